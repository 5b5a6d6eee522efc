"""
The pads' state from measured passages: bounded least squares on third-octave levels.

Model
    L_pcb(θ) = the FDS third-octave level (Eq. 28 pads; dB re 1e-6 m/s²) of component c in
    band b at passage p's speed, with the fitted pad parameters θ and every other parameter
    as declared.  Residual r_pcb = L^meas_pcb - L_pcb(θ) - o_p, where o_p is the passage's
    excitation offset (dB): the roughness level of a real line is rarely known, so by default
    each passage's mean level is not used, only its spectral shape.  o_p is eliminated in
    closed form (o_p = the mean of passage p's residuals), so the search is over θ alone.
Search
    scipy.optimize.least_squares ('trf', bounded) in the coordinates x: ln K₀, ln η_f, and
    the slope k itself; a forward-difference Jacobian (step 1e-4 in x); each evaluation is
    one pad update of the cached geometry for all passages' speeds at once.
Interval
    The linearised covariance s²(JᵀJ)⁻¹ with s² = Σr²/(N - n_θ - n_offsets) and the
    Student t quantile at 95 % (a two-sided 90 % interval), in x, mapped back.  A parameter
    whose interval is wider than a factor 2 (ln K₀, ln η_f) or ±0.25 (k), that sits on a
    search bound, or that the data do not move at all, is "not identifiable".
The frequency the data see
    To first order, a fit of the uniform scale of K(f) returns K at the frequency f* where
    ln(f*/f₀) = Σ_b w_b u_b, u_b = ln(f_b/f₀) (0 below f₀ when the FDS law holds K₀ there),
    w_b = J̃_b D_b / Σ J̃_b², D_b = ∂L_b/∂ln K₀ and J̃ = D with each passage's mean taken
    out (the offset).  With K₀ and k fitted, f* is also where the fitted ln K(f) has its
    least variance.  ``stiffness_at_identified_n_per_m`` = Re K(f*) = K₀ (f*/f₀)^k and its
    interval are what a drift alarm compares: K₀ and k alone trade off in the band the data
    see, K(f*) does not.
Temperature
    Each passage is evaluated at its own pads' temperature T_p (``Passage.temperature_c``,
    else the case's ``fastener.temperature_c``): K(f, T_p) = a_T(T_p)^k K(f, T_ref), the WLF
    shift of the pad law (docs/model.md).  θ holds the pads at T_ref, so the estimate of
    K₀ and K(f*) is temperature-compensated: what a drift alarm compares with the declared
    pads whatever the season.  ``fastener.wlf_c1`` may be fitted beside them when the
    passages span enough temperature (docs/measurement.md says how much).
"""
from __future__ import annotations

import math
import time

import numpy as np

from ._estimate import ComponentLevels, IDENTIFIABLE_FACTOR, IDENTIFIABLE_SLOPE, PadEstimate
from ._passages import at_temperature, match_bands, MeasurementError
from ..model import COMPONENTS, ComputeAborted, MODELS, PARAMETER_SPECS, TRBModel
from ..model import TRBParameters

__all__ = ['FITTABLE', 'DEFAULT_FIT', 'identify_pads', 'check_fit_names', 'SEARCH_FACTOR']

#: the parameters the fit may estimate, and the coordinate each is searched in
FITTABLE = {'fastener.stiffness_n_per_m': 'log', 'fastener.slope': 'linear',
            'fastener.loss_factor': 'log', 'fastener.wlf_c1': 'log'}
_TEMPERATURE = 'fastener.temperature_c'
DEFAULT_FIT = ('fastener.stiffness_n_per_m',)
#: a log-searched parameter is searched within this factor of its declared value
SEARCH_FACTOR = 10.0
#: the forward-difference step of the Jacobian, in the search coordinates
_STEP = 1e-4
#: the search's tolerances: 1e-4 in ln K0 is 0.01 % of K0, a hundredth of what 1 dB of noise
#: leaves on three passages (1 %); tighter costs 35-45 % more evaluations for < 0.01 %
_XTOL, _FTOL = 1e-4, 1e-6
_FDS = MODELS.index('FDS')
_CS = MODELS.index('CS')


