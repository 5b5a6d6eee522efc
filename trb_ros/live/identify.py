"""
The pads' state, live: one thread fits the latest measured passages (no rclpy).

:class:`PadIdentifier` runs :func:`trb_ros.measurement.identify_pads` off the executor on
the newest :class:`FitJob`: a passage arriving while a fit runs replaces the pending job (a
flood of measured messages costs one fit at a time and one waiting), and the executor never
waits on a fit.  The fits evaluate with a model of their own that shares the node's solved
geometry (:class:`trb_ros.live.worker.ModelPool`'s cache: 'eigen' once it is built, else
'sweep'), and hold one of the process's compute slots for each evaluation, behind any recompute
that waits for one.
"""
from __future__ import annotations

from dataclasses import dataclass
import time
from typing import Callable

from .latest import LatestJobThread, StopJobThread
from ..measurement import identify_pads, MeasurementError
from ..model import ComputeAborted, TRBModel, TRBParameters

__all__ = ['FitJob', 'PadIdentifier', 'IdentifyStats']


@dataclass(frozen=True)
class FitJob:
    """One fit: the declared case, the node settings, the passages, and the newest stamp."""

    params: TRBParameters
    settings: object
    passages: tuple
    stamp: object
    received: float


@dataclass
class IdentifyStats:
    """What the identifier did: fits run, jobs superseded before they ran, the last fit."""

    fits: int = 0
    superseded: int = 0
    failed: int = 0
    last_compute_s: float = 0.0
    last_evaluations: int = 0


class PadIdentifier:
    """
    Fit the pads to the newest job, on one thread.

    Parameters
    ----------
    publish : callable(FitJob, PadEstimate)
        Called on the identifier's thread with each estimate.
    pool : ModelPool
        The node's models: the fit shares their geometry and compute slots.
    on_error : callable(str)
        One line for a fit that could not be made.

    """

    def __init__(self, publish: Callable, pool, on_error: Callable[[str], None]):
        self._publish, self._pool, self._on_error = publish, pool, on_error
        self._models: dict = {}
        self.stats = IdentifyStats()
        self._thread = LatestJobThread('trb-identify', self._fit, on_error=self._failed)

    def submit(self, job: FitJob):
        """Queue ``job``; a job still pending is superseded (counted)."""
        self._thread.submit(job)
        self.stats.superseded = self._thread.superseded

    @property
    def idle(self) -> bool:
        """Tell whether no fit is running or pending."""
        return self._thread.idle

    def _model(self, job: FitJob) -> '_SlotModel':
        solver = self._pool.solver_for(job.params, job.settings.model.pad_solver)
        if solver not in self._models:
            model = TRBModel(pad_solver=solver, abort=lambda: self._thread.stopping,
                             geometry_cache=self._pool.share.geometries)
            model.adopt_geometry(job.params)
            self._models[solver] = _SlotModel(model, self._pool.share)
        return self._models[solver]

    def _failed(self, line: str):
        self.stats.failed += 1
        self._on_error(f'pad identification failed: {line}')

    def _fit(self, job: FitJob):
        """Fit once, each evaluation in a compute slot that yields (identifier thread)."""
        s = job.settings.identify
        t0 = time.perf_counter()
        try:
            estimate = identify_pads(
                job.params, job.passages, fit=s.parameters,
                excitation_offset=s.excitation_offset, max_evaluations=s.max_evaluations,
                model=self._model(job), abort=lambda: self._thread.stopping)
        except ComputeAborted:
            raise StopJobThread from None
        except MeasurementError as e:
            self.stats.failed += 1
            self._on_error(f'pad identification: {e}')
            return
        self.stats.fits += 1
        self.stats.last_compute_s = time.perf_counter() - t0
        self.stats.last_evaluations = estimate.evaluations
        if not self._thread.stopping:
            self._publish(job, estimate)

    def request_stop(self):
        """Stop after the evaluation under way; a pending job is dropped."""
        self._thread.request_stop()

    def close(self, timeout: float = 10.0):
        """Stop and wait up to ``timeout`` s for the thread."""
        self._thread.close(timeout)

    @property
    def alive(self) -> bool:
        """Tell whether the thread still runs (a fit that did not stop within the timeout)."""
        return self._thread.alive


#: speeds of a fit's evaluation computed in one hold of the compute slot: a recompute
#: that waits goes first between two such chunks (the results are those of one run)
SPEEDS_PER_SLOT = 32


class _SlotModel:
    """
    A model whose every evaluation holds a background compute slot, a chunk at a time.

    An evaluation of many passages is computed :data:`SPEEDS_PER_SLOT` speeds at a time,
    each chunk in a background slot; a recompute that waits goes first between two
    chunks, so a fit delays the answer to a speed or pad input by one chunk at most.
    """

    def __init__(self, model: TRBModel, share):
        self._model, self._share = model, share

    def compute(self, params):
        with self._share.compute_slot(background=True):
            return self._model.compute(params)

    def compute_many(self, params_list):
        params_list, out = list(params_list), []
        for i in range(0, len(params_list), SPEEDS_PER_SLOT):
            with self._share.compute_slot(background=True):
                out += self._model.compute_many(params_list[i:i + SPEEDS_PER_SLOT])
        return out
