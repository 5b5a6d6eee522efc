"""The processes a test may leave behind, read from /proc (conftest's checks, and tests')."""
import os
from pathlib import Path
import signal

#: Python's own per-interpreter helpers (Dask's worker processes start the resource tracker
#: once; it ends with the interpreter): not a process a test left behind.
INTERPRETER_HELPERS = (b'multiprocessing.resource_tracker', b'multiprocessing.forkserver')


def _processes(keep):
    """
    Give the pids of the live processes that ``keep(proc_dir, ppid)`` accepts.

    Not this one, no zombie, no interpreter helper (:data:`INTERPRETER_HELPERS`).
    """
    me, out = os.getpid(), set()
    for d in Path('/proc').iterdir():
        if not d.name.isdigit() or int(d.name) == me:
            continue
        try:
            stat = (d / 'stat').read_text()
            fields = stat[stat.rindex(')') + 2:].split()
            if fields[0] == 'Z' or not keep(d, int(fields[1])):
                continue
            cmd = (d / 'cmdline').read_bytes()
        except OSError:
            continue
        if not any(h in cmd for h in INTERPRETER_HELPERS):
            out.add(int(d.name))
    return out


def children():
    """Give the pids of this process's live child processes."""
    me = os.getpid()
    return _processes(lambda d, ppid: ppid == me)


def on_our_graph():
    """
    Give the pids of the other processes on this test process's ROS graph, children or not.

    They carry its ROS_DOMAIN_ID and PYTEST_XDIST_WORKER in their environment: a grandchild
    whose parent ended (a shell's, a fleet's shard) is no child of ours any more, and it
    still answers on our graph.
    """
    mark = {f'ROS_DOMAIN_ID={os.environ.get("ROS_DOMAIN_ID", "")}'.encode(),
            f'PYTEST_XDIST_WORKER={os.environ.get("PYTEST_XDIST_WORKER", "")}'.encode()}
    return _processes(lambda d, ppid: mark <= set((d / 'environ').read_bytes().split(b'\0')))


def commands(pids) -> dict:
    """Give ``{pid: its command line (200 characters at most)}`` of those still running."""
    out = {}
    for pid in pids:
        try:
            out[pid] = Path(f'/proc/{pid}/cmdline').read_bytes().replace(b'\0', b' ')[
                :200].decode(errors='replace')
        except OSError:
            pass
    return out


def end_processes(pids):
    """End ``pids`` with SIGKILL, reaping those that are this process's children."""
    for pid in pids:
        try:
            os.kill(pid, signal.SIGKILL)
            os.waitpid(pid, 0)
        except (OSError, ChildProcessError):
            pass
