"""
``trb-foxglove``'s ROS side: discover every section on the graph and serve its outputs.

:class:`FoxgloveBridge` is a node of its own (``trb_foxglove``) in its own process: the
sections do not know it exists.  Every second it reads the graph: a topic
``<node>/bands`` of type DiagnosticArray is a section (a trb_spectra node or a fleet section,
any process, any machine of the domain; ``namespace`` limits it to names under it), and it
subscribes to the section's outputs with their declared QoS (:data:`trb_ros.ros.interface.TOPICS`),
its health in ``/diagnostics``, its ``section.chainage_m`` (parameter service, asked again
while unanswered: :mod:`trb_ros.ros.service_call`), and every
``nav_msgs/Odometry`` topic a section listens to (the trains).  Each message is decoded by
:mod:`trb_ros.ros.messages`, rendered by :mod:`trb_ros.view` and logged on one Foxglove
channel per section and output, named after the ROS topic, with its JSON schema; the line
picture (``/trb_foxglove/line``, foxglove.SceneUpdate) and one figure against chainage
(``/trb_foxglove/along_line``) are logged whenever a section's level or a train moves.

Threads: everything here runs on the bridge's one executor thread; the Foxglove server's
own threads only take what is logged (a copy) and send it, each client from a bounded
queue of ``backlog`` messages (the oldest dropped first), so a slow client costs the bridge
a bounded amount and the sections nothing.
"""
from __future__ import annotations

import json
import math

import foxglove
from foxglove import Channel, Schema
from foxglove.channels import SceneUpdateChannel
from foxglove.websocket import ServerListener
from rclpy.node import Node

from . import messages as conv
from .interface import NODE_NAME, TOPICS
from .service_call import ServiceCall
from ..model import MODELS
from ..view import ALONG_LINE_TOPIC, figure_along_line, line_scene, LINE_TOPIC, LineState
from ..view import render, schema_of, SectionView

__all__ = ['FoxgloveBridge', 'LineFeed', 'Listener', 'write_foxglove_mcap', 'serve',
           'ServeError', 'BRIDGE_NODE', 'LINE_TOPIC', 'ALONG_LINE_TOPIC', 'LOOPBACK']

BRIDGE_NODE = 'trb_foxglove'
_OUTPUTS = ('bands', 'spectra', 'third_octave', 'passage', 'pad_estimate', 'residual')
_DECODE = {'bands': conv.bands_from_message, 'spectra': conv.spectra_from_message,
           'third_octave': conv.third_octave_from_message, 'passage': conv.passage_from_message,
           'pad_estimate': conv.pad_estimate_from_message,
           'residual': conv.residual_from_message}
_LEVELS = {'OK': 0, 'WARN': 1, 'ERROR': 2, 'STALE': 3}
_ODOMETRY = 'nav_msgs/msg/Odometry'


class _Channels:
    """
    Hold the Foxglove channels and each one's latest message.

    A channel is made on first use with the first object's schema; its latest message is
    sent again to a client that subscribes (the sections' outputs are latched: a viewer
    that connects sees the line at once, not at its next change).

    The executor thread logs; the server's thread asks for a channel's latest on a
    subscription (:meth:`resend`): the one lock here is all that crosses.
    """

    def __init__(self, context=None):
        import threading
        self._context, self._channels, self._latest = context, {}, {}
        self._lock = threading.Lock()

    def log(self, topic: str, kind: str, obj: dict, log_time=None):
        """Log ``obj`` as JSON on ``topic`` (its schema ``kind``'s, from the first object)."""
        def make():
            schema = Schema(name=f'trb_ros.{kind}', encoding='jsonschema',
                            data=json.dumps(schema_of(kind, obj)).encode())
            return Channel(topic, schema=schema, message_encoding='json', context=self._context)
        self._send(topic, make, json.dumps(obj, allow_nan=False).encode(), log_time)

    def scene(self, topic: str, update, log_time=None):
        """Log a ``foxglove.SceneUpdate`` on ``topic``."""
        self._send(topic, lambda: SceneUpdateChannel(topic, context=self._context), update,
                   log_time)

    def _send(self, topic, make, msg, log_time):
        with self._lock:
            ch = self._channels.get(topic)
            if ch is None:
                ch = self._channels[topic] = make()
            self._latest[ch.id()] = (ch, msg)
        ch.log(msg, log_time=log_time)

    def resend(self, channel_id: int):
        """Log channel ``channel_id``'s latest message again (the server's thread)."""
        with self._lock:
            ch, msg = self._latest.get(channel_id, (None, None))
        if ch is not None:
            ch.log(msg)

    @property
    def topics(self) -> list:
        with self._lock:
            return sorted(self._channels)


