"""
One input message from the command line, where no ``ros2 topic pub`` exists (trb-publish).

:func:`input_message` builds the message of each input the node takes (speed, fastener,
roughness, train position, measured passage) with the node's own encoders, and
:func:`publish_once` sends it with the input's declared QoS once a subscriber has matched
(a volatile message sent before discovery is lost), then waits for a reliable one to be
acknowledged; :func:`use_fast_acks` (trb-publish's start) has that acknowledgement come at once.
"""
from __future__ import annotations

import os
from pathlib import Path
import time

from . import messages as conv
from .interface import TOPICS

__all__ = ['INPUT_KINDS', 'input_message', 'publish_once', 'PublishError', 'use_fast_acks',
           'FAST_ACKS_PROFILE']

#: what trb-publish sends: ``{kind: input topic key}``
INPUT_KINDS = {'speed': 'speed', 'fastener': 'fastener_params', 'roughness': 'roughness',
               'position': 'train_position', 'passage': 'measured_vibration'}


#: a best-effort input (the speed) is sent this many times, :data:`BEST_EFFORT_PERIOD_S`
#: apart, as a sensor's stream repeats it; the node takes a repeat as no change.  Over a
#: second, not at once: our writer has matched the node's reader when it sends, but the
#: reader may not have matched our writer yet, and a best-effort reader drops what comes
#: from a writer it does not know (found in CI under load: 3 repeats within 0.1 s, all lost)
BEST_EFFORT_REPEATS = 10
BEST_EFFORT_PERIOD_S = 0.1


#: trb-publish's Fast DDS profile: its writers' heartbeat every 50 ms.  A reliable reader
#: acknowledges a sample when a heartbeat comes, Fast DDS sends one every 3 s by default, and
#: trb-publish waits for the acknowledgement: every reliable input took 3 s more than it needs
#: (docs/benchmarks.md, "trb-publish")
FAST_ACKS_PROFILE = Path(__file__).with_name('fast_acks.xml')
#: the variables that name a Fast DDS profiles file (2.x, 3.x): the user's own wins
_PROFILE_VARIABLES = ('FASTRTPS_DEFAULT_PROFILES_FILE', 'FASTDDS_DEFAULT_PROFILES_FILE')


def use_fast_acks(environ=os.environ) -> bool:
    """
    Have this process's Fast DDS writers send heartbeats every 50 ms (:data:`FAST_ACKS_PROFILE`).

    Call before rclpy starts, in a process of its own (trb-publish's).  Left alone (False)
    when the user names a profiles file of their own or another middleware
    (``RMW_IMPLEMENTATION``); True when set.
    """
    if any(v in environ for v in _PROFILE_VARIABLES) or \
            environ.get('RMW_IMPLEMENTATION', 'rmw_fastrtps_cpp') != 'rmw_fastrtps_cpp':
        return False
    environ['FASTRTPS_DEFAULT_PROFILES_FILE'] = str(FAST_ACKS_PROFILE)
    return True


class PublishError(RuntimeError):
    """The message could not be delivered (one line says why)."""


def input_message(kind: str, values: dict, stamp=None):
    """
    Give the message of input ``kind`` (:data:`INPUT_KINDS`) from ``values``.

    ``speed``: ``speed_mps`` (m/s); ``fastener``: any of ``stiffness_n_per_m`` (N/m),
    ``slope``, ``loss_factor``, ``reference_frequency_hz`` (Hz), ``spacing_m`` (m);
    ``roughness``: ``wavelength_m`` (m) and ``level_db`` (dB re 1 µm), lists;
    ``position``: ``train_id``, ``chainage_m`` (m), ``speed_mps`` (m/s);
    ``passage``: ``passage`` (a :class:`trb_ros.measurement.Passage`).  ``stamp`` the
    header stamp (builtin_interfaces Time), None: now (the wall clock).
    """
    if stamp is None:
        from rclpy.clock import Clock, ClockType
        stamp = Clock(clock_type=ClockType.SYSTEM_TIME).now().to_msg()
    if kind == 'speed':
        return conv.twist_message(values['speed_mps'], stamp)
    if kind == 'fastener':
        return conv.fastener_message(stamp, **values)
    if kind == 'roughness':
        return conv.roughness_message(values['wavelength_m'], values['level_db'], stamp)
    if kind == 'position':
        return conv.odometry_message(values['train_id'], values['chainage_m'],
                                     values['speed_mps'], stamp)
    if kind == 'passage':
        return conv.measured_vibration_message(values['passage'], stamp)
    raise ValueError(f'input {kind!r}; allowed: ' + ', '.join(INPUT_KINDS))


def publish_once(kind: str, messages, *, topic: str | None = None, wait_s: float = 10.0,
                 node_name: str = 'trb_publish') -> tuple:
    """
    Publish ``messages`` (a list) on input ``kind``'s topic; give (topic, subscribers).

    ``topic``: the name to publish on (default the input's, e.g. ``speed``, resolved in
    the root namespace).  Waits up to ``wait_s`` seconds for a subscriber, and after
    sending for a reliable input's acknowledgements; a best-effort one is sent
    :data:`BEST_EFFORT_REPEATS` times over a second.  Raises PublishError when no
    subscriber matched.
    """
    import rclpy
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor
    key = INPUT_KINDS[kind]
    declared = TOPICS[key]
    context = Context()
    rclpy.init(args=[node_name], context=context)
    node = rclpy.create_node(node_name, context=context)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    try:
        pub = node.create_publisher(declared.message_class(), topic or key,
                                    declared.qos.profile())
        name = pub.topic_name
        end = time.monotonic() + wait_s
        while pub.get_subscription_count() == 0 and time.monotonic() < end:
            executor.spin_once(timeout_sec=0.05)
        subscribers = pub.get_subscription_count()
        if not subscribers:
            raise PublishError(f'no subscriber of {name} after {wait_s:g} s (is the node '
                               'running, in this ROS_DOMAIN_ID and namespace?); nothing sent')
        reliable = declared.qos.reliability == 'reliable'
        for _ in range(1 if reliable else BEST_EFFORT_REPEATS):
            for m in messages:
                pub.publish(m)
            if not reliable:
                next_send = time.monotonic() + BEST_EFFORT_PERIOD_S
                while time.monotonic() < next_send:
                    executor.spin_once(timeout_sec=max(0.0, next_send - time.monotonic()))
        if reliable:
            pub.wait_for_all_acked(rclpy.duration.Duration(seconds=wait_s))
        else:
            executor.spin_once(timeout_sec=0.2)       # best effort: let it leave
        return name, subscribers
    finally:
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown(context=context)
