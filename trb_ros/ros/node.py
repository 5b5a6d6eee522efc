"""
``trb_spectra`` node: live CS/FDS spectra and band summaries from speed and fastener inputs.

A thin rclpy layer that wires small parts together:

- :mod:`trb_ros.ros.interface`: every topic (name, type, QoS); the endpoints are made from it;
- :mod:`trb_ros.ros.settings`: the node-only parameters, read back as :class:`NodeSettings`;
- :mod:`trb_ros.ros.messages`: messages to model inputs, results to messages;
- :class:`trb_ros.ros.worker.RecomputeWorker`: one thread on the latest inputs (coalescing),
  with a :class:`~trb_ros.ros.worker.ModelPool` (sweep first, eigen built in the background);
- :class:`trb_ros.ros.health.Health`: counters and the ``/diagnostics`` health status;
- :class:`trb_ros.ros.recording.Recording`: what goes to MCAP.
"""
from __future__ import annotations

import collections
import dataclasses
import math
import os
import signal
import sys
import threading
import time
from types import SimpleNamespace

from rcl_interfaces.msg import ParameterDescriptor, ParameterType, SetParametersResult
from rcl_interfaces.srv import SetParameters, SetParametersAtomically
import rclpy
from rclpy.clock import Clock, ClockType
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.serialization import deserialize_message, serialize_message
from rclpy.time import Time as RosTime

from . import messages as conv
from .health import Health, truncate
from .identify import FitJob, PadIdentifier
from .interface import ACCELERATION_TOPICS, NODE_NAME, TOPICS
from .recording import Recording
from .sections import record_budget_warnings
from .settings import ALL_PARAMETER_SPECS, default_record_directory, startup_settings
from .settings import thresholds
from .worker import ComputeShare, Job, ModelPool, RecomputeWorker
from ..host import keep_freed_memory, limit_math_threads, process_age_s
from ..line import LineError, SectionOccupancy, Span
from ..measurement import check_bands, MeasurementError
from ..model import check_cost, PARAMETER_SPECS, ParameterError, TRBParameters
from ..recording.mcap import RecorderState

__all__ = ['TRBSpectraNode', 'StartupError', 'parameter_overrides', 'start_ros',
           'spin_until_stopped', 'main']

#: the most measured passages a node keeps (identify.passages is at most this)
NODE_PASSAGES_KEPT = 1000
#: How long a stopping node waits for a compute under way before it abandons it (s).
STOP_TIMEOUT_S = 1.0
_PARAMETER_TYPES = {'float': ParameterType.PARAMETER_DOUBLE,
                    'int': ParameterType.PARAMETER_INTEGER,
                    'float_list': ParameterType.PARAMETER_DOUBLE_ARRAY,
                    'bool': ParameterType.PARAMETER_BOOL,
                    'str': ParameterType.PARAMETER_STRING,
                    'str_list': ParameterType.PARAMETER_STRING_ARRAY}


class StartupError(ValueError):
    """The node cannot start with its parameters (one line says which and why)."""


def _descriptor(spec) -> ParameterDescriptor:
    """
    Descriptor with type, description (with unit) and the allowed range.

    The range goes into ``additional_constraints`` as text ("allowed: (0, inf) N/m"):
    FloatingPointRange cannot express open bounds, and rclpy would reject out-of-range
    values before our callback, so the rejection would miss the log and /diagnostics.
    Doubles are dynamically typed so that integer overrides (60000000) load; the
    on-set callback checks every type and range.
    """
    unit = f' [{spec.unit}]' if spec.unit else ''
    d = ParameterDescriptor(name=spec.name, description=f'{spec.description}{unit}',
                            additional_constraints=f'allowed: {spec.allowed()}')
    d.type = _PARAMETER_TYPES[spec.kind]
    d.dynamic_typing = spec.kind in ('float', 'float_list')
    return d


#: the most entries one SetParameters / SetParametersAtomically request may hold (a node
#: declares about 100 parameters)
MAX_PARAMETERS_PER_REQUEST = 256


def _py(value):
    """Parameter value as plain Python (arrays -> list)."""
    if isinstance(value, (str, bytes, bool, int, float)) or value is None:
        return value
    return list(value)


def parameter_overrides(values) -> list:
    """
    Give ``parameter_overrides`` for the node from ``{dotted name: value}``.

    Each value is typed by its parameter's spec (an integer for a double becomes a double,
    an empty list an empty list of that spec's type), so that what a YAML file or a test
    gives loads as the parameter file would.
    """
    types = {'float': Parameter.Type.DOUBLE, 'float_list': Parameter.Type.DOUBLE_ARRAY,
             'str_list': Parameter.Type.STRING_ARRAY}
    out = []
    for name, value in values.items():
        kind = getattr(ALL_PARAMETER_SPECS.get(name), 'kind', None)
        try:
            if kind == 'float' and isinstance(value, int) and not isinstance(value, bool):
                value = float(value)
            elif kind == 'float_list' and isinstance(value, (list, tuple)):
                value = [float(v) for v in value]
            elif kind == 'str_list' and isinstance(value, (list, tuple)) and \
                    all(isinstance(v, str) for v in value):
                value = list(value)
                if not value and not ALL_PARAMETER_SPECS[name].default:
                    continue    # the default: rclpy would type an empty override as bytes
            else:
                kind = None
        except (TypeError, ValueError):
            kind = None
        out.append(Parameter(name, types[kind], value) if kind in types else
                   Parameter(name, value=value))   # as given: the node reports a bad one
    return out


