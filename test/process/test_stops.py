"""
Stops that finish every file (issue 25): the node and the fleet as separate processes.

Before: SIGHUP (a closed terminal, an ssh session gone) killed node and fleet at once with
every file cut; a second Ctrl-C during a fleet's stop cut 18-19 of 20 files; Ctrl-C during
a fleet's start-up gave a traceback and cut files.
"""
import re
import signal
import subprocess
import time

from diagnostic_msgs.msg import DiagnosticArray
import pytest
from test_fleet import _start, _write_line, FLEET_EXE
from test_node_process import start_node
from trb_ros.recording.mcap import read_messages
from trb_ros.ros.interface import LATCHED


def _wait(proc, timeout=30):
    try:
        proc.wait(timeout)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait()
    proc.out.seek(0)
    return proc.returncode, proc.out.read()


def _signal_when(argv, log, ready, sig=signal.SIGTERM, cwd=None, poll_s=0.005):
    """
    Start ``argv`` logging to ``log``; send ``sig`` once ``ready(proc)``; give (status, text).

    The log is opened for appending, so that the test reads it while the child writes.
    """
    with open(log, 'a') as out:
        proc = subprocess.Popen(argv, cwd=cwd, stdout=out, stderr=out, text=True)
    try:
        _until(proc, ready, log.read_text, poll_s)
        proc.send_signal(sig)
        code = proc.wait(60)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    return code, log.read_text()


def _until(proc, ready, say, poll_s=0.005, timeout_s=120):
    """Wait until ``ready(proc)``; fail with ``say()`` if ``proc`` ends first or time is up."""
    deadline = time.monotonic() + timeout_s
    while not ready(proc):
        assert proc.poll() is None and time.monotonic() < deadline, say()
        time.sleep(poll_s)


def _catches(pid, sig):
    """Say whether process ``pid`` has a handler of its own for ``sig`` (/proc SigCgt)."""
    try:
        with open(f'/proc/{pid}/status') as f:
            mask = next(int(line.split()[1], 16) for line in f if line.startswith('SigCgt:'))
    except (OSError, StopIteration):
        return False
    return bool(mask >> (sig - 1) & 1)


def _share_of_a_core(seconds: float = 0.3) -> float:
    """Give the share of a core this process gets now (its CPU time over wall time, <= 1)."""
    t0, c0 = time.perf_counter(), time.process_time()
    while time.process_time() - c0 < seconds:
        pass
    return min(1.0, (time.process_time() - c0) / (time.perf_counter() - t0))


def _files_finished(directory):
    files = sorted(directory.rglob('*.mcap'))
    return files, [f for f in files if read_messages(f).truncated]


@pytest.mark.slow
@pytest.mark.parametrize('signals', [(signal.SIGHUP,),
                                     (signal.SIGINT, signal.SIGINT, signal.SIGTERM)],
                         ids=['sighup', 'sigint-then-more'])
def test_the_node_finishes_its_file_on_hangup_and_on_repeated_signals(ros, tmp_path, signals):
    proc = start_node('-p', 'record.flush_period_s:=10.0', record_dir=str(tmp_path))
    probe = ros.node('waiter')
    got = []
    probe.create_subscription(DiagnosticArray, '/trb_spectra/bands', got.append,
                              LATCHED.profile())
    try:
        assert ros.spin_until(lambda: got and list(tmp_path.glob('*.mcap')), 30)
    finally:
        for s in signals:
            proc.send_signal(s)
            time.sleep(0.02)
        code, text = _wait(proc)
    assert code == 0 and 'Traceback' not in text, text[-2000:]
    files, cut = _files_finished(tmp_path)
    assert files and not cut
    # issue 33: a stop says one line (it said nothing)
    (said,) = [x for x in text.splitlines() if x.startswith('trb_spectra_node: stopped')]
    assert re.fullmatch(r'trb_spectra_node: stopped, its files finished in [\d.]+ s; \d+ '
                        r'recomputes; recording finished: 1 file\(s\) in .*, \d+ messages',
                        said), said


