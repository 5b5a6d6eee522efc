"""
What a case costs before it is computed: pads, frequencies, deck modes, peak memory.

The model's arrays grow with n_freq × n_pads × (modes + a few): the rail Green's functions
and the pad-system vectors of every pad at every frequency, the banded factors of the
sweep; the 'eigen' set-up adds three (n_pads/2)² matrices per frequency and half.  The
coefficients below were measured with ``tracemalloc`` (numpy reports its allocations to
it) on the default case, on cases with 2×, 4× the pads and frequencies and on a 3-coach
train, by least squares (within 10 % of every one; ``test/unit/test_cost.py`` holds the
estimate within 0.7-1.5 times the measured peak).
:func:`check_cost` turns an estimate over a memory bound into a ParameterError that names
the parameter driving it, before any work is done.
"""
from __future__ import annotations

from dataclasses import dataclass
import math

from ._params import ParameterError, TRBParameters

__all__ = ['CostEstimate', 'estimate_cost', 'check_cost', 'check_speeds_cost',
           'MODE_CUTOFF_FACTOR']

#: How far above f_max the deck's modal basis reaches (docs/model.md §3: at least 5×).
MODE_CUTOFF_FACTOR = 5.0
#: Bytes per (frequency, pad, column) of the sweep's arrays, and fixed bytes per
#: (frequency, pad): fitted to tracemalloc peaks (see the module notes).
_SWEEP_PER_COLUMN = 16 * 3.3
_SWEEP_FIXED = 16 * 19.7
#: Bytes per (frequency, half, pad, pad) of the eigen set-up (A, V, V⁻¹ and temporaries),
#: and the share of the sweep-sized arrays (pad-system vectors) it builds as well.
_EIGEN_PER_ENTRY = 57.0
_EIGEN_SWEEP_SHARE = 0.38
#: (n_w x n_w) complex arrays per frequency alive at once in the wheel solve (β^V, β^TB,
#: their sum, its inverse and products): an upper count, not a measurement.
_WHEEL_ARRAYS = 6
#: Complex numbers per frequency that one more speed of a run costs at the peak of
#: ``TRBModel.compute_many`` (its speed stage and its result), as a constant and per deck
#: mode, plus per wheelset: tracemalloc peaks over 20-80 speeds, 1.19 MB a speed for the
#: default case (4 wheelsets, 14 modes, 1593 frequencies) and 3.33 MB for the 6-car train
#: (24 wheelsets), within 3 % of both.
_SPEED_PER_MODE = 2.0
_SPEED_FIXED = 2.0
_SPEED_PER_WHEEL = 4.25


@dataclass(frozen=True)
class CostEstimate:
    """
    Size and peak memory of a case.

    Attributes
    ----------
    n_frequencies, n_pads, n_modes : int
        Grid points, pads on the modelled rail, deck modes in the basis.
    sweep_bytes, eigen_bytes : int
        Estimated peak memory (B) of a cold start with the 'sweep' solver, and of the
        'eigen' set-up on a mirror-symmetric layout.  The node holds both while it builds
        the eigen solution in the background (:meth:`bytes_for`).
    speed_bytes : int
        Estimated memory (B) one more speed adds to a run of speeds on a solved geometry
        (``TRBModel.compute_many``: a pad fit evaluates every passage's speed at once).

    """

    n_frequencies: int
    n_pads: int
    n_modes: int
    sweep_bytes: int
    eigen_bytes: int
    speed_bytes: int = 0

    def bytes_for(self, pad_solver: str) -> int:
        """Return the node's peak memory with ``pad_solver`` (eigen: both models alive)."""
        return self.sweep_bytes + (self.eigen_bytes if pad_solver == 'eigen' else 0)


def _n_modes(p: TRBParameters) -> int:
    # bridge_modes: the smallest n >= 2 with ((n + 0.5)π)² c >= 2π f_cut, plus 2 rigid modes
    b = p.bridge
    ei, m, L = b.bending_stiffness_n_m2 / b.rails, b.mass_per_length_kg_m / b.rails, b.span_m
    c = math.sqrt(ei / m) / L ** 2
    f_cut = MODE_CUTOFF_FACTOR * p.analysis.f_max_hz
    n = max(2, math.ceil(math.sqrt(2 * math.pi * f_cut / c) / math.pi - 0.5))
    return n + 2


#: the most grid points or pads an estimate counts: a ratio past it (a step of 1e-308 Hz)
#: is refused by any bound as this many
_MAX_COUNT = 10 ** 15


def _count(ratio: float) -> int:
    """Give the points of a grid of ``ratio`` steps, however small the step (bounded)."""
    return int(math.floor(min(ratio, _MAX_COUNT) + 1e-9)) + 1