class Listener(ServerListener):
    """The server's listener: a client's subscription gets the channel's latest message."""

    def __init__(self):
        self.channels = None

    def on_subscribe(self, client, channel):
        """Send the latest message of ``channel`` (the server's thread)."""
        if self.channels is not None:
            self.channels.resend(channel.id)


class LineFeed:
    """
    What the bridge does with each message, without a graph: decode, render, log, draw.

    One owner: the thread that feeds it (the bridge's executor, or a file's reader).
    ``log_time`` (ns) is the message's time in a file; live, the server's clock.
    """

    def __init__(self, channels: _Channels, figure: str):
        self.channels, self.figure = channels, figure
        self.line = LineState()

    def add_section(self, section: str):
        self.line.sections.setdefault(section, SectionView())

    def place(self, section: str, chainage_m, span_m, log_time=None):
        """Set a section's chainage and span (m) when they are numbers (chainage >= 0)."""
        view = self.line.sections.setdefault(section, SectionView())
        if isinstance(chainage_m, (int, float)) and chainage_m >= 0:
            view.chainage_m = float(chainage_m)
        if isinstance(span_m, (int, float)) and span_m > 0:
            view.span_m = float(span_m)
        self.draw(log_time)

    def output(self, section: str, kind: str, msg, log_time=None) -> str:
        """Serve one output message; give '' or the one line why it was not shown."""
        try:
            obj = render(kind, _DECODE[kind](msg), section=section)
        except (ValueError, KeyError, IndexError, TypeError) as e:
            return f'{section}/{kind}: not shown: {e}'
        self.channels.log(f'{section}/{kind}', kind, obj, log_time)
        view = self.line.sections.setdefault(section, SectionView())
        if kind == 'bands':
            view.level = int(obj['level'])
            worst = [f.get(self.figure) for m in MODELS for f in obj.get(m, {}).values()]
            worst = [v for v in worst if isinstance(v, float)]
            view.figure = max(worst) if worst else math.nan
            if isinstance(obj.get('span_m'), float):
                view.span_m = obj['span_m']
            self.draw(log_time)
        elif kind == 'pad_estimate':
            view.pad_level = _LEVELS.get(str(obj.get('level')), 3)
            self.draw(log_time)
        return ''

    def diagnostics(self, msg, log_time=None):
        """Serve the health status of each known section in a ``/diagnostics`` message."""
        for st in msg.status:
            section, _, what = st.name.partition(': ')
            if what == 'health' and section in self.line.sections:
                values = conv.status_values(st)
                values['level'] = st.level[0] if isinstance(st.level, bytes) else st.level
                self.channels.log(f'{section}/health', 'health',
                                  render('health', values, section=section), log_time)

    def position(self, msg, log_time=None):
        """Move a train to the chainage a ``train_position`` Odometry reports."""
        try:
            report = conv.position_from_odometry(msg, 0.0)
        except conv.InputError:
            return
        self.line.trains[report.train_id] = report.chainage_m
        self.draw(log_time)

    def draw(self, log_time=None):
        self.channels.scene(LINE_TOPIC, line_scene(self.line), log_time)
        self.channels.log(ALONG_LINE_TOPIC, 'along_line',
                          figure_along_line(self.line, self.figure), log_time)