@pytest.mark.slow
@pytest.mark.parametrize('sig', [signal.SIGINT, signal.SIGTERM, signal.SIGHUP])
def test_a_stop_signal_during_a_fleets_start_up_finishes_every_file_opened(ros, tmp_path, sig):
    n = 8
    path = _write_line(tmp_path, n=n, **{'record.flush_period_s': 10.0})
    proc = _start(path, tmp_path)
    root = tmp_path / 'trb_recordings'
    deadline = time.monotonic() + 60
    while not list(root.rglob('*.mcap')) and time.monotonic() < deadline:
        time.sleep(0.01)                 # the first section records: the others still start
    proc.send_signal(sig)
    time.sleep(0.05)
    proc.send_signal(sig)                # and again, as an impatient operator does
    code, text = _wait(proc)
    assert code == 0 and 'Traceback' not in text, text[-2000:]
    files, cut = _files_finished(root)
    assert files and not cut, cut


@pytest.mark.slow
def test_sigterm_during_the_background_eigen_build_under_load_stops_within_3_s(
        ros, tmp_path):
    # before: one SIGTERM in the first seconds of a node (its background eigen build) took
    # 2-4 s, against the documented 2 s.  Two busy loops take the machine's two cores; in
    # make test the suite's second worker runs beside them (2.03 s once): 3 s allowed here.
    import sys
    from trb_ros.ros.interface import TOPICS
    busy = [subprocess.Popen([sys.executable, '-c', 'while True: pass']) for _ in range(2)]
    proc = start_node('-p', 'diagnostics.period_s:=0.1', record_dir=str(tmp_path))
    try:
        probe = ros.node('eigen_watcher')
        states = []
        probe.create_subscription(
            TOPICS['/diagnostics'].message_class(), '/diagnostics',
            lambda m: states.extend(kv.value for st in m.status for kv in st.values
                                    if kv.key == 'eigen_solver_state'), 50)
        assert ros.spin_until(lambda: 'building' in states, 120), states[-5:]
        t0 = time.monotonic()
        proc.send_signal(signal.SIGTERM)
        code, text = _wait(proc, timeout=60)
        took = time.monotonic() - t0
    finally:
        for b in busy:
            b.kill()
            b.wait()
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert code == 0 and 'Traceback' not in text, text[-2000:]
    assert took < 3.0, f'took {took:.2f} s to stop'
    files, cut = _files_finished(tmp_path)
    assert files and not cut


@pytest.mark.slow
@pytest.mark.parametrize('moment', ['supervisor loading', 'shards loading', 'shards recording'])
def test_a_stop_at_any_moment_of_a_supervised_fleets_start_up_exits_0(ros, tmp_path, moment):
    # issue 32 (CI, 2 cores under load): a SIGTERM while the supervisor still loaded set the
    # early-stop flag, which --processes never looked at: its shards were started after the
    # stop and ran on; one while a shard's interpreter still loaded killed it (signal 15,
    # the fleet's status 1).  Now the shards start with the stop signals blocked, pending
    # until their handlers are in place, and a supervisor stopped early starts nothing.
    path = _write_line(tmp_path, n=2, **{'record.flush_period_s': 10.0})
    log = tmp_path / 'out.txt'
    root = tmp_path / 'trb_recordings'
    ready = {
        'supervisor loading': lambda proc: _catches(proc.pid, signal.SIGTERM),  # its 1st line
        'shards loading': lambda proc: 'sections in 2 processes' in log.read_text(),  # forked
        'shards recording': lambda proc: bool(list(root.rglob('*.mcap'))),
    }[moment]
    code, text = _signal_when([str(FLEET_EXE), '--sections', str(path), '--processes', '2'],
                              log, ready, cwd=tmp_path, poll_s=0.001)
    assert code == 0 and 'Traceback' not in text and 'killed' not in text, text[-2000:]
    assert 'ended its stop' not in text, text[-2000:]
    files, cut = _files_finished(root) if root.exists() else ([], [])
    assert not cut, cut
    if moment == 'supervisor loading' and 'sections in 2 processes' not in text:
        assert not files                # stopped before it started anything


