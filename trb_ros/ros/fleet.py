"""
``trb_spectra_fleet``: one process hosting one ``trb_spectra`` node per bridge section.

    trb_spectra_fleet --sections FILE.yaml [--workers N] [--processes N | --shard i/N]
                      [--ros-args ...]

``--processes N`` (default: the cores) runs the sections as N fleet processes, identical
geometries together (:func:`~trb_ros.ros.sections.assign_shards`); ``--shard i/N`` runs part
i of N in this process, so that one file serves several machines on one ROS domain.  A
section's names, topics, parameters and files do not depend on where it runs.

Each section (:mod:`trb_ros.ros.sections`) is a :class:`~trb_ros.ros.node.TRBSpectraNode` in its
own namespace, with its own parameters, ``section_id`` and record directory, and the same
topics, QoS, parameters, services, ``/diagnostics`` and recordings as a lone
``trb_spectra_node``.  What the nodes share (:class:`~trb_ros.live.worker.ComputeShare`):

- identical geometries are solved once (the speed- and pad-independent rail-bridge system,
  and its eigensolutions): every later stage stays each section's own, so a pad or speed
  change in one section never changes another's results;
- a bound on recomputes at once over all sections (``--workers``, the file's ``workers:``,
  default the cores), each section still coalescing its own inputs on its own thread: one
  slow section holds one slot, never the executor or the others;
- one executor (single-threaded: the callbacks only decode and hand over);
- one ``/parameter_events`` subscription, on the first section's node, that hands each
  section its own events to record: every section subscribing itself made each of the
  ~90 events a section publishes as it declares its parameters a delivery to every other
  section, and the start-up quadratic in the sections;
- for the sections on a line (``section.chainage_m``), one ``train_position`` subscription
  per topic they resolve it to (:class:`FleetLine`): a report is decoded once and handed to
  the sections whose span it touches, and to those the train is on, so that what it costs
  does not grow with the sections it does not concern; spans that overlap stop start-up
  with one line.

``--ros-args`` apply to every section (``-p use_sim_time:=true``, ``-p fastener.slope:=0.2``
over the sections file's values, ``--log-level``); a section's ``remap:`` is its own.
SIGINT, SIGTERM and SIGHUP stop every section, each recording finished; a bad section stops
start-up with one line naming the section and the parameter, before any node starts.
"""
from __future__ import annotations

import argparse
import os
import sys
import threading
import time

from rcl_interfaces.msg import ParameterEvent
import rclpy
from rclpy.clock import Clock, ClockType
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.serialization import deserialize_message

from . import messages as conv
from .interface import TOPICS
from .launch import cli_parameters, ignore_stop_signals, run, Running, StartupError
from .launch import spin_until_stop, stopped_starting
from .node import STOP_TIMEOUT_S, TRBSpectraNode
from .parameters import parameter_overrides
from .sections import assign_shards, parse_shard, record_budget_warnings, SectionsError
from .sections import SectionsFile
from ..host import available_cores, EARLY_STOP, limit_math_threads, STOP_SIGNALS
from ..line import LineError, LineIndex
from ..live.health import truncate
from ..live.worker import ComputeShare

__all__ = ['TRBSpectraFleet', 'main', 'FLEET_STOP_S']

#: How long after its stop begins (s) a fleet still takes nodes off the graph; the rest
#: leave with the process.  The stop takes the longer of this and finishing the files (200
#: sections: 0.7 s here), so that a supervisor's grace (``ros2 launch``: 5 s) does not run
#: out however many sections there are.
FLEET_STOP_S = 2.0


