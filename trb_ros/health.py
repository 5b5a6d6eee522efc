"""
The node's health report for ``/diagnostics`` (no rclpy here).

:class:`Health` holds what the node counts about its inputs (rates, rejections, the
speed hold, the last stiffness fit) and renders, with the worker's
:class:`~trb_ros.worker.WorkerStats`, the ``<node>: health`` DiagnosticStatus.
"""
from __future__ import annotations

import collections
from dataclasses import dataclass, field
import math
import threading
import time

from . import conversions as conv

__all__ = ['Rate', 'Health', 'REJECTION_WARN_S']

#: A rejection keeps the health at WARN this long (s).
REJECTION_WARN_S = 10.0


class Rate:
    """Messages per second over the last ``window_s`` seconds (bounded memory)."""

    def __init__(self, window_s: float = 5.0):
        self.window = window_s
        self.times: collections.deque = collections.deque(maxlen=10000)
        self.count = 0

    def tick(self, t: float):
        self.times.append(t)
        self.count += 1

    def hz(self, now: float) -> float:
        while self.times and self.times[0] < now - self.window:
            self.times.popleft()
        return len(self.times) / self.window


@dataclass
class Health:
    """
    Input counters of the node and its health status.

    ``rejected``/``last_rejection`` count and name every rejected input or parameter
    change; ``holding`` is the reason results are held (speed below the minimum), '' if
    not; ``last_fit`` the last accepted stiffness-curve fit.
    """

    speed: Rate = field(default_factory=Rate)
    fastener: Rate = field(default_factory=Rate)
    rejected: int = 0
    last_rejection: str = ''
    last_rejection_time: float = -math.inf
    holding: str = ''
    last_fit: object = None
    _lock: threading.Lock = field(default_factory=threading.Lock, repr=False)

    def reject(self, reason: str):
        """Count one rejection (``reason`` is the one line that was logged)."""
        with self._lock:
            self.rejected += 1
            self.last_rejection = reason
            self.last_rejection_time = time.monotonic()

    def status(self, *, name: str, section_id: str, stats, speed_mps: float,
               pad_solver: str, eigen_state: str, now: float | None = None,
               ready: tuple | None = None):
        """
        Render the ``<name>`` DiagnosticStatus.

        ERROR after a failed recompute, WARN while holding or within
        :data:`REJECTION_WARN_S` of a rejection, else OK.
        """
        now = time.monotonic() if now is None else now
        level, msg = 0, 'ok'
        if stats.error:
            level, msg = 2, stats.error
        elif self.holding:
            level, msg = 1, self.holding
        elif now - self.last_rejection_time < REJECTION_WARN_S:
            level, msg = 1, self.last_rejection
        values = {
            'recomputes': stats.recomputes,
            'last_recompute_stamp': stats.last_stamp,
            'last_recompute_latency_s': stats.last_latency_s,
            'last_compute_s': stats.last_compute_s,
            'last_recompute_pad_solver': stats.last_pad_solver,
            'speed_mps': speed_mps,
            'speed_input_rate_hz': self.speed.hz(now),
            'speed_messages': self.speed.count,
            'fastener_input_rate_hz': self.fastener.hz(now),
            'fastener_messages': self.fastener.count,
            'rejected': self.rejected,
            'last_rejection': self.last_rejection,
            'holding': self.holding,
            'pad_solver': pad_solver,
            'eigen_solver_state': eigen_state,
        }
        if ready is not None and stats.first_result_at is not None:
            values.update(startup_first_result_s=ready[0] + stats.first_result_at - ready[1],
                          ready_first_result_s=stats.first_result_at - ready[1])
        f = self.last_fit
        if f is not None:
            values.update(fit_stiffness_n_per_m=f.stiffness_n_per_m, fit_slope=f.slope,
                          fit_r_squared=f.r_squared, fit_rms_log10_residual=f.rms_log10_residual,
                          fit_points=f.n_points)
        return conv.health_status(name=name, section_id=section_id, level=level, message=msg,
                                  values=values)
