"""
Replaying a recording onto the graph with its recorded timing and QoS (``trb-replay``).

:func:`plan_replay` chooses the topics and the messages (only those a subscriber could
decode); :func:`replay` publishes them as recorded (raw CDR), at their recorded log-time
spacing divided by ``rate``, on publishers with the recorded QoS (a latched topic is
published transient-local, so late joiners still get its last message).  Before the first
message it waits (up to ``wait_s``) for a subscriber on every volatile topic, since a
volatile message sent before discovery is lost.

The recorded node's own parameter changes (its ``/parameter_events``) are replayed as what
they were, atomic parameter sets on that node (:func:`parameter_sets`), at their times, in
order with the messages: every result of the recording is then made again, those of
parameter-service calls too.  The changes the node made itself from a replayed input (a
``fastener_params`` or ``roughness`` message sets the node's own parameters) are left to
that input, which makes them again: replaying both would compute each twice.
"""
from __future__ import annotations

from dataclasses import dataclass, field
import time

from . import messages as conv
from .interface import INPUTS, message_class, NODE_NAME, QoS, TOPICS
from ..recording.mcap import RecordingError

__all__ = ['qos_from_metadata', 'parse_remaps', 'ReplayPlan', 'plan_replay', 'replay',
           'ParameterSet', 'parameter_sets']

#: The inputs that set the node's own parameters (the node's handlers, trb_ros.ros.node).
_SETTING_INPUTS = ('fastener_params', 'roughness')


def qos_from_metadata(text: str):
    """Return the QoSProfile of an ``offered_qos_profiles`` YAML list (first profile)."""
    return QoS.from_metadata(text).profile()


def parse_remaps(items) -> dict:
    """Return ``{from: to}`` of ``FROM:=TO`` items; ValueError names a malformed one."""
    out = {}
    for it in items or ():
        if ':=' not in it:
            raise ValueError(f'--remap {it!r}: expected FROM:=TO')
        a, b = it.split(':=', 1)
        out[a] = b
    return out


@dataclass
class ParameterSet:
    """One recorded parameter change of ``node``: ``parameters`` (rcl_interfaces Parameter)."""

    log_time_ns: int
    node: str
    parameters: list


@dataclass
class ReplayPlan:
    """
    What :func:`replay` sends: topics ``{name: (type, qos text)}``, messages in order.

    ``parameter_sets``: the :class:`ParameterSet` list to make on the recorded node;
    ``left_to_inputs``: the recorded changes a replayed input makes again; ``target``: the
    node the replayed inputs feed (:func:`fed_node`), the only one parameters are set on;
    ``foreign``: recorded parameter changes of any other node, skipped.
    """

    topics: dict
    messages: list
    skipped: dict = field(default_factory=dict)     # {topic: messages that do not decode}
    parameter_sets: list = field(default_factory=list)
    left_to_inputs: int = 0
    target: str = ''
    foreign: int = 0


def fed_node(topics) -> str:
    """
    Give the full name of the node that replayed input topics feed, or '' if none.

    The node whose input ``/ns/speed`` is, is ``/ns/trb_spectra``: a replay sets parameters
    on the node it publishes inputs to, never on a node a recorded event names.
    """
    for t in sorted(topics, key=lambda t: t.endswith('/train_position')):  # a line's: last
        ns, _, leaf = t.rpartition('/')
        if leaf in INPUTS or t.split('/')[-2:-1] == ['acceleration']:
            if leaf not in INPUTS:          # acceleration/<component>
                ns = ns.rpartition('/')[0]
            return f'{ns}/{NODE_NAME}'
    return ''


def _python(value):
    """Return a ParameterValue as a plain Python value (lists for arrays)."""
    from rclpy.parameter import parameter_value_to_python
    return _plain(parameter_value_to_python(value))


def _plain(v):
    """Return ``v`` with an array (array.array, tuple, list) as a list."""
    return v if isinstance(v, (bool, int, float, str)) or v is None else list(v)


