"""
The life of a ROS process of ours, written once: a lone node's and a fleet's.

:func:`run` does every step in order: ``--help``/``--version`` without ROS
(:func:`own_arguments`), the parameter files checked before rcl reads them
(:func:`start_ros`, :func:`init_ros`), every stop signal made one that wakes the executors
(:func:`stop_on_signals`), the node or fleet built
(a :class:`StartupError` is one line and exit 2; a stop signal during the start-up exits 0
with no traceback), spun until a stop signal, stopped with every file finished
(:func:`spin_until_stopped`).  ``trb_spectra_node`` and ``trb_spectra_fleet`` are both
:func:`run` with their own ``build``.
"""
from __future__ import annotations

import os
import signal
import sys
import threading
import time
from typing import Callable

import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.task import Future

from .interface import NODE_NAME
from .settings import ALL_PARAMETER_SPECS
from ..host import EARLY_STOP, ignore_stop_signals, keep_freed_memory, say_stacks_if_stuck
from ..host import stop_early_on_signals
from ..host import STOP_SIGNALS
from ..live.health import truncate

__all__ = ['StartupError', 'Running', 'run', 'start_ros', 'init_ros', 'stop_on_signals',
           'wake_on_stop', 'spin_until_stop',
           'ignore_stop_signals', 'spin_until_stopped', 'own_arguments', 'STOP_SIGNALS',
           'RCLPY_PARAMETERS', 'check_params_files', 'cli_parameters', 'check_cli_parameters',
           'stopped_starting']


class StartupError(ValueError):
    """The node cannot start with its parameters (one line says which and why)."""


#: parameters rclpy declares on every node, allowed in a node's block of a parameter file
RCLPY_PARAMETERS = ('use_sim_time', 'start_type_description_service')


def _full_name(argv) -> str:
    """Return the node's full name after ``-r __ns:=`` / ``-r __node:=`` remaps in ``argv``."""
    ns, name = '/', NODE_NAME
    for a in argv:
        a = a.removeprefix(f'{NODE_NAME}:')         # a remap meant for this node only
        if a.startswith('__ns:='):
            ns = a[len('__ns:='):]
        elif a.startswith('__node:='):
            name = a[len('__node:='):]
    return '/' + '/'.join(t for t in (ns.strip('/'), name) if t)


def _applies(key, full_name: str) -> bool:
    """Tell whether a parameter file's block ``key`` applies to the node ``full_name`` (rcl)."""
    import re
    # '/**' is any number of namespace tokens, none included; '*' one token
    parts = re.split(r'(/\*\*|\*)', '/' + str(key).lstrip('/'))
    regex = ''.join('(/.*)?' if p == '/**' else '[^/]*' if p == '*' else re.escape(p)
                    for p in parts)
    return re.fullmatch(regex, full_name) is not None


def check_params_files(argv) -> str:
    """
    Read every ``--params-file`` of ``argv`` the way rcl will; return the problem, or ''.

    rcl prints its own lines for a file it cannot parse; checked first, the user gets one.
    Every key of a block that applies to this node (``/**``, its name, its full name, their
    wildcards) must be a parameter it declares: rcl would set an undeclared one nowhere, and
    the node would run on the default without a word.
    """
    from ..model import FileFormatError, flatten_parameters, read_text_bounded
    from ..model import safe_load_bounded
    from ..model.declare import unknown_parameter
    argv = list(argv)
    full_name = _full_name(argv)
    for i, a in enumerate(argv[:-1]):
        if a == '--params-file':
            path = argv[i + 1]
            try:                        # a regular file within the bound: rcl reads it next
                doc = safe_load_bounded(read_text_bounded(path, 'parameter file'), path)
            except FileFormatError as e:
                return truncate(str(e), 300)
            if not isinstance(doc, dict):
                continue                # rcl says what is wrong with it
            for key, body in doc.items():
                if not (isinstance(body, dict) and isinstance(body.get('ros__parameters'), dict)
                        and _applies(key, full_name)):
                    continue
                for name in flatten_parameters(body['ros__parameters']):
                    if name in ALL_PARAMETER_SPECS or name in RCLPY_PARAMETERS or \
                            name.startswith('qos_overrides.'):
                        continue
                    e = unknown_parameter(name, None, ALL_PARAMETER_SPECS)
                    return truncate(f'{path}: {key}: {e.args[0]} (the node would run without '
                                    'it)', 300)
    return ''


