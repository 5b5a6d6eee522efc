"""
The pads' state, live: one thread fits the latest measured passages (no rclpy).

:class:`PadIdentifier` runs :func:`trb_ros.measurement.identify_pads` off the executor on
the newest :class:`FitJob`: a passage arriving while a fit runs replaces the pending job (a
flood of measured messages costs one fit at a time and one waiting), and the executor never
waits on a fit.  The fits evaluate with a model of their own that shares the node's solved
geometry (:class:`trb_ros.ros.worker.ModelPool`'s cache: 'eigen' once it is built, else
'sweep'), and hold one of the process's compute slots while they run.
"""
from __future__ import annotations

from dataclasses import dataclass
import threading
import time
from typing import Callable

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
        self._cond = threading.Condition()
        self._pending: FitJob | None = None
        self._stop = False
        self._busy = False
        self._models: dict = {}
        self.stats = IdentifyStats()
        self._thread = threading.Thread(target=self._run, name='trb-identify', daemon=True)
        self._thread.start()

    def submit(self, job: FitJob):
        """Queue ``job``; a job still pending is superseded (counted)."""
        with self._cond:
            if self._pending is not None:
                self.stats.superseded += 1
            self._pending = job
            self._cond.notify()

    @property
    def idle(self) -> bool:
        """Tell whether no fit is running or pending."""
        with self._cond:
            return self._pending is None and not self._busy

    def _model(self, job: FitJob) -> TRBModel:
        solver = self._pool.solver_for(job.params, job.settings.model.pad_solver)
        if solver not in self._models:
            self._models[solver] = TRBModel(pad_solver=solver, abort=lambda: self._stop,
                                            geometry_cache=self._pool.share.geometries)
            self._models[solver].adopt_geometry(job.params)
        return self._models[solver]

    def _run(self):
        while True:
            with self._cond:
                while self._pending is None and not self._stop:
                    self._cond.wait()
                if self._stop:
                    return
                job, self._pending, self._busy = self._pending, None, True
            try:
                s = job.settings.identify
                with self._pool.share.compute_slot():
                    t0 = time.perf_counter()
                    estimate = identify_pads(
                        job.params, job.passages, fit=s.parameters,
                        excitation_offset=s.excitation_offset,
                        max_evaluations=s.max_evaluations, model=self._model(job),
                        abort=lambda: self._stop)
                self.stats.fits += 1
                self.stats.last_compute_s = time.perf_counter() - t0
                self.stats.last_evaluations = estimate.evaluations
                if not self._stop:
                    self._publish(job, estimate)
            except ComputeAborted:
                return
            except MeasurementError as e:
                self.stats.failed += 1
                self._on_error(f'pad identification: {e}')
            except Exception as e:      # noqa: BLE001 - a fit must never end the node
                self.stats.failed += 1
                self._on_error(f'pad identification failed: {type(e).__name__}: {e}')
            finally:
                with self._cond:
                    self._busy = False
                    self._cond.notify_all()

    def request_stop(self):
        """Stop after the evaluation under way; a pending job is dropped."""
        with self._cond:
            self._stop = True
            self._pending = None
            self._cond.notify_all()

    def close(self, timeout: float = 10.0):
        """Stop and wait up to ``timeout`` s for the thread."""
        self.request_stop()
        self._thread.join(timeout)

    @property
    def alive(self) -> bool:
        """Tell whether the thread still runs (a fit that did not stop within the timeout)."""
        return self._thread.is_alive()