def pad_estimate_level(estimate, alarm):
    """
    Give the (level, one line) of a pad estimate against ``alarm.pad_drift`` and ``.residual``.

    ERROR when |K(f*)/K_declared(f*) - 1| reaches ``error_ratio``, WARN when it reaches
    ``warn_ratio`` or the fitted residual RMS reaches ``alarm.residual.warn_db``; data that
    cannot see the pads are OK and say so (they tell nothing of the pads).
    """
    d, r = estimate.drift_ratio, estimate.residual_rms_db['fitted']
    f, k = estimate.identified_frequency_hz, estimate.stiffness_at_identified_n_per_m
    kd = estimate.declared_stiffness_at_identified_n_per_m
    if math.isnan(d):
        text = 'the pads are not identifiable from these passages'
    else:
        text = (f'pad stiffness at {f:.0f} Hz {k / 1e6:.4g} kN/mm, declared {kd / 1e6:.4g} '
                f'({100 * (k / kd - 1):+.1f} %)')
    text += f'; residual {r:.2f} dB RMS, {estimate.better_model} explains the data better'
    level = conv.Level.OK
    pd, rl = alarm.pad_drift, alarm.residual
    if not math.isnan(d) and pd.error_ratio > 0 and d >= pd.error_ratio:
        level = conv.Level.ERROR
    elif not math.isnan(d) and pd.warn_ratio > 0 and d >= pd.warn_ratio:
        level = conv.Level.WARN
    elif rl.warn_db > 0 and r >= rl.warn_db:
        level = conv.Level.WARN
    return level, text


class InputParameter(Parameter):
    """
    A parameter change asked for by an input message.

    It carries the message's stamp and the input's name, so the callbacks report and stamp
    it as that input's.
    """

    def __init__(self, name, value, *, stamp, source):
        if isinstance(value, (list, tuple)):
            super().__init__(name, Parameter.Type.DOUBLE_ARRAY, [float(v) for v in value])
        else:
            super().__init__(name, Parameter.Type.DOUBLE, float(value))
        self.stamp = stamp
        self.source = source


