"""``trb_spectra`` node: live CS/FDS spectra and band summaries from speed and fastener inputs.

A thin rclpy layer over :mod:`trb_ros.model`: it converts messages to model inputs and
results to messages (:mod:`trb_ros.conversions`), validates every parameter change, and
runs the model in one worker thread that always computes on the latest inputs (inputs
that arrive while it computes are coalesced, never queued).
"""
from __future__ import annotations

import collections
import dataclasses
import math
import sys
import threading
import time

import rclpy
from rcl_interfaces.msg import ParameterDescriptor, ParameterType, SetParametersResult
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import (DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy,
                       qos_profile_sensor_data)

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import TwistStamped
from rcl_interfaces.msg import ParameterEvent
from rclpy.serialization import deserialize_message
from std_msgs.msg import Float64MultiArray

from . import conversions as conv
from .mcap_io import McapRecorder, qos_metadata
from .model import PARAMETER_SPECS, ParameterError, TRBModel, TRBParameters
from .node_params import NODE_PARAMETER_SPECS, thresholds, validate_node_values

__all__ = ['TRBSpectraNode', 'StartupError', 'LATCHED_QOS', 'main']

NODE_NAME = 'trb_spectra'
#: Reliable, transient-local, depth 1: late joiners get the last results at once.
LATCHED_QOS = QoSProfile(depth=1, history=HistoryPolicy.KEEP_LAST,
                         reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)
ALL_SPECS = {**PARAMETER_SPECS, **NODE_PARAMETER_SPECS}


class StartupError(ValueError):
    """The node cannot start with its parameters (one line says which and why)."""


def _descriptor(spec) -> ParameterDescriptor:
    """Descriptor with type, description (with unit) and the allowed range.

    The range goes into ``additional_constraints`` as text ("allowed: (0, inf) N/m"):
    FloatingPointRange cannot express open bounds, and rclpy would reject out-of-range
    values before our callback, so the rejection would miss the log and /diagnostics.
    Doubles are dynamically typed so that integer overrides (60000000) load; the
    on-set callback checks every type and range.
    """
    unit = f' [{spec.unit}]' if spec.unit else ''
    d = ParameterDescriptor(name=spec.name, description=f'{spec.description}{unit}',
                            additional_constraints=f'allowed: {spec.allowed()}')
    d.type = {'float': ParameterType.PARAMETER_DOUBLE, 'int': ParameterType.PARAMETER_INTEGER,
              'float_list': ParameterType.PARAMETER_DOUBLE_ARRAY,
              'bool': ParameterType.PARAMETER_BOOL,
              'str': ParameterType.PARAMETER_STRING,
              'str_list': ParameterType.PARAMETER_STRING_ARRAY}[spec.kind]
    d.dynamic_typing = spec.kind in ('float', 'float_list')
    return d


def _py(value):
    """Parameter value as plain Python (arrays -> list)."""
    if isinstance(value, (str, bytes, bool, int, float)) or value is None:
        return value
    return list(value)


class _Rate:
    """Messages per second over the last few seconds (bounded memory)."""

    def __init__(self, window_s=5.0):
        self.window = window_s
        self.times = collections.deque(maxlen=10000)
        self.count = 0

    def tick(self, t):
        self.times.append(t)
        self.count += 1

    def hz(self, now):
        while self.times and self.times[0] < now - self.window:
            self.times.popleft()
        return len(self.times) / self.window


@dataclasses.dataclass(frozen=True)
class _Job:
    params: TRBParameters
    node_values: dict
    stamp: object
    received: float
    cause: str


