"""
``trb_spectra`` node: live CS/FDS spectra and band summaries from speed and fastener inputs.

A thin adapter around the ROS-free section (:class:`trb_ros.live.Section`): every endpoint is
made from :data:`trb_ros.ros.interface.TOPICS`; an input is decoded
(:mod:`trb_ros.ros.messages`), handed to the section, and recorded only when the section took
it (the gate, :func:`trb_ros.ros.section_io.section_inputs`); what the section emits is
encoded, published and recorded through :class:`trb_ros.ros.section_io.NodeOutputs`.  The
parameters are one object (:class:`trb_ros.ros.parameters.NodeParameters`), the process's
life one function (:func:`trb_ros.ros.launch.run`).

No exception leaves a callback of this node: an unexpected one is one ERROR line, counted in
``/diagnostics`` (``unexpected_errors``), and the section goes on with its last results.
"""
from __future__ import annotations

import sys
import time
from types import SimpleNamespace

from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.serialization import deserialize_message, serialize_message

from . import messages as conv
from .interface import NODE_NAME, TOPICS
from .launch import own_arguments, run, Running, spin_until_stop, StartupError
from .parameters import NodeParameters
from .recording import Recording
from .section_io import NodeOutputs, section_inputs
from .sections import record_budget_warnings
from ..host import ignore_stop_signals, keep_freed_memory, limit_math_threads, process_age_s
from ..live import Section, SectionError
from ..live.worker import ComputeShare
from ..recording.mcap import RecorderState

__all__ = ['TRBSpectraNode', 'main', 'STOP_TIMEOUT_S']

#: How long a stopping node waits for a compute under way before it abandons it (s).
STOP_TIMEOUT_S = 1.0