@pytest.mark.slow
def test_a_200_section_fleet_stops_within_5_s_with_every_file_finished(ros, tmp_path):
    # before: 200 sections took 37.5 s to stop, and a supervisor's SIGKILL after 20 s cut
    # 138 of 200 files.  The files are finished first; the nodes' teardown on the graph
    # (quadratic in the middleware) runs while the stop's time lasts, the rest of it is left
    # to the process's end (trb_ros.ros.fleet.FLEET_STOP_S).
    n = 200
    path = _write_line(tmp_path, n=n, **{'record.max_total_bytes': 10 ** 8})
    from trb_ros.ros.interface import TOPICS
    diagnostics = []
    ros.node('stop_watch').create_subscription(DiagnosticArray, '/diagnostics',
                                               diagnostics.append,
                                               TOPICS['/diagnostics'].qos.profile())
    proc = _start(path, tmp_path, '--processes', '1')       # all 200 in one process
    root = tmp_path / 'trb_recordings'
    try:
        deadline = time.monotonic() + 240
        while len(list(root.rglob('*.mcap'))) < n and time.monotonic() < deadline:
            assert proc.poll() is None, 'the fleet ended before every section recorded'
            time.sleep(0.2)
        assert len(list(root.rglob('*.mcap'))) == n
        # the fleet's housekeeping publishes: it spins (a stop during its start-up, before
        # the spin, shuts rclpy down instead, which the start-up tests hold to their bound)
        diagnostics.clear()
        assert ros.spin_until(lambda: diagnostics, 60), 'no /diagnostics from the fleet'
        share = _share_of_a_core()
        t0 = time.monotonic()
        proc.send_signal(signal.SIGTERM)
        code, text = _wait(proc, timeout=60)
        took = time.monotonic() - t0
        share = min(share, _share_of_a_core())
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert code == 0 and 'Traceback' not in text, text[-2000:]
    # 5 s of a core's time: where other work takes the cores (two suites at once), the
    # bound grows with the share of a core this process gets, measured around the stop
    assert took < 5.0 / share, f'took {took:.2f} s to stop, with {share:.2f} of a core'
    assert 'could not be written' not in text, text[-2000:]
    files, cut = _files_finished(root)
    assert len(files) == n and not cut, cut
    (said,) = [x for x in text.splitlines() if x.startswith('trb_spectra_fleet: stopped')]
    # the stop may come while the fleet's own node still starts (the files exist by then)
    assert re.match(r'trb_spectra_fleet: stopped, its files finished in [\d.]+ s; 200 sections, '
                    'every file finished', said) or said == (
        'trb_spectra_fleet: stopped during its start-up; every file it had opened is '
        'finished'), said


@pytest.mark.slow
@pytest.mark.parametrize('sig, delays', [(signal.SIGINT, (0.0, 0.3, 1.0, 2.5)),
                                         (signal.SIGTERM, (0.1, 0.6, 1.6, 2.5)),
                                         (signal.SIGHUP, (0.0, 0.6, 1.6))],
                         ids=['sigint', 'sigterm', 'sighup'])
def test_a_stop_signal_at_any_moment_of_the_start_up_exits_0_without_a_traceback(
        tmp_path, sig, delays):
    # issue 32: SIGINT or SIGTERM in the first 0.3-2.5 s of a node gave a
    # KeyboardInterrupt/RCLError traceback and exit -2 or 1.  The moments count from the
    # process's first line (it has taken the stop signals): before it the interpreter is
    # still starting, nothing of ours runs, and a signal does what it does to any program
    # (0.1 s after the start was before it with two suites on two cores: -15, -1, 1).
    # The three signals take one path (trb_ros.host.STOP_SIGNALS): the moments 0-2.5 s are
    # shared out among them, each signal early, midway and late in the start-up.
    for k, delay in enumerate(delays):
        proc = start_node(record_dir=str(tmp_path / f'rec{k}'))
        _until(proc, lambda p: _catches(p.pid, signal.SIGTERM), proc.poll, 0.001, 60)
        time.sleep(delay)
        proc.send_signal(sig)
        rc, text = _wait(proc)
        assert rc == 0 and 'Traceback' not in text, (delay, rc, text)
        _, cut = _files_finished(tmp_path / f'rec{k}')
        assert not cut, (delay, cut)