class TRBSpectraNode(Node):
    """Publishes ``~/bands``, ``~/band_levels``, ``~/spectra`` and ``/diagnostics``.

    Subscribes to ``speed`` (geometry_msgs/TwistStamped, |twist.linear.x| in m/s,
    sensor-data QoS) and ``fastener_params`` (diagnostic_msgs/DiagnosticArray).
    Every parameter of ``config/nanchang_metro.yaml`` and of
    :data:`trb_ros.node_params.NODE_PARAMETER_SPECS` is declared with a descriptor.
    """

    def __init__(self, **kwargs):
        super().__init__(NODE_NAME, **kwargs)
        for name, spec in ALL_SPECS.items():
            default = list(spec.default) if spec.kind.endswith('_list') else spec.default
            try:
                self.declare_parameter(name, default, _descriptor(spec))
            except Exception as e:      # rclpy raises for a bad override in the params file
                raise StartupError(f'parameter {name}: {e}'.splitlines()[0]) from None
        values = {n: _py(self.get_parameter(n).value) for n in ALL_SPECS}
        try:
            self._core = TRBParameters.from_flat(
                {n: v for n, v in values.items() if n in PARAMETER_SPECS})
            self._node_values = validate_node_values(
                {n: v for n, v in values.items() if n in NODE_PARAMETER_SPECS})
        except ParameterError as e:
            raise StartupError(str(e)) from None
        self._speed = self._core.speed_mps
        self._last_submitted_speed = None
        self._holding = None
        self._pending_stamp = None          # stamp of the input behind a parameter change
        self._rejection_source = 'parameter'
        self._lock = threading.Lock()
        self._rates = {'speed': _Rate(), 'fastener': _Rate()}
        self._rejected = 0
        self._last_rejection = ''
        self._last_rejection_time = -math.inf
        self._last_fit = None
        self._stats = {'recomputes': 0, 'last_compute_s': math.nan, 'last_latency_s': math.nan,
                       'last_recompute_stamp': '', 'error': '', 'pad_solver': None}
        self._last_result = None

        self.add_on_set_parameters_callback(self._validate_parameters)
        self.add_post_set_parameters_callback(self._apply_parameters)

        self._pub_bands = self.create_publisher(DiagnosticArray, '~/bands', LATCHED_QOS)
        self._pub_levels = self.create_publisher(Float64MultiArray, '~/band_levels', LATCHED_QOS)
        self._pub_spectra = self.create_publisher(Float64MultiArray, '~/spectra', LATCHED_QOS)
        self._pub_diag = self.create_publisher(DiagnosticArray, '/diagnostics', 10)
        # inputs arrive raw (CDR) so that they are recorded exactly as received
        sub_speed = self.create_subscription(TwistStamped, 'speed', self._on_speed_raw,
                                             qos_profile_sensor_data, raw=True)
        sub_fast = self.create_subscription(DiagnosticArray, 'fastener_params',
                                            self._on_fastener_raw, 10, raw=True)
        sub_events = self.create_subscription(ParameterEvent, '/parameter_events',
                                              self._on_parameter_event_raw, 1000, raw=True)
        latched = qos_metadata(durability='transient_local', depth=1)
        #: topic as named in record.topics -> (full name, type, offered QoS YAML)
        self._topics = {
            'speed': (sub_speed.topic_name, 'geometry_msgs/msg/TwistStamped',
                      qos_metadata(reliability='best_effort', depth=5)),
            'fastener_params': (sub_fast.topic_name, 'diagnostic_msgs/msg/DiagnosticArray',
                                qos_metadata(depth=10)),
            '~/bands': (self._pub_bands.topic_name, 'diagnostic_msgs/msg/DiagnosticArray',
                        latched),
            '~/band_levels': (self._pub_levels.topic_name, 'std_msgs/msg/Float64MultiArray',
                              latched),
            '~/spectra': (self._pub_spectra.topic_name, 'std_msgs/msg/Float64MultiArray',
                          latched),
            '/diagnostics': (self._pub_diag.topic_name, 'diagnostic_msgs/msg/DiagnosticArray',
                             qos_metadata(depth=10)),
            '/parameter_events': (sub_events.topic_name, 'rcl_interfaces/msg/ParameterEvent',
                                  qos_metadata(depth=1000)),
        }
        self._recorder = None
        self._recorded = set()
        self._configure_recorder()

        self._model = TRBModel(pad_solver=self._node_values['model.pad_solver'])
        self._job = None
        self._cond = threading.Condition()
        self._stop = False
        self._worker = threading.Thread(target=self._work, name='trb-spectra-worker', daemon=True)
        self._worker.start()
        self._diag_timer = self.create_timer(self._node_values['diagnostics.period_s'],
                                             self._publish_health)
        self._submit(self.get_clock().now().to_msg(), 'start-up')

    # -- parameters ------------------------------------------------------------------------
    def _candidate(self, params):
        core, node = {}, {}
        for p in params:
            (core if p.name in PARAMETER_SPECS else node)[p.name] = _py(p.value)
        new_core = TRBParameters.from_flat(core, base=self._core) if core else self._core
        merged = dict(self._node_values)
        merged.update(node)
        return new_core, validate_node_values(merged), core

    def _validate_parameters(self, params) -> SetParametersResult:
        try:
            self._candidate(params)
        except ParameterError as e:
            self._reject(f'{self._rejection_source} rejected: {e}')
            return SetParametersResult(successful=False, reason=str(e))
        return SetParametersResult(successful=True)

    def _apply_parameters(self, params):
        new_core, new_node, core = self._candidate(params)
        with self._lock:
            self._core = new_core
            self._node_values = new_node
            if 'speed_mps' in core:
                self._speed = new_core.speed_mps
        if 'diagnostics.period_s' in {p.name for p in params}:
            self._diag_timer.cancel()
            self.destroy_timer(self._diag_timer)
            self._diag_timer = self.create_timer(new_node['diagnostics.period_s'],
                                                 self._publish_health)
        if any(p.name.startswith('record.') for p in params):
            self._configure_recorder()
        stamp = self._pending_stamp or self.get_clock().now().to_msg()
        self._submit(stamp, 'parameters')

    def _reject(self, reason: str):
        self._rejected += 1
        self._last_rejection = reason
        self._last_rejection_time = time.monotonic()
        self.get_logger().warning(reason)

    # -- inputs ----------------------------------------------------------------------------
    def _on_speed_raw(self, data, info):
        self._record('speed', data, info)
        self._on_speed(deserialize_message(data, TwistStamped))

    def _on_fastener_raw(self, data, info):
        self._record('fastener_params', data, info)
        self._on_fastener(deserialize_message(data, DiagnosticArray))

    def _on_parameter_event_raw(self, data, info):
        self._record('/parameter_events', data, info)

    def _on_speed(self, msg):
        self._rates['speed'].tick(time.monotonic())
        try:
            v = conv.speed_from_twist(msg)
            if v > 0:
                PARAMETER_SPECS['speed_mps'].check(v)
        except (conv.InputError, ParameterError) as e:
            self._reject(f'speed rejected: {e}')
            return
        nv = self._node_values
        if v < nv['input.min_speed_mps']:
            self._holding = (f'speed {v:.3g} m/s below input.min_speed_mps = '
                             f'{nv["input.min_speed_mps"]:g} m/s: keeping the last results')
            return
        self._holding = None
        last = self._last_submitted_speed
        if last is not None and abs(v - last) < nv['input.speed_tolerance_mps']:
            return
        with self._lock:
            self._speed = v
        self._submit(msg.header.stamp, 'speed')

    def _on_fastener(self, msg):
        self._rates['fastener'].tick(time.monotonic())
        try:
            upd = conv.fastener_update_from_diagnostics(
                msg, self._core.fastener.reference_frequency_hz)
        except conv.InputError as e:
            self._reject(f'fastener_params rejected: {e}')
            return
        if upd.fit is not None:
            min_r2 = self._node_values['fastener_fit.min_r_squared']
            if upd.fit.r_squared < min_r2:
                self._reject(f'fastener_params rejected: fit R^2 = {upd.fit.r_squared:.3f} '
                             f'below fastener_fit.min_r_squared = {min_r2:g}')
                return
        params = [Parameter(n, Parameter.Type.DOUBLE, float(v)) for n, v in upd.changes.items()]
        # the on-set callback validates (and reports a rejection) as for any parameter call
        self._pending_stamp, self._rejection_source = msg.header.stamp, 'fastener_params'
        try:
            result = self.set_parameters_atomically(params)
        finally:
            self._pending_stamp, self._rejection_source = None, 'parameter'
        if not result.successful:
            return
        if upd.fit is not None:
            self._last_fit = upd.fit
            self.get_logger().info(
                f'fastener curve fit: K0 = {upd.fit.stiffness_n_per_m:.4g} N/m, slope = '
                f'{upd.fit.slope:.4f}, R^2 = {upd.fit.r_squared:.4f} ({upd.fit.n_points} points)')

    # -- compute ---------------------------------------------------------------------------
    def _submit(self, stamp, cause):
        with self._lock:
            params = dataclasses.replace(self._core, speed_mps=self._speed)
            job = _Job(params=params, node_values=dict(self._node_values), stamp=stamp,
                       received=time.monotonic(), cause=cause)
            self._last_submitted_speed = self._speed
        with self._cond:
            self._job = job                   # coalesce: only the latest job is kept
            self._cond.notify()

    def _work(self):
        while True:
            with self._cond:
                while self._job is None and not self._stop:
                    self._cond.wait()
                if self._stop:
                    return
                job, self._job = self._job, None
            t0 = time.monotonic()
            try:
                solver = job.node_values['model.pad_solver']
                if solver != self._model.pad_solver:
                    self._model = TRBModel(pad_solver=solver)
                result = self._model.compute(job.params)
                if self._model.pad_solver_in_use != self._stats['pad_solver']:
                    self._stats['pad_solver'] = self._model.pad_solver_in_use
                    self.get_logger().info(
                        f'pad solver: {self._stats["pad_solver"]}'
                        + ('' if self._stats['pad_solver'] == solver else
                           f" ('{solver}' needs pads mirror-symmetric about mid-span and "
                           'well-conditioned eigenvectors)'))
                warn, err = thresholds(job.node_values)
                bands = conv.bands_message(result, stamp=job.stamp,
                                           section_id=job.node_values['section_id'],
                                           warn=warn, error=err)
                levels = conv.band_levels_message(result)
                spectra = conv.spectra_message(result)
                if self._stop:
                    return
                self._pub_bands.publish(bands)
                self._pub_levels.publish(levels)
                self._pub_spectra.publish(spectra)
                self._record('~/bands', bands)
                self._record('~/band_levels', levels)
                self._record('~/spectra', spectra)
            except Exception as e:          # keep the last good results published
                self._stats['error'] = f'recompute failed: {e}'
                self.get_logger().error(self._stats['error'])
                continue
            t1 = time.monotonic()
            self._last_result = result
            self._stats.update(recomputes=self._stats['recomputes'] + 1,
                               last_compute_s=t1 - t0, last_latency_s=t1 - job.received,
                               last_recompute_stamp=f'{job.stamp.sec}.{job.stamp.nanosec:09d}',
                               error='', last_cause=job.cause)

    @property
    def last_result(self):
        """The SpectraResult last published (None before the first)."""
        return self._last_result

    # -- health ----------------------------------------------------------------------------
    def _publish_health(self):
        if not self.context.ok():
            return
        now = time.monotonic()
        st = self._stats
        level, msg = 0, 'ok'
        if st['error']:
            level, msg = 2, st['error']
        elif self._holding:
            level, msg = 1, self._holding
        elif now - self._last_rejection_time < 10.0:
            level, msg = 1, self._last_rejection
        values = {
            'recomputes': st['recomputes'],
            'last_recompute_stamp': st['last_recompute_stamp'],
            'last_recompute_latency_s': st['last_latency_s'],
            'last_compute_s': st['last_compute_s'],
            'speed_mps': self._speed,
            'speed_input_rate_hz': self._rates['speed'].hz(now),
            'speed_messages': self._rates['speed'].count,
            'fastener_input_rate_hz': self._rates['fastener'].hz(now),
            'fastener_messages': self._rates['fastener'].count,
            'rejected': self._rejected,
            'last_rejection': self._last_rejection,
            'holding': self._holding or '',
            'pad_solver': st['pad_solver'] or '',
        }
        if self._last_fit is not None:
            f = self._last_fit
            values.update(fit_stiffness_n_per_m=f.stiffness_n_per_m, fit_slope=f.slope,
                          fit_r_squared=f.r_squared, fit_rms_log10_residual=f.rms_log10_residual,
                          fit_points=f.n_points)
        arr = DiagnosticArray()
        arr.header.stamp = self.get_clock().now().to_msg()
        arr.status = [conv.health_status(name=f'{self.get_name()}: health',
                                         section_id=self._node_values['section_id'],
                                         level=level, message=msg, values=values),
                      self._recorder_status()]
        self._pub_diag.publish(arr)
        self._record('/diagnostics', arr)

    # -- recording -------------------------------------------------------------------------
    def _parameter_snapshot(self):
        with self._lock:
            flat = self._core.to_flat()
            flat.update({k: list(v) if isinstance(v, tuple) else v
                         for k, v in self._node_values.items()})
        flat['speed_mps'] = self._speed
        return flat

    def _configure_recorder(self):
        nv = self._node_values
        old, self._recorder = self._recorder, None
        if old is not None:
            old.close()
        if not nv['record.enabled']:
            self._recorded = set()
            return
        rec = McapRecorder(nv['record.directory'], prefix=f'trb_{nv["section_id"]}',
                           max_file_bytes=nv['record.max_file_bytes'],
                           max_file_duration_s=nv['record.max_file_duration_s'],
                           flush_period_s=nv['record.flush_period_s'],
                           parameters=self._parameter_snapshot)
        for key in nv['record.topics']:
            name, type_name, qos = self._topics[key]
            rec.add_channel(name, type_name, qos)
        self._recorded = set(nv['record.topics'])
        self._recorder = rec

    def _record(self, key, data, info=None):
        rec = self._recorder
        if rec is None or key not in self._recorded:
            return
        if info is not None:
            log_ns = info.get('received_timestamp') or time.time_ns()
            pub_ns = info.get('source_timestamp') or log_ns
        else:
            log_ns = pub_ns = time.time_ns()
        rec.write(self._topics[key][0], data, log_ns, pub_ns)

    def _recorder_status(self):
        nv = self._node_values
        rec = self._recorder
        st = None
        if rec is None:
            level, msg = 0, 'recording disabled (record.enabled = false)'
        else:
            st = rec.status()
            if st.state == 'error':
                level, msg = 2, f'recorder error: {st.reason}; retrying'
            elif st.file:
                level, msg = 0, f'recording to {st.file}'
            else:
                level, msg = 0, f'recording to {nv["record.directory"]} (no file open yet)'
        values = {'directory': str(nv['record.directory'])}
        if st is not None:
            values.update(file=st.file, files=len(st.files), messages=st.messages,
                          dropped=st.dropped, state=st.state)
        return conv.health_status(name=f'{self.get_name()}: recorder',
                                  section_id=nv['section_id'], level=level, message=msg,
                                  values=values)

    @property
    def recorder(self):
        """The McapRecorder in use (None when recording is disabled)."""
        return self._recorder

    def destroy_node(self):
        with self._cond:
            self._stop = True
            self._cond.notify()
        if self._worker.is_alive():
            self._worker.join(timeout=10.0)
        if self._recorder is not None:
            self._recorder.close()          # finish the current file (summary, index)
        return super().destroy_node()


def main(args=None) -> int:
    """Console entry point ``trb_spectra_node`` (``ros2 run trb_ros trb_spectra_node``)."""
    rclpy.init(args=args)
    try:
        node = TRBSpectraNode()
    except StartupError as e:
        print(f'trb_spectra_node: error: {e}', file=sys.stderr)
        rclpy.try_shutdown()
        return 2
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except Exception:
        # a signal shuts the context down asynchronously: a callback that was running may
        # then fail to publish.  That is shutdown, not an error; anything else is.
        if node.context.ok():
            raise
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == '__main__':
    sys.exit(main())