def check_fit_names(names) -> tuple:
    """Return ``names`` as a tuple if each is in :data:`FITTABLE` once, else raise ValueError."""
    names = tuple(names)
    for n in names:
        if n not in FITTABLE:
            raise MeasurementError(f'fit parameter {n!r} is not fittable; allowed: '
                                   + ', '.join(FITTABLE))
    if not names or len(set(names)) != len(names):
        raise MeasurementError(f'fit parameters {list(names)}; allowed: one or more distinct '
                               'of ' + ', '.join(FITTABLE))
    return names


class _Problem:
    """The measured levels in one vector and the model levels of the same rows."""

    def __init__(self, params, passages, model, abort, offsets):
        if not passages:
            raise MeasurementError('no passage to identify from; allowed: at least one')
        #: each passage at its pads' temperature (degC): its own, else the case's
        self.passages = [at_temperature(p, params) for p in passages]
        self.params, self.model, self.abort, self.offsets = params, model, abort, offsets
        self.temperature_c = [p.temperature_c for p in self.passages]
        #: the evaluation order: passages at one temperature in a row share their pad stage
        self.order = sorted(range(len(self.passages)), key=lambda i: self.temperature_c[i])
        ref = model.compute(params.replace(speed_mps=self.passages[0].speed_mps)).third_octave
        self.nominal_hz, self.centre_hz = ref.nominal_hz, ref.centre_hz
        rows, y, group = [], [], []
        for p_i, p in enumerate(self.passages):
            for s in p.spectra:
                try:
                    idx = match_bands(s.band_hz, ref.nominal_hz, ref.centre_hz)
                except MeasurementError as e:
                    raise MeasurementError(f'passage {p.passage_id} {s.component}: {e}') \
                        from None
                rows.append((p_i, COMPONENTS.index(s.component), idx))
                y.append(np.asarray(s.level_db))
                group.append(np.full(idx.size, p_i))
        self.rows, self.y, self.group = rows, np.concatenate(y), np.concatenate(group)
        self.counts = np.bincount(self.group, minlength=len(self.passages)).astype(float)
        self.band_index = np.concatenate([idx for _, _, idx in rows])
        self.evaluations = 0

    def levels(self, values: dict) -> np.ndarray:
        """Give the CS and FDS model levels, shape (2, n_rows), with the given pad values."""
        if self.abort is not None and self.abort():
            raise ComputeAborted('pad identification aborted')
        base = self.params.replace(**values) if values else self.params
        ordered = self.model.compute_many([
            base.replace(speed_mps=self.passages[i].speed_mps,
                         **{_TEMPERATURE: self.temperature_c[i]}) for i in self.order])
        results = [None] * len(ordered)
        for i, r in zip(self.order, ordered):
            results[i] = r
        self.evaluations += 1
        out = np.concatenate([results[p_i].third_octave.level_db[:, c, idx]
                              for p_i, c, idx in self.rows], axis=1)
        if not np.all(np.isfinite(out)):
            raise MeasurementError('the model has no response in a measured band (is '
                                   'excitation.roughness none?); allowed: bands with a response')
        return out

    def project(self, r: np.ndarray) -> np.ndarray:
        """Take each passage's mean out of ``r`` (along the first axis) when offsets are fitted."""
        if not self.offsets:
            return r
        mean = np.stack([np.bincount(self.group, weights=c, minlength=self.counts.size)
                         for c in np.atleast_2d(r.T)]) / self.counts
        return r - mean.T[self.group].reshape(r.shape)

    def offset(self, r: np.ndarray) -> np.ndarray:
        """Give each passage's mean residual (dB), or zeros."""
        if not self.offsets:
            return np.zeros(self.counts.size)
        return np.bincount(self.group, weights=r, minlength=self.counts.size) / self.counts