class TRBSpectraNode(Node):
    """
    The trb_spectra node: CS/FDS spectra, band summaries and the pads' state, live.

    Publishes ``~/bands``, ``~/band_levels``, ``~/third_octave``, ``~/spectra``,
    ``~/pad_estimate``, ``~/residual`` and ``/diagnostics``.

    Subscribes to ``speed``, ``fastener_params``, ``roughness``, ``measured_vibration`` and
    the ``acceleration/<component>`` of ``measure.acceleration``
    (:data:`trb_ros.ros.interface.TOPICS`).
    Every parameter of :data:`trb_ros.model.PARAMETER_SPECS` and of
    :data:`trb_ros.ros.settings.NODE_PARAMETER_SPECS` is declared with a descriptor.
    """

    def __init__(self, *, compute_share: ComputeShare | None = None,
                 parameter_events: bool = True, line_inputs: bool = True,
                 timers: bool = True, **kwargs):
        """
        Declare the parameters, make the endpoints, start the first compute.

        ``compute_share`` is shared with the other nodes of a fleet
        (:class:`trb_ros.ros.worker.ComputeShare`: identical geometries solved once, a bound on
        recomputes at once); ``parameter_events=False``: the node does not subscribe to
        ``/parameter_events`` itself, its owner hands it its own events
        (:meth:`record_parameter_event`; a fleet, so that each event is delivered once, not to
        every section); ``line_inputs=False``: a section on a line does not subscribe to
        ``train_position`` itself, its owner routes it the reports that concern it
        (:meth:`on_position`); ``timers=False``: the node makes no timers, its owner calls
        :meth:`housekeep` (a fleet, from one timer of its own: every timer is a wake-up of the
        executor that carries the node, and each wake-up costs a pass over every entity of
        that executor); ``kwargs`` go to ``rclpy.node.Node`` (``context``, ``namespace``,
        ``parameter_overrides``, ``cli_args``).  Raises StartupError (one line) for parameters
        the node cannot start with.
        """
        self._ready = (process_age_s(), time.monotonic())     # for the start-up figures
        super().__init__(NODE_NAME, **kwargs)
        own_directory = default_record_directory(self.get_fully_qualified_name())
        for name, spec in ALL_PARAMETER_SPECS.items():
            default = list(spec.default) if spec.kind.endswith('_list') else spec.default
            if name == 'record.directory' and not default:
                default = own_directory         # '' is this node's own directory
            try:
                if spec.kind == 'str_list' and not default:
                    # rclpy types an empty list as a byte array: declare the type, then []
                    self.declare_parameter(name, Parameter.Type.STRING_ARRAY, _descriptor(spec))
                    if self.get_parameter_or(name).type_ == Parameter.Type.NOT_SET:
                        self.set_parameters([Parameter(name, Parameter.Type.STRING_ARRAY, [])])
                else:
                    self.declare_parameter(name, default, _descriptor(spec))
            except Exception as e:      # rclpy raises for a bad override in the params file
                raise StartupError(f'parameter {name}: {e}'.splitlines()[0]) from None
        values = {n: _py(self.get_parameter(n).value) for n in ALL_PARAMETER_SPECS}
        for n, spec in ALL_PARAMETER_SPECS.items():  # rcl reads an empty YAML list as unset
            if values[n] is None and spec.kind.endswith('_list'):
                values[n] = []
        values['record.directory'] = values['record.directory'] or own_directory
        try:
            self._core, self._settings = startup_settings(values)
        except ParameterError as e:
            raise StartupError(truncate(str(e))) from None
        limit_math_threads(self._settings.model.math_threads)
        keep_freed_memory()                 # process-wide: recomputes reuse their memory
        self._speed = self._core.speed_mps
        self._last_submitted_speed = None
        self._lock = threading.Lock()
        self.health = Health()

        self._bound_parameter_requests()
        self.add_pre_set_parameters_callback(self._report_wrong_types)
        self.add_on_set_parameters_callback(self._validate_parameters)
        self.add_post_set_parameters_callback(self._apply_parameters)

        # every endpoint from the one declared interface
        self._pubs, endpoints = {}, {}
        handlers = {'speed': self._on_speed_raw, 'fastener_params': self._on_fastener_raw,
                    'roughness': self._on_roughness_raw,
                    'measured_vibration': self._on_measured_raw,
                    '/parameter_events': self._on_parameter_event_raw}
        self._occupancy = None
        self._line_lock = threading.Lock()
        if self._settings.section.chainage_m >= 0:
            self._occupancy = self._make_occupancy(self._core, self._settings)
            if line_inputs:
                handlers['train_position'] = self._on_position_raw
        self._windows = None
        if self._settings.measure.acceleration:
            from .acceleration import AccelerationWindows
            self._windows = AccelerationWindows(self._settings)
            for c in self._settings.measure.acceleration:
                handlers[ACCELERATION_TOPICS[c]] = self._on_acceleration_raw(c)
        for key, topic in TOPICS.items():
            if key == '/parameter_events' and not parameter_events:
                endpoints[key] = topic.name         # handed over by the owner
                continue
            if topic.direction == 'in' and key not in handlers:
                continue                # an acceleration input measure.acceleration leaves out
            if topic.direction == 'out':
                ep = self._pubs[key] = self.create_publisher(
                    topic.message_class(), topic.name, topic.qos.profile())
            else:       # inputs arrive raw (CDR), so that they are recorded exactly as received
                ep = self.create_subscription(topic.message_class(), topic.name, handlers[key],
                                              topic.qos.profile(), raw=True)
            endpoints[key] = ep.topic_name
        self._recording = Recording(
            endpoints, self._parameter_snapshot,
            on_delete=lambda path, why: self.get_logger().info(
                f'recording retention: deleted {path}: {why}'),
            on_state=self._log_recorder_state, name=self.get_fully_qualified_name())
        self._recording.configure(self._settings)
        #: what the start-up said of the recording budget against the disk (logged too)
        self.budget_warnings = record_budget_warnings([SimpleNamespace(settings=self._settings)])
        for line in self.budget_warnings:
            self.get_logger().warning(line)

        self._worker = RecomputeWorker(
            self._publish_result, ModelPool(on_event=lambda text: self.get_logger().info(text),
                                            share=compute_share),
            on_error=lambda text: self.get_logger().error(text))
        #: the last measured passages (the newest last); the fit takes identify.passages
        self._passages = collections.deque(maxlen=NODE_PASSAGES_KEPT)
        self._identifier = PadIdentifier(
            self._publish_estimate, self._worker.pool,
            on_error=lambda text: self._reject(text))
        # /diagnostics on the steady clock: it keeps reporting with use_sim_time and no /clock
        self._steady = Clock(clock_type=ClockType.STEADY_TIME)
        self._diag_timer = None
        self._next_health = time.monotonic() + self._settings.diagnostics.period_s
        if timers:
            self._diag_timer = self.create_timer(self._settings.diagnostics.period_s,
                                                 self._publish_health, clock=self._steady)
            if self._occupancy is not None:   # silent trains: their passages close incomplete
                self.create_timer(min(1.0, self._settings.input.position_timeout_s / 4),
                                  self._expire_positions, clock=self._steady)
        self._submit(self.get_clock().now().to_msg(), 'start-up')

    # -- parameters ------------------------------------------------------------------------
    def _candidate(self, params):
        core, node = {}, {}
        for p in params:
            (core if p.name in PARAMETER_SPECS else node)[p.name] = _py(p.value)
        new_core = TRBParameters.from_flat(core, base=self._core) if core else self._core
        new_settings = self._settings.from_flat(node, base=self._settings)
        check_cost(new_core, new_settings.model.max_memory_bytes)    # the sweep must fit
        return new_core, new_settings, core

    def _report_wrong_types(self, params):
        """Count and log a set whose type rclpy will refuse before the on-set callback."""
        for p in params:
            spec = ALL_PARAMETER_SPECS.get(p.name)
            if spec is None or p.type_ == Parameter.Type.NOT_SET or \
                    spec.kind in ('float', 'float_list'):
                continue                # doubles are dynamically typed: the on-set checks
            if p.type_.value != _PARAMETER_TYPES[spec.kind]:
                self._reject(f'parameter rejected: {p.name} given as {p.type_.name.lower()}; '
                             f'allowed: {spec.allowed()}')
        return params

    def _validate_parameters(self, params) -> SetParametersResult:
        source = getattr(params[0], 'source', 'parameter') if params else 'parameter'
        for p in params:                # what is kept, where, and how much of the machine
            spec = ALL_PARAMETER_SPECS.get(p.name)
            if spec is None or not spec.read_only:
                continue
            now = _py(self.get_parameter(p.name).value)
            if _py(p.value) != now:
                reason = (f'{p.name} is read-only after start-up (it is {now!r}); set it in the '
                          'parameter file or with -p at start-up')
                self._reject(f'{source} rejected: {reason}')
                return SetParametersResult(successful=False, reason=truncate(reason))
        try:
            self._candidate(params)
        except ParameterError as e:
            self._reject(f'{source} rejected: {e}')
            return SetParametersResult(successful=False, reason=truncate(str(e)))
        return SetParametersResult(successful=True)

    def _apply_parameters(self, params):
        new_core, new_settings, core = self._candidate(params)
        old, old_core = self._settings, self._core
        with self._lock:
            self._core = new_core
            self._settings = new_settings
            if 'speed_mps' in core:
                self._speed = new_core.speed_mps
        if new_settings.diagnostics.period_s != old.diagnostics.period_s and \
                self._diag_timer is not None:
            self._diag_timer.cancel()
            self.destroy_timer(self._diag_timer)
            self._diag_timer = self.create_timer(new_settings.diagnostics.period_s,
                                                 self._publish_health, clock=self._steady)
        if self._occupancy is not None and (
                new_core.bridge.span_m != old_core.bridge.span_m or
                new_core.vehicle.wheel_positions_m() != old_core.vehicle.wheel_positions_m()):
            self._reshape_span(new_core, new_settings)
        stamp = getattr(params[0], 'stamp', None) if params else None
        self._submit(stamp or self.get_clock().now().to_msg(), 'parameters')

    def _reshape_span(self, core, settings):
        """Close the passages under way as incomplete: the span or the train changed."""
        with self._line_lock:
            old, self._occupancy = self._occupancy, self._make_occupancy(core, settings)
            gone = old.expire(math.inf)
        for p in gone:
            self._publish_passage(p)

    def _bound_parameter_requests(self):
        """
        Bound the parameter services: at most MAX_PARAMETERS_PER_REQUEST entries a request.

        A longer request is refused whole in one line; in a SetParameters request only the
        last entry of each name is applied (the earlier ones answer as it does), so that a
        request costs at most one set per parameter, in time linear in its length.
        """
        for srv in self.services:
            if srv.srv_type is SetParameters:
                srv.callback = self._bounded(srv.callback, folded=True)
            elif srv.srv_type is SetParametersAtomically:
                srv.callback = self._bounded(srv.callback, folded=False)

    def _bounded(self, handle, folded):
        def callback(request, response):
            n = len(request.parameters)
            if n > MAX_PARAMETERS_PER_REQUEST:
                reason = (f'parameter request of {n} entries refused; allowed: at most '
                          f'{MAX_PARAMETERS_PER_REQUEST}')
                self._reject(reason)
                result = SetParametersResult(successful=False, reason=reason)
                if folded:
                    response.results = [result] * n
                else:
                    response.result = result
                return response
            if not folded:
                return handle(request, response)
            names = [p.name for p in request.parameters]
            last = {name: i for i, name in enumerate(names)}
            request.parameters = [p for i, p in enumerate(request.parameters)
                                  if last[p.name] == i]
            handle(request, response)
            by_name = {p.name: r for p, r in zip(request.parameters, response.results)}
            response.results = [by_name[name] for name in names]
            return response
        return callback

    def _log_recorder_state(self, st):
        """Log each change of the recorder's state once (error and its reason, recovery)."""
        log = self.get_logger()
        if st.state == RecorderState.ERROR:
            log.error(f'recording stopped: {st.reason}; retrying every second')
        elif st.state == RecorderState.RECORDING:
            log.info(f'recording to {st.file}')

    def _reject(self, reason: str):
        self.get_logger().warning(self.health.reject(reason))

    # -- inputs ----------------------------------------------------------------------------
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

    def _on_speed_raw(self, data, info):
        msg = self._decode('speed', data)
        if msg is not None:
            self._recording.record('speed', data, info)
            self._on_speed(msg)

    def _on_fastener_raw(self, data, info):
        msg = self._decode('fastener_params', data)
        if msg is not None:
            self._recording.record('fastener_params', data, info)
            self._on_fastener(msg)

    def _on_roughness_raw(self, data, info):
        msg = self._decode('roughness', data)
        if msg is not None:
            self._recording.record('roughness', data, info)
            self._on_roughness(msg)

    # -- the line ------------------------------------------------------------------------
    @staticmethod
    def _make_occupancy(core, settings):
        c = settings.section.chainage_m
        wheels = core.vehicle.wheel_positions_m()
        try:
            return SectionOccupancy(Span(settings.section_id, c, c + core.bridge.span_m),
                                    max(wheels) - min(wheels),
                                    speed_tolerance_mps=settings.input.speed_tolerance_mps,
                                    position_timeout_s=settings.input.position_timeout_s)
        except LineError as e:
            raise StartupError(str(e)) from None

    @property
    def span(self):
        """Give the section's :class:`trb_ros.line.Span` on its line (None when not on one)."""
        return None if self._occupancy is None else self._occupancy.span

    def holds(self, train_id: str) -> bool:
        """Tell whether the train is on the section's span (a passage under way)."""
        with self._line_lock:
            return self._occupancy is not None and train_id in self._occupancy.trains

    @property
    def train_length_m(self) -> float:
        """Give the length a train occupies, first to last wheelset (m)."""
        return 0.0 if self._occupancy is None else self._occupancy.length

    def _on_position_raw(self, data, info):
        msg = self._decode('train_position', data)
        if msg is None:
            return
        try:
            conv.check_stamp(msg.header.stamp, 'train_position')
            report = conv.position_from_odometry(msg, time.monotonic())
        except conv.InputError as e:
            self._reject(f'train_position rejected: {e}')
            return
        self.on_position(report, msg.header.stamp, data, info)

    def on_position(self, report, stamp, data=None, info=None):
        """
        Take one train position report (a fleet routes here the ones that concern it).

        A train entering the span computes, a speed change beyond
        ``input.speed_tolerance_mps`` while on recomputes, a train leaving publishes its
        ``~/passage``; the raw message ``data`` is recorded when it concerned the span.
        """
        self.health.position.tick(time.monotonic())
        with self._line_lock:
            event, passage = self._occupancy.update(report)
        if event is None:
            return
        if data is not None:
            self._recording.record('train_position', data, info)
        if event in ('enter', 'speed'):
            v = abs(report.speed_mps)
            s = self._settings.input
            if v < s.min_speed_mps:
                self.health.holding = (f'train {report.train_id} at {v:.3g} m/s on the span, '
                                       f'below input.min_speed_mps = {s.min_speed_mps:g} m/s: '
                                       'keeping the last results')
                return
            self.health.holding = ''
            with self._lock:
                self._speed = v
            self._submit(stamp, f'train {report.train_id} {event}')
        elif event == 'exit':
            self._publish_passage(passage)

    def housekeep(self, now: float):
        """
        Do what the node's timers would at ``now`` (``time.monotonic()``), for an owner.

        Publishes ``/diagnostics`` when ``diagnostics.period_s`` has passed since the last,
        and closes the passages of silent trains.
        """
        if now >= self._next_health:
            self._next_health = max(self._next_health + self._settings.diagnostics.period_s,
                                    now)
            self._publish_health()
        if self._occupancy is not None:
            self._expire_positions()

    def _expire_positions(self):
        with self._line_lock:
            gone = self._occupancy.expire(time.monotonic())
        for p in gone:
            self.get_logger().warning(
                f'train {p.train_id}: no train_position for input.position_timeout_s = '
                f'{self._settings.input.position_timeout_s:g} s while on the span; its '
                'passage is closed as incomplete')
            self._publish_passage(p)

    def _keep_worst(self, bands_msg):
        """Keep, for every train on the span, the worst ``~/bands`` status of each figure."""
        if self._occupancy is None:
            return

        def rank(st):
            v = conv.status_values(st)
            return (st.level, sum(float(v[k]) for k in v if k.endswith('_rms_m_s2')))
        with self._line_lock:
            for p in self._occupancy.trains.values():
                worst = p.worst or {}
                for st in bands_msg.status:
                    if st.name not in worst or rank(st) > rank(worst[st.name]):
                        worst[st.name] = st
                p.worst = worst

    def _publish_passage(self, passage):
        statuses = list((passage.worst or {}).values())
        if not statuses:            # nothing computed while it was on: the last results
            last = self._last_bands
            statuses = list(last.status) if last is not None else []
        exit_s = passage.exit_stamp_s
        stamp = (RosTime(nanoseconds=int(round(exit_s * 1e9))).to_msg()
                 if math.isfinite(exit_s) and exit_s >= 0 else self.get_clock().now().to_msg())
        msg = conv.passage_message(passage, statuses, stamp=stamp)
        data = serialize_message(msg)
        self._pubs['~/passage'].publish(data)
        self._recording.record('~/passage', data)
        self.passages_published += 1

    #: ``~/passage`` records published
    passages_published = 0
    #: the last ``~/bands`` message published (the statuses of a passage with no recompute)
    _last_bands = None

    def _on_measured_raw(self, data, info):
        msg = self._decode('measured_vibration', data)
        if msg is None:
            return
        self.health.measured.tick(time.monotonic())
        try:
            conv.check_stamp(msg.header.stamp, 'measured_vibration')
            with self._lock:
                core = self._core
            passage = check_bands(conv.passage_from_diagnostics(msg), core)
        except (conv.InputError, MeasurementError) as e:
            self._reject(f'measured_vibration rejected: {e}')
            return
        self._recording.record('measured_vibration', data, info)
        self._add_passage(passage, msg.header.stamp)

    def _on_acceleration_raw(self, component):
        key = ACCELERATION_TOPICS[component]

        def handle(data, info):
            msg = self._decode(key, data)
            if msg is None:
                return
            self._recording.record(key, data, info)
            with self._lock:
                speed, core = self._speed, self._core
            try:
                done = self._windows.add(component, msg, speed, core)
            except MeasurementError as e:
                self._reject(f'{key} rejected: {e}')
                return
            for passage, stamp in done:
                self._measured_window(passage, stamp)
        return handle

    def _measured_window(self, passage, stamp):
        """Check and fit a passage cut from the raw accelerations, as a measured one."""
        try:
            with self._lock:
                core = self._core
            passage = check_bands(passage, core)
        except MeasurementError as e:
            self._reject(f'acceleration window rejected: {e}')
            return
        self._add_passage(passage, stamp)

    def _add_passage(self, passage, stamp):
        with self._lock:
            self._passages.append(passage)
            n = self._settings.identify.passages
            job = FitJob(params=dataclasses.replace(self._core, speed_mps=passage.speed_mps),
                         settings=self._settings, passages=tuple(self._passages)[-n:],
                         stamp=stamp, received=time.monotonic())
        self._identifier.submit(job)

    def _publish_estimate(self, job, estimate):
        """Publish and record ``~/pad_estimate`` and ``~/residual`` (identifier thread)."""
        s = job.settings
        level, message = pad_estimate_level(estimate, s.alarm)
        applied = self._apply_estimate(job, estimate) if s.identify.apply else ''
        if applied:
            message = f'{message}; applied {applied}'
        msgs = {'~/pad_estimate': conv.pad_estimate_message(
                    estimate, stamp=job.stamp, section_id=s.section_id, level=level,
                    message=message, passage_ids=[p.passage_id for p in job.passages],
                    applied=bool(applied)),
                '~/residual': conv.residual_message(
                    estimate, job.passages[-1].passage_id, stamp=job.stamp,
                    section_id=s.section_id)}
        for key, msg in msgs.items():
            if self._worker.stopping:
                return
            data = serialize_message(msg)
            self._pubs[key].publish(data)
            self._recording.record(key, data)
        self.last_estimate = estimate

    #: the PadEstimate last published (None before the first)
    last_estimate = None

    def _apply_estimate(self, job, estimate) -> str:
        """
        Apply ``estimate`` as a fastener message would, when the data say the pads changed.

        Only identifiable parameters; only when the pads moved by at least
        ``alarm.pad_drift.warn_ratio`` (K at the identified frequency; an estimate is not
        chased through its own noise, so an applied one is not applied again), the declared
        value is outside the 90 % interval and the interval is narrower than
        ``identify.apply_max_interval_ratio``.  Returns what was applied ('' if nothing).
        """
        ratio = job.settings.identify.apply_max_interval_ratio
        warn = job.settings.alarm.pad_drift.warn_ratio
        if not estimate.drift_ratio >= warn:          # NaN (not identifiable) included
            return ''
        changes = {}
        for n in estimate.fitted:
            lo, hi = estimate.ci90[n]
            narrow = (hi / lo < ratio) if lo > 0 else False
            if estimate.identifiable[n] and narrow and not (lo <= estimate.declared[n] <= hi):
                changes[n] = estimate.estimate[n]
        if not changes:
            return ''
        with self._lock:
            current = self._core.to_flat()
        if any(current[n] != estimate.declared[n] for n in changes):
            return ''               # the pads changed since the fit began: the next fit decides
        params = [InputParameter(n, v, stamp=job.stamp, source='pad_estimate')
                  for n, v in changes.items()]
        if not self.set_parameters_atomically(params).successful:
            return ''
        text = ', '.join(f'{n} = {v:.6g}' for n, v in changes.items())
        self.get_logger().info(f'pad estimate applied: {text}')
        return text

    def _on_parameter_event_raw(self, data, info):
        ev = self._decode('/parameter_events', data)
        if ev is not None and ev.node == self.get_fully_qualified_name():
            self.record_parameter_event(data, info)                 # only the node's own

    def record_parameter_event(self, data: bytes, info):
        """Record one of this node's own ``/parameter_events`` (CDR ``data``, its ``info``)."""
        self._recording.record('/parameter_events', data, info)

    def _on_speed(self, msg):
        self.health.speed.tick(time.monotonic())
        try:
            conv.check_stamp(msg.header.stamp, 'speed')
            v = conv.speed_from_twist(msg)
            if v > 0:
                PARAMETER_SPECS['speed_mps'].check(v)
        except (conv.InputError, ParameterError) as e:
            self._reject(f'speed rejected: {e}')
            return
        s = self._settings.input
        if v < s.min_speed_mps:
            self.health.holding = (f'speed {v:.3g} m/s below input.min_speed_mps = '
                                   f'{s.min_speed_mps:g} m/s: keeping the last results')
            return
        self.health.holding = ''
        last = self._last_submitted_speed
        if last is not None and abs(v - last) < s.speed_tolerance_mps:
            return
        with self._lock:
            self._speed = v
        self._submit(msg.header.stamp, 'speed')

    def _on_fastener(self, msg):
        self.health.fastener.tick(time.monotonic())
        try:
            conv.check_stamp(msg.header.stamp, 'fastener_params')
            upd = conv.fastener_update_from_diagnostics(
                msg, self._core.fastener.reference_frequency_hz)
        except conv.InputError as e:
            self._reject(f'fastener_params rejected: {e}')
            return
        if upd.fit is not None:
            min_r2 = self._settings.fastener_fit.min_r_squared
            if upd.fit.r_squared < min_r2:
                self._reject(f'fastener_params rejected: fit R^2 = {upd.fit.r_squared:.3f} '
                             f'below fastener_fit.min_r_squared = {min_r2:g}')
                return
        # through the node's own parameters: the on-set callback validates (and reports a
        # rejection as this input's), the post-set callback stamps the recompute with it
        params = [InputParameter(n, v, stamp=msg.header.stamp, source='fastener_params')
                  for n, v in upd.changes.items()]
        if not self.set_parameters_atomically(params).successful:
            return
        if upd.fit is not None:
            self.health.last_fit = upd.fit
            self.get_logger().info(
                f'fastener curve fit: K0 = {upd.fit.stiffness_n_per_m:.4g} N/m, slope = '
                f'{upd.fit.slope:.4f}, R^2 = {upd.fit.r_squared:.4f} ({upd.fit.n_points} points)')

    def _on_roughness(self, msg):
        self.health.roughness.tick(time.monotonic())
        try:
            conv.check_stamp(msg.header.stamp, 'roughness')
            changes = conv.roughness_from_diagnostics(msg)
        except conv.InputError as e:
            self._reject(f'roughness rejected: {e}')
            return
        # both arrays in one atomic set: validated together, one recompute of the excitation
        self.set_parameters_atomically([
            InputParameter(n, v, stamp=msg.header.stamp, source='roughness')
            for n, v in changes.items()])

    # -- compute ---------------------------------------------------------------------------
    def _submit(self, stamp, cause):
        with self._lock:
            job = Job(params=dataclasses.replace(self._core, speed_mps=self._speed),
                      settings=self._settings, stamp=stamp, received=time.monotonic(),
                      cause=cause)
            self._last_submitted_speed = self._speed
        self._worker.submit(job)

    def _publish_result(self, job, result, solver):
        """Worker thread: the result messages, published and recorded."""
        bands = conv.bands_message(result, stamp=job.stamp, section_id=job.settings.section_id,
                                   limits=thresholds(job.settings))
        self._keep_worst(bands)
        self._last_bands = bands
        msgs = {'~/bands': bands,
                '~/band_levels': conv.band_levels_message(result, stamp=job.stamp),
                '~/third_octave': conv.third_octave_message(result, stamp=job.stamp),
                '~/spectra': conv.spectra_message(result, stamp=job.stamp)}
        record_spectra = self._recording.spectra_due(result.parameters)
        for key, msg in msgs.items():
            if self._worker.stopping:
                return
            data = serialize_message(msg)     # once: published raw, recorded as published
            self._pubs[key].publish(data)
            if key != '~/spectra' or record_spectra:
                self._recording.record(key, data)      # each as soon as it is out

    @property
    def last_result(self):
        """Give the SpectraResult last published (None before the first)."""
        return self._worker.last_result

    @property
    def worker_stats(self):
        """Give the worker's :class:`~trb_ros.ros.worker.WorkerStats`."""
        return self._worker.stats

    # -- health ----------------------------------------------------------------------------
    def _publish_health(self):
        if not self.context.ok():
            return
        with self._lock:
            core, settings = self._core, self._settings
        pool = self._worker.pool
        arr = TOPICS['/diagnostics'].message_class()()
        arr.header.stamp = self.get_clock().now().to_msg()
        arr.status = [
            self.health.status(name=f'{self.get_fully_qualified_name()}: health',
                               section_id=settings.section_id, stats=self._worker.stats,
                               speed_mps=self._speed,
                               pad_solver=pool.solver_for(core, settings.model.pad_solver),
                               eigen_state=pool.eigen_state, ready=self._ready,
                               stale_after_s=settings.diagnostics.period_s,
                               identify=self._identifier.stats,
                               clock=self._clock_state()),
            self._recording.status(f'{self.get_fully_qualified_name()}: recorder', settings)]
        self._pubs['/diagnostics'].publish(arr)
        if self._recording.diagnostics_due(arr):
            self._recording.record('/diagnostics', arr)

    def _clock_state(self) -> str:
        """Say which clock stamps the outputs, and whether sim time has started."""
        if self.get_parameter('use_sim_time').value:
            if self.get_clock().now().nanoseconds == 0:
                return 'sim time, no /clock received: stamps are 0'
            return 'sim time'
        return 'ros time'

    # -- recording -------------------------------------------------------------------------
    def _parameter_snapshot(self):
        with self._lock:
            flat = self._core.to_flat()
            flat.update(self._settings.to_flat())
        flat['speed_mps'] = self._speed
        return flat

    @property
    def recorder(self):
        """Give the McapRecorder in use (None when recording is disabled)."""
        return self._recording.recorder

    def request_stop(self):
        """
        Stop computing after the compute under way and finish the recording, without waiting.

        A fleet asks all its nodes at once, so that their files are finished in parallel.
        """
        self._worker.request_stop()
        self._identifier.request_stop()
        self._recording.request_close()

    def finish(self, timeout: float = 10.0):
        """
        Stop the worker (waiting up to ``timeout`` s) and finish the recording; idempotent.

        What the recorder could not write within its bound is counted and logged; its file
        is finished all the same.
        """
        self._worker.close(timeout)
        self._identifier.close(timeout)
        dropped = self._recording.close(max(timeout, 1.0))   # summary and index written
        if dropped:
            self.get_logger().warning(f'recording: {dropped} queued messages could not be '
                                      'written before the stop; the file is finished')

    def destroy_node(self, timeout: float = 10.0):
        """
        Stop the worker (waiting up to ``timeout`` s), finish the recording, destroy.

        A compute still running after ``timeout`` is abandoned (``compute_abandoned``); its
        thread never publishes again, and the node's endpoints are left to the process's
        end rather than destroyed under it.
        """
        self.finish(timeout)
        if self.compute_abandoned:
            self.get_logger().warning('stopping with a compute under way: abandoned')
            return None
        return super().destroy_node()

    @property
    def compute_abandoned(self) -> bool:
        """Tell whether a compute (or a fit) was still running when the node was stopped."""
        return self._worker.alive or self._identifier.alive

    @property
    def identify_stats(self):
        """Give the identifier's :class:`~trb_ros.ros.identify.IdentifyStats`."""
        return self._identifier.stats

    @property
    def identify_idle(self) -> bool:
        """Tell whether no pad fit is running or pending."""
        return self._identifier.idle


