"""trb_spectra_fleet as a process: stops and start-up refusals."""
import signal
import subprocess

from diagnostic_msgs.msg import DiagnosticArray
import pytest
from rclpy.parameter_client import AsyncParameterClient
from rclpy.qos import DurabilityPolicy
from test_fleet import _start, _write_line, FLEET_EXE
from trb_ros.recording.mcap import read_messages
from trb_ros.ros.interface import LATCHED, TOPICS
from trb_ros.ros.messages import twist_message


@pytest.mark.slow
def test_sigterm_stops_every_section_with_its_recording_finished(ros, tmp_path):
    # 12 sections on one speed feed: sections start while others compute (a fleet once
    # deadlocked there, in threadpoolctl; see limit_math_threads)
    n = 12
    path = _write_line(tmp_path, n=n, remap={'speed': '/line1/train/speed'})
    # issue 33: a node parameter of the fleet's --ros-args applies to every section
    proc = _start(path, tmp_path, '--ros-args', '-p', 'fastener.slope:=0.2', '-p',
                  f'record.max_total_bytes:={10 ** 18}')        # more than any disk
    probe = ros.node('fleet_watcher')
    got = {i: [] for i in range(n)}
    for i in range(n):
        probe.create_subscription(DiagnosticArray, f'/line1/bridge_{i:03d}/trb_spectra/bands',
                                  got[i].append, LATCHED.profile())
    healthy = set()
    probe.create_subscription(DiagnosticArray, '/diagnostics', lambda m: healthy.update(
        st.name for st in m.status if st.name.endswith(': health')), 50)
    sp = probe.create_publisher(TOPICS['speed'].message_class(), '/line1/train/speed',
                                TOPICS['speed'].qos.profile())
    try:
        assert ros.spin_until(lambda: all(got.values()) and len(healthy) == n, 120), healthy
        assert [got[i][0].status[0].hardware_id for i in range(n)] == [
            f'bridge_{i:03d}' for i in range(n)]
        assert ros.spin_until(lambda: sp.get_subscription_count() == n, 30)

        def all_at_19():            # one speed message: every section answers at 19 m/s
            sp.publish(twist_message(19.0, probe.get_clock().now().to_msg()))
            ros.spin_for(0.5)
            return all(float({kv.key: kv.value for kv in got[i][-1].status[0].values}.get(
                'speed_mps', 'nan')) == 19.0 for i in range(n))
        assert ros.spin_until(all_at_19, 60)
        # as a lone node: latched outputs, and the parameter services (ros2 param get)
        (pub,) = probe.get_publishers_info_by_topic('/line1/bridge_003/trb_spectra/bands')
        assert pub.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL
        client = AsyncParameterClient(probe, '/line1/bridge_003/trb_spectra')
        assert client.wait_for_services(20)
        value, slope = ros.call(
            lambda: client.get_parameters(['section_id', 'fastener.slope'])).values
        assert value.string_value == 'bridge_003' and slope.double_value == 0.2
    finally:
        proc.send_signal(signal.SIGTERM)
        try:
            proc.wait(20)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
        proc.out.seek(0)
        text = proc.out.read()
    assert proc.returncode == 0 and 'Traceback' not in text, text[-2000:]
    # issue 33: one disk-budget figure, said once, by the process that owns the budget (the
    # fleet: its parent; before, every section said its own, and the shards theirs)
    said = [x for x in text.splitlines() if 'record.max_total_bytes of the' in x]
    assert len(said) == 1 and said[0].startswith('trb_spectra_fleet: warning: '
                                                 'record.max_total_bytes of the 12 sections'), said
    # a clean stop logs nothing into a context already shut down (issue 23)
    assert 'Failed to publish log message to rosout' not in text, text[-2000:]
    for i in range(n):           # base record.directory (trb_recordings) / section_id
        files = list((tmp_path / 'trb_recordings' / f'bridge_{i:03d}').glob('*.mcap'))
        assert len(files) == 1
        rec = read_messages(files[0])
        assert not rec.truncated                  # summary and index written
        assert {'/line1/bridge_%03d/trb_spectra/bands' % i, '/diagnostics'} <= {
            m.topic for m in rec.messages}


def test_a_bad_section_stops_start_up_with_one_line(tmp_path):
    path = _write_line(tmp_path, n=2)
    path.write_text(path.read_text().replace(
        'namespace: /line1/bridge_001\n  parameters:\n',
        'namespace: /line1/bridge_001\n  parameters:\n    fastener.loss_factor: 1.5\n'))
    proc = subprocess.run([str(FLEET_EXE), '--sections', str(path)], cwd=tmp_path,
                          capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2
    assert proc.stderr.strip().splitlines() == [
        'trb_spectra_fleet: error: section 2 (/line1/bridge_001): fastener.loss_factor = 1.5 '
        'is out of range; allowed: [0, 1)']
    assert not (tmp_path / 'trb_recordings').exists()          # no node started
