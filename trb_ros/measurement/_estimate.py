"""
The pads' state, :class:`PadEstimate`, and its one flat schema (no rclpy).

:data:`PAD_ESTIMATE_FIELDS` and :data:`PAD_PARAMETER_FIELDS` name every figure of an estimate
once, with its unit; :meth:`PadEstimate.flat` renders them, and every flat form is that
rendering: the ``~/pad_estimate`` message's values, ``trb-review --pads``' CSV columns.
"""
from __future__ import annotations

from dataclasses import dataclass, field
import math

import numpy as np

__all__ = ['PadEstimate', 'ComponentLevels', 'PAD_ESTIMATE_FIELDS', 'PAD_PARAMETER_FIELDS',
           'IDENTIFIABLE_FACTOR', 'IDENTIFIABLE_SLOPE', 'LOW_SENSITIVITY_DB', 'PAD_LIST_FIELDS']

#: identifiable: a 90 % interval within this factor of the estimate (ln K0, ln eta_f) ...
IDENTIFIABLE_FACTOR = 2.0
#: ... or within +- this of the slope
IDENTIFIABLE_SLOPE = 0.25
#: below this RMS change of the levels (dB) for a 10 % change of the pad stiffness, the
#: bands used barely see the pads (an estimate's line says so): 1 dB of measurement noise
#: is then more than ten times what the pads do to the data
LOW_SENSITIVITY_DB = 0.1

#: per fitted parameter ``<name><suffix>``: (suffix, what it is); the unit is the parameter's
PAD_PARAMETER_FIELDS = (('', 'the estimate'), ('.ci90_low', 'its 90 % interval, low end'),
                        ('.ci90_high', 'its 90 % interval, high end'),
                        ('.declared', 'the declared value'),
                        ('.identifiable', 'whether the data see it (true/false)'))
#: the estimate's own figures: (key, unit); then ``correlation.<a>|<b>`` per pair of fitted
#: parameters (dimensionless)
PAD_ESTIMATE_FIELDS = (
    ('identified_frequency_hz', 'Hz'), ('stiffness_at_identified_n_per_m', 'N/m'),
    ('stiffness_at_identified_ci90_low', 'N/m'), ('stiffness_at_identified_ci90_high', 'N/m'),
    ('declared_stiffness_at_identified_n_per_m', 'N/m'), ('drift_ratio', '1'),
    ('residual_rms_declared_db', 'dB'), ('residual_rms_fitted_db', 'dB'),
    ('residual_rms_cs_db', 'dB'), ('residual_rms_fds_db', 'dB'), ('better_model', ''),
    ('passages', ''), ('bands', ''), ('band_hz', 'Hz'), ('levels', ''), ('evaluations', ''),
    ('compute_s', 's'), ('converged', ''), ('sensitivity_db', 'dB'),
    ('reference_temperature_c', 'degC'), ('temperature_c', 'degC'),
    ('stiffness_at_temperature_n_per_m', 'N/m'), ('temperature_min_c', 'degC'),
    ('temperature_max_c', 'degC'), ('passage_temperature_c', 'degC'),
    ('passage_stiffness_at_identified_n_per_m', 'N/m'))
#: the fields of :data:`PAD_ESTIMATE_FIELDS` that are lists (comma-separated in the flat form)
PAD_LIST_FIELDS = ('band_hz', 'passage_temperature_c', 'passage_stiffness_at_identified_n_per_m')


@dataclass(frozen=True)
class ComponentLevels:
    """
    Measured and modelled levels of one component of one passage (dB re 1e-6 m/s²).

    ``cs_db``, ``fds_db`` (declared pads) and ``fitted_db`` include the passage's excitation
    offset of that model when the fit estimates offsets, so that measured minus any of them
    is that model's residual.
    """

    passage_id: str
    component: str
    band_hz: tuple
    measured_db: np.ndarray
    cs_db: np.ndarray
    fds_db: np.ndarray
    fitted_db: np.ndarray