class TRBSpectraFleet:
    """
    The nodes of a sections file, in one Context.

    Parameters
    ----------
    sections : list of ResolvedSection
        From :meth:`trb_ros.ros.sections.SectionsFile.resolve`.
    context : rclpy.context.Context, optional
    workers : int, optional
        Recomputes at once over all sections (default: the cores).

    Raises
    ------
    StartupError
        A section whose node cannot start (its nodes started before are destroyed).

    """

    def __init__(self, sections, *, context=None, workers: int | None = None):
        self.share = ComputeShare(slots=workers or None)
        self.nodes: list = []
        #: nodes :meth:`destroy` left to the process's end
        self.left_to_exit = 0
        self.sections = list(sections)
        # process-wide, and set before any section computes (see limit_math_threads)
        if self.sections:
            limit_math_threads(self.sections[0].settings.model.math_threads)
        self.node = None
        self.lines = {}
        try:
            self._start(context)
        except BaseException as e:
            # a section that cannot start, spans that overlap, or a stop signal (the context
            # shut down) at any moment of the start-up: what was made finishes its files
            if not isinstance(e, StartupError):
                ignore_stop_signals()
            try:                        # as a stop does: the graph teardown is bounded
                self.destroy(timeout=STOP_TIMEOUT_S,
                             leave_by=time.monotonic() + FLEET_STOP_S)
            except Exception:           # noqa: BLE001 - a node's teardown on a context shut
                pass                    # down: the files were finished before it
            raise

    def _start(self, context):
        """Make a node per section, then the fleet's own node and its lines."""
        for s in self.sections:
            try:
                node = TRBSpectraNode(context=context, namespace=s.namespace,
                                      parameter_overrides=parameter_overrides(s.parameters),
                                      cli_args=s.ros_arguments() or None,
                                      compute_share=self.share, parameter_events=False,
                                      line_inputs=False, timers=False, budget=False)
            except StartupError as e:
                raise StartupError(f'{s.label}: {e}') from None
            self.nodes.append(node)
        self._by_name = {n.get_fully_qualified_name(): n for n in self.nodes}
        if self.nodes:
            name = 'trb_spectra_fleet_' + self.sections[0].section_id.replace('-', '_')
            #: the fleet's own node: the process-level inputs and the sections' housekeeping
            self.node = Node(name, context=context)
            events = TOPICS['/parameter_events']
            self.node.create_subscription(events.message_class(), events.name,
                                          self._guard(self._route_parameter_event),
                                          events.qos.profile(), raw=True)
            self.lines = self._make_lines()
            self.node.create_timer(HOUSEKEEPING_PERIOD_S, self._guard(self._housekeep, timer=True),
                                   clock=Clock(clock_type=ClockType.STEADY_TIME))

    #: exceptions no callback of the fleet's own node expected (each logged, counted)
    unexpected_errors = 0

    def log_unexpected(self, error: BaseException, where: str = 'fleet'):
        """Count and log, in one line, an exception no callback expected (a bug)."""
        self.unexpected_errors += 1
        if self.node is not None:
            self.node.get_logger().error(truncate(
                f'{where}: unexpected {type(error).__name__}: {error}; the fleet goes on'))

    def _guard(self, callback, timer: bool = False):
        """Wrap ``callback`` for the fleet's own node so that no exception leaves it."""
        def call(*args):
            try:
                callback(*args)
            except Exception as e:      # noqa: BLE001 - the fleet's thread never dies
                if self.node is not None and self.node.context.ok():
                    self.log_unexpected(e, getattr(callback, '__name__', 'fleet'))
        if timer:
            return lambda: call()
        return lambda data, info: call(data, info)   # rclpy passes MessageInfo to two

    def _housekeep(self):
        """Each section's /diagnostics when due, and its silent trains (one timer for all)."""
        now = time.monotonic()
        for n in self.nodes:
            if n.context.ok():
                n.housekeep(now)

    def _make_lines(self) -> dict:
        """
        One :class:`FleetLine` per ``train_position`` topic the sections on a line resolve to.

        Each gets one subscription (on its first section's node) and routes every report to
        the sections whose span it touches, and to those the train is on (to see it leave).
        Raises StartupError (one line) for spans that overlap.
        """
        groups: dict = {}
        for n in self.nodes:
            if n.span is not None:
                groups.setdefault(n.resolve_topic_name('train_position'), []).append(n)
        lines = {}
        for topic, nodes in groups.items():
            try:
                line = FleetLine(nodes)
            except LineError as e:
                raise StartupError(f'{topic}: {e}') from None
            t = TOPICS['train_position']
            self.node.create_subscription(t.message_class(), topic,
                                          self._guard(line.on_message), t.qos.profile(),
                                          raw=True)
            lines[topic] = line
        return lines

    def _route_parameter_event(self, data, info):
        """Hand a ``/parameter_events`` message to the section it is of (one dict lookup)."""
        try:
            node = self._by_name.get(deserialize_message(data, ParameterEvent).node)
        except Exception:               # noqa: BLE001 - a malformed event is nobody's
            return
        if node is not None:
            node.record_parameter_event(data, info)

    def add_to(self, executor, own=None):
        """
        Add every section's node to ``executor``, and the fleet's own to ``own``; return both.

        ``own`` None: the fleet's node goes to ``executor`` too.  Given an executor of its own
        (spun on a thread of its own), the fleet's node keeps the line inputs and the
        housekeeping out of the sections' executor: a wake-up of an executor costs a pass
        over every entity it carries, and the fleet's node carries a handful.
        """
        for n in self.nodes:
            executor.add_node(n)
        if self.node is not None:
            (own or executor).add_node(self.node)
        return executor, own

    @property
    def compute_abandoned(self) -> bool:
        """Tell whether any node was stopped with a compute it could not leave."""
        return any(n.compute_abandoned for n in self.nodes)

    def destroy(self, timeout: float = 10.0, *, leave_by: float | None = None) -> int:
        """
        Stop every node: all asked at once, every file finished, then the nodes destroyed.

        The files come first (their writers finish in parallel, within about ``timeout``
        however many sections there are), so that a supervisor's SIGKILL during the slower
        part, the nodes' teardown on the graph, cuts none.  That teardown costs each endpoint
        a scan of every endpoint of the process in the middleware (Fast DDS checks whether
        the endpoint's type is still in use), so it grows with the square of the sections:
        nodes not destroyed by ``leave_by`` (``time.monotonic()``) are left to the
        process's end, and the graph drops them after the DDS participant lease (Fast DDS:
        20 s).  Returns how many were left (:attr:`left_to_exit` too).
        """
        for n in self.nodes:
            n.request_stop()
        end = time.monotonic() + timeout
        for n in self.nodes:
            n.finish(timeout=max(0.0, end - time.monotonic()))
        destroyed = 0
        if self.node is not None:
            self.node.destroy_node()
            self.node = None
        for n in self.nodes:
            if leave_by is not None and time.monotonic() >= leave_by:
                break
            n.destroy_node(timeout=0.0)
            destroyed += 1
        self.left_to_exit = len(self.nodes) - destroyed
        return self.left_to_exit