class TRBSpectraNode(Node):
    """
    The trb_spectra node: CS/FDS spectra, band summaries and the pads' state, live.

    Publishes ``~/bands``, ``~/band_levels``, ``~/third_octave``, ``~/spectra``,
    ``~/pad_estimate``, ``~/residual``, ``~/passage`` and ``/diagnostics``; subscribes to
    ``speed``, ``fastener_params``, ``roughness``, ``measured_vibration``, ``train_position``
    (a section on a line) and the ``acceleration/<component>`` of ``measure.acceleration``
    (:data:`trb_ros.ros.interface.TOPICS`).
    """

    def __init__(self, *, compute_share: ComputeShare | None = None,
                 parameter_events: bool = True, line_inputs: bool = True,
                 timers: bool = True, budget: bool = True, **kwargs):
        """
        Declare the parameters, make the endpoints, start the first compute.

        ``compute_share`` is shared with the other nodes of a fleet (identical geometries
        solved once, a bound on recomputes at once); ``parameter_events=False``: the owner
        hands the node its own ``/parameter_events`` (:meth:`record_parameter_event`);
        ``line_inputs=False``: the owner routes it the ``train_position`` reports that
        concern it (:meth:`on_position`); ``timers=False``: the owner calls
        :meth:`housekeep`; ``budget=False``: the owner says the recording budget of all its
        nodes against the disk, once; ``kwargs`` go to ``rclpy.node.Node``.  Raises
        StartupError (one line) for parameters the node cannot start with.
        """
        self._ready = (process_age_s(), time.monotonic())     # for the start-up figures
        super().__init__(NODE_NAME, **kwargs)
        self.section = self.recording = None
        self._says_budget = budget
        try:
            self.parameters = NodeParameters(
                self, current=lambda: self.section.snapshot()[:2], on_reject=self._reject,
                on_applied=self._on_parameters)
            settings = self.parameters.settings
            limit_math_threads(settings.model.math_threads)
            keep_freed_memory()             # process-wide: recomputes reuse their memory
            self._start(settings, compute_share, parameter_events, line_inputs, timers)
        except BaseException:
            # a start-up that failed midway leaves nothing running and nothing on the graph:
            # a node left to the garbage collector kept its subscriptions and parameter
            # services there, never answering (in a CI run, a later test's trb-publish
            # counted 2 /speed readers and a parameter get timed out: reproduced here)
            self.request_stop()
            self.destroy_node(STOP_TIMEOUT_S)
            raise

    def _start(self, settings, compute_share, parameter_events, line_inputs, timers):
        """Make the section, the endpoints and the recording; submit the first compute."""
        try:
            self.section = Section(self.parameters.params, settings, NodeOutputs(self),
                                   compute_share=compute_share)
        except SectionError as e:
            raise StartupError(str(e)) from None
        self.last_bands = None
        self.passages_published = 0
        self._pubs, endpoints = {}, {}
        handlers = section_inputs(self.section, own_name=self.get_fully_qualified_name(),
                                  line_inputs=line_inputs)
        for key, topic in TOPICS.items():
            if key == '/parameter_events' and not parameter_events:
                endpoints[key] = topic.name         # handed over by the owner
                continue
            if topic.direction == 'in' and key not in handlers:
                continue                # an input this section does not take
            if topic.direction == 'out':
                ep = self._pubs[key] = self.create_publisher(
                    topic.message_class(), topic.name, topic.qos.profile())
            else:       # inputs arrive raw (CDR), so that they are recorded exactly as received
                ep = self.create_subscription(topic.message_class(), topic.name,
                                              self._guarded(key, handlers[key]),
                                              topic.qos.profile(), raw=True)
            endpoints[key] = ep.topic_name
        self.recording = Recording(
            endpoints, self.section.parameter_values,
            on_delete=lambda path, why: self.get_logger().info(
                f'recording retention: deleted {path}: {why}'),
            on_state=self._log_recorder_state, name=self.get_fully_qualified_name())
        self.recording.configure(settings)
        #: what the start-up said of the recording budget against the disk (logged too)
        self.budget_warnings = record_budget_warnings([SimpleNamespace(settings=settings)]) \
            if self._says_budget else []
        for line in self.budget_warnings:
            self.get_logger().warning(line)
        # /diagnostics on the steady clock: it keeps reporting with use_sim_time and no /clock
        self._steady = Clock(clock_type=ClockType.STEADY_TIME)
        self._diag_timer = None
        self._next_health = time.monotonic() + settings.diagnostics.period_s
        if timers:
            self._diag_timer = self._health_timer(settings)
            if settings.section.chainage_m >= 0 or settings.measure.acceleration:
                # silent trains close their passages incomplete, silent sensors their windows
                self.create_timer(min(1.0, settings.input.position_timeout_s / 4),
                                  self._guarded('position timeout', lambda: self.section
                                                .housekeep(time.monotonic())),
                                  clock=self._steady)
        self.section.submit(self.get_clock().now().to_msg(), 'start-up')

    # -- inputs: decode, hand to the section, record what it took ------------------------
    def _guarded(self, key, take):
        """Give the callback of input (or timer) ``key``: no exception leaves it."""
        if key not in TOPICS:
            def tick():
                try:
                    take()
                except Exception as e:      # noqa: BLE001 - never out of a callback
                    self._unexpected(key, e)
            return tick

        def callback(data, info):           # rclpy hands MessageInfo to a 2-argument callback
            try:
                msg = self._decode(key, data)
                if msg is None:
                    return
                self.health.arrived(key)
                try:
                    if key != '/parameter_events':
                        conv.check_stamp(msg.header.stamp, key)
                    taken = take(msg)
                except conv.InputError as e:
                    self._reject(f'{key} rejected: {e}')
                    return
                if taken:
                    self.recording.record(key, data, info)
            except Exception as e:          # noqa: BLE001 - never out of a callback
                self._unexpected(key, e)
        return callback

    def _unexpected(self, where, error):
        if self.context.ok():
            self.get_logger().error(self.health.unexpected(where, error))

    def _decode(self, key, data):
        """Deserialize an input; a message that does not is counted, reported, not recorded."""
        try:
            return deserialize_message(data, TOPICS[key].message_class())
        except Exception as e:          # noqa: BLE001 - any malformed CDR, never fatal
            if not self.context.ok():
                return None             # shutting down: rclpy cannot convert any more
            line = self.health.malformed(key, len(data), f'{type(e).__name__}: {e}')
            if line:
                self.get_logger().warning(line)
            return None

    def on_position(self, report, stamp, data=None, info=None):
        """Take one train position report a fleet routed here; record it if it concerned us."""
        try:
            self.health.arrived('train_position')
            if self.section.on_position(report, stamp) and data is not None:
                self.recording.record('train_position', data, info)
        except Exception as e:          # noqa: BLE001 - never out of the fleet's router
            self._unexpected('train_position', e)

    def record_parameter_event(self, data: bytes, info):
        """Record one of this node's own ``/parameter_events`` (CDR ``data``, its ``info``)."""
        self.recording.record('/parameter_events', data, info)

    def _on_parameters(self, params, settings, *, speed_changed, stamp):
        """Post-set: the section takes the new values; a new diagnostics period re-times."""
        old = self.section.settings
        self.section.on_parameters(params, settings, speed_changed=speed_changed,
                                   stamp=stamp or self.get_clock().now().to_msg())
        if settings.diagnostics.period_s != old.diagnostics.period_s and \
                self._diag_timer is not None:
            self._diag_timer.cancel()
            self.destroy_timer(self._diag_timer)
            self._diag_timer = self._health_timer(settings)

    def _health_timer(self, settings):
        """Make the /diagnostics timer of ``settings.diagnostics.period_s`` (steady clock)."""
        return self.create_timer(settings.diagnostics.period_s,
                                 self._guarded('diagnostics', self._health), clock=self._steady)

    def _reject(self, reason: str):
        self.get_logger().warning(self.health.reject(reason))

    def _log_recorder_state(self, st):
        """Log each change of the recorder's state once (error and its reason, recovery)."""
        if st.state == RecorderState.ERROR:
            self.get_logger().error(f'recording stopped: {st.reason}; retrying every second')
        elif st.state == RecorderState.RECORDING:
            self.get_logger().info(f'recording to {st.file}')

    # -- outputs -------------------------------------------------------------------------
    def publish(self, key: str, msg, record: bool = True):
        """Serialize ``msg`` once, publish it on output ``key``, record it as published."""
        data = serialize_message(msg)
        self._pubs[key].publish(data)
        if record:
            self.recording.record(key, data)

    def housekeep(self, now: float):
        """Do what the node's timers would at ``now`` (``time.monotonic()``), for an owner."""
        if now >= self._next_health:
            period = self.section.settings.diagnostics.period_s
            self._next_health = max(self._next_health + period, now)
            self._health()
        self.section.housekeep(now)

    def _health(self):
        if not self.context.ok():
            return
        params, settings, speed = self.section.snapshot()
        worker = self.section.worker
        pool = worker.pool
        report = self.health.status(
            name=f'{self.get_fully_qualified_name()}: health', section_id=settings.section_id,
            stats=worker.stats, speed_mps=speed,
            pad_solver=pool.solver_for(params, settings.model.pad_solver),
            eigen_state=pool.eigen_state, ready=self._ready,
            stale_after_s=settings.diagnostics.period_s, identify=self.identify_stats,
            clock=self._clock_state())
        arr = TOPICS['/diagnostics'].message_class()()
        arr.header.stamp = self.get_clock().now().to_msg()
        arr.status = [conv.health_status(name=report.name, section_id=report.section_id,
                                         level=report.level, message=report.message,
                                         values=report.values),
                      self.recording.status(f'{self.get_fully_qualified_name()}: recorder',
                                            settings)]
        self._pubs['/diagnostics'].publish(arr)
        if self.recording.diagnostics_due(arr):
            self.recording.record('/diagnostics', arr)

    def _clock_state(self) -> str:
        """Say which clock stamps the outputs, and whether sim time has started."""
        if self.get_parameter('use_sim_time').value:
            if self.get_clock().now().nanoseconds == 0:
                return 'sim time, no /clock received: stamps are 0'
            return 'sim time'
        return 'ros time'

    # -- what tests and owners read ------------------------------------------------------
    @property
    def health(self):
        """Give the section's :class:`~trb_ros.live.health.Health` (counters, rejections)."""
        return self.section.health

    @property
    def span(self):
        """Give the section's :class:`trb_ros.line.Span` on its line (None when not on one)."""
        return self.section.span

    def holds(self, train_id: str) -> bool:
        """Tell whether the train is on the section's span (a passage under way)."""
        return self.section.holds(train_id)

    @property
    def train_length_m(self) -> float:
        """Give the length a train occupies, first to last wheelset (m)."""
        return self.section.train_length_m

    @property
    def last_result(self):
        """Give the SpectraResult last published (None before the first)."""
        return self.section.worker.last_result

    @property
    def last_estimate(self):
        """Give the PadEstimate last published (None before the first)."""
        return self.section.last_estimate

    @property
    def worker_stats(self):
        """Give the worker's :class:`~trb_ros.live.worker.WorkerStats`."""
        return self.section.worker.stats

    @property
    def identify_stats(self):
        """Give the identifier's :class:`~trb_ros.live.identify.IdentifyStats`."""
        return self.section.identifier.stats

    @property
    def identify_idle(self) -> bool:
        """Tell whether no pad fit is running or pending."""
        return self.section.identifier.idle

    @property
    def recorder(self):
        """Give the McapRecorder in use (None when recording is disabled)."""
        return self.recording.recorder

    # -- stopping ------------------------------------------------------------------------
    def request_stop(self):
        """Stop computing after the work under way and finish the recording, not waiting."""
        if self.section is not None:        # None: a start-up that failed before it was made
            self.section.request_stop()
        if self.recording is not None:
            self.recording.request_close()

    def stop_summary(self) -> str:
        """Say what a stop left: the recomputes made, the recording (the stop's one line)."""
        rec = self.recording.recorder if self.recording is not None else None
        if rec is None:
            where = 'recording disabled'
        else:
            st = rec.status()
            where = (f'recording finished: {len(st.files)} file(s) in {rec.directory}, '
                     f'{st.messages} messages' + (f', {st.dropped} dropped' if st.dropped
                                                  else ''))
        return f'{self.worker_stats.recomputes} recomputes; {where}'

    def finish(self, timeout: float = 10.0):
        """Stop the section's threads (up to ``timeout`` s) and finish the recording."""
        if self.section is not None:
            self.section.close(timeout)
        if self.recording is None:
            return
        dropped = self.recording.close(max(timeout, 1.0))   # summary and index written
        if dropped:
            self.get_logger().warning(f'recording: {dropped} queued messages could not be '
                                      'written before the stop; the file is finished')

    def destroy_node(self, timeout: float = 10.0):
        """
        Finish (waiting up to ``timeout`` s), then destroy the node.

        A compute still running after ``timeout`` is abandoned (``compute_abandoned``); its
        thread never publishes again, and the endpoints are left to the process's end.
        """
        self.finish(timeout)
        if self.compute_abandoned:
            self.get_logger().warning('stopping with a compute under way: abandoned')
            return None
        return super().destroy_node()

    @property
    def compute_abandoned(self) -> bool:
        """Tell whether a compute (or a fit) was still running when the node was stopped."""
        return self.section is not None and self.section.abandoned


