"""The node as users run it: a separate process, inspected the way ``ros2 topic`` would."""
import os
from pathlib import Path
import shutil
import signal
import subprocess
import sys
import time

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import TwistStamped
import numpy as np
import pytest
from rclpy.parameter_client import AsyncParameterClient
from rclpy.qos import DurabilityPolicy, ReliabilityPolicy
from trb_ros.model import compute_spectra, TRBParameters
from trb_ros.ros.interface import LATCHED

ROOT = Path(__file__).resolve().parents[2]
CONFIG = ROOT / 'config' / 'nanchang_metro.yaml'
NODE_EXE = Path(sys.executable).with_name('trb_spectra_node')


def start_node(*extra, exe=NODE_EXE, env=None, record_dir=None):
    import tempfile
    record_dir = record_dir or tempfile.mkdtemp(prefix='trb_rec_')
    # output to files, not pipes: a full pipe would block the node
    out = tempfile.TemporaryFile('w+')
    p = subprocess.Popen([str(exe), '--ros-args', '--params-file', str(CONFIG),
                          '-p', f'record.directory:={record_dir}', *extra],
                         stdout=out, stderr=out, text=True, env=env or os.environ.copy())
    p.out = out
    return p


def stop(proc, sig=signal.SIGTERM, timeout=20):
    proc.send_signal(sig)
    try:
        proc.wait(timeout=timeout)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait()
        proc.out.seek(0)
        pytest.fail(f'node did not stop on {sig!r}: {proc.out.read()[-2000:]}')
    proc.out.seek(0)
    text = proc.out.read()
    return proc.returncode, text, text


def rss_kib(pid):
    for line in Path(f'/proc/{pid}/status').read_text().splitlines():
        if line.startswith('VmRSS:'):
            return int(line.split()[1])
    raise AssertionError('no VmRSS')


def _vals(status):
    return {kv.key: kv.value for kv in status.values}


@pytest.mark.slow
def test_cross_process_graph_latched_and_sigterm(ros):
    proc = start_node('-p', 'section_id:=span-42')
    try:
        probe = ros.node('inspector')
        want = {'/trb_spectra/bands': 'diagnostic_msgs/msg/DiagnosticArray',
                '/trb_spectra/band_levels': 'std_msgs/msg/Float64MultiArray',
                '/trb_spectra/third_octave': 'std_msgs/msg/Float64MultiArray',
                '/trb_spectra/spectra': 'std_msgs/msg/Float64MultiArray',
                '/diagnostics': 'diagnostic_msgs/msg/DiagnosticArray',
                '/speed': 'geometry_msgs/msg/TwistStamped',
                '/fastener_params': 'diagnostic_msgs/msg/DiagnosticArray'}

        def topics():   # what `ros2 topic list -t` shows
            return {n: t[0] for n, t in probe.get_topic_names_and_types()}
        assert ros.spin_until(lambda: all(topics().get(k) == v for k, v in want.items()), 30), \
            topics()
        # `ros2 topic info -v`: the outputs are reliable and transient-local (latched)
        # (node names reach the graph later than their topics)
        for name in ('/trb_spectra/bands', '/trb_spectra/band_levels',
                     '/trb_spectra/third_octave', '/trb_spectra/spectra'):
            assert ros.spin_until(lambda: [p.node_name for p in probe.get_publishers_info_by_topic(
                name)] == ['trb_spectra'], 20)
            pubs = probe.get_publishers_info_by_topic(name)
            assert pubs[0].qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL
            assert pubs[0].qos_profile.reliability == ReliabilityPolicy.RELIABLE
            # (history depth is not exchanged in discovery: the graph reports 0 remotely)
        subs = probe.get_subscriptions_info_by_topic('/speed')
        assert subs and subs[0].qos_profile.reliability == ReliabilityPolicy.BEST_EFFORT
        # `ros2 topic echo` started late gets the start-up results at once
        time.sleep(1.0)
        got = []
        probe.create_subscription(DiagnosticArray, '/trb_spectra/bands', got.append,
                                  LATCHED.profile())
        assert ros.spin_until(lambda: got, 20)
        assert len(got[0].status) == 10 and got[0].status[0].hardware_id == 'span-42'
        ref = compute_spectra(TRBParameters())
        v = _vals(got[0].status[2])
        assert float(v['medium_rms_m_s2']) == pytest.approx(
            ref.band('CS', 'wheelset', 'medium')['rms_m_s2'], rel=1e-9)
    finally:
        code, out, err = stop(proc)
    assert code == 0, err[-2000:]
    assert 'Traceback' not in err