class FleetLine:
    """
    The sections of one ``train_position`` topic, and the routing of its reports.

    A report is decoded once, then handed to the sections whose span the train occupies
    (:class:`trb_ros.line.LineIndex`: a bisection and a walk over those spans) and to the
    sections it was on, so that they see it leave.  What a report costs does not depend on
    the sections it does not concern: ``routed`` counts the sections reports were handed to,
    ``index.visited`` the spans looked at.
    """

    def __init__(self, nodes):
        self.nodes = {n.span.name: n for n in nodes}
        self.index = LineIndex([n.span for n in nodes])
        self.length = max(n.train_length_m for n in nodes)
        self.on: dict = {}                  # train id -> names of the sections it is on
        self.messages = 0
        self.routed = 0
        self.rejected = 0

    def on_message(self, data, info):
        """Decode one raw ``train_position`` message and route it."""
        first = next(iter(self.nodes.values()))
        try:
            msg = deserialize_message(data, TOPICS['train_position'].message_class())
            conv.check_stamp(msg.header.stamp, 'train_position')
            report = conv.position_from_odometry(msg, time.monotonic())
        except Exception as e:          # noqa: BLE001 - malformed CDR or values, never fatal
            self.rejected += 1
            why = (str(e) if isinstance(e, conv.InputError) else
                   f'a {len(data)}-byte message that does not decode ({type(e).__name__})')
            first.get_logger().warning(first.health.reject(f'train_position rejected: {why}'))
            return
        self.route(report, msg.header.stamp, data, info)

    def route(self, report, stamp, data=None, info=None) -> list:
        """Hand ``report`` to the sections it concerns; return their names."""
        self.messages += 1
        lo = report.chainage_m - self.length
        hi = report.chainage_m + self.length        # either direction: the exact test is theirs
        names = {s.name for s in self.index.touching(lo, hi)}
        names |= self.on.get(report.train_id, set())
        on = set()
        for name in sorted(names):
            node = self.nodes[name]
            node.on_position(report, stamp, data, info)
            if node.holds(report.train_id):
                on.add(name)
        self.routed += len(names)
        if on:
            self.on[report.train_id] = on
        else:
            self.on.pop(report.train_id, None)
        return sorted(names)