def estimate_cost(params: TRBParameters) -> CostEstimate:
    """Estimate the size and peak memory of computing ``params`` (no arrays are made)."""
    a = params.analysis
    n_f = _count((a.f_max_hz - a.f_min_hz) / a.df_hz)
    b = params.bridge
    n_p = _count((b.span_m + 2 * b.approach_length_m) / params.fastener.spacing_m)
    n_m = _n_modes(params)
    n_w = 4 * params.vehicle.coaches
    cols = n_w + 1 + n_m                    # [wheels | rail output | modes]
    # plus the wheel systems of Eq. (25), a few (n_w x n_w) complex arrays per frequency
    # (not measured: negligible for one coach, 1/5 of the total for twelve)
    sweep = (n_f * n_p * (_SWEEP_FIXED + _SWEEP_PER_COLUMN * cols) + 16.0 * n_f * n_m ** 2
             + 16.0 * _WHEEL_ARRAYS * n_f * n_w ** 2)
    half = n_p / 2
    eigen = _EIGEN_SWEEP_SHARE * sweep + _EIGEN_PER_ENTRY * n_f * 2 * half * half
    speed = 16.0 * n_f * (_SPEED_FIXED + _SPEED_PER_MODE * n_m + _SPEED_PER_WHEEL * n_w)
    return CostEstimate(n_frequencies=n_f, n_pads=n_p, n_modes=n_m, sweep_bytes=int(sweep),
                        eigen_bytes=int(eigen), speed_bytes=int(speed))


def _mb(x):
    return f'{x / 1e6:.0f} MB'


def check_cost(params: TRBParameters, max_memory_bytes: int, pad_solver: str = 'sweep',
               bound_name: str = 'model.max_memory_bytes') -> CostEstimate:
    """
    Return the estimate of ``params``, or raise ParameterError when it exceeds the bound.

    The error names the parameter that drives the size furthest beyond the default case
    (pad spacing, span or approach for the pads; the frequency step or range for the grid;
    the deck for its modes) and the bound.
    """
    est = estimate_cost(params)
    need = est.bytes_for(pad_solver)
    if need <= max_memory_bytes:
        return est
    ref = estimate_cost(TRBParameters())
    growth = {'pads': est.n_pads / ref.n_pads, 'frequencies': est.n_frequencies /
              ref.n_frequencies, 'modes': est.n_modes / ref.n_modes}
    what = max(growth, key=growth.get)
    p, d = params, TRBParameters()
    if what == 'pads':
        cands = {'fastener.spacing_m': d.fastener.spacing_m / p.fastener.spacing_m,
                 'bridge.span_m': p.bridge.span_m / d.bridge.span_m,
                 'bridge.approach_length_m': (p.bridge.approach_length_m + 1e-9)
                 / d.bridge.approach_length_m}
    elif what == 'frequencies':
        cands = {'analysis.df_hz': d.analysis.df_hz / p.analysis.df_hz,
                 'analysis.f_max_hz': p.analysis.f_max_hz / d.analysis.f_max_hz,
                 'analysis.f_min_hz': d.analysis.f_min_hz / p.analysis.f_min_hz}
    else:
        cands = {'bridge.span_m': p.bridge.span_m / d.bridge.span_m,
                 'analysis.f_max_hz': p.analysis.f_max_hz / d.analysis.f_max_hz,
                 'bridge.mass_per_length_kg_m': p.bridge.mass_per_length_kg_m
                 / d.bridge.mass_per_length_kg_m}
    name = max(cands, key=cands.get)
    value = p.to_flat()[name]
    raise ParameterError(
        name, value, f'a case within {bound_name} = {_mb(max_memory_bytes)}',
        f'{name} = {value:g} makes the case too large: {est.n_pads} pads x '
        f'{est.n_frequencies} frequencies x {est.n_modes} deck modes need about '
        f'{_mb(need)} ({pad_solver} solver); allowed: within {bound_name} = '
        f'{_mb(max_memory_bytes)}')


def check_speeds_cost(params: TRBParameters, n_speeds: int, max_memory_bytes: int,
                      bound_name: str = 'model.max_memory_bytes', what: str = 'passages',
                      count_name: str = 'identify.passages') -> CostEstimate:
    """
    Return the estimate of ``params``, or raise when ``n_speeds`` at once exceed the bound.

    A pad fit evaluates all its passages' speeds in one run, beside the solved case
    (:attr:`CostEstimate.speed_bytes` each, on the sweep's arrays).  The error says how many
    fit within ``bound_name``.
    """
    est = estimate_cost(params)
    need = est.sweep_bytes + n_speeds * est.speed_bytes
    if need <= max_memory_bytes:
        return est
    fit = max(0, (max_memory_bytes - est.sweep_bytes) // max(est.speed_bytes, 1))
    raise ParameterError(
        count_name, n_speeds, f'at most {fit} {what} within {bound_name}',
        f'{count_name} = {n_speeds}: {what} need about {_mb(need)} ({_mb(est.speed_bytes)} '
        f'each beside {_mb(est.sweep_bytes)} of the case); allowed: at most {fit} {what} within '
        f'{bound_name} = {_mb(max_memory_bytes)}')
