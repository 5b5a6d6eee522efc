"""A line as processes: fleets in shards, their supervisor, and trb-review of a passage."""
from diagnostic_msgs.msg import DiagnosticArray
import pytest
from test_line_node import CHAINAGE, LineProbe, values
from trb_ros.recording.mcap import read_messages
from trb_ros.ros import messages as conv
from trb_ros.ros.interface import LATCHED
from trb_ros.testing import start_node


def _line_file(tmp_path, n):
    from trb_ros.ros.sections import Section, SectionsFile
    spec = SectionsFile(directory=tmp_path, sections=tuple(
        Section(namespace=f'/line1/b{i:02d}',
                parameters={'bridge.span_m': (30.0, 24.0)[i % 2], 'model.pad_solver': 'sweep',
                            'record.directory': str(tmp_path / 'rec' / f'b{i:02d}')})
        for i in range(n)))
    path = tmp_path / 'line.yaml'
    spec.write(path)
    return path


def _fleet(path, *args):
    import os
    import subprocess
    import sys
    import tempfile
    out = tempfile.TemporaryFile('w+')
    p = subprocess.Popen([sys.executable, '-m', 'trb_ros.ros.fleet', '--sections', str(path),
                          *args], stdout=out, stderr=out, text=True, env=os.environ.copy())
    p.out = out
    return p


def _stop(p, timeout=None):
    """
    Send SIGTERM to ``p``; give (status, output).

    Waits longer than the supervisor's own bound (PROCESS_STOP_TIMEOUT_S, then it kills the
    shard) and, past it, fails with the output: a stuck shard's stacks are in it
    (trb_ros.host.say_stacks_if_stuck).
    """
    import signal
    import subprocess
    import processes
    from trb_ros.ros.fleet import PROCESS_STOP_TIMEOUT_S
    p.send_signal(signal.SIGTERM)
    try:
        rc = p.wait(timeout=timeout or PROCESS_STOP_TIMEOUT_S + 15)
    except subprocess.TimeoutExpired:
        processes.end_processes(_children_of(p.pid))
        p.kill()
        p.wait()
        p.out.seek(0)
        raise AssertionError(f'the fleet did not stop; its output:\n{p.out.read()[-6000:]}')
    p.out.seek(0)
    return rc, p.out.read()


def _answering(ros, n):
    probe = ros.node('line_watch')
    got = {i: [] for i in range(n)}
    for i in range(n):
        probe.create_subscription(DiagnosticArray, f'/line1/b{i:02d}/trb_spectra/bands',
                                  got[i].append, LATCHED.profile())
    return got


def _finished_files(tmp_path, n):
    out = {}
    for i in range(n):
        files = sorted((tmp_path / 'rec' / f'b{i:02d}').glob('*.mcap'))
        out[i] = [read_messages(f).truncated for f in files]
    return out


def _children_of(pid):
    try:
        return [int(c) for c in open(f'/proc/{pid}/task/{pid}/children').read().split()]
    except OSError:
        return []


def _alive(pid):
    import os
    return os.path.exists(f'/proc/{pid}') and open(f'/proc/{pid}/stat').read().split()[2] != 'Z'