NODE_USAGE = """\
usage: trb_spectra_node [-h] [--version] [--ros-args ROS_ARGUMENTS ...]

The trb_spectra node: CS and FDS spectra of a metro train on a rail on a bridge, recomputed
from train speed and rail-fastener inputs; band summaries on ~/bands, recorded to MCAP.

ROS arguments (after --ros-args), e.g.:
  --params-file config/nanchang_metro.yaml   the case and the node's settings
  -p fastener.stiffness_n_per_m:=3.0e+7      one parameter (docs/parameters.md)
  -r __ns:=/line1/bridge_a                   a namespace

Topics, parameters and files: docs/node.md, docs/parameters.md, docs/recording.md."""


def main(args=None) -> int:
    """Console entry point ``trb_spectra_node`` (``ros2 run trb_ros trb_spectra_node``)."""
    done = own_arguments('trb_spectra_node', args, NODE_USAGE)
    if done is not None:
        return done

    def build():
        from rclpy.executors import SingleThreadedExecutor
        node = TRBSpectraNode()
        try:
            executor = SingleThreadedExecutor()
            executor.add_node(node)
        except BaseException:
            ignore_stop_signals()       # the context shut down under the start-up
            node.finish(STOP_TIMEOUT_S)
            raise
        return Running(lambda: spin_until_stop(executor),
                       lambda: node.destroy_node(timeout=STOP_TIMEOUT_S),
                       lambda: node.compute_abandoned,
                       close=lambda: executor.shutdown(timeout_sec=STOP_TIMEOUT_S),
                       wake=executor.wake, summary=node.stop_summary)
    return run('trb_spectra_node', args, 'bad --ros-args or parameter file?', build)


if __name__ == '__main__':
    sys.exit(main())
