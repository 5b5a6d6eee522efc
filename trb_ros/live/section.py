"""
What one section does, live, with no ROS: the state of a bridge section and its rules.

:class:`Section` owns a section's state: its case (the model parameters), its settings, the
train speed it computes for, the trains on its span (:class:`trb_ros.line.SectionOccupancy`),
the measured passages it fits, its open raw-acceleration windows and its counters
(:class:`~trb_ros.live.health.Health`).  It takes decoded inputs (``on_speed``,
``on_fastener``, ``on_roughness``, ``on_temperature``, ``on_position``, ``on_passage``,
``on_samples``, ``on_parameters``) and answers through a :class:`SectionOutputs`.  The node
(:mod:`trb_ros.ros.node`) is the adapter: it decodes messages, hands them here, and encodes,
publishes and records what comes out.

Threads, and who may touch what
-------------------------------
- The **input thread** (the node's executor) calls the ``on_*`` methods and
  :meth:`Section.housekeep`.
- The **worker thread** (:class:`~trb_ros.live.worker.RecomputeWorker`) computes and calls
  :meth:`SectionOutputs.result`; the outputs call :meth:`Section.keep_worst` from there.
- The **identifier thread** (:class:`~trb_ros.live.identify.PadIdentifier`) fits and calls
  :meth:`SectionOutputs.estimate`; an applied estimate goes through
  :meth:`SectionOutputs.request_parameters`, whose validation calls :meth:`Section.on_parameters`
  back on that thread.

Every field below is read and written only while holding ``Section._lock`` (one lock, the
one mechanism), and no output is called while it is held, so an output may call back in.
Jobs handed to the threads are frozen snapshots.

Parameter changes that come from inputs (a fastener message, a roughness message, an applied
estimate) are never applied here: they go out through :meth:`SectionOutputs.request_parameters`
(the node's own parameter service), so that they take the one validation path and appear on
``/parameter_events``; the change comes back in through :meth:`Section.on_parameters`.
"""
from __future__ import annotations

import collections
import dataclasses
import math
import threading
import time
from typing import Protocol

from .alarms import pad_estimate_level
from .health import Health
from .identify import FitJob, PadIdentifier
from .worker import ComputeShare, Job, ModelPool, RecomputeWorker
from ..line import LineError, SectionOccupancy, Span
from ..measurement import at_temperature, check_bands, MeasurementError
from ..model import PARAMETER_SPECS, ParameterError

__all__ = ['Section', 'SectionOutputs', 'SectionError', 'NODE_PASSAGES_KEPT', 'check_speed']

#: the most measured passages a section keeps (identify.passages is at most this)
NODE_PASSAGES_KEPT = 1000


class SectionError(ValueError):
    """The section cannot start with these parameters (one line says which and why)."""


class SectionOutputs(Protocol):
    """What a :class:`Section` emits; the node encodes, publishes and records it."""

    def result(self, job: Job, result, solver: str) -> None:
        """Take what a recompute gave (worker thread)."""

    def passage(self, passage, own, worst) -> None:
        """
        Take a closed passage and what the section kept of its results (input thread).

        ``own``: the worst of the results computed for the train's own speed; ``worst``: of
        every result while it was on the span (other trains' too).
        """

    def estimate(self, job: FitJob, estimate, level, message: str, applied: bool) -> None:
        """Take a pad estimate, its alarm level and one line (identifier thread)."""

    def request_parameters(self, changes: dict, stamp, source: str) -> bool:
        """Ask the node's parameter service for ``changes``; tell whether they were applied."""

    def reject(self, line: str) -> None:
        """Say that an input was refused, in one line (counted in ``Section.health``)."""

    def log(self, level: str, line: str) -> None:
        """Log one line at ``level`` ('info', 'warning' or 'error')."""