@pytest.mark.slow
def test_a_train_passing_computes_on_entry_and_publishes_one_passage_record(ros, tmp_path):
    node = start_node(ros, tmp_path / 'rec', **{'section.chainage_m': CHAINAGE})
    probe = LineProbe(ros)
    probe.wait_connected()
    # the start-up compute counted first (under load it had not ended when the count was
    # taken; the worker counts it after it sets last_result)
    assert ros.spin_until(lambda: node.worker_stats.recomputes >= 1, 60)
    recomputes = node.worker_stats.recomputes
    # 40 s of a train at 20 m/s from 600 m: on the span from 1000 m to its rear past 1030 m
    probe.drive('T101', 600.0, 20.0, t0=1_800_000_000.0, steps=80)
    assert ros.spin_until(lambda: probe.passages, 30)
    assert ros.spin_until(lambda: node.worker_stats.recomputes == recomputes + 1, 60)
    ros.spin_for(0.5)
    assert node.worker_stats.recomputes == recomputes + 1       # entry only: a steady speed
    (msg,) = probe.passages
    assert len(msg.status) == 10                                 # the statuses of ~/bands
    st = {s.name: values(s) for s in msg.status}
    ws = st['trb_spectra/FDS/wheelset']
    assert ws['train_id'] == 'T101' and ws['direction'] == '+1' and ws['complete'] == 'true'
    assert float(ws['speed_mps']) == 20.0                        # computed at the train's speed
    assert float(ws['speed_min_mps']) == float(ws['speed_max_mps']) == 20.0
    assert ws['entry_stamp'] == '1800000020.000000000'          # the front at 1000 m
    assert float(ws['exit_stamp']) > float(ws['entry_stamp'])
    assert msg.header.stamp.sec == int(float(ws['exit_stamp']))
    node.finish()
    topics = [m.topic for f in (tmp_path / 'rec').glob('*.mcap')
              for m in read_messages(f).messages]
    assert topics.count('/trb_spectra/passage') == 1
    # only the reports that concerned the span are recorded (entry to exit), not the line's
    assert 0 < topics.count('/train_position') < 80
    # trb-review lists the section's passages and draws them over time
    import csv
    import subprocess
    import sys
    files = [str(f) for f in (tmp_path / 'rec').glob('*.mcap')]
    r = subprocess.run([sys.executable, '-m', 'trb_ros.cli.review', *files, '--passages',
                        str(tmp_path / 'passages')], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    assert 'passages: 1 (train' in r.stdout and 'T101 +1 1800000020.000000000 -> ' in r.stdout
    with open(tmp_path / 'passages' / 'passages.csv') as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == 10 and {r_['train_id'] for r_ in rows} == {'T101'}
    assert (tmp_path / 'passages' / 'passages.png').stat().st_size > 10_000


@pytest.mark.slow
def test_two_shards_as_two_machines_run_every_section_once_with_its_names(ros, tmp_path):
    n = 4
    path = _line_file(tmp_path, n)
    shards = [_fleet(path, '--shard', '1/2'), _fleet(path, '--shard', '2/2')]
    got = _answering(ros, n)
    try:
        assert ros.spin_until(lambda: all(got.values()), 120), {i: len(v) for i, v in got.items()}
        # section i answers as b<i>: its hardware_id (section_id) and its span, whichever shard
        for i in range(n):
            st = {s.name: conv.status_values(s) for s in got[i][-1].status}
            assert got[i][-1].status[0].hardware_id == f'b{i:02d}'
            assert float(st['trb_spectra/CS/car_body']['span_m']) == (30.0, 24.0)[i % 2]
    finally:
        results = [_stop(p) for p in shards]
    assert [rc for rc, _ in results] == [0, 0], results
    files = _finished_files(tmp_path, n)
    assert all(len(f) == 1 and f == [False] for f in files.values()), files   # one, finished


@pytest.mark.slow
def test_a_multi_process_fleet_stops_every_process_on_sigterm_with_files_finished(ros,
                                                                                  tmp_path):
    import os
    n = 4
    path = _line_file(tmp_path, n)
    p = _fleet(path, '--processes', '2')
    got = _answering(ros, n)
    try:
        assert ros.spin_until(lambda: all(got.values()), 120)
        children = [int(c) for c in
                    open(f'/proc/{p.pid}/task/{p.pid}/children').read().split()]
        assert len(children) == 2                                  # two fleet processes
    finally:
        rc, text = _stop(p)
    assert rc == 0, text
    assert 'Traceback' not in text and '4 sections in 2 processes (2, 2 sections' in text
    assert not any(os.path.exists(f'/proc/{c}') and
                   open(f'/proc/{c}/stat').read().split()[2] != 'Z' for c in children)
    files = _finished_files(tmp_path, n)
    assert all(f == [False] for f in files.values()), files


@pytest.mark.slow
def test_a_supervised_fleet_restarts_a_killed_shard_reports_a_stopped_one_and_dies_with_it(
        ros, tmp_path):
    # issue 32: after a SIGKILL of the --processes parent its children ran on as orphans; a
    # child stopped by SIGTERM finished and exited 0 while the parent ran on and said nothing
    import os
    import signal
    n = 4
    p = _fleet(_line_file(tmp_path, n), '--processes', '2')
    got = _answering(ros, n)
    shards = []
    ros.node('shard_watch').create_subscription(
        DiagnosticArray, '/diagnostics',
        lambda m: shards.append({s.name: conv.status_values(s) for s in m.status
                                 if s.name.startswith('trb_spectra_fleet: shard')}) or None,
        10)

    def shard(k):
        return next((d[f'trb_spectra_fleet: shard {k}/2'] for d in reversed(shards)
                     if f'trb_spectra_fleet: shard {k}/2' in d), {})
    try:
        assert ros.spin_until(lambda: all(got.values()), 120)
        first, second = sorted(_children_of(p.pid), key=lambda c: open(
            f'/proc/{c}/cmdline').read().split('\0').index('--shard'))
        by_pid = {int(shard(k).get('pid', 0)): k for k in (1, 2)} if ros.spin_until(
            lambda: shard(1) and shard(2), 20) else {}
        k_first = by_pid[first]
        os.kill(first, signal.SIGKILL)                      # an unexpected end: restarted
        assert ros.spin_until(lambda: shard(k_first).get('restarts') == '1' and
                              shard(k_first).get('state') == 'running', 60), shard(k_first)
        assert int(shard(k_first)['pid']) != first and shard(k_first)['last_exit'] == '-9'
        for v in got.values():
            v.clear()           # the restarted shard's sections answer again (the others held)
        assert ros.spin_until(lambda: sum(map(bool, got.values())) == n // 2, 120), got
        os.kill(second, signal.SIGTERM)                     # an operator's stop: reported
        k_second = 3 - k_first
        assert ros.spin_until(lambda: shard(k_second).get('state') == 'stopped', 60)
        assert shard(k_second)['last_exit'] == '0'
        left = _children_of(p.pid)
        assert len(left) == 1
        os.kill(p.pid, signal.SIGKILL)                      # the parent dies: so do they
        p.wait(10)
        assert ros.spin_until(lambda: not any(_alive(c) for c in left), 20), left
    finally:
        if p.poll() is None:
            p.kill()
            p.wait(10)
    p.out.seek(0)
    text = p.out.read()
    assert 'ended unexpectedly (killed by signal 9 (SIGKILL)); restarting in 1 s' in text, text
    assert 'stopped by itself with its files finished' in text and 'Traceback' not in text