#: parameters rclpy declares on every node, allowed in a node's block of a parameter file
RCLPY_PARAMETERS = ('use_sim_time', 'start_type_description_service')


def _full_name(argv) -> str:
    """Return the node's full name after ``-r __ns:=`` / ``-r __node:=`` remaps in ``argv``."""
    ns, name = '/', NODE_NAME
    for a in argv:
        a = a.removeprefix(f'{NODE_NAME}:')         # a remap meant for this node only
        if a.startswith('__ns:='):
            ns = a[len('__ns:='):]
        elif a.startswith('__node:='):
            name = a[len('__node:='):]
    return '/' + '/'.join(t for t in (ns.strip('/'), name) if t)


def _applies(key, full_name: str) -> bool:
    """Tell whether a parameter file's block ``key`` applies to the node ``full_name`` (rcl)."""
    import re
    # '/**' is any number of namespace tokens, none included; '*' one token
    parts = re.split(r'(/\*\*|\*)', '/' + str(key).lstrip('/'))
    regex = ''.join('(/.*)?' if p == '/**' else '[^/]*' if p == '*' else re.escape(p)
                    for p in parts)
    return re.fullmatch(regex, full_name) is not None


def _check_params_files(argv) -> str:
    """
    Read every ``--params-file`` of ``argv`` the way rcl will; return the problem, or ''.

    rcl prints its own lines for a file it cannot parse; checked first, the user gets one.
    Every key of a block that applies to this node (``/**``, its name, its full name, their
    wildcards) must be a parameter it declares: rcl would set an undeclared one nowhere, and
    the node would run on the default without a word.
    """
    from ..model import FileFormatError, flatten_parameters, read_text_bounded
    from ..model import safe_load_bounded
    from ..model.declare import unknown_parameter
    from .settings import ALL_PARAMETER_SPECS
    argv = list(argv)
    full_name = _full_name(argv)
    for i, a in enumerate(argv[:-1]):
        if a == '--params-file':
            path = argv[i + 1]
            try:                        # a regular file within the bound: rcl reads it next
                doc = safe_load_bounded(read_text_bounded(path, 'parameter file'), path)
            except FileFormatError as e:
                return truncate(str(e), 300)
            if not isinstance(doc, dict):
                continue                # rcl says what is wrong with it
            for key, body in doc.items():
                if not (isinstance(body, dict) and isinstance(body.get('ros__parameters'), dict)
                        and _applies(key, full_name)):
                    continue
                for name in flatten_parameters(body['ros__parameters']):
                    if name in ALL_PARAMETER_SPECS or name in RCLPY_PARAMETERS or \
                            name.startswith('qos_overrides.'):
                        continue
                    e = unknown_parameter(name, None, ALL_PARAMETER_SPECS)
                    return truncate(f'{path}: {key}: {e.args[0]} (the node would run without '
                                    'it)', 300)
    return ''