def check_speed(v: float, what: str) -> float:
    """
    Give the speed ``v`` (m/s) when the model can compute at it (or 0: no train); else raise.

    Raises ParameterError naming ``what`` (the input's field), the value and the allowed
    range of ``speed_mps``: the gate every speed passes before it reaches a job.
    """
    spec = PARAMETER_SPECS['speed_mps']
    if not math.isfinite(v):
        raise ParameterError(what, v, f'a finite speed; {spec.allowed()}')
    if v > 0:
        try:
            spec.check(v)
        except ParameterError as e:
            if what == spec.name:
                raise
            raise ParameterError(what, v, e.allowed, f'{what}: {e}') from None
    return v


def _worse(kept, items: dict) -> dict:
    """Give ``kept`` (``{name: (rank, item)}`` or None) with the worse of ``items`` in."""
    kept = dict(kept or {})
    for name, (rank, item) in items.items():
        if name not in kept or rank > kept[name][0]:
            kept[name] = (rank, item)
    return kept


class Section:
    """
    One section's state and rules (see the module docstring for its threads).

    Parameters
    ----------
    params : TRBParameters
        The case at start-up (the model parameters, SI units).
    settings : NodeSettings
        The node-only settings at start-up.
    outputs : SectionOutputs
        Where results, passages, estimates, parameter requests and refusals go.
    compute_share : ComputeShare, optional
        Shared with the other sections of a process (identical geometries solved once).

    """

    def __init__(self, params, settings, outputs: SectionOutputs, *,
                 compute_share: ComputeShare | None = None):
        self._lock = threading.Lock()
        self._out = outputs
        self._params, self._settings = params, settings
        self._speed = params.speed_mps
        self._last_submitted_speed = None
        self.health = Health()
        self._occupancy = self._make_occupancy(params, settings) \
            if settings.section.chainage_m >= 0 else None
        self._windows = None
        if settings.measure.acceleration:
            from .acceleration import AccelerationWindows
            self._windows = AccelerationWindows(settings.measure.acceleration)
        #: the last measured passages (the newest last); the fit takes identify.passages
        self._passages = collections.deque(maxlen=NODE_PASSAGES_KEPT)
        self._worker = RecomputeWorker(
            outputs.result, ModelPool(on_event=lambda text: outputs.log('info', text),
                                      share=compute_share),
            on_error=lambda text: outputs.log('error', text))
        self._identifier = PadIdentifier(self._estimate, self._worker.pool,
                                         on_error=self._refuse)
        self.last_estimate = None

    # -- state, read ---------------------------------------------------------------------
    def snapshot(self):
        """Give (params, settings, speed) as they are now, one consistent triple."""
        with self._lock:
            return self._params, self._settings, self._speed

    @property
    def params(self):
        """Give the case in use (TRBParameters)."""
        with self._lock:
            return self._params

    @property
    def settings(self):
        """Give the node settings in use (NodeSettings)."""
        with self._lock:
            return self._settings

    @property
    def speed_mps(self) -> float:
        """Give the train speed the results are for (m/s)."""
        with self._lock:
            return self._speed

    def parameter_values(self) -> dict:
        """Give every parameter's value, dotted names, with the live speed (the recording's)."""
        with self._lock:
            flat = self._params.to_flat()
            flat.update(self._settings.to_flat())
            flat['speed_mps'] = self._speed
        return flat

    @property
    def span(self):
        """Give the section's :class:`trb_ros.line.Span` on its line (None when not on one)."""
        with self._lock:
            return None if self._occupancy is None else self._occupancy.span

    @property
    def train_length_m(self) -> float:
        """Give the length a train occupies, first to last wheelset (m)."""
        with self._lock:
            return 0.0 if self._occupancy is None else self._occupancy.length

    def holds(self, train_id: str) -> bool:
        """Tell whether the train is on the section's span (a passage under way)."""
        with self._lock:
            return self._occupancy is not None and train_id in self._occupancy.trains

    # -- refusals ------------------------------------------------------------------------
    def _refuse(self, line: str):
        self._out.reject(self.health.reject(line))

    # -- inputs --------------------------------------------------------------------------
    def on_speed(self, v: float, stamp) -> bool:
        """
        Take a measured train speed (m/s, >= 0) stamped ``stamp``; recompute if it changed.

        Tell whether it passed the gate (to be recorded; a held or unchanged speed did).
        """
        try:
            check_speed(v, 'speed_mps')
        except ParameterError as e:
            self._refuse(f'speed rejected: {e}')
            return False
        with self._lock:
            s = self._settings.input
            if v < s.min_speed_mps:
                self.health.holding = (f'speed {v:.3g} m/s below input.min_speed_mps = '
                                       f'{s.min_speed_mps:g} m/s: keeping the last results')
                params, settings = self._params, self._settings
            else:
                params = None
        if params is not None:                    # no train: an open raw window closes now
            if self._windows is not None:
                self._take_windows(self._windows.on_speed(v, params, settings))
            return True
        with self._lock:
            s = self._settings.input
            self.health.holding = ''
            last = self._last_submitted_speed
            if last is not None and abs(v - last) < s.speed_tolerance_mps:
                return True
            self._speed = v
        self.submit(stamp, 'speed')
        return True

    def on_fastener(self, update, stamp) -> bool:
        """
        Take a decoded ``fastener_params`` update (``changes``, the curve ``fit`` or None).

        Tell whether it was applied (to be recorded).
        """
        if update.fit is not None:
            min_r2 = self.settings.fastener_fit.min_r_squared
            if update.fit.r_squared < min_r2:
                self._refuse(f'fastener_params rejected: fit R^2 = {update.fit.r_squared:.3f} '
                             f'below fastener_fit.min_r_squared = {min_r2:g}')
                return False
        if not self._out.request_parameters(update.changes, stamp, 'fastener_params'):
            return False
        if update.fit is not None:
            f = self.health.last_fit = update.fit
            self._out.log('info', f'fastener curve fit: K0 = {f.stiffness_n_per_m:.4g} N/m, '
                          f'slope = {f.slope:.4f}, R^2 = {f.r_squared:.4f} ({f.n_points} points)')
        return True

    def on_temperature(self, temperature_c: float, stamp) -> bool:
        """
        Take the pads' measured temperature (degC); tell whether it was taken (to be recorded).

        A change of ``input.temperature_tolerance_c`` or more sets ``fastener.temperature_c``
        through the node's parameter service (validated there: the WLF law's range; on
        ``/parameter_events``), which recomputes; a smaller one is taken and changes nothing.
        """
        with self._lock:
            now = self._params.fastener.temperature_c
            tolerance = self._settings.input.temperature_tolerance_c
        if abs(temperature_c - now) < tolerance:
            return True
        return self._out.request_parameters({'fastener.temperature_c': temperature_c}, stamp,
                                            'pad_temperature')

    def on_roughness(self, changes: dict, stamp) -> bool:
        """Take a decoded ``roughness`` input: both arrays in one atomic set; tell if applied."""
        return self._out.request_parameters(changes, stamp, 'roughness')

    def on_parameters(self, params, settings, *, speed_changed: bool, stamp) -> None:
        """
        Take a validated parameter set (the node's post-set callback) and recompute.

        ``speed_changed``: the set named ``speed_mps`` (the speed follows it).  A change of
        the span or the train closes the passages under way as incomplete.
        """
        with self._lock:
            old = self._params
            self._params, self._settings = params, settings
            if speed_changed:
                self._speed = params.speed_mps
            gone = []
            if self._occupancy is not None and (
                    params.bridge.span_m != old.bridge.span_m or
                    params.vehicle.wheel_positions_m() != old.vehicle.wheel_positions_m()):
                previous, self._occupancy = self._occupancy, self._make_occupancy(params,
                                                                                  settings)
                gone = previous.expire(math.inf)
        for p in gone:
            self._close_passage(p)
        self.submit(stamp, 'parameters')

    # -- the line ------------------------------------------------------------------------
    @staticmethod
    def _make_occupancy(params, settings):
        c = settings.section.chainage_m
        wheels = params.vehicle.wheel_positions_m()
        try:
            return SectionOccupancy(Span(settings.section_id, c, c + params.bridge.span_m),
                                    max(wheels) - min(wheels),
                                    speed_tolerance_mps=settings.input.speed_tolerance_mps,
                                    position_timeout_s=settings.input.position_timeout_s)
        except LineError as e:
            raise SectionError(str(e)) from None

    def on_position(self, report, stamp) -> bool:
        """
        Take one train position report; tell whether it concerned the span (to be recorded).

        A train entering the span computes, a speed change beyond
        ``input.speed_tolerance_mps`` while on recomputes, a train leaving closes its
        passage.  A speed the model cannot compute at is refused before anything changes.
        """
        try:
            check_speed(abs(report.speed_mps), 'train_position: twist.twist.linear.x')
        except ParameterError as e:
            self._refuse(f'train_position rejected: {e}')
            return False
        with self._lock:
            if self._occupancy is None:
                return False
            event, passage = self._occupancy.update(report)
            if event in ('enter', 'speed'):
                v, s = abs(report.speed_mps), self._settings.input
                if v < s.min_speed_mps:
                    self.health.holding = (
                        f'train {report.train_id} at {v:.3g} m/s on the span, below '
                        f'input.min_speed_mps = {s.min_speed_mps:g} m/s: keeping the last '
                        'results')
                    return True
                self.health.holding = ''
                self._speed = v
        if event is None:
            return False
        if event in ('enter', 'speed'):
            self.submit(stamp, f'train {report.train_id} {event}', train_id=report.train_id)
        elif event == 'exit':
            self._close_passage(passage)
        return True

    def keep_worst(self, items: dict, train_id: str = '') -> None:
        """
        Keep, for every train on the span, the worst of each named item (worker thread).

        ``items``: ``{name: (rank, item)}``; a higher rank is worse.  ``train_id``: the train
        whose speed the result was computed for ('' for none): its passage keeps the worst
        of its own results apart.  What is kept goes out with the passage
        (:meth:`SectionOutputs.passage`).
        """
        with self._lock:
            if self._occupancy is None:
                return
            for p in self._occupancy.trains.values():
                p.worst = _worse(p.worst, items)
                if p.train_id == train_id:
                    p.own = _worse(p.own, items)

    def _close_passage(self, passage):
        own = [item for _rank, item in (passage.own or {}).values()]
        worst = [item for _rank, item in (passage.worst or {}).values()]
        self._out.passage(passage, own, worst)

    def housekeep(self, now: float) -> None:
        """
        Close what went silent by ``now`` (monotonic s).

        Trains without a position for ``input.position_timeout_s`` close their passages, a raw
        window without a sample for ``measure.idle_s`` closes.
        """
        with self._lock:
            gone = [] if self._occupancy is None else self._occupancy.expire(now)
            timeout = self._settings.input.position_timeout_s
            params, settings = self._params, self._settings
        if self._windows is not None:
            self._take_windows(self._windows.idle(now, params, settings))
        for p in gone:
            self._out.log('warning', f'train {p.train_id}: no train_position for '
                          f'input.position_timeout_s = {timeout:g} s while on the span; its '
                          'passage is closed as incomplete')
            self._close_passage(p)

    # -- measured passages -----------------------------------------------------------------
    def on_passage(self, passage, stamp, source: str = 'measured_vibration') -> bool:
        """
        Take a measured passage; tell whether it was accepted (to be recorded).

        Its bands are checked against the case (:func:`trb_ros.measurement.check_bands`), its
        speed against the model's range and its pads' temperature against the WLF law's (a
        passage without one is at the case's ``fastener.temperature_c`` now); an accepted
        passage starts a fit of the newest ``identify.passages``, each at its temperature.
        """
        params = self.params
        try:
            check_speed(passage.speed_mps, f'{source}: speed_mps')
            passage = check_bands(at_temperature(passage, params), params)   # its T, or now
        except (MeasurementError, ParameterError) as e:
            self._refuse(f'{source} rejected: {e}')
            return False
        with self._lock:
            self._passages.append(passage)
            n = self._settings.identify.passages
            job = FitJob(params=dataclasses.replace(self._params, speed_mps=passage.speed_mps),
                         settings=self._settings, passages=tuple(self._passages)[-n:],
                         stamp=stamp, received=time.monotonic())
        self._identifier.submit(job)
        return True

    def on_samples(self, component: str, sample) -> bool:
        """
        One raw acceleration sample of ``component``; a closed window becomes a passage.

        Tell whether the sample was taken (to be recorded).  Samples arrive on the input
        thread only: the windows are that thread's.
        """
        with self._lock:                # no train at speed while the results are held
            speed = 0.0 if self.health.holding else self._speed
            params, settings = self._params, self._settings
        if self._windows is None or component not in self._windows.components:
            return False
        try:
            done = self._windows.add(component, sample, speed, params, settings,
                                     time.monotonic())
        except MeasurementError as e:
            self._refuse(f'acceleration/{component} rejected: {e}')
            return False
        self._take_windows(done)
        return True

    def _take_windows(self, closed):
        """Refuse each unusable component, log each window, fit each passage (input thread)."""
        for w in closed:
            for line in w.refusals:
                self._refuse(line)
            p = w.passage
            if p is None:
                continue
            lost = '; '.join(f'{c}: {i.missing} samples lost ({i.missing_share:.1%}, longest '
                             f'gap {i.longest_gap_s:.3g} s), filled, levels within '
                             f'{i.fill_uncertainty_db:.2f} dB of a refill'
                             for c, i in w.infos.items() if i.missing)
            kept = ', '.join(s.component for s in p.spectra)
            self._out.log('info', f'acceleration window closed ({w.why}): passage '
                          f'{p.passage_id} at {p.speed_mps:.4g} m/s, {kept}'
                          + (f'; {lost}' if lost else ''))
            self.on_passage(p, w.stamp, source='acceleration window')

    # -- the pads' state -------------------------------------------------------------------
    def _estimate(self, job: FitJob, estimate):
        """Judge, maybe apply, then emit an estimate (identifier thread)."""
        s = job.settings
        level, message = pad_estimate_level(estimate, s.alarm)
        applied = self._apply_estimate(job, estimate) if s.identify.apply else ''
        if applied:
            message = f'{message}; applied {applied}'
        if self._worker.stopping:
            return
        self._out.estimate(job, estimate, level, message, bool(applied))
        self.last_estimate = estimate

    def _apply_estimate(self, job: FitJob, estimate) -> str:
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
        current = self.params.to_flat()
        if any(current[n] != estimate.declared[n] for n in changes):
            return ''               # the pads changed since the fit began: the next fit decides
        if not self._out.request_parameters(changes, job.stamp, 'pad_estimate'):
            return ''
        text = ', '.join(f'{n} = {v:.6g}' for n, v in changes.items())
        self._out.log('info', f'pad estimate applied: {text}')
        return text

    # -- compute -------------------------------------------------------------------------
    def submit(self, stamp, cause: str, train_id: str = '') -> None:
        """
        Recompute the current case at the current speed (coalesced with a waiting one).

        ``train_id``: the train on the span whose speed it is ('' for none).
        """
        with self._lock:
            job = Job(params=dataclasses.replace(self._params, speed_mps=self._speed),
                      settings=self._settings, stamp=stamp, received=time.monotonic(),
                      cause=cause, train_id=train_id)
            self._last_submitted_speed = self._speed
        self._worker.submit(job)

    @property
    def worker(self) -> RecomputeWorker:
        """Give the :class:`RecomputeWorker` (its stats, pool and last result)."""
        return self._worker

    @property
    def identifier(self) -> PadIdentifier:
        """Give the :class:`PadIdentifier` (its stats, whether it is idle)."""
        return self._identifier

    # -- stopping ------------------------------------------------------------------------
    def request_stop(self) -> None:
        """Stop computing and fitting after the work under way, without waiting."""
        self._worker.request_stop()
        self._identifier.request_stop()

    def close(self, timeout: float) -> None:
        """Stop the worker and the identifier, waiting up to ``timeout`` s each."""
        self._worker.close(timeout)
        self._identifier.close(timeout)

    @property
    def abandoned(self) -> bool:
        """Tell whether a compute (or a fit) still ran when the section was stopped."""
        return self._worker.alive or self._identifier.alive
