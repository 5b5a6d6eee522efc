"""
The parent of a ``trb_spectra_fleet --processes N``: its shard processes, kept running.

:class:`Supervisor` starts one fleet process per shard and watches them:

- every child dies with its parent: it asks Linux for SIGTERM when its parent goes
  (``PR_SET_PDEATHSIG``, :func:`die_with_parent`, called by the child itself first thing), so
  a SIGKILL of the parent leaves no orphan recording on;
- a child that exits unexpectedly (a non-zero status, or killed) is started again after a
  back-off that doubles from :data:`RESTART_BACKOFF_S` up to :data:`MAX_BACKOFF_S`; each
  restart is one line on stderr and counted;
- a child that exits 0 by itself (an operator's SIGTERM or SIGHUP: it finished its files) is
  reported, and not restarted: stopping it was somebody's choice;
- SIGINT, SIGTERM and SIGHUP to the parent stop every child (each finishes its files).

The parent publishes ``/diagnostics`` once a second: one status per shard (its pid, state,
restarts and last exit), so that a line running on half its sections is seen.

Threads: the main thread owns the children; the ROS node only publishes what it is handed.
"""
from __future__ import annotations

import ctypes
import os
import signal
import subprocess
import sys
import time

from ..host import say_stacks_if_stuck, STOP_SIGNALS, STUCK_STOP_S

__all__ = ['Supervisor', 'die_with_parent', 'RESTART_BACKOFF_S', 'MAX_BACKOFF_S',
           'PARENT_ENV']

#: the first wait before a restart (s); it doubles with each restart of the same shard
RESTART_BACKOFF_S = 1.0
#: the longest wait before a restart (s)
MAX_BACKOFF_S = 30.0
#: a restart this long after the last one (s) waits RESTART_BACKOFF_S again
BACKOFF_RESET_S = 60.0
#: the environment variable that hands a child its parent's pid
PARENT_ENV = 'TRB_FLEET_PARENT_PID'
_PR_SET_PDEATHSIG = 1


def die_with_parent() -> None:
    """
    Ask Linux to send this process SIGTERM when its parent ends (a shard of a fleet).

    Called by the child at its start; if the parent named in :data:`PARENT_ENV` is already
    gone (it died before the request), the process stops at once.
    """
    parent = os.environ.get(PARENT_ENV)
    if not parent:
        return
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(_PR_SET_PDEATHSIG, signal.SIGTERM, 0, 0, 0)
    except (OSError, AttributeError):
        return                                  # not Linux: the parent's stop still reaches it
    if os.getppid() != int(parent):
        os.kill(os.getpid(), signal.SIGTERM)    # orphaned before the request took


class _Shard:
    def __init__(self, index: int, argv: list):
        self.index, self.argv = index, argv
        self.proc: subprocess.Popen | None = None
        self.restarts = 0
        self.last_exit: int | None = None
        self.state = 'starting'
        self.restart_at: float | None = None
        self.backoff = RESTART_BACKOFF_S
        self.started_at = 0.0
        self.killed = False                     # killed by the stop's deadline

    def start(self):
        env = dict(os.environ, **{PARENT_ENV: str(os.getpid())})
        # The child inherits the blocked stop signals across exec, so a stop that comes
        # while its interpreter is still loading waits (pending) until its handlers are in
        # place (trb_ros.host.stop_early_on_signals unblocks them) instead of killing it.
        old = signal.pthread_sigmask(signal.SIG_BLOCK, STOP_SIGNALS)
        try:
            self.proc = subprocess.Popen(self.argv, env=env)
        finally:
            signal.pthread_sigmask(signal.SIG_SETMASK, old)
        self.started_at = time.monotonic()
        self.state, self.restart_at = 'running', None


def _exit_text(rc: int) -> str:
    """Say a child's exit status: ``exit status 3`` or ``killed by signal 9 (SIGKILL)``."""
    if rc >= 0:
        return f'exit status {rc}'
    try:
        return f'killed by signal {-rc} ({signal.Signals(-rc).name})'
    except ValueError:
        return f'killed by signal {-rc}'