class FoxgloveBridge(Node):
    """
    Serve every section's outputs as Foxglove channels (see the module docstring).

    Parameters
    ----------
    namespace : str
        Only sections whose node name is under it ('/' for all).
    figure : str
        The ``~/bands`` figure drawn against chainage (the worst over models and
        components), e.g. ``vlz_max_db``.
    context : foxglove.Context, optional
        Where the channels log (the server's); default the SDK's global context.
    listener : Listener, optional
        The server's listener: a subscription gets the channel's latest message.
    discovery_s : float
        How often the graph is read (s).
    rclpy_context : rclpy.context.Context, optional
        The node's rclpy Context (a test's own); default the global one.

    """

    def __init__(self, *, namespace: str = '/', figure: str = 'vlz_max_db', context=None,
                 listener: Listener | None = None, discovery_s: float = 1.0,
                 rclpy_context=None):
        super().__init__(BRIDGE_NODE, context=rclpy_context)
        self._ns = '/' + namespace.strip('/')
        channels = _Channels(context)
        if listener is not None:
            listener.channels = channels
        self.feed = LineFeed(channels, figure)
        self._sections, self._odometry, self._params, self._subs = set(), set(), {}, []
        self._asked = {}                # section: its ServiceCall for chainage and span
        from diagnostic_msgs.msg import DiagnosticArray
        self._subs.append(self.create_subscription(
            DiagnosticArray, '/diagnostics', self.feed.diagnostics,
            TOPICS['/diagnostics'].qos.profile()))
        self._timer = self.create_timer(discovery_s, self.discover)
        self.discover()

    def _mine(self, name: str) -> bool:
        return self._ns == '/' or name == self._ns or name.startswith(self._ns + '/')

    def discover(self):
        """Read the graph once: subscribe to new sections and train feeds (executor thread)."""
        for topic, types in self.get_topic_names_and_types():
            if (topic.endswith('/bands') and 'diagnostic_msgs/msg/DiagnosticArray' in types
                    and topic.count('/') >= 2):
                section = topic[:-len('/bands')]
                if section not in self._sections and self._mine(section) \
                        and section.rsplit('/', 1)[-1] == NODE_NAME:
                    self._add_section(section)
            elif _ODOMETRY in types and topic not in self._odometry:
                # a section's, or a fleet's node (trb_spectra_fleet_*) that reads the line
                if any(i.node_name.startswith(NODE_NAME) and (self._mine(topic) or self._mine(
                        f'{i.node_namespace.rstrip("/")}/{i.node_name}'))
                       for i in self.get_subscriptions_info_by_topic(topic)):
                    self._odometry.add(topic)
                    declared = TOPICS['train_position']
                    self._subs.append(self.create_subscription(
                        declared.message_class(), topic, self.feed.position,
                        declared.qos.profile()))
        for section, client in list(self._params.items()):
            asked = self._asked.get(section)
            if asked is None and client.services_are_ready():
                # asked again while unanswered: an answer to another process can be lost
                self._asked[section] = asked = ServiceCall(
                    lambda c=client: c.get_parameters(['section.chainage_m', 'bridge.span_m']))
            answer = asked.poll() if asked is not None else None
            if answer is not None:
                del self._params[section], self._asked[section]
                self._placed(section, answer)

    def _add_section(self, section: str):
        self._sections.add(section)
        self.feed.add_section(section)
        for kind in _OUTPUTS:
            declared = TOPICS[f'~/{kind}']
            self._subs.append(self.create_subscription(
                declared.message_class(), f'{section}/{kind}',
                lambda m, s=section, k=kind: self._output(s, k, m), declared.qos.profile()))
        from rclpy.parameter_client import AsyncParameterClient
        self._params[section] = AsyncParameterClient(self, section)
        self.get_logger().info(f'serving section {section}')

    def _output(self, section, kind, msg):
        why = self.feed.output(section, kind, msg)
        if why:
            self.get_logger().warning(why)

    def _placed(self, section, future):
        try:
            values = [conv.parameter_value(v) for v in future.result().values]
        except Exception:                   # noqa: BLE001 - a section gone meanwhile
            return
        self.feed.place(section, *(values + [None, None])[:2])

    @property
    def channel_topics(self) -> list:
        """Give the Foxglove channels made so far (their topics)."""
        return self.feed.channels.topics


class ServeError(RuntimeError):
    """The server cannot start (the address is taken or not this machine's): one line."""


#: the addresses that reach this machine only
LOOPBACK = ('127.0.0.1', 'localhost', '::1')