def start_ros(prog: str, args, hint: str) -> int:
    """
    Check ``args``' parameter files, then start rclpy with them; return 0, or 2 after one line.

    ``hint`` says in that line what a bad argument may be (``bad --ros-args?``).
    """
    problem = _check_params_files(sys.argv if args is None else args)
    if problem:
        print(f'{prog}: error: {problem}', file=sys.stderr)
        return 2
    try:
        rclpy.init(args=args)
    except Exception as e:              # noqa: BLE001 - e.g. rcl cannot parse --params-file
        text = ' '.join(str(e).split()) or type(e).__name__
        print(f'{prog}: error: cannot start ROS ({hint}): {truncate(text, 300)}',
              file=sys.stderr)
        return 2
    return 0


#: the signals that stop a node or a fleet: rclpy's two, and SIGHUP (a closed terminal)
STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)


def stop_on_hangup():
    """
    Make SIGHUP stop the process as SIGTERM does (rclpy handles SIGINT and SIGTERM only).

    Call in the main thread.  Whichever thread the signal reaches (the maths library's
    threads included), Python's handler writes its number to a wake-up pipe; a thread
    reading it shuts rclpy's context down, which wakes and ends ``spin`` at once, as a
    SIGTERM does.
    """
    read_end, write_end = os.pipe()
    os.set_blocking(write_end, False)
    signal.signal(signal.SIGHUP, lambda signum, frame: None)    # not the default: death
    signal.set_wakeup_fd(write_end, warn_on_full_buffer=False)

    def wait():
        while True:
            if signal.SIGHUP in os.read(read_end, 64):
                rclpy.try_shutdown()
    threading.Thread(target=wait, name='trb-sighup', daemon=True).start()