class Supervisor:
    """
    Run ``commands`` (one argv per shard) as child processes; keep them running.

    Parameters
    ----------
    commands : list of list of str
        The argv of each shard's process.
    report : callable(list of dict), optional
        Called about once a second with each shard's state (the ``/diagnostics`` publisher).
    say : callable(str)
        One line for stderr.

    """

    def __init__(self, commands, report=None, say=None):
        self.shards = [_Shard(k, list(c)) for k, c in enumerate(commands, 1)]
        self._report = report or (lambda states: None)
        self._say = say or (lambda line: print(f'trb_spectra_fleet: {line}', file=sys.stderr))
        self.stopping = False

    def start(self):
        """Start every shard's process (none once a stop has come)."""
        for s in self.shards:
            if self.stopping:
                s.state = 'stopped'
            else:
                s.start()

    def stop(self, signum=None, frame=None):
        """Stop every child (SIGTERM: each finishes its files); no restart from now on."""
        self.stopping = True
        for s in self.shards:
            if s.proc is not None and s.proc.poll() is None:
                s.proc.send_signal(signal.SIGTERM)

    def states(self) -> list:
        """Give each shard's state: index, pid, state, restarts, last exit status."""
        return [{'shard': s.index, 'pid': s.proc.pid if s.proc else 0, 'state': s.state,
                 'restarts': s.restarts,
                 'last_exit': '' if s.last_exit is None else str(s.last_exit)}
                for s in self.shards]

    def poll(self, now: float) -> None:
        """Look at every child once: note exits, restart what is due."""
        for s in self.shards:
            if s.state == 'running' and s.proc.poll() is not None:
                s.last_exit = rc = s.proc.returncode
                if self.stopping:
                    s.state = 'stopped'
                    if rc != 0:             # the worst status is the fleet's: say whose
                        self._say(f'shard {s.index}/{len(self.shards)} (pid {s.proc.pid}) '
                                  f'ended its stop with {_exit_text(rc)}')
                elif rc == 2:               # a refusal (one line said why): not transient
                    s.state = 'failed'
                    self._say(f'shard {s.index}/{len(self.shards)} refused to start (exit 2); '
                              'stopping the others')
                    self.stop()
                elif rc == 0:
                    s.state = 'stopped'
                    self._say(f'shard {s.index}/{len(self.shards)} (pid {s.proc.pid}) stopped '
                              'by itself with its files finished (a signal from outside?); '
                              'not restarted: its sections are not running')
                else:
                    if now - s.started_at > BACKOFF_RESET_S:
                        s.backoff = RESTART_BACKOFF_S
                    s.state, s.restart_at = 'restarting', now + s.backoff
                    self._say(f'shard {s.index}/{len(self.shards)} (pid {s.proc.pid}) ended '
                              f'unexpectedly ({_exit_text(rc)}); restarting in {s.backoff:g} s')
                    s.backoff = min(2 * s.backoff, MAX_BACKOFF_S)
            elif s.state == 'restarting' and not self.stopping and now >= s.restart_at:
                s.restarts += 1
                s.start()
                self._say(f'shard {s.index}/{len(self.shards)} restarted (pid {s.proc.pid}, '
                          f'restart {s.restarts})')
            elif s.state == 'restarting' and self.stopping:
                s.state = 'stopped'

    def run(self, stop_timeout_s: float, period_s: float = 0.05) -> int:
        """Supervise until every child has stopped after a stop; return the worst status."""
        end, next_report = None, 0.0
        while True:
            now = time.monotonic()
            self.poll(now)
            if now >= next_report:
                self._report(self.states())
                next_report = now + 1.0
            alive = [s for s in self.shards if s.proc is not None and s.proc.poll() is None]
            if self.stopping:
                if not alive:
                    break
                if end is None:         # the stop's first look: its bound, then this
                    end = now + stop_timeout_s      # process's stacks if it outlives it
                    say_stacks_if_stuck(stop_timeout_s + STUCK_STOP_S)
                if now > end:
                    for s in alive:
                        if s.killed:
                            continue            # killed once; its exit is on its way
                        s.killed = True
                        self._say(f'shard {s.index}/{len(self.shards)} (pid {s.proc.pid}) '
                                  f'did not stop within {stop_timeout_s:g} s; killed')
                        s.proc.kill()
            elif not alive and all(s.state in ('stopped', 'failed') for s in self.shards):
                break                   # every child stopped by itself: nothing to run
            time.sleep(period_s)
        say_stacks_if_stuck()           # every child gone: what is left is this process's end
        codes = [s.last_exit if s.last_exit is not None
                 else s.proc.returncode if s.proc is not None else None
                 for s in self.shards]
        bad = [rc for rc in codes if rc not in (0, None)]
        return 0 if not bad else (bad[0] if bad[0] > 0 else 1)     # killed: 1