def _rcl_value(text: str):
    """Read a ``-p name:=value`` value as rcl's YAML parser types it (3.0e7 is a double)."""
    from .._yaml import safe_load
    try:
        value = safe_load(text)
    except Exception:                   # noqa: BLE001 - rcl takes unparsable text as a string
        return text

    def typed(v):
        if isinstance(v, str):
            for kind in (int, float):
                try:
                    return kind(v)
                except ValueError:
                    pass
        return v
    return [typed(v) for v in value] if isinstance(value, list) else typed(value)


def cli_parameters(argv) -> dict:
    """
    Give ``{name: value}`` of every ``-p``/``--param name:=value`` in ``argv``'s ``--ros-args``.

    Only those that apply to this node: no node prefix, or its name's (rcl's
    ``-p node:name:=value``; ``trb_spectra`` or its ``__node:=`` remap).  Values typed as
    rcl types them.
    """
    argv = list(argv)
    own = _full_name(argv).rsplit('/', 1)[-1]
    out, in_ros = {}, False
    for i, a in enumerate(argv):
        if a == '--ros-args':
            in_ros = True
        elif a == '--':
            in_ros = False
        elif in_ros and a in ('-p', '--param') and i + 1 < len(argv):
            item = argv[i + 1]
            if ':=' not in item:
                continue                        # rcl says what is wrong with it
            name, text = item.split(':=', 1)
            node, _, bare = name.rpartition(':')
            if node and node not in (NODE_NAME, own):
                continue                        # meant for another node
            out[bare] = _rcl_value(text)
    return out


def check_cli_parameters(argv) -> str:
    """
    Return the problem with ``argv``'s ``-p`` names for this node, or ''.

    rcl sets an undeclared ``-p`` nowhere and the node would run on the default without a
    word; a name the node does not declare gets one line with a did-you-mean.
    """
    from ..model.declare import unknown_parameter
    for name in cli_parameters(argv):
        if name in ALL_PARAMETER_SPECS or name in RCLPY_PARAMETERS or \
                name.startswith('qos_overrides.'):
            continue
        e = unknown_parameter(name, None, ALL_PARAMETER_SPECS)
        return truncate(f'--ros-args -p: {e.args[0]} (the node would run without it)', 300)
    return ''


def start_ros(prog: str, args, hint: str) -> int:
    """
    Check ``args``' parameter files, then start rclpy with them; return 0, or 2 after one line.

    ``hint`` says in that line what a bad argument may be (``bad --ros-args?``).
    """
    argv = sys.argv if args is None else args
    problem = check_params_files(argv) or check_cli_parameters(argv)
    if problem:
        print(f'{prog}: error: {problem}', file=sys.stderr)
        return 2
    try:
        init_ros(args)
    except Exception as e:              # noqa: BLE001 - e.g. rcl cannot parse --params-file
        text = ' '.join(str(e).split()) or type(e).__name__
        print(f'{prog}: error: cannot start ROS ({hint}): {truncate(text, 300)}',
              file=sys.stderr)
        return 2
    return 0


def init_ros(args) -> None:
    """
    Start rclpy with ``args`` and without rclpy's signal handlers (:func:`stop_on_signals`'s).

    rclpy's own handling races with an executor's end: its signal thread walks the list of
    executors' guard conditions while an executor it has just woken shuts down, which
    unregisters its guard condition and frees that list under the walk.  The process then
    dies of SIGSEGV in ``rcl_trigger_guard_condition`` (found by CI: ``trb-foxglove``
    stopped at once after its start, 1 stop in about 300 here; rclpy 7.1, Jazzy).
    :func:`stop_on_signals` does what rclpy's did (shut the context down, wake every
    executor) through Python objects that outlive the walk.
    """
    from rclpy.signals import SignalHandlerOptions
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)