def test_bad_parameter_file_fails_cleanly(tmp_path):
    bad = tmp_path / 'bad.yaml'
    bad.write_text(CONFIG.read_text().replace('loss_factor: 0.25  # Pad',
                                              'loss_factor: 1.5  # Pad'))
    proc = subprocess.run([str(NODE_EXE), '--ros-args', '--params-file', str(bad),
                           '-p', f'record.directory:={tmp_path}'],
                          capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2
    assert proc.stderr.strip().splitlines()[-1] == \
        'trb_spectra_node: error: fastener.loss_factor = 1.5 is out of range; allowed: [0, 1)'
    assert 'Traceback' not in proc.stderr


@pytest.mark.slow
def test_sigint_stops_cleanly(ros):
    proc = start_node()
    probe = ros.node('waiter')
    got = []
    probe.create_subscription(DiagnosticArray, '/trb_spectra/bands', got.append, LATCHED.profile())
    try:
        assert ros.spin_until(lambda: got, 30)
    finally:
        code, _, err = stop(proc, signal.SIGINT)
    assert code == 0 and 'Traceback' not in err


@pytest.mark.slow
def test_flood_200_hz_for_10_s(ros):
    proc = start_node('-p', 'diagnostics.period_s:=0.5')
    try:
        probe = ros.node('flooder')
        pub = probe.create_publisher(TwistStamped, 'speed', 10)
        bands = []
        probe.create_subscription(DiagnosticArray, '/trb_spectra/bands', bands.append,
                                  LATCHED.profile())
        client = AsyncParameterClient(probe, 'trb_spectra')
        ready = []                 # start-up is over once the eigen solver is built and in use
        probe.create_subscription(DiagnosticArray, '/diagnostics', lambda m: ready.extend(
            s for s in m.status if s.name == '/trb_spectra: health'
            and any(kv.key == 'eigen_solver_state' and kv.value == 'ready' for kv in s.values)),
            10)
        assert ros.spin_until(lambda: pub.get_subscription_count() > 0 and bands and ready
                              and client.wait_for_services(timeout_sec=0.0), 120)
        ros.spin_for(1.0)
        rss0 = rss_kib(proc.pid)
        rng = np.random.default_rng(7)
        t0 = time.monotonic()
        next_pub, next_get, pending, sent, worst = t0, t0, None, 0, 0.0
        rss = [rss0]
        while sent < 2000 or time.monotonic() - t0 < 10.0:
            now = time.monotonic()
            while next_pub <= now:
                m = TwistStamped()
                m.header.stamp.sec = 1000 + sent
                m.twist.linear.x = float(rng.uniform(8.0, 30.0))
                pub.publish(m)
                sent += 1
                next_pub += 1 / 200.0
            if pending is None and now >= next_get:
                pending = (client.get_parameters(['fastener.stiffness_n_per_m']), now)
            if pending is not None:
                if pending[0].done():
                    worst = max(worst, now - pending[1])
                    pending, next_get = None, now + 0.2
                    rss.append(rss_kib(proc.pid))
                else:
                    assert now - pending[1] < 1.0, 'parameter get not answered within 1 s'
            ros.executor.spin_once(timeout_sec=0.001)
        assert sent >= 2000
        assert worst < 1.0
        # memory bounded: no growth with the number of messages
        assert max(rss) - rss0 < 40 * 1024, f'RSS grew from {rss0} to {max(rss)} KiB'
        # a final, distinct speed: its bands arrive and match the model core
        m = TwistStamped()
        m.header.stamp.sec = 99999
        m.twist.linear.x = 24.5
        pub.publish(m)
        assert ros.spin_until(lambda: bands and bands[-1].header.stamp.sec == 99999, 20)
        ref = compute_spectra(TRBParameters().replace(speed_mps=24.5))
        for st in bands[-1].status:
            _, model, comp = st.name.split('/')
            assert float(_vals(st)['high_rms_m_s2']) == pytest.approx(
                ref.band(model, comp, 'high')['rms_m_s2'], rel=1e-9)
            assert float(_vals(st)['speed_mps']) == 24.5
    finally:
        code, _, err = stop(proc)
    assert code == 0, err[-2000:]


@pytest.mark.slow
def test_colcon_build_symlink_install(tmp_path):
    colcon = Path(sys.executable).with_name('colcon')
    assert colcon.exists(), 'colcon is in requirements.txt'
    src = tmp_path / 'ws' / 'src' / 'trb_ros'
    src.mkdir(parents=True)
    for name in ('package.xml', 'setup.py', 'setup.cfg', 'README.md'):
        shutil.copy(ROOT / name, src / name)
    for name in ('resource', 'trb_ros', 'config'):
        shutil.copytree(ROOT / name, src / name, ignore=shutil.ignore_patterns('__pycache__'))
    env = os.environ.copy()
    env['PATH'] = f'{Path(sys.executable).parent}{os.pathsep}{env["PATH"]}'
    r = subprocess.run([str(colcon), 'build', '--symlink-install', '--base-paths', 'src'],
                       cwd=tmp_path / 'ws', env=env, capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    prefix = tmp_path / 'ws' / 'install' / 'trb_ros'
    exe = prefix / 'lib' / 'trb_ros' / 'trb_spectra_node'          # what `ros2 run` finds
    assert exe.exists()
    assert (prefix / 'share' / 'trb_ros' / 'config' / 'nanchang_metro.yaml').exists()
    assert (prefix / 'share' / 'ament_index' / 'resource_index' / 'packages' / 'trb_ros').exists()
    site = next(prefix.glob('lib/python3*/site-packages'))
    env['PYTHONPATH'] = f'{site}{os.pathsep}{env.get("PYTHONPATH", "")}'
    env['AMENT_PREFIX_PATH'] = f'{prefix}{os.pathsep}{Path(sys.executable).parents[1]}'
    share = subprocess.run(
        [sys.executable, '-c', 'from ament_index_python.packages import '
         'get_package_share_directory as g; print(g("trb_ros"))'],
        env=env, capture_output=True, text=True, timeout=60)
    assert share.stdout.strip() == str(prefix / 'share' / 'trb_ros'), share.stderr
    proc = start_node(exe=exe, env=env)
    time.sleep(4.0)
    assert proc.poll() is None
    code, _, err = stop(proc)
    assert code == 0 and 'Traceback' not in err


@pytest.mark.slow
def test_sigterm_during_a_long_compute_stops_within_2_s(tmp_path):
    # a start-up compute of several seconds (16 000 frequencies, sweep), signalled while it
    # runs: the node ends within 2 s, exit 0, its recording finished
    from test_recording import _finished
    rec = tmp_path / 'rec'
    proc = start_node('-p', 'analysis.df_hz:=0.0125', '-p', 'model.pad_solver:=sweep',
                      '-p', 'model.max_memory_bytes:=8000000000', '-p',
                      'diagnostics.period_s:=0.1', record_dir=str(rec))
    try:
        end = time.monotonic() + 60 * 3
        while not list(rec.glob('*.mcap')) and time.monotonic() < end:
            time.sleep(0.05)                    # the first /diagnostics opened the file
        assert list(rec.glob('*.mcap')), 'no recording started'
        time.sleep(0.5)                         # well inside the compute (seconds)
        assert proc.poll() is None
        t0 = time.monotonic()
        proc.send_signal(signal.SIGTERM)
        code = proc.wait(30)
        took = time.monotonic() - t0
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    proc.out.seek(0)
    log = proc.out.read()
    assert code == 0, log[-2000:]
    assert took < 2.0, f'took {took:.2f} s to stop'
    assert 'abandoned' in log                  # it was mid-compute
    (f,) = list(rec.glob('*.mcap'))
    assert _finished(f)


@pytest.mark.parametrize('text', ['trb_spectra:\n  ros__parameters:\n    x: [1, 2\n',
                                  'trb_spectra: {ros__parameters: {a: *b}}\n',
                                  '\x00\x01garbage'])
def test_syntactically_bad_parameter_file_is_one_line(tmp_path, text):
    bad = tmp_path / 'bad.yaml'
    bad.write_text(text)
    r = subprocess.run([str(NODE_EXE), '--ros-args', '--params-file', str(bad)],
                       capture_output=True, text=True, timeout=60)
    lines = r.stderr.strip().splitlines()
    assert r.returncode == 2, r.stderr[-2000:]
    assert len(lines) == 1 and lines[0].startswith('trb_spectra_node: error: '), r.stderr
    assert 'Traceback' not in r.stderr


@pytest.mark.slow
def test_shipped_parameter_file_applies_under_a_namespace(ros, tmp_path):
    # issue 12: config files are keyed /**, so -r __ns:=... does not silently drop them
    cal = ROOT / 'config' / 'paper_calibrated.yaml'
    proc = subprocess.Popen([str(NODE_EXE), '--ros-args', '-r', '__ns:=/line1/bridge_a',
                             '--params-file', str(cal), '-p', 'record.enabled:=false',
                             '-p', 'model.pad_solver:=sweep'],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        probe = ros.node('asker')
        client = AsyncParameterClient(probe, '/line1/bridge_a/trb_spectra')
        assert ros.spin_until(lambda: client.wait_for_services(timeout_sec=0.0), 60)
        got = ros.call(lambda: client.get_parameters(['fastener.loss_factor',
                                                      'vehicle.position_m']))
        # the calibrated file's values, not the built-in defaults (0.25, 15.0)
        assert [v.double_value for v in got.values] == [0.374037, 10.1857]
    finally:
        proc.send_signal(signal.SIGTERM)
        proc.wait(20)