def _coordinates(names, declared):
    """Start point and bounds in the search coordinates."""
    x0, lo, hi = [], [], []
    for n in names:
        spec, v = PARAMETER_SPECS[n], declared[n]
        if FITTABLE[n] == 'log':
            a = max(spec.low, v / SEARCH_FACTOR) if spec.low is not None else v / SEARCH_FACTOR
            b = min(spec.high, v * SEARCH_FACTOR) if spec.high is not None else v * SEARCH_FACTOR
            x0.append(math.log(v))
            lo.append(math.log(max(a, 1e-300)))
            hi.append(math.log(b))
        else:
            x0.append(v)
            lo.append(spec.low)
            hi.append(spec.high)
    return np.array(x0), np.array(lo), np.array(hi)


def _values(names, x) -> dict:
    return {n: float(math.exp(v) if FITTABLE[n] == 'log' else v) for n, v in zip(names, x)}


def _exp(v: float, otherwise: float) -> float:
    """Give e^v, or ``otherwise`` where it is not a finite number (NaN, or over 1e308)."""
    return math.exp(v) if math.isfinite(v) and v < 709.0 else otherwise


def _rms(r):
    return float(np.sqrt(np.mean(np.square(r))))


def identify_pads(params: TRBParameters, passages, *, fit=DEFAULT_FIT,
                  excitation_offset: bool = True, max_evaluations: int = 100,
                  model: TRBModel | None = None, abort=None) -> PadEstimate:
    """
    Fit the pad parameters ``fit`` to measured ``passages`` (bounded least squares).

    Parameters
    ----------
    params : TRBParameters
        The declared case; every parameter not in ``fit`` is held at its value.
    passages : sequence of Passage
        Measured third-octave levels (dB re 1e-6 m/s²) and speeds (m/s).
    fit : sequence of str
        Dotted names of :data:`FITTABLE` (default: K₀ alone).
    excitation_offset : bool
        Estimate a level offset per passage (dB): the fit then reads the pads from the
        spectra's shape, not their level.
    max_evaluations : int
        The most model evaluations the fit may take (the interval needs n + 1 more).
    model : TRBModel, optional
        The model to evaluate with (its cached geometry is reused); default a new one.
    abort : callable returning bool, optional
        Checked before each evaluation; True stops the fit with ComputeAborted.

    Returns
    -------
    PadEstimate

    Raises
    ------
    MeasurementError
        For passages that cannot be used (bands outside the analysis range, no response).

    """
    t0 = time.perf_counter()
    names = check_fit_names(fit)
    if not (isinstance(max_evaluations, int) and max_evaluations >= 2 * len(names) + 2):
        raise MeasurementError(f'max_evaluations = {max_evaluations!r}; allowed: an integer '
                               f'>= {2 * len(names) + 2}')
    flat = params.to_flat()
    declared = {n: float(flat[n]) for n in names}
    prob = _Problem(params, passages, model or TRBModel(), abort, excitation_offset)
    x0, lo, hi = _coordinates(names, declared)
    n_extra = len(names) + 1            # the Jacobian at the estimate, and D if K0 is not fitted
    limit = [max_evaluations - n_extra]         # for the search; the interval may add n_extra
    cache = {}

    def model_levels(x):
        key = tuple(np.round(x, 15))
        if key not in cache:
            if prob.evaluations >= limit[0]:
                raise _Budget()
            cache[key] = prob.levels(_values(names, x))
        return cache[key]

    def fun(x):
        return prob.project(prob.y - model_levels(x)[_FDS])

    def raw_jac(x):
        base = model_levels(x)[_FDS]
        cols = []
        for i in range(len(names)):
            xi = x.copy()
            xi[i] += _STEP if xi[i] + _STEP <= hi[i] else -_STEP
            cols.append((model_levels(xi)[_FDS] - base) / (xi[i] - x[i]))
        return np.stack(cols, axis=1)

    def jac(x):
        return -prob.project(raw_jac(x))

    declared_levels = model_levels(x0)
    converged, x = True, x0.copy()
    try:
        from scipy import optimize      # here: its import (~0.5 s) is for a fit's first use
        res = optimize.least_squares(fun, np.clip(x0, lo, hi), jac=jac, bounds=(lo, hi),
                                     method='trf', x_scale=1.0,
                                     max_nfev=max(1, limit[0] // (len(names) + 1)),
                                     xtol=_XTOL, ftol=_FTOL, gtol=_FTOL)
        x, converged = res.x, bool(res.status > 0)
    except _Budget:
        converged = False
    except ValueError as e:             # e.g. "Residuals are not finite in the initial point"
        raise MeasurementError(f'the fit cannot be made: {e}'.rstrip('.')
                               + ' (the model or the levels give non-finite residuals)') from None
        x = min(cache, key=lambda k: float(np.sum(fun(np.array(k)) ** 2)))
        x = np.array(x)
    limit[0] = math.inf                 # what the interval needs
    fitted_levels = model_levels(x)
    r = prob.project(prob.y - fitted_levels[_FDS])
    D = raw_jac(x)
    if 'fastener.stiffness_n_per_m' in names:
        d_k0 = D[:, names.index('fastener.stiffness_n_per_m')]
    else:
        xs = dict(_values(names, x))
        k0 = float(flat['fastener.stiffness_n_per_m'])
        shifted = prob.levels({**xs, 'fastener.stiffness_n_per_m': k0 * math.exp(_STEP)})
        d_k0 = (shifted[_FDS] - fitted_levels[_FDS]) / _STEP
    Jp = prob.project(D)
    n_off = len(prob.passages) if excitation_offset else 0
    dof = prob.y.size - len(names) - n_off
    s2 = float(np.sum(r ** 2)) / dof if dof > 0 else math.inf
    cov = _covariance(Jp, s2)
    sd = np.sqrt(np.abs(np.diag(cov)))
    from scipy import stats
    tq = float(stats.t.ppf(0.95, dof)) if dof > 0 else math.inf
    estimate, ci90, identifiable = _values(names, x), {}, {}
    for i, n in enumerate(names):
        half = tq * sd[i]
        lo_i, hi_i = x[i] - half, x[i] + half
        if FITTABLE[n] == 'log':
            ci90[n] = (_exp(lo_i, 0.0), _exp(hi_i, math.inf))
            narrow = half < math.log(IDENTIFIABLE_FACTOR)
        else:
            ci90[n] = (lo_i, hi_i)
            narrow = half < IDENTIFIABLE_SLOPE
        on_bound = min(x[i] - lo[i], hi[i] - x[i]) < 1e-6 * max(1.0, abs(x[i]))
        identifiable[n] = bool(math.isfinite(half) and narrow and not on_bound)
    with np.errstate(divide='ignore', invalid='ignore'):
        corr = cov / np.outer(sd, sd)
    corr[~np.isfinite(corr)] = np.nan

    # the frequency the data see (module docstring) and K there
    f0 = float(flat['fastener.reference_frequency_hz'])
    u_b = np.log(prob.centre_hz[prob.band_index] / f0)
    if flat['fastener.hold_below_reference']:
        u_b = np.maximum(u_b, 0.0)
    dp = prob.project(d_k0)
    denom = float(dp @ dp)
    u_star = float(np.clip((dp * d_k0) @ u_b / denom, u_b.min(), u_b.max())) if denom > 0 \
        else float(np.median(u_b))
    f_star = f0 * math.exp(u_star)
    g = np.array([1.0 if n == 'fastener.stiffness_n_per_m' else
                  u_star if n == 'fastener.slope' else 0.0 for n in names])
    k0_fit = estimate.get('fastener.stiffness_n_per_m', float(flat['fastener.stiffness_n_per_m']))
    slope_fit = estimate.get('fastener.slope', float(flat['fastener.slope']))
    k_star = k0_fit * math.exp(slope_fit * u_star)
    k_declared = float(flat['fastener.stiffness_n_per_m']) * math.exp(
        float(flat['fastener.slope']) * u_star)
    if np.any(g):
        on = np.flatnonzero(g)                  # K(f*, T_ref) does not depend on C1
        sub = cov[np.ix_(on, on)]
        var = float(g[on] @ sub @ g[on]) if np.all(np.isfinite(sub)) else math.inf
        half = tq * math.sqrt(max(var, 0.0))
        k_ci = (k_star * _exp(-half, 0.0), k_star * _exp(half, math.inf)) if math.isfinite(half) \
            else (0.0, math.inf)
    else:                               # only the loss factor fitted: K(f*) is as declared
        k_ci = (math.nan, math.nan)

    def resid(levels_row):
        return prob.project(prob.y - levels_row)
    rms = {'declared': _rms(resid(declared_levels[_FDS])), 'fitted': _rms(r),
           'CS': _rms(resid(declared_levels[_CS])), 'FDS': _rms(resid(declared_levels[_FDS]))}
    offsets = prob.offset(prob.y - fitted_levels[_FDS])
    per = _per_component(prob, declared_levels, fitted_levels[_FDS])
    used = sorted({float(prob.nominal_hz[i]) for i in prob.band_index})
    fitted_case = params.replace(**estimate)
    scale = [fitted_case.replace(**{_TEMPERATURE: t}).fastener.shift_factor() ** slope_fit
             for t in prob.temperature_c]           # K(f, T_p) / K(f, T_ref), Eq. (28) x a_T^k
    return PadEstimate(
        fitted=names, declared=declared, estimate=estimate, ci90=ci90,
        identifiable=identifiable, correlation=corr, identified_frequency_hz=f_star,
        stiffness_at_identified_n_per_m=k_star,
        declared_stiffness_at_identified_n_per_m=k_declared,
        stiffness_at_identified_ci90=k_ci,
        excitation_offset_db={p.passage_id: float(o) for p, o in zip(prob.passages, offsets)},
        residual_rms_db=rms, better_model='CS' if rms['CS'] < rms['FDS'] else 'FDS',
        passages=len(prob.passages), bands=len(used), levels=int(prob.y.size),
        band_hz=tuple(used), evaluations=prob.evaluations,
        compute_s=time.perf_counter() - t0, converged=converged, per_component=per,
        sensitivity_db=float(np.sqrt(np.mean(dp ** 2))) * math.log(1.1) if dp.size else math.nan,
        reference_temperature_c=float(params.fastener.reference_temperature_c),
        passage_temperature_c={p.passage_id: float(t) for p, t in
                               zip(prob.passages, prob.temperature_c)},
        stiffness_at_passage_n_per_m={p.passage_id: k_star * a for p, a in
                                      zip(prob.passages, scale)})


def _covariance(Jp, s2) -> np.ndarray:
    """
    Give s²(JᵀJ)⁻¹ of the parameters the data move; inf for those they do not move at all.

    A parameter whose column is zero (``fastener.wlf_c1`` with every passage at T_ref) is
    left out of the inversion, so that it does not blind the others; an ill-conditioned rest
    (cond > 1e12) is inf throughout.
    """
    n = Jp.shape[1]
    cov = np.full((n, n), np.inf)
    seen = np.flatnonzero(np.any(Jp != 0, axis=0)) if np.all(np.isfinite(Jp)) else []
    if len(seen):
        info = Jp[:, seen].T @ Jp[:, seen]
        with np.errstate(divide='ignore', invalid='ignore'):
            try:
                if np.linalg.cond(info) < 1e12:
                    cov[np.ix_(seen, seen)] = s2 * np.linalg.inv(info)
            except np.linalg.LinAlgError:
                pass
    return cov


class _Budget(Exception):
    """The fit used its evaluations."""


def _per_component(prob, declared_levels, fitted):
    """Measured and modelled levels per passage and component, offsets included."""
    def with_offset(row):
        return row + prob.offset(prob.y - row)[prob.group]
    cs, fds, fit = (with_offset(declared_levels[_CS]), with_offset(declared_levels[_FDS]),
                    with_offset(fitted))
    out, start = [], 0
    for (p_i, c, idx) in prob.rows:
        sl = slice(start, start + idx.size)
        start += idx.size
        out.append(ComponentLevels(
            passage_id=prob.passages[p_i].passage_id, component=COMPONENTS[c],
            band_hz=tuple(float(prob.nominal_hz[i]) for i in idx), measured_db=prob.y[sl],
            cs_db=cs[sl], fds_db=fds[sl], fitted_db=fit[sl]))
    return tuple(out)