#: what a stop signal wakes (each a callable), registered by :func:`wake_on_stop`; written by
#: the main thread, read by the stop-signal thread
_WAKE_ON_STOP: list = []
#: the stop of this process: done when a stop signal comes (the stop-signal thread sets it);
#: :func:`spin_until_stop` spins until then
_STOP = Future()
#: set by the main thread as it begins to spin (:func:`spin_until_stop`); read by the
#: stop-signal thread: before it, a stop shuts the context down (the start-up's next rcl call
#: fails), after it, a stop only ends the spin
_SPINNING = threading.Event()


def wake_on_stop(wake: Callable) -> None:
    """Have a stop signal call ``wake()`` (an executor's) once :func:`stop_on_signals` runs."""
    _WAKE_ON_STOP.append(wake)


def stop_on_signals():
    """
    Make SIGINT, SIGTERM and SIGHUP end ``spin`` at once, whatever it waits for (main thread).

    Call after :func:`trb_ros.host.stop_early_on_signals`: whichever thread a stop signal
    reaches (the maths library's threads included), Python's handler it installed (rclpy
    installs none: :func:`init_ros`; SIGHUP's is not death) writes its number to a wake-up
    pipe, and a thread reading it stops the process in one of two ways:

    - while the process spins (:func:`spin_until_stop`), it ends the spin and nothing else:
      the stop future is done, every executor :func:`wake_on_stop` registered is woken, and
      the main thread finishes the files, then shuts the context down itself.  Shutting the
      context down here held the interpreter's lock for seconds in a fleet:
      ``rclpy.try_shutdown`` finalizes every node's ``/rosout`` publisher in one C call with
      the GIL held (``rclpy_logging_fini``; 200 sections: 3.7 s before the main thread could
      begin the stop, and every other thread of the process stood still);
    - during the start-up, it shuts rclpy's context down, so that the build's next rcl call
      fails and the start-up ends (:func:`run`: exit 0, every file opened finished).

    rclpy's own path was not enough: a fleet shard under load did not stop in 30 s (CI), its
    stacks showing the fleet's own executor ended (its next timer found the context shut
    down) and the sections' executor, which has no timer, waiting on in ``rcl_wait`` with no
    timeout: rclpy triggers the executors' signal guard conditions and shuts the context down
    separately, and an executor woken between the two waits again.  SIGHUP, which rclpy does
    not handle, stops the same way.
    """
    read_end, write_end = os.pipe()
    os.set_blocking(write_end, False)
    signal.set_wakeup_fd(write_end, warn_on_full_buffer=False)
    stops = {int(s) for s in STOP_SIGNALS}

    def wait():
        while True:
            if stops & set(os.read(read_end, 64)):
                steps = () if _SPINNING.is_set() else (rclpy.try_shutdown,)
                for step in (*steps, _end_spin, *_WAKE_ON_STOP):
                    try:
                        step()
                    except Exception:   # noqa: BLE001 - rclpy's own path got there first
                        pass            # ("rcl_shutdown already called"): nothing left to do
    threading.Thread(target=wait, name='trb-stop-signals', daemon=True).start()


def _end_spin():
    """Make :func:`spin_until_stop` return (the stop-signal thread; once)."""
    if not _STOP.done():
        _STOP.set_result(True)


def spin_until_stop(executor) -> None:
    """
    Spin ``executor`` until a stop signal (:func:`stop_on_signals`) or the context's shutdown.

    Main thread.  The context stays up: the caller finishes the files, then shuts it down.
    """
    _SPINNING.set()
    executor.spin_until_future_complete(_STOP)


def spin_until_stopped(spin, stop, abandoned, close=lambda: None, said=None) -> int:
    """
    Run ``spin()`` until SIGINT/SIGTERM/SIGHUP or shutdown; then ``stop()`` and shut down.

    Once the stop begins, further stop signals are ignored, so that every file is finished.

    ``stop`` finishes the nodes (their recordings); when ``abandoned()`` says the process
    must end now (a compute thread in C code that could not be left must not hold it up, or
    a fleet left nodes to the process's end), it exits at once, else ``close()`` and
    ``rclpy.try_shutdown()``.  ``said(seconds)``, when given, says the stop in one line once
    the files are finished (``seconds`` from the stop's start).  Returns the exit status, 0.
    """
    try:
        spin()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except Exception:
        # a signal shuts the context down asynchronously: a callback that was running may
        # then fail to publish.  That is shutdown, not an error; anything else is.
        if rclpy.ok():
            raise
    finally:
        # stop means stop: within 2 s at any moment, the recording finished, exit 0
        ignore_stop_signals()
        say_stacks_if_stuck()
        began = time.monotonic()
        stop()
        if said is not None:
            try:
                said(time.monotonic() - began)
            except Exception:           # noqa: BLE001 - a line must not keep a file open
                pass
        if abandoned():
            sys.stdout.flush()
            sys.stderr.flush()
            os._exit(0)
        close()
        rclpy.try_shutdown()
    return 0