#: the period of the fleet's one housekeeping timer (s): each section's /diagnostics when
#: due (diagnostics.period_s), its silent trains
HOUSEKEEPING_PERIOD_S = 0.1
#: how long a multi-process fleet waits for its processes after forwarding a stop (s)
PROCESS_STOP_TIMEOUT_S = 30.0


def run_processes(argv, opts, sections, processes: int, file_workers: int = 0) -> int:
    """
    Run the sections as ``processes`` fleet processes (``--shard k/N`` each); return the status.

    The parts are :func:`~trb_ros.ros.sections.assign_shards`'s (identical geometries
    together); each process gets ``--workers`` = the cores divided among them (or the given
    ``--workers``) and the same ``--ros-args``.  They are kept running by a
    :class:`~trb_ros.ros.supervisor.Supervisor` (they die with this process; one that ends
    unexpectedly is restarted; each shard's state on this process's ``/diagnostics``).
    SIGINT, SIGTERM and SIGHUP stop every process, which finishes its recordings; the status
    is the worst of theirs (0 when all stopped cleanly).
    """
    import signal
    from .supervisor import Supervisor
    parts = [p for p in assign_shards(sections, min(processes, len(sections))) if p]
    n = len(parts)
    workers = opts.workers or file_workers or max(1, available_cores() // n)
    ros_args = argv[argv.index('--ros-args'):] if '--ros-args' in argv else []
    commands = [[sys.executable, '-m', 'trb_ros.ros.fleet', '--sections', opts.sections,
                 '--shard', f'{k}/{n}', '--workers', str(workers), *ros_args]
                for k in range(1, n + 1)]
    publish, close = _supervisor_diagnostics(ros_args)
    sup = Supervisor(commands, report=publish)
    for sig in STOP_SIGNALS:
        signal.signal(sig, sup.stop)
    if EARLY_STOP.is_set():     # a stop while this process loaded: start nothing
        close()
        return 0
    try:
        sup.start()
        print(f'trb_spectra_fleet: {len(sections)} sections in {n} processes '
              f'({", ".join(str(len(p)) for p in parts)} sections; pids '
              f'{" ".join(str(s.proc.pid) for s in sup.shards)})', file=sys.stderr)
        return sup.run(PROCESS_STOP_TIMEOUT_S)
    finally:
        close()


def _supervisor_diagnostics(ros_args):
    """Give (publish(states), close()) of the supervisor's ``/diagnostics`` (its own node)."""
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
    from rclpy.context import Context
    from rclpy.signals import SignalHandlerOptions
    context = Context()
    try:
        rclpy.init(args=['trb_spectra_fleet', *ros_args], context=context,
                   signal_handler_options=SignalHandlerOptions.NO)
        node = rclpy.create_node('trb_spectra_fleet_supervisor', context=context)
        pub = node.create_publisher(DiagnosticArray, TOPICS['/diagnostics'].name,
                                    TOPICS['/diagnostics'].qos.profile())
    except Exception as e:              # noqa: BLE001 - the shards run all the same
        print(f'trb_spectra_fleet: warning: no /diagnostics of the shards ({e})',
              file=sys.stderr)
        return (lambda states: None), (lambda: None)
    levels = {'running': 0, 'restarting': 1, 'starting': 0, 'stopped': 2, 'failed': 2}

    def publish(states):
        arr = DiagnosticArray()
        arr.header.stamp = node.get_clock().now().to_msg()
        for st in states:
            arr.status.append(DiagnosticStatus(
                level=bytes([levels.get(st['state'], 2)]),
                name=f'trb_spectra_fleet: shard {st["shard"]}/{len(states)}',
                hardware_id=f'pid {st["pid"]}', message=st['state'],
                values=[KeyValue(key=k, value=str(v)) for k, v in st.items()]))
        pub.publish(arr)

    def close():
        node.destroy_node()
        rclpy.try_shutdown(context=context)
    return publish, close


def _parse(argv):
    from rclpy.utilities import remove_ros_args

    from .. import __version__
    ap = argparse.ArgumentParser(
        prog='trb_spectra_fleet',
        description='One process hosting one trb_spectra node per bridge section.',
        epilog='--ros-args after these apply to every section.')
    ap.add_argument('--sections', required=True, metavar='FILE.yaml',
                    help='the sections file (see trb_ros.ros.sections)')
    ap.add_argument('--workers', type=int, default=None, metavar='N',
                    help="recomputes at once over all sections (default: the file's "
                         'workers:, else the cores)')
    ap.add_argument('--processes', type=int, default=None, metavar='N',
                    help='spread the sections over N processes, identical geometries together '
                         '(default: the cores this process may use)')
    ap.add_argument('--shard', default=None, metavar='i/N',
                    help='run part i of N of the file (1 <= i <= N), as every machine of a line '
                         'given the same file does; one process')
    ap.add_argument('--version', action='version', version=f'trb_spectra_fleet {__version__}')
    return ap.parse_args(remove_ros_args(list(argv))[1:])


def main(args=None) -> int:
    """Console entry point ``trb_spectra_fleet``."""
    argv = list(sys.argv if args is None else ['trb_spectra_fleet'] + list(args))
    opts = _parse(argv)
    from .supervisor import die_with_parent
    die_with_parent()                   # a shard of --processes: it goes with its parent
    try:
        if opts.workers is not None and not 1 <= opts.workers <= 256:
            raise SectionsError(f'--workers = {opts.workers}; allowed: 1 to 256')
        if opts.processes is not None and not 1 <= opts.processes <= 256:
            raise SectionsError(f'--processes = {opts.processes}; allowed: 1 to 256')
        shard = parse_shard(opts.shard) if opts.shard is not None else None
        spec = SectionsFile.read(opts.sections)
        sections = spec.resolve(overrides=cli_parameters(argv))
    except SectionsError as e:
        print(f'trb_spectra_fleet: error: {truncate(str(e), 300)}', file=sys.stderr)
        return 2
    if shard is None:
        for line in record_budget_warnings(sections):
            print(f'trb_spectra_fleet: warning: {line}', file=sys.stderr)
        processes = opts.processes or available_cores()
        if processes > 1 and len(sections) > 1:
            return run_processes(argv, opts, sections, processes, spec.workers)
    else:
        i, n = shard
        sections = assign_shards(sections, n)[i - 1]
        if not sections:
            print(f'trb_spectra_fleet: shard {i}/{n} holds no section (the file has fewer '
                  'than N); nothing to run', file=sys.stderr)
            return 0
    return run('trb_spectra_fleet', argv, 'bad --ros-args?',
               lambda: _running(sections, opts.workers or spec.workers or None))


def _running(sections, workers) -> Running:
    """Build the fleet and its two executors (its own node on a thread of its own)."""
    fleet = None
    try:
        fleet = TRBSpectraFleet(sections, workers=workers)      # cleans up after itself
        executor, own = fleet.add_to(SingleThreadedExecutor(), SingleThreadedExecutor())
    except StartupError:
        raise
    except BaseException:
        if fleet is not None:           # made, then the context shut down under the start-up
            ignore_stop_signals()
            fleet.destroy(timeout=STOP_TIMEOUT_S, leave_by=time.monotonic() + FLEET_STOP_S)
        if rclpy.ok():
            raise
        # a stop during the start-up: every file made is finished, the rest of the sections'
        # teardown on the graph is left to the process's end, as after a stop (FLEET_STOP_S)
        stopped_starting('trb_spectra_fleet')
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(0)

    def spin_own():
        while True:             # the fleet's own thread: routing, housekeeping, events
            try:
                own.spin()
                return
            except (ExternalShutdownException, KeyboardInterrupt):
                return
            except Exception as e:      # noqa: BLE001 - restart the loop, never die
                if not rclpy.ok():
                    return
                fleet.log_unexpected(e)
    threading.Thread(target=spin_own, name='trb-fleet', daemon=True).start()

    left = []

    def stop():
        own.shutdown(timeout_sec=STOP_TIMEOUT_S)        # no more routing or housekeeping
        left.append(fleet.destroy(timeout=STOP_TIMEOUT_S,
                                  leave_by=time.monotonic() + FLEET_STOP_S))

    def summary():
        n = len(fleet.nodes)
        gone = left[-1] if left else 0
        return (f'{n} sections, every file finished' + (
            f'; {gone} of {n} sections leave the graph with the process (the DDS lease drops '
            'them)' if gone else ''))
    return Running(lambda: spin_until_stop(executor), stop,
                   lambda: fleet.compute_abandoned or fleet.left_to_exit,
                   close=lambda: executor.shutdown(timeout_sec=STOP_TIMEOUT_S),
                   wake=lambda: (executor.wake(), own.wake()), summary=summary)


if __name__ == '__main__':
    sys.exit(main())