def ignore_stop_signals():
    """Let no further SIGINT/SIGTERM/SIGHUP interrupt a stop under way (main thread)."""
    for s in STOP_SIGNALS:
        try:
            signal.signal(s, signal.SIG_IGN)
        except ValueError:              # not the main thread: nothing to protect here
            return


def spin_until_stopped(spin, stop, abandoned, close=lambda: None) -> int:
    """
    Run ``spin()`` until SIGINT/SIGTERM/SIGHUP or shutdown; then ``stop()`` and shut down.

    Once the stop begins, further stop signals are ignored, so that every file is finished.

    ``stop`` finishes the nodes (their recordings); when ``abandoned()`` says the process
    must end now (a compute thread in C code that could not be left must not hold it up, or
    a fleet left nodes to the process's end), it exits at once, else ``close()`` and
    ``rclpy.try_shutdown()``.  Returns the exit status, 0.
    """
    try:
        spin()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except Exception:
        # a signal shuts the context down asynchronously: a callback that was running may
        # then fail to publish.  That is shutdown, not an error; anything else is.
        if rclpy.ok():
            raise
    finally:
        # stop means stop: within 2 s at any moment, the recording finished, exit 0
        ignore_stop_signals()
        stop()
        if abandoned():
            sys.stdout.flush()
            sys.stderr.flush()
            os._exit(0)
        close()
        rclpy.try_shutdown()
    return 0


