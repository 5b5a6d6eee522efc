"""
What this process may use of the machine: cores, maths threads, freed memory and its age.

It also writes files whole or not at all (:func:`atomic_write`).

No rclpy and no ROS messages here: the sweep's workers and the command-line tools import
it too.

Each setting is process-wide and idempotent, so every node of a fleet, every sweep task
and the command-line tools can ask for it without knowing who asked first.
"""
from __future__ import annotations

import math
import os
from pathlib import Path
import signal
import stat
import tempfile
import threading

__all__ = ['EARLY_STOP', 'STOP_SIGNALS', 'stop_early_on_signals', 'ignore_stop_signals',
           'say_stacks_if_stuck', 'STUCK_STOP_S',
           'available_cores',
           'limit_math_threads',
           'keep_freed_memory', 'process_age_s',
           'atomic_write']


#: set by a stop signal before ROS's own handlers take over (:func:`stop_early_on_signals`)
EARLY_STOP = threading.Event()
#: the signals that stop a node, a fleet or a fleet's supervisor: rclpy's two, and SIGHUP (a
#: closed terminal, an ssh session gone)
STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)


def stop_early_on_signals() -> None:
    """
    Make SIGINT, SIGTERM and SIGHUP set :data:`EARLY_STOP` (main thread; a process's start).

    Also unblocks them: a fleet's supervisor starts a shard with them blocked, so that a
    stop while the interpreter loads waits for this handler rather than killing the shard.

    A flag, not an exception: a signal that lands inside a library's callback (threadpoolctl
    calls Python from C) would otherwise print an "Exception ignored" traceback; the start-up
    looks at the flag between its steps and stops cleanly.
    """
    for s in STOP_SIGNALS:
        signal.signal(s, lambda signum, frame: EARLY_STOP.set())
    # a supervisor starts its shards with these blocked (trb_ros.ros.supervisor): one that
    # came while this process was loading is pending, and is delivered here, to the flag
    signal.pthread_sigmask(signal.SIG_UNBLOCK, STOP_SIGNALS)


def ignore_stop_signals() -> None:
    """
    Let no further SIGINT/SIGTERM/SIGHUP interrupt a stop under way (main thread).

    Also on a process's way out: at the interpreter's end Python puts a signal whose
    handler is a Python function back to its default, death, so that a second stop (a
    supervisor's, an impatient operator's) killed a process that was ending cleanly
    (status -15 in the test suite).
    """
    for s in STOP_SIGNALS:
        try:
            signal.signal(s, signal.SIG_IGN)
        except ValueError:              # not the main thread: nothing to protect here
            return


#: a stop that has not ended its process this long after it began (s) prints every thread's
#: stack on stderr (:func:`say_stacks_if_stuck`); a fleet's supervisor kills a shard after
#: trb_ros.ros.fleet.PROCESS_STOP_TIMEOUT_S
STUCK_STOP_S = 10.0


def say_stacks_if_stuck(after_s: float = STUCK_STOP_S) -> None:
    """
    Print every thread's Python stack on stderr if this process is still alive ``after_s`` s on.

    Called as a stop begins (a later call replaces the earlier one); the process's end
    cancels it.  A stop that hangs (a lock, the middleware) then says where, in the log a
    supervisor or CI keeps, without a debugger: Python's faulthandler prints from a thread of
    its own, which needs no interpreter lock.
    """
    import faulthandler
    import sys
    try:
        faulthandler.dump_traceback_later(after_s, repeat=False, file=sys.stderr, exit=False)
    except (ValueError, OSError, AttributeError):   # stderr closed or not a file: no report
        pass