def serve(*, host: str = '127.0.0.1', port: int = 8765, namespace: str = '/',
          figure: str = 'vlz_max_db', backlog: int = 64, say=print, warn=print) -> None:
    """
    Run the bridge until SIGINT/SIGTERM: a Foxglove server and the ROS node that feeds it.

    Parameters
    ----------
    host, port : str, int
        Where the WebSocket server listens (port 0: any free one, said in the first line).
    namespace : str
        Only sections under it.
    figure : str
        The ``~/bands`` figure drawn against chainage.
    backlog : int
        Messages queued per client before the oldest is dropped.
    say, warn : callable(str)
        Where its lines go: "serving ws://...", "stopped"; a bind beyond this machine.

    """
    import rclpy
    from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
    from .launch import init_ros, spin_until_stop, stop_on_signals, wake_on_stop
    from ..host import EARLY_STOP, ignore_stop_signals, say_stacks_if_stuck
    from ..host import stop_early_on_signals
    stop_early_on_signals()             # a stop from here on is a flag, then a wake: launch's
    listener = Listener()
    try:
        server = foxglove.start_server(name='trb_ros', host=host, port=port,
                                       message_backlog_size=backlog, server_listener=listener)
    except Exception as e:              # noqa: BLE001 - the SDK's bind error, as one line
        raise ServeError(f'cannot serve on {host}:{port}: {e}') from None
    node = executor = None
    try:                                # a stop at any moment from here: the same clean end
        if host not in LOOPBACK:
            warn(f'bound to {host}, not 127.0.0.1: anyone who can reach this address sees '
                 'the line (the Foxglove protocol has no authentication)')
        init_ros(['trb-foxglove'])
        stop_on_signals()
        node = FoxgloveBridge(namespace=namespace, figure=figure, listener=listener)
        executor = SingleThreadedExecutor()
        executor.add_node(node)
        wake_on_stop(executor.wake)
        if not EARLY_STOP.is_set():     # a stop before here: the pipe's thread shut rclpy down
            say(f'serving ws://{host}:{server.port} (sections under {namespace}); open it in '
                'Foxglove: Open connection, Foxglove WebSocket')
            spin_until_stop(executor)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except Exception:
        if not EARLY_STOP.is_set():     # a stop shuts the context down under a callback;
            raise                       # anything else (rclpy's start failing) is an error
    finally:
        ignore_stop_signals()           # a second stop must not cut the closing short
        say_stacks_if_stuck()
        server.stop()
        if executor is not None:
            executor.shutdown()
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    say('stopped')


def write_foxglove_mcap(recordings, out) -> dict:
    """
    Write recordings as the live bridge serves them: one MCAP of the same channels.

    ``recordings``: the RecordedFiles of :func:`trb_ros.ros.review.read_recordings` (what
    ``trb-review`` reviews); ``out``: the new MCAP file.  Every recorded section output,
    health status and train position goes through the same :class:`LineFeed` as live, at
    its recorded log time, so that Foxglove opens the file with the same layout and scrubs a
    recorded day with its own player; a record that does not decode is left out.  Gives
    ``{topic: messages written}``.  ``out`` is made new (an existing file is refused by the
    SDK) and removed again if the writing fails, so that no half file is left.
    """
    from pathlib import Path
    from rclpy.serialization import deserialize_message
    from .interface import message_class
    context = foxglove.Context()
    counts = {}
    writer = foxglove.open_mcap(str(out), allow_overwrite=False, context=context)
    try:
        feed = LineFeed(_Channels(context), 'vlz_max_db')
        for r in recordings:
            snap = r.parameter_snapshot()
            for topic in r.topics():
                if topic.endswith(f'/{NODE_NAME}/bands'):
                    feed.place(topic[:-len('/bands')], snap.get('section.chainage_m'),
                               snap.get('bridge.span_m'))
        messages = sorted((m for r in recordings for m in r.messages),
                          key=lambda m: m.log_time_ns)
        classes = {}
        for m in messages:
            section, _, kind = m.topic.rpartition('/')
            output = kind in _OUTPUTS and section.endswith(f'/{NODE_NAME}')
            if not (output or m.topic == '/diagnostics' or m.type_name == _ODOMETRY):
                continue
            try:
                if m.type_name not in classes:
                    classes[m.type_name] = message_class(m.type_name)
                msg = deserialize_message(m.data, classes[m.type_name])
                if output:
                    if feed.output(section, kind, msg, m.log_time_ns):
                        continue                    # not shown (its line), not counted
                elif m.topic == '/diagnostics':
                    feed.diagnostics(msg, m.log_time_ns)
                else:
                    feed.position(msg, m.log_time_ns)
            except Exception:               # noqa: BLE001 - a record that does not decode
                continue
            counts[m.topic] = counts.get(m.topic, 0) + 1
    except BaseException:
        writer.close()
        Path(out).unlink(missing_ok=True)           # ours, just made: no half file stays
        raise
    writer.close()
    return counts