@dataclass(frozen=True)
class PadEstimate:
    """
    The pads' state identified from measured passages.

    Attributes
    ----------
    fitted : tuple of str
        The fitted parameters (dotted names), in the order of ``correlation``'s axes.
    declared, estimate : dict
        ``{dotted name: value}`` before and after the fit (SI units).
    ci90 : dict
        ``{dotted name: (low, high)}``, the 90 % interval.
    identifiable : dict
        ``{dotted name: bool}``: False where the data cannot see the parameter.
    correlation : (n, n) ndarray
        Correlation of the estimates (in the search coordinates).
    identified_frequency_hz : float
        f*, the frequency where the data constrain the pad stiffness (Hz).
    stiffness_at_identified_n_per_m, declared_stiffness_at_identified_n_per_m : float
        Re K(f*) fitted and declared (N/m, FDS law).
    stiffness_at_identified_ci90 : tuple
        Its 90 % interval (N/m).
    excitation_offset_db : dict
        ``{passage id: o_p}`` (dB; 0 when not estimated).
    residual_rms_db : dict
        RMS of the residuals (dB): ``declared`` (FDS, declared pads), ``fitted``, ``CS`` and
        ``FDS`` (declared pads).
    better_model : str
        'CS' or 'FDS': the pad law whose declared-pad residual is smaller.
    passages, bands, levels : int
        Passages used, distinct bands used, band levels used.
    band_hz : tuple
        The distinct nominal band centres used (Hz).
    evaluations : int
        Model evaluations (one pad update and all passages' speeds each).
    compute_s : float
        Wall time of the fit (s).
    converged : bool
        Whether the search met its tolerance within ``max_evaluations``.
    per_component : tuple of ComponentLevels
        Measured, CS, FDS and fitted levels per passage and component.
    sensitivity_db : float
        How much the levels used see the pads: the RMS change of the levels (dB, each
        passage's mean taken out when offsets are fitted) for a 10 % change of the stiffness
        at every frequency.  Below :data:`LOW_SENSITIVITY_DB` the data barely see the pads,
        whatever the interval says.
    reference_temperature_c : float
        T_ref (°C): the estimate and ``stiffness_at_identified_n_per_m`` are the pads at
        T_ref (temperature-compensated), as the declared values are.
    passage_temperature_c : dict
        ``{passage id: T_p}``, the pads' temperature each passage was evaluated at (°C).
    stiffness_at_passage_n_per_m : dict
        ``{passage id: Re K(f*, T_p)}``, the fitted stiffness at each passage's temperature
        (N/m): ``stiffness_at_identified_n_per_m`` × a_T(T_p)^k.

    """

    fitted: tuple
    declared: dict
    estimate: dict
    ci90: dict
    identifiable: dict
    correlation: np.ndarray
    identified_frequency_hz: float
    stiffness_at_identified_n_per_m: float
    declared_stiffness_at_identified_n_per_m: float
    stiffness_at_identified_ci90: tuple
    excitation_offset_db: dict
    residual_rms_db: dict
    better_model: str
    passages: int
    bands: int
    levels: int
    band_hz: tuple
    evaluations: int
    compute_s: float
    converged: bool
    per_component: tuple = field(repr=False)
    sensitivity_db: float = math.nan
    reference_temperature_c: float = 20.0
    passage_temperature_c: dict = field(default_factory=dict)
    stiffness_at_passage_n_per_m: dict = field(default_factory=dict)

    @property
    def temperature_c(self) -> float:
        """Give the newest passage's pads' temperature (°C; NaN without passages)."""
        return next(reversed(self.passage_temperature_c.values()), math.nan)

    @property
    def stiffness_at_temperature_n_per_m(self) -> float:
        """Give Re K(f*) at the newest passage's temperature (N/m; NaN without passages)."""
        return next(reversed(self.stiffness_at_passage_n_per_m.values()), math.nan)

    @property
    def drift_ratio(self) -> float:
        """Give |K(f*) fitted / K(f*) declared - 1| (NaN when K(f*) is not identifiable)."""
        lo, hi = self.stiffness_at_identified_ci90
        if not (math.isfinite(lo) and math.isfinite(hi) and hi / lo <= IDENTIFIABLE_FACTOR ** 2):
            return math.nan
        return abs(self.stiffness_at_identified_n_per_m /
                   self.declared_stiffness_at_identified_n_per_m - 1.0)

    @property
    def stiffness_identifiable(self) -> bool:
        """Tell whether K(f*) is seen by the data (its interval within a factor 2)."""
        return math.isfinite(self.drift_ratio)

    def flat(self) -> dict:
        """
        Give every figure once, ``{key: value}``, in the schema's order.

        First per fitted parameter (:data:`PAD_PARAMETER_FIELDS`), then
        :data:`PAD_ESTIMATE_FIELDS`, then the correlations.  Values are float, int, bool or
        str (``better_model``; ``band_hz`` and the per-passage ``passage_*`` lists
        comma-separated, in the passages' order); SI units as the keys say (°C for
        temperatures).
        """
        out = {}
        for n in self.fitted:
            lo, hi = self.ci90[n]
            out.update({n: float(self.estimate[n]), f'{n}.ci90_low': float(lo),
                        f'{n}.ci90_high': float(hi), f'{n}.declared': float(self.declared[n]),
                        f'{n}.identifiable': bool(self.identifiable[n])})
        lo, hi = self.stiffness_at_identified_ci90
        r = self.residual_rms_db
        temps = [float(v) for v in self.passage_temperature_c.values()]
        own = {'identified_frequency_hz': float(self.identified_frequency_hz),
               'stiffness_at_identified_n_per_m': float(self.stiffness_at_identified_n_per_m),
               'stiffness_at_identified_ci90_low': float(lo),
               'stiffness_at_identified_ci90_high': float(hi),
               'declared_stiffness_at_identified_n_per_m':
                   float(self.declared_stiffness_at_identified_n_per_m),
               'drift_ratio': float(self.drift_ratio),
               'residual_rms_declared_db': float(r['declared']),
               'residual_rms_fitted_db': float(r['fitted']),
               'residual_rms_cs_db': float(r['CS']), 'residual_rms_fds_db': float(r['FDS']),
               'better_model': str(self.better_model), 'passages': int(self.passages),
               'bands': int(self.bands), 'band_hz': ','.join(f'{v:g}' for v in self.band_hz),
               'levels': int(self.levels), 'evaluations': int(self.evaluations),
               'compute_s': float(self.compute_s), 'converged': bool(self.converged),
               'sensitivity_db': float(self.sensitivity_db),
               'reference_temperature_c': float(self.reference_temperature_c),
               'temperature_c': float(self.temperature_c),
               'stiffness_at_temperature_n_per_m': float(self.stiffness_at_temperature_n_per_m),
               'temperature_min_c': min(temps, default=math.nan),
               'temperature_max_c': max(temps, default=math.nan),
               'passage_temperature_c': ','.join(f'{v:g}' for v in temps),
               'passage_stiffness_at_identified_n_per_m': ','.join(
                   repr(float(v)) for v in self.stiffness_at_passage_n_per_m.values())}
        out.update((k, own[k]) for k, _ in PAD_ESTIMATE_FIELDS)     # the schema's order
        for i, a in enumerate(self.fitted):
            for j, b in enumerate(self.fitted[i + 1:], i + 1):
                out[f'correlation.{a}|{b}'] = float(self.correlation[i, j])
        return out

    def report_lines(self) -> list:
        """Give the estimate as a table, one line each (what ``trb-identify`` prints)."""
        unit = {'fastener.stiffness_n_per_m': ' N/m'}
        out = [f'{"parameter":<28} {"declared":>12} {"estimate":>12} {"90 % interval":>27}']
        for n in self.fitted:
            lo, hi = self.ci90[n]
            shown = (f'{self.estimate[n]:12.5g} {lo:13.5g} - {hi:<11.5g}'
                     if self.identifiable[n] else f'{"not identifiable":>12} '
                     f'({lo:.3g} - {hi:.3g})')
            out.append(f'{n:<28} {self.declared[n]:12.5g} {shown}{unit.get(n, "")}')
        for i, a in enumerate(self.fitted):
            for j, b in enumerate(self.fitted[i + 1:], i + 1):
                out.append(f'correlation {a} / {b}: {self.correlation[i, j]:+.3f}')
        lo, hi = self.stiffness_at_identified_ci90
        k = (f'{self.stiffness_at_identified_n_per_m:.5g} N/m (90 %: {lo:.5g} - {hi:.5g}), '
             f'declared {self.declared_stiffness_at_identified_n_per_m:.5g} N/m'
             if self.stiffness_identifiable else 'not identifiable')
        out.append(f'identified frequency {self.identified_frequency_hz:.1f} Hz: K = {k}'
                   f' at {self.reference_temperature_c:g} degC')
        temps = list(self.passage_temperature_c.values())
        if temps and (min(temps) != max(temps) or temps[0] != self.reference_temperature_c):
            out.append(f'pads at {min(temps):g} to {max(temps):g} degC; K at the newest '
                       f"passage's {self.temperature_c:g} degC: "
                       f'{self.stiffness_at_temperature_n_per_m:.5g} N/m')
        r = self.residual_rms_db
        out.append(f'residual RMS: declared {r["declared"]:.2f} dB, fitted {r["fitted"]:.2f} '
                   f'dB; declared pads CS {r["CS"]:.2f} dB, FDS {r["FDS"]:.2f} dB '
                   f'({self.better_model} explains the data better)')
        if any(self.excitation_offset_db.values()):
            out.append('excitation offsets: ' + ', '.join(
                f'{k} {v:+.2f} dB' for k, v in self.excitation_offset_db.items()))
        out.append(f'{self.passages} passages, {self.bands} bands ({self.levels} levels), '
                   f'{self.evaluations} evaluations, {self.compute_s:.2f} s'
                   + ('' if self.converged else '; the search stopped at max_evaluations'))
        return out

    def to_json(self) -> dict:
        """Give the estimate as plain JSON (the shape ``trb-identify --json`` writes)."""
        def num(v):
            return float(v) if math.isfinite(v) else None
        names = self.fitted
        corr = {f'{a}|{b}': num(self.correlation[i, j]) for i, a in enumerate(names)
                for j, b in enumerate(names) if i < j}
        return {'estimate': {n: num(self.estimate[n]) for n in names},
                'ci90': {n: [num(v) for v in self.ci90[n]] for n in names},
                'identifiable': {n: bool(self.identifiable[n]) for n in names},
                'correlation': corr,
                'declared': {n: num(self.declared[n]) for n in names},
                'identified_frequency_hz': num(self.identified_frequency_hz),
                'stiffness_at_identified_n_per_m': num(self.stiffness_at_identified_n_per_m),
                'stiffness_at_identified_ci90': [num(v) for v in
                                                 self.stiffness_at_identified_ci90],
                'declared_stiffness_at_identified_n_per_m':
                    num(self.declared_stiffness_at_identified_n_per_m),
                'excitation_offset_db': {k: num(v) for k, v in
                                         self.excitation_offset_db.items()},
                'residual_rms_db': {k: num(v) for k, v in self.residual_rms_db.items()},
                'better_model': self.better_model,
                'passages': self.passages, 'bands': self.bands, 'levels': self.levels,
                'evaluations': self.evaluations, 'compute_s': self.compute_s,
                'converged': self.converged,
                'reference_temperature_c': num(self.reference_temperature_c),
                'at_temperature': [
                    {'passage': pid, 'temperature_c': num(t),
                     'stiffness_at_identified_n_per_m':
                         num(self.stiffness_at_passage_n_per_m.get(pid, math.nan))}
                    for pid, t in self.passage_temperature_c.items()]}