def available_cores() -> int:
    """Return the number of cores this process may run on (its CPU affinity)."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except (AttributeError, OSError):       # pragma: no cover - not Linux
        return max(1, os.cpu_count() or 1)


_math_lock = threading.Lock()
_math_applied: list = []            # [(n, threadpool_info)] of the last change, per process


def limit_math_threads(n: int):
    """
    Size the maths library's thread pools (OpenBLAS, MKL, OpenMP) for this process.

    ``n`` = 0 leaves the library default (one thread per core).  Returns what threadpoolctl
    reports after the change (a list of dicts), or None when it is not installed.

    The limit is process-wide, and a call with the limit already in force does nothing:
    threadpoolctl walks the loaded libraries under the dynamic loader's lock with the GIL
    held in a callback, which deadlocks against a thread that holds the GIL while it waits
    for that lock (a compute importing an extension module).  A fleet sets it once, before
    its first section computes; every section then finds it in force.
    """
    with _math_lock:
        if _math_applied and _math_applied[-1][0] == n:
            return _math_applied[-1][1]
        try:
            from threadpoolctl import threadpool_info, threadpool_limits
        except ImportError:                # pragma: no cover - pinned in requirements.txt
            return None
        if n > 0:
            threadpool_limits(limits=int(n))
        info = threadpool_info()
        _math_applied[:] = [(n, info)]
        return info


#: glibc mallopt parameters (malloc.h): M_TRIM_THRESHOLD, M_MMAP_THRESHOLD, M_ARENA_MAX.
_M_TRIM_THRESHOLD, _M_MMAP_THRESHOLD, _M_ARENA_MAX = -1, -3, -8
#: Allocations below this come from the heap, not from their own mapping (glibc's maximum).
KEEP_MMAP_THRESHOLD_BYTES = 32 << 20
#: Free memory the heap keeps at its top before it gives any back to the system.
KEEP_TRIM_THRESHOLD_BYTES = 1 << 30
_keep_lock = threading.Lock()
_keep_applied: list = []            # [result] once applied in this process


def keep_freed_memory() -> bool:
    """
    Keep the memory numpy frees in this process for its next arrays, in small pages.

    Every recompute allocates and frees some 100 MB of temporaries.  By default glibc
    gives blocks over a moving threshold back to the system (``munmap``) and maps new ones
    for the next compute; in a process with several threads each unmapping flushes the
    other cores' TLBs (an inter-processor interrupt, costly in a virtual machine) and every
    new page faults again.  This serves allocations below
    :data:`KEEP_MMAP_THRESHOLD_BYTES` from the heap and keeps up to
    :data:`KEEP_TRIM_THRESHOLD_BYTES` of freed heap for reuse, so the resident memory stays
    at the peak the process has reached (which the memory bound already allows for).

    What is kept is kept per heap (glibc "arena"), and glibc gives threads that allocate at
    once up to eight heaps per core: in a fleet every section's worker and recorder thread
    held a heap of its own at its own peak (docs/benchmarks.md, "Design studies", has the
    resident memory of 200 sections both ways).  So the heaps are limited to one per core
    this process may run on (:func:`available_cores`, at least 2); numpy allocates with
    the GIL held, so threads sharing a heap seldom wait for it.

    It also stops numpy asking for transparent huge pages for its arrays: on a virtual
    machine whose host backs guest memory only when it is first touched, a 2 MB page comes
    from wherever the guest has 2 MB free, often never touched, while small pages reuse the
    ones just freed.  docs/benchmarks.md ("Design studies") has the system time this saves.

    Process-wide and idempotent.  Returns True when the heap is kept, False where the C
    library has no ``mallopt`` (not glibc); numpy's page advice is set either way.
    """
    with _keep_lock:
        if _keep_applied:
            return _keep_applied[0]
        try:
            from numpy._core import multiarray
            multiarray._set_madvise_hugepage(False)
        except (ImportError, AttributeError):    # pragma: no cover - another numpy
            pass
        ok = False
        try:
            import ctypes
            import platform
            if platform.libc_ver()[0] == 'glibc':
                libc = ctypes.CDLL(None)
                ok = bool(libc.mallopt(_M_MMAP_THRESHOLD, KEEP_MMAP_THRESHOLD_BYTES)) and \
                    bool(libc.mallopt(_M_TRIM_THRESHOLD, KEEP_TRIM_THRESHOLD_BYTES)) and \
                    bool(libc.mallopt(_M_ARENA_MAX, max(2, available_cores())))
        except (OSError, AttributeError):        # pragma: no cover - no usable C library
            ok = False
        _keep_applied.append(ok)
        return ok


def process_age_s() -> float:
    """Return the seconds since this process started (Linux ``/proc``; nan elsewhere)."""
    try:
        with open('/proc/self/stat') as fh:
            start_ticks = int(fh.read().rsplit(')', 1)[1].split()[19])   # field 22
        with open('/proc/uptime') as fh:
            uptime = float(fh.read().split()[0])
        return uptime - start_ticks / os.sysconf('SC_CLK_TCK')
    except (OSError, ValueError, IndexError):
        return math.nan


class OutputError(ValueError):
    """An output path the tool may not write: one line naming it and what is allowed."""


def check_output(path, option: str = '--out'):
    """
    Check, before any work, that ``path`` can take a tool's output file.

    Allowed: a new file in a writable directory (created, with its parents, if missing),
    or an existing regular file, which is replaced whole.  A symlink, a directory, a FIFO
    or a device is refused (OutputError, one line), so that nothing is written through it
    or in its place.
    """
    p = Path(path)
    try:
        st = os.lstat(p)
    except FileNotFoundError:
        st = None
    except OSError as e:
        raise OutputError(f'{option} {p}: {e.strerror or e}') from None
    if st is not None and not stat.S_ISREG(st.st_mode):
        kind = ('a symlink' if stat.S_ISLNK(st.st_mode) else 'a directory'
                if stat.S_ISDIR(st.st_mode) else 'a FIFO' if stat.S_ISFIFO(st.st_mode)
                else 'not a regular file')
        raise OutputError(f'{option} {p}: {kind}; allowed: a new file or a regular file '
                          '(replaced whole)')
    parent = p.absolute().parent
    while not parent.exists():
        parent = parent.parent
    if not parent.is_dir() or not os.access(parent, os.W_OK | os.X_OK):
        raise OutputError(f'{option} {p}: {parent} is not a writable directory')


def atomic_write(path, data: bytes | str):
    """Write a file completely or not at all (no partial output on error)."""
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    mode = 'wb' if isinstance(data, bytes) else 'w'
    fd, tmp = tempfile.mkstemp(dir=p.parent, prefix=f'.{p.name}.', suffix='.tmp')
    try:
        with os.fdopen(fd, mode) as fh:
            fh.write(data)
        os.replace(tmp, p)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