def parameter_sets(recording, replayed_topics=()) -> tuple:
    """
    Return the recorded node's own parameter changes to make again, and how many are not.

    ``(sets, left_to_inputs)``: a :class:`ParameterSet` per recorded ``/parameter_events``
    message with changed parameters, except those a replayed input (``fastener_params`` or
    ``roughness`` in ``replayed_topics``) makes again: the node sets its own parameters from
    such an input, so its next change that equals what that input asks for (the node's own
    decoding, at the parameters of the time) is left to the input.
    """
    from rcl_interfaces.msg import ParameterEvent
    from rclpy.serialization import deserialize_message
    known = recording.topics()
    if '/parameter_events' not in known:
        return [], 0
    state = recording.parameter_snapshot()          # the parameters at the file's start
    inputs = {}
    for t in replayed_topics:
        key = next((k for k in _SETTING_INPUTS if t.rsplit('/', 1)[-1] == k), None)
        if key is not None:
            inputs[t] = key
    pending: list = []                  # what the replayed inputs will set, in order
    sets, left = [], 0
    for m in recording.messages:
        if m.topic in inputs:
            try:
                msg = deserialize_message(m.data, TOPICS[inputs[m.topic]].message_class())
                if inputs[m.topic] == 'fastener_params':
                    changes = conv.fastener_update_from_diagnostics(
                        msg, state.get('fastener.reference_frequency_hz', 0.0)).changes
                else:
                    changes = conv.roughness_from_diagnostics(msg)
            except Exception:           # noqa: BLE001 - the node refused it: it sets nothing
                continue
            pending.append({k: _plain(v) for k, v in changes.items()})
            continue
        if m.topic != '/parameter_events':
            continue
        try:
            ev = deserialize_message(m.data, ParameterEvent)
        except Exception:               # noqa: BLE001 - malformed CDR in the file
            continue
        made = list(ev.new_parameters) + list(ev.changed_parameters)  # new: was unset
        if not made:
            continue
        changed = {p.name: _python(p.value) for p in made}
        state.update(changed)
        match = next((k for k, want in enumerate(pending) if want == changed), None)
        if match is not None:
            del pending[:match + 1]     # the earlier ones were refused by the node
            left += 1
            continue
        sets.append(ParameterSet(m.log_time_ns, ev.node, made))
    return sets, left


def plan_replay(recording, topics=None, parameters: bool = True) -> ReplayPlan:
    """
    Choose what to replay of a :class:`~trb_ros.recording.mcap.RecordedFile`.

    ``topics``: the topics to replay (default: every topic but ``/parameter_events``).  When
    they include one of the node's inputs, the node's parameter changes are replayed as
    parameter sets (:func:`parameter_sets`), unless ``parameters`` is False.
    Messages that do not deserialize are left out and counted per topic.  Raises
    RecordingError for a topic the file does not hold.
    """
    from rclpy.serialization import deserialize_message
    known = recording.topics()
    if topics:
        missing = [t for t in topics if t not in known]
        if missing:
            raise RecordingError(f'{recording.path}: topic {missing[0]} is not in the recording '
                                 f'(topics: {", ".join(sorted(known))})')
        chosen = [t for t in topics if t != '/parameter_events']
    else:
        chosen = [t for t in known if t != '/parameter_events']
    msgs, skipped = [], {}
    for m in recording.messages:            # never send what a subscriber could not decode
        if m.topic not in chosen:
            continue
        try:
            deserialize_message(m.data, message_class(known[m.topic][0]))
        except Exception:                   # noqa: BLE001 - malformed CDR in the file
            skipped[m.topic] = skipped.get(m.topic, 0) + 1
            continue
        msgs.append(m)
    # a replay that feeds the node (one of its inputs) makes its parameter changes too;
    # one of outputs only (to look at them) sets nothing on a node
    target = fed_node(chosen)
    sets, left = parameter_sets(recording, chosen) if parameters and target else ([], 0)
    own = [s for s in sets if s.node == target]
    return ReplayPlan({t: known[t] for t in chosen}, msgs, skipped, own, left, target,
                      foreign=len(sets) - len(own))


#: the seconds of wall time between two progress lines of a replay
PROGRESS_PERIOD_S = 5.0


def _feeds_a_node(topic: str) -> bool:
    """Tell whether a recorded topic is one of the node's inputs (its last names)."""
    return any(topic == f'/{key}' or topic.endswith(f'/{key}') for key in INPUTS)


