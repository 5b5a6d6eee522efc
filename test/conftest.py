"""
Test session set-up: ROS isolation variables before anything imports rclpy; the tiers.

The suite is in three tiers, one folder each, and the folder sets the marker:

- ``test/unit/`` (marker ``unit``): no ROS graph and no child process;
- ``test/node/`` (marker ``node``): an in-process graph (each test its own rclpy Context);
- ``test/process/`` (marker ``process``): child processes, signals, the console scripts.

``slow`` marks a test of more than about 5 s.  ``make check`` runs ``unit and not slow``;
``make test`` runs everything.
"""
import os
from pathlib import Path
import sys
import threading
import time

os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
os.environ.setdefault('ROS_DOMAIN_ID', str(os.getpid() % 100 + 1))
# pytest-xdist's workers (gw0, gw1, ...) inherit the session's domain: each takes its own,
# the next ones after it (1 to 100), so that two workers' graphs never meet
_WORKER = os.environ.get('PYTEST_XDIST_WORKER', '')
if _WORKER.startswith('gw') and _WORKER[2:].isdigit():
    os.environ['ROS_DOMAIN_ID'] = str((int(os.environ['ROS_DOMAIN_ID']) + int(_WORKER[2:]))
                                      % 100 + 1)
os.environ.setdefault('MPLBACKEND', 'Agg')
#: the tiers (folders under test/), each a marker
TIERS = ('unit', 'node', 'process')
# the helpers (fe_data, fuzz) and each tier's modules, importable from every tier
for _d in (Path(__file__).parent, *(Path(__file__).parent / t for t in TIERS)):
    sys.path.insert(0, str(_d))

from processes import children, commands, end_processes, on_our_graph  # noqa: E402,I100
import pytest  # noqa: E402


from stop_signals import stop_signals_restored  # noqa: E402,F401 - an autouse fixture


@pytest.fixture(autouse=True)
def no_process_left_behind():
    """Fail a test that leaves a child process running (and end that process)."""
    before = children()
    yield
    left = children() - before
    end_processes(left)
    assert not left, f'the test left processes running: {sorted(left)} (killed)'


@pytest.fixture(autouse=True)
def nothing_left_on_the_graph(request):
    """
    Fail a test that leaves any process on this worker's ROS graph (and end it).

    The next test would count its subscribers and call its services: a CI run saw two
    subscribers of ``/speed`` where a test's node was the only one, and a parameter get go
    unanswered (that one was a node left in this process, not a process: see
    test_fleet.py::test_a_node_that_cannot_start_leaves_nothing_on_the_graph).
    """
    if request.node.get_closest_marker('process') is None:
        yield                               # the other tiers start no process
        return
    before = on_our_graph()
    yield
    end = time.monotonic() + 5.0            # a grandchild on its way out is not left behind
    while on_our_graph() - before and time.monotonic() < end:
        time.sleep(0.1)
    left = commands(on_our_graph() - before)
    end_processes(left)
    assert not left, f'the test left processes on its ROS graph: {left} (killed)'


@pytest.fixture
def ros():
    """Give a fresh rclpy Context with an executor, torn down after the test."""
    from trb_ros.testing import RosHarness
    h = RosHarness()
    try:
        yield h
    finally:
        h.close()


#: the files whose tests take longest in all (measured with --durations in CI, 2026-12-24),
#: longest first: run first, so that the two workers of ``make test`` (``--dist loadfile
#: --no-loadscope-reorder``) end together instead of one finishing a long file alone (xdist's
#: own reordering puts files of many short tests first and these last)
LONGEST_FIRST = ('unit/test_measurement.py', 'process/test_recording.py', 'process/test_docs.py',
                 'process/test_cli.py', 'process/test_foxglove.py', 'unit/test_seasons.py',
                 'process/test_stops.py', 'unit/test_model.py', 'node/test_fleet.py',
                 'process/test_surfaces.py', 'process/test_node_process.py',
                 'unit/test_paper.py', 'process/test_measured_review.py',
                 'node/test_measured_node.py')


def pytest_collection_modifyitems(config, items):
    """
    Mark each test with its tier, by its folder (a test outside the tiers is an error).

    Then run the longest files first (:data:`LONGEST_FIRST`), each file's tests in their order.
    """
    root = Path(__file__).parent
    gone = [f for f in LONGEST_FIRST if not (root / f).is_file()]
    if gone:
        raise pytest.UsageError(f'conftest.LONGEST_FIRST names {gone[0]}, not a test file')
    for item in items:
        rel = Path(item.fspath).relative_to(root)
        tier = rel.parts[0] if len(rel.parts) > 1 else ''
        if tier not in TIERS:
            raise pytest.UsageError(f'{rel}: a test belongs in one of test/{{{",".join(TIERS)}}}/')
        item.add_marker(getattr(pytest.mark, tier))
    rank = {f: i for i, f in enumerate(LONGEST_FIRST)}
    items.sort(key=lambda it: rank.get(Path(it.fspath).relative_to(root).as_posix(),
                                       len(rank)))


_EXIT = {}


def pytest_sessionfinish(session, exitstatus):
    _EXIT['status'] = int(exitstatus)


def pytest_unconfigure(config):
    # the test process must end with the run: a thread that a failed test left running
    # (a stuck executor or writer) must not keep it alive
    stuck = [t.name for t in threading.enumerate()
             if t is not threading.main_thread() and t.is_alive() and not t.daemon]
    if stuck and 'status' in _EXIT:
        print(f'\nconftest: threads still running at the end: {stuck}; exiting anyway',
              file=sys.stderr, flush=True)
        sys.stdout.flush()
        os._exit(_EXIT['status'])