NODE_USAGE = """\
usage: trb_spectra_node [-h] [--version] [--ros-args ROS_ARGUMENTS ...]

The trb_spectra node: CS and FDS spectra of a metro train on a rail on a bridge, recomputed
from train speed and rail-fastener inputs; band summaries on ~/bands, recorded to MCAP.

ROS arguments (after --ros-args), e.g.:
  --params-file config/nanchang_metro.yaml   the case and the node's settings
  -p fastener.stiffness_n_per_m:=3.0e+7      one parameter (docs/parameters.md)
  -r __ns:=/line1/bridge_a                   a namespace

Topics, parameters and files: docs/node.md, docs/parameters.md, docs/recording.md."""


def own_arguments(prog: str, args, usage: str) -> int | None:
    """
    Answer ``-h``/``--help`` and ``--version`` before ``--ros-args``, without starting ROS.

    Returns the exit status when the process should end here (0 after help or version, 2
    for an argument it does not know), else None.
    """
    from .. import __version__
    argv = list(sys.argv if args is None else args)[1:]
    own = argv[:argv.index('--ros-args')] if '--ros-args' in argv else argv
    if '-h' in own or '--help' in own:
        print(usage)
        return 0
    if '--version' in own:
        print(f'{prog} {__version__}')
        return 0
    if own:
        print(f'{prog}: error: unrecognized arguments: {truncate(" ".join(own), 200)} (ROS '
              'arguments go after --ros-args; see --help)', file=sys.stderr)
        return 2
    return None


def main(args=None) -> int:
    """Console entry point ``trb_spectra_node`` (``ros2 run trb_ros trb_spectra_node``)."""
    done = own_arguments('trb_spectra_node', args, NODE_USAGE)
    if done is not None:
        return done
    keep_freed_memory()             # before the middleware's threads take heaps of their own
    if start_ros('trb_spectra_node', args, 'bad --ros-args or parameter file?'):
        return 2
    stop_on_hangup()
    try:
        node = TRBSpectraNode()
    except StartupError as e:
        print(f'trb_spectra_node: error: {e}', file=sys.stderr)
        rclpy.try_shutdown()
        return 2
    return spin_until_stopped(lambda: rclpy.spin(node),
                              lambda: node.destroy_node(timeout=STOP_TIMEOUT_S),
                              lambda: node.compute_abandoned)


if __name__ == '__main__':
    sys.exit(main())