def replay(plan: ReplayPlan, *, rate=1.0, remap=None, wait_s=10.0, linger_s=1.0,
           warn=print, node_name='trb_replay', progress=None) -> float:
    """
    Publish ``plan`` on a node of its own; return the seconds the messages took.

    ``remap``: ``{recorded topic or node: name to use}``; ``warn`` gets one line when a
    volatile input of the node has no subscriber, or the recorded node no parameter
    service, after ``wait_s``, and for each parameter set the node refuses.  Only the
    node's inputs are waited for (a volatile output such as ``/diagnostics`` is heard by
    whoever listens).  A parameter set is made once the messages before it are sent, and
    waited for (up to ``wait_s``) before the next.  ``progress(sent, total, recorded_s,
    span_s)`` is called every :data:`PROGRESS_PERIOD_S` seconds of the replay.
    """
    import rclpy
    from rcl_interfaces.srv import SetParametersAtomically
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.qos import DurabilityPolicy
    remap = remap or {}
    context = Context()
    rclpy.init(args=[node_name], context=context)   # our argv is not rcl's: no remap rules
    node = rclpy.create_node(node_name, context=context)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)

    def spin(timeout):
        executor.spin_once(timeout_sec=timeout)
    try:
        pubs, volatile, clients = {}, [], {}
        for t, (type_name, qos_text) in plan.topics.items():
            qos = qos_from_metadata(qos_text)
            pubs[t] = node.create_publisher(message_class(type_name), remap.get(t, t), qos)
            if qos.durability != DurabilityPolicy.TRANSIENT_LOCAL and _feeds_a_node(t):
                volatile.append(t)
        if plan.foreign:
            warn(f'{plan.foreign} recorded parameter change(s) of nodes other than '
                 f'{plan.target} (the node the replayed inputs feed) are skipped')
        for ps in plan.parameter_sets:          # all of plan.target, the node it feeds
            if ps.node not in clients:
                target = remap.get(ps.node, ps.node)
                clients[ps.node] = node.create_client(
                    SetParametersAtomically, f'{target.rstrip("/")}/set_parameters_atomically')
        end = time.monotonic() + wait_s
        while time.monotonic() < end and not (
                all(pubs[t].get_subscription_count() > 0 for t in volatile)
                and all(c.service_is_ready() for c in clients.values())):
            spin(0.05)
        waiting = [remap.get(t, t) for t in volatile if pubs[t].get_subscription_count() == 0]
        if waiting:
            warn(f'no subscriber on {", ".join(waiting)} after {wait_s:g} s; replaying anyway')
        absent = [remap.get(n, n) for n, c in clients.items() if not c.service_is_ready()]
        if absent:
            warn(f'no parameter service of {", ".join(absent)} after {wait_s:g} s; its '
                 'recorded parameter changes are skipped')
        timeline = sorted([(m.log_time_ns, 0, k, m) for k, m in enumerate(plan.messages)] +
                          [(ps.log_time_ns, 1, k, ps)
                           for k, ps in enumerate(plan.parameter_sets)],
                          key=lambda e: e[:3])
        if not timeline:
            return 0.0
        t_rec0 = timeline[0][0]
        span_s = (timeline[-1][0] - t_rec0) / 1e9
        t0 = time.monotonic()
        next_report = t0 + PROGRESS_PERIOD_S
        for sent, (log_time_ns, kind, _, item) in enumerate(timeline):
            due = t0 + (log_time_ns - t_rec0) / 1e9 / rate
            while True:
                now = time.monotonic()
                if progress is not None and now >= next_report:
                    next_report += PROGRESS_PERIOD_S
                    progress(sent, len(timeline), min((now - t0) * rate, span_s), span_s)
                left = due - now
                if left <= 0:
                    break
                spin(min(left, 0.05))
            if kind == 0:
                pubs[item.topic].publish(item.data)
            elif clients[item.node].service_is_ready():
                _set_parameters(node, clients[item.node], item, wait_s, spin, warn)
        took = time.monotonic() - t0
        end = time.monotonic() + linger_s
        while time.monotonic() < end:
            spin(0.05)
        return took
    finally:
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown(context=context)


def _set_parameters(node, client, item: ParameterSet, wait_s, spin, warn):
    """Make one recorded parameter set, waiting for its answer; one line if it fails."""
    from rcl_interfaces.srv import SetParametersAtomically
    from .service_call import call
    request = SetParametersAtomically.Request(parameters=item.parameters)
    # sent again while unanswered (an answer to another process can be lost: service_call);
    # the same values set twice are set once
    future = call(lambda: client.call_async(request), spin, wait_s)
    names = ', '.join(p.name for p in item.parameters)
    if future is None:
        warn(f'setting {names} on {item.node}: no answer after {wait_s:g} s')
    elif not future.result().result.successful:
        warn(f'setting {names} on {item.node} was refused: {future.result().result.reason}')