_SPIN_WITHOUT_RCLPY_WAKE = """
import sys
import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.signals import uninstall_signal_handlers
from trb_ros.ros.launch import run, Running, spin_until_stop


def build():
    # rclpy's own SIGINT/SIGTERM path (guard conditions, then the context shut down) taken
    # away: what is left is ours.  A node whose one timer fires once, from the spin (so the
    # test signals a spinning process), and is cancelled: nothing else wakes its executor.
    uninstall_signal_handlers()
    node = rclpy.create_node('no_timers')
    executor = SingleThreadedExecutor()
    executor.add_node(node)

    def spinning():
        timer.cancel()
        print('spinning', flush=True)
    timer = node.create_timer(0.01, spinning)

    def stop():
        print('context up during the stop:', rclpy.ok(), flush=True)
        node.destroy_node()
    return Running(lambda: spin_until_stop(executor), stop, lambda: False,
                   close=executor.shutdown, wake=executor.wake)


sys.exit(run('t', None, 'hint', build))
"""


@pytest.mark.parametrize('sig', [signal.SIGINT, signal.SIGTERM, signal.SIGHUP])
def test_a_stop_signal_ends_a_spin_that_nothing_else_wakes(tmp_path, sig):
    # issue 32 (CI, a fleet shard under load did not stop in 30 s): rclpy's SIGTERM path
    # triggers the executors' guard conditions, then shuts the context down; an executor
    # woken between the two waited again with no timeout, and a section's executor has no
    # timer.  Our stop path (trb_ros.ros.launch.stop_on_signals) ends the spin and wakes the
    # executors itself, so a spin ends even with rclpy's path taken away.  It leaves the
    # context up for the stop: shutting it down from the signal's thread held the GIL for
    # 3.7 s in a 200-section fleet (every /rosout publisher finalized in one C call) before
    # the stop could begin.
    import sys
    log = tmp_path / 'out.txt'
    started = []

    def spinning(proc):             # then a little longer: into the executor's wait
        if 'spinning' in log.read_text():
            started.append(time.monotonic())
        return started and time.monotonic() - started[0] > 0.2
    code, text = _signal_when([sys.executable, '-c', _SPIN_WITHOUT_RCLPY_WAKE], log,
                              spinning, sig=sig)
    assert code == 0 and 'Traceback' not in text, text[-2000:]
    assert 'context up during the stop: True' in text, text[-2000:]


_STUCK_STOP = """
import time
from trb_ros.host import say_stacks_if_stuck


def hung_in_the_stop():
    time.sleep(30)


say_stacks_if_stuck(0.5)
hung_in_the_stop()
"""


def test_a_stop_that_hangs_says_where_on_stderr(tmp_path):
    # CI: a fleet shard did not stop in 30 s and the log had nothing of why.  A stop now
    # prints every thread's stack if its process is alive STUCK_STOP_S after it began.
    import sys
    log = tmp_path / 'err.txt'
    with open(log, 'a') as out:
        proc = subprocess.Popen([sys.executable, '-c', _STUCK_STOP], stderr=out, text=True)
    try:
        _until(proc, lambda p: 'hung_in_the_stop' in log.read_text(), log.read_text,
               timeout_s=60)
    finally:
        proc.kill()
        proc.wait()
    err = log.read_text().splitlines()
    assert any(line.startswith('Thread 0x') for line in err), '\n'.join(err)