def own_arguments(prog: str, args, usage: str) -> int | None:
    """
    Answer ``-h``/``--help`` and ``--version`` before ``--ros-args``, without starting ROS.

    Returns the exit status when the process should end here (0 after help or version, 2
    for an argument it does not know), else None.
    """
    from .. import __version__
    argv = list(sys.argv if args is None else args)[1:]
    own = argv[:argv.index('--ros-args')] if '--ros-args' in argv else argv
    if '-h' in own or '--help' in own:
        print(usage)
        return 0
    if '--version' in own:
        print(f'{prog} {__version__}')
        return 0
    if own:
        print(f'{prog}: error: unrecognized arguments: {truncate(" ".join(own), 200)} (ROS '
              'arguments go after --ros-args; see --help)', file=sys.stderr)
        return 2
    return None


class Running:
    """
    What :func:`run` spins and stops.

    ``spin()``, ``stop()`` (finish every file), ``abandoned()`` (exit at once: a compute
    could not be left), ``close()``, ``wake()`` (wake every executor it spins, from any
    thread: a stop signal's) and ``summary()`` (what the stop left, in words: the one line
    a stop says).
    """

    def __init__(self, spin: Callable, stop: Callable, abandoned: Callable,
                 close: Callable = lambda: None, wake: Callable = lambda: None,
                 summary: Callable = lambda: ''):
        self.spin, self.stop, self.abandoned, self.close = spin, stop, abandoned, close
        self.wake, self.summary = wake, summary


def run(prog: str, args, hint: str, build: Callable[[], Running]) -> int:
    """
    Start ROS with ``args``, ``build()`` the node or fleet, spin it until a stop; exit status.

    ``args`` are rclpy's (``sys.argv`` when None); ``hint`` says in a bad argument's line
    what may be wrong.  A :class:`StartupError` from ``build`` is one line and 2; a stop
    signal at any moment of the start-up is 0 with no traceback.
    """
    keep_freed_memory()             # before the middleware's threads take heaps of their own
    stop_early_on_signals()         # until rclpy's own: a stop is a flag, looked at below
    try:
        return _run(prog, args, hint, build)
    finally:
        ignore_stop_signals()       # on the way out a further stop must not kill it (host)


def stopped_starting(prog) -> int:
    """Say a stop that came during the start-up, in one line; give its exit status, 0."""
    print(f'{prog}: stopped during its start-up; every file it had opened is finished',
          file=sys.stderr, flush=True)
    return 0


def _run(prog, args, hint, build) -> int:
    try:
        if EARLY_STOP.is_set():
            return 0
        if start_ros(prog, args, hint):
            return 2
        if EARLY_STOP.is_set():
            rclpy.try_shutdown()
            return 0
        stop_on_signals()
        running = build()
        wake_on_stop(running.wake)
    except StartupError as e:
        print(f'{prog}: error: {e}', file=sys.stderr)
        rclpy.try_shutdown()
        return 2
    except (KeyboardInterrupt, ExternalShutdownException):
        rclpy.try_shutdown()            # stopped while starting: nothing is left open
        return stopped_starting(prog)
    except Exception:
        if rclpy.ok():
            raise
        return stopped_starting(prog)  # the context was shut down under the start-up

    def said(seconds):
        what = running.summary()
        print(f'{prog}: stopped, its files finished in {seconds:.2f} s'
              + (f'; {what}' if what else ''), file=sys.stderr, flush=True)
    if EARLY_STOP.is_set():             # a stop during the build: finish what it opened
        return spin_until_stopped(lambda: None, running.stop, running.abandoned, running.close,
                                  said)
    return spin_until_stopped(running.spin, running.stop, running.abandoned, running.close,
                              said)
