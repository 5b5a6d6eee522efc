"""
One thread that always works on the newest job: the "latest job wins" loop, written once.

A job submitted while another waits replaces it (coalescing: nothing queues), so a flood of
inputs costs one job running and one waiting.  The recompute worker, the pad identifier and
the background eigen build each run on one :class:`LatestJobThread`.

Threads: :meth:`LatestJobThread.submit`, :meth:`~LatestJobThread.request_stop` and the
properties may be called from any thread; ``handle`` runs on the job thread only.  No
exception leaves ``handle``: an unexpected one is counted (``errors``), handed to
``on_error`` as one line, and the loop takes the next job.
"""
from __future__ import annotations

import threading
from typing import Callable

__all__ = ['LatestJobThread', 'StopJobThread']


class StopJobThread(Exception):
    """Raised by a job's handler to end the thread (stopping: the work was aborted)."""


class LatestJobThread:
    """
    Run ``handle(job)`` on one thread for the newest submitted job.

    Parameters
    ----------
    name : str
        The thread's name (``trb-spectra-worker``, ``trb-identify``, ...).
    handle : callable(job)
        The work; runs on the job thread.  Raising :class:`StopJobThread` ends the thread.
    on_error : callable(str), optional
        Called with one line when ``handle`` raised anything else (the loop goes on).
    start : bool
        Start the thread now (False: on the first :meth:`submit`).

    Attributes
    ----------
    superseded : int
        Jobs replaced before they ran.
    errors : int
        Jobs whose handler raised.

    """

    def __init__(self, name: str, handle: Callable, on_error: Callable[[str], None] | None = None,
                 start: bool = True):
        self._name, self._handle = name, handle
        self._on_error = on_error or (lambda text: None)
        self._cond = threading.Condition()
        self._pending = None
        self._has_pending = False
        self._busy = False
        self._stop = False
        self.superseded = 0
        self.errors = 0
        self._thread = None
        if start:
            self._start()

    def _start(self):
        self._thread = threading.Thread(target=self._run, name=self._name, daemon=True)
        self._thread.start()

    def submit(self, job) -> None:
        """Run ``job`` next; a job still waiting is replaced (counted in ``superseded``)."""
        with self._cond:
            if self._stop:
                return
            if self._has_pending:
                self.superseded += 1
            self._pending, self._has_pending = job, True
            if self._thread is None or not self._thread.is_alive():
                self._start()
            self._cond.notify_all()

    @property
    def stopping(self) -> bool:
        """Tell whether a stop was asked for."""
        return self._stop

    @property
    def alive(self) -> bool:
        """Tell whether the thread still runs (a job it could not leave)."""
        return self._thread is not None and self._thread.is_alive()

    @property
    def idle(self) -> bool:
        """Tell whether no job is running or waiting."""
        with self._cond:
            return not self._has_pending and not self._busy

    def wait_idle(self, timeout: float) -> bool:
        """Wait up to ``timeout`` s until no job runs or waits; tell whether it is so."""
        with self._cond:
            return self._cond.wait_for(lambda: not self._has_pending and not self._busy,
                                       timeout)

    def _run(self):
        while True:
            with self._cond:
                while not self._has_pending and not self._stop:
                    self._cond.wait()
                if self._stop:
                    return
                job, self._pending, self._has_pending = self._pending, None, False
                self._busy = True
            try:
                self._handle(job)
            except StopJobThread:
                return
            except Exception as e:      # noqa: BLE001 - no job may end the thread
                self.errors += 1
                try:
                    self._on_error(f'{self._name}: {type(e).__name__}: {e}'.splitlines()[0])
                except Exception:       # noqa: BLE001, S110 - the reporter itself failed
                    pass
            finally:
                with self._cond:
                    self._busy = False
                    self._cond.notify_all()

    def request_stop(self) -> None:
        """Stop after the job under way; a waiting job is dropped."""
        with self._cond:
            self._stop = True
            self._pending, self._has_pending = None, False
            self._cond.notify_all()

    def close(self, timeout: float = 10.0) -> None:
        """Stop and wait up to ``timeout`` s for the thread."""
        self.request_stop()
        if self._thread is not None and self._thread.is_alive():
            self._thread.join(timeout)