_WAY_OUT = """
import signal
from trb_ros.cli.ros_main import run_ros_main
from trb_ros.host import EARLY_STOP
from trb_ros.ros.launch import run


def ignored():
    return all(signal.getsignal(s) == signal.SIG_IGN
               for s in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP))


a = run_ros_main('node', ['trb_spectra_node', '--version'])  # a script's way out
after_a = ignored()
EARLY_STOP.set()                            # a stop during the start-up: 0 at once
b = run('t', None, 'hint', lambda: None)    # (its first step puts handlers back)
print('ways out', a, after_a, b, ignored())
"""


def test_every_way_out_ignores_further_stop_signals():
    # two suites at once: a shard ending cleanly was killed by its supervisor's second
    # SIGTERM (status -15): Python puts a signal whose handler is a Python function back
    # to death at the interpreter's end (CPython's signal module finalization)
    import sys
    out = subprocess.run([sys.executable, '-c', _WAY_OUT], capture_output=True, text=True,
                         timeout=120)
    assert out.returncode == 0, out.stderr[-2000:]
    assert 'ways out 0 True 0 True' in out.stdout, out.stdout + out.stderr[-2000:]


def test_ctrl_c_stops_the_suite_after_a_test_that_ran_a_stop_in_process(tmp_path):
    # issue 33: after a test ran a stop in-process (which ignores further stop signals),
    # pytest ignored SIGINT, SIGTERM and SIGHUP: Ctrl-C did not stop `make test`
    import os
    import sys
    from pathlib import Path
    (tmp_path / 'test_x.py').write_text(
        'import time\n'
        'from trb_ros.host import ignore_stop_signals\n\n\n'
        'def test_a_stop():\n    ignore_stop_signals()\n\n\n'
        "def test_long():\n    print('sleeping', flush=True)\n    time.sleep(120)\n")
    env = dict(os.environ, PYTHONPATH=str(Path(__file__).resolve().parents[1]))
    proc = subprocess.Popen([sys.executable, '-m', 'pytest', '-p', 'stop_signals', '-p',
                             'no:cacheprovider', '-s', '-q', str(tmp_path / 'test_x.py')],
                            cwd=tmp_path, env=env, stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True)
    try:
        for line in proc.stdout:
            if 'sleeping' in line:
                break
        proc.send_signal(signal.SIGINT)
        out, _ = proc.communicate(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == 2, out[-2000:]               # pytest: interrupted
    assert 'KeyboardInterrupt' in out


_RCLPY_SIGNAL_OPTIONS = """
import os
import signal
import sys
from rclpy.signals import get_current_signal_handlers_options as options
from trb_ros.ros.foxglove_bridge import serve
from trb_ros.ros.launch import start_ros


def said(line):
    print(line.split()[0], options().name, flush=True)
    if line.startswith('serving'):
        os.kill(os.getpid(), signal.SIGINT)         # a stop at once after the start
if sys.argv[1] == 'bridge':
    serve(port=0, say=said)
else:
    print('started', start_ros('t', ['t'], 'hint'), options().name, flush=True)
"""


@pytest.mark.parametrize('process', ['node', 'bridge'])
def test_no_process_of_ours_runs_rclpys_signal_thread(process):
    # CI: trb-foxglove stopped at once after its start died of SIGSEGV in
    # rcl_trigger_guard_condition (1 stop in ~300 here): rclpy's signal thread walks the
    # executors' guard conditions while the executor it woke shuts down and frees that list.
    # The node, a fleet's shards (both start_ros) and the bridge start rclpy without its
    # handlers; our stop path (trb_ros.ros.launch.stop_on_signals) wakes them instead.
    import sys
    out = subprocess.run([sys.executable, '-c', _RCLPY_SIGNAL_OPTIONS, process],
                         capture_output=True, text=True, timeout=60)
    assert out.returncode == 0 and 'Traceback' not in out.stderr, out.stderr[-2000:]
    want = ['started 0 NO'] if process == 'node' else ['serving NO', 'stopped NO']
    assert out.stdout.split('\n')[:-1] == want, out.stdout + out.stderr[-2000:]
