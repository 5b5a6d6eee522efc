"""MCAP recording: the writer class, files made by the running node, review, replay, faults."""
import csv
import errno
import json
import os
from pathlib import Path
import re
import signal
import subprocess
import sys
import textwrap
import time

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import TwistStamped
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
import numpy as np
import pytest
from rclpy.parameter import Parameter
from rclpy.serialization import deserialize_message, serialize_message
from rosbags.highlevel import AnyReader
from std_msgs.msg import Float64MultiArray
from trb_ros.recording.mcap import McapRecorder, read_messages, RecordingError, RecordOptions
from trb_ros.ros import messages as conv
from trb_ros.ros.interface import LATCHED, QoS
from trb_ros.testing import start_node
import yaml

ROOT = Path(__file__).resolve().parents[2]
CONFIG = ROOT / 'config' / 'nanchang_metro.yaml'
NODE_EXE = Path(sys.executable).with_name('trb_spectra_node')


def _twist(v, sec):
    m = TwistStamped()
    m.header.stamp.sec = sec
    m.twist.linear.x = v
    return m


def _diag(i):
    return DiagnosticArray(status=[DiagnosticStatus(name=f's{i}', values=[
        KeyValue(key='k', value=str(i))])])


def _finished(path):
    """Tell a finished file: the summary (statistics, chunk index) is there."""
    try:
        with open(path, 'rb') as fh:
            summary = make_reader(fh).get_summary()
    except Exception:           # noqa: BLE001 - a cut file has no footer to seek to
        return False
    return summary is not None and summary.statistics is not None


#: a latched output's reader that keeps every message: a history of 50, not the writer's 1
#: (under load the probe's executor may take a message after the next one came, and a
#: history of 1 would drop it)
EVERY = QoS(reliability='reliable', durability='transient_local', depth=50)


def _run(tool, *args, timeout=300):
    return subprocess.run([sys.executable, '-m', f'trb_ros.cli.{tool}', *map(str, args)],
                          capture_output=True, text=True, timeout=timeout, cwd=ROOT)


# -- the writer class ----------------------------------------------------------------------
def test_recorder_round_trip_two_readers(tmp_path):
    with McapRecorder(RecordOptions(directory=tmp_path), parameters=lambda: {'speed_mps': 12.5},
                      serialize=serialize_message) as rec:      # closed on leaving the block
        rec.add_channel('/speed', 'geometry_msgs/msg/TwistStamped',
                        QoS(reliability='best_effort', depth=5).to_metadata())
        rec.add_channel('/x/bands', 'diagnostic_msgs/msg/DiagnosticArray',
                        QoS(durability='transient_local', depth=1).to_metadata())
        rec.add_channel('/x/levels', 'std_msgs/msg/Float64MultiArray',
                        QoS(durability='transient_local', depth=1).to_metadata())
        t = time.time_ns()
        for i in range(25):
            rec.write('/speed', serialize_message(_twist(float(i), i)), t + i * 1000,
                      t + i * 1000 - 7)
            rec.write('/x/bands', _diag(i), t + i * 1000 + 1)
            rec.write('/x/levels', Float64MultiArray(data=[float(i), 2.0 * i]), t + i * 1000 + 2)
    st = rec.status()
    assert st.state == 'closed' and st.messages == 75 and st.dropped == 0
    (path,) = st.files
    assert _finished(path)
    # reader 1: mcap with the mcap-ros2-support decoders
    with open(path, 'rb') as fh:
        reader = make_reader(fh, decoder_factories=[DecoderFactory()])
        assert reader.get_header().profile == 'ros2'
        summary = reader.get_summary()
        chans = {c.topic: c for c in summary.channels.values()}
        assert {s.name for s in summary.schemas.values()} == {
            'geometry_msgs/msg/TwistStamped', 'diagnostic_msgs/msg/DiagnosticArray',
            'std_msgs/msg/Float64MultiArray'}
        assert all(s.encoding == 'ros2msg' for s in summary.schemas.values())
        assert all(c.message_encoding == 'cdr' for c in chans.values())
        q = yaml.safe_load(chans['/x/bands'].metadata['offered_qos_profiles'])
        assert q[0]['durability'] == 'transient_local' and q[0]['depth'] == 1
        assert len(q[0]) == 9 and q[0]['deadline'] == {'sec': 9223372036, 'nsec': 854775807}
        assert chans['/speed'].metadata['topic_type_hash'].startswith('RIHS01_')
        counts = summary.statistics.channel_message_counts
        assert sorted(counts.values()) == [25, 25, 25]
        speeds = [m.twist.linear.x for _, c, _, m in reader.iter_decoded_messages(
            topics=['/speed'])]
        assert speeds == [float(i) for i in range(25)]
        meta = {m.name: m.metadata for m in reader.iter_metadata()}
        assert json.loads(meta['trb_parameters']['json']) == {'speed_mps': 12.5}
        bag = yaml.safe_load(meta['rosbag2']['serialized_metadata'])
        info = bag['rosbag2_bagfile_information']
        assert info['ros_distro'] == 'jazzy' and info['message_count'] == 75
    # reader 2: rosbags' AnyReader (its own CDR and msg parsers)
    with AnyReader([Path(path)]) as ar:
        conns = {c.topic: c for c in ar.connections}
        assert conns['/x/levels'].msgtype == 'std_msgs/msg/Float64MultiArray'
        assert conns['/speed'].msgcount == 25
        got = [ar.deserialize(raw, c.msgtype) for c, _, raw in ar.messages(
            connections=[conns['/x/bands']])]
        assert [g.status[0].values[0].value for g in got] == [str(i) for i in range(25)]
        lv = [ar.deserialize(raw, c.msgtype).data.tolist() for c, _, raw in ar.messages(
            connections=[conns['/x/levels']])]
        assert lv[3] == [3.0, 6.0]


def test_the_metadata_texts_are_those_of_pyyamls_own_emitter():
    # the recorder writes rosbag2's metadata and a QoS list per channel through libyaml
    # (21 ms a file in PyYAML's Python emitter, a 200-section fleet's stop spent seconds
    # there): the texts must be the ones PyYAML's own safe_dump gives
    from trb_ros.recording.mcap import bag_metadata
    from trb_ros.ros.interface import TOPICS
    topics = [(t.name, t.type_name, t.qos.to_metadata(), 5) for t in TOPICS.values()]
    for t in TOPICS.values():
        assert t.qos.to_metadata() == yaml.safe_dump([t.qos.to_dict()],
                                                     sort_keys=False).rstrip('\n')
    text = bag_metadata(path_name='x.mcap', starting_ns=1797853077604263832, duration_ns=7,
                        message_count=3, topics=topics)
    assert text == yaml.safe_dump(yaml.safe_load(text), sort_keys=False)
    assert yaml.__with_libyaml__        # the wheel we install has it: the fast path is taken


def test_retention_deletes_the_oldest_finished_files_first(tmp_path):
    # issue 12: record.max_total_bytes keeps the recorder's files within a budget, the
    # oldest finished first, never the open one, each deletion counted and reported; another
    # section's files in the same directory are not touched
    other = tmp_path / 'trb_other_20260101T000000_0.mcap'
    other.write_bytes(b'x' * 50_000)
    deleted, whys = [], []
    rec = McapRecorder(RecordOptions(directory=tmp_path, prefix='trb_me', max_file_bytes=20_000,
                                     max_total_bytes=60_000, chunk_size=4096),
                       on_delete=lambda path, why: (deleted.append(path), whys.append(why)),
                       serialize=serialize_message)
    rec.add_channel('/x/levels', 'std_msgs/msg/Float64MultiArray',
                    QoS(durability='transient_local', depth=1).to_metadata())
    rng = np.random.default_rng(1)
    t = time.time_ns()
    for i in range(400):                          # incompressible data: about 8 kB a message
        rec.write('/x/levels', Float64MultiArray(data=rng.random(1000).tolist()), t + i)
        if i % 50 == 0:
            time.sleep(0.02)                      # distinct modification times
    rec.close()
    st = rec.status()
    assert st.dropped == 0 and len(st.files) > 8
    left = sorted(tmp_path.glob('trb_me_*.mcap'))
    assert sum(p.stat().st_size for p in left) <= 60_000 + 30_000   # budget + one file
    assert st.deleted == len(deleted) == len(st.files) - len(left) > 0
    # the oldest went first: what is left are the newest files, in order
    assert set(map(str, left)) == set(st.files[-len(left):])
    assert str(deleted[0]) == st.files[0] and st.last_deleted == str(deleted[-1])
    assert other.exists()                         # not this recorder's file
    # each deletion says which limit fired
    assert all(w.startswith('its files held ') and w.endswith(
        'more than max_total_bytes = 60000 B') for w in whys), whys
    # max_age_s: files older than the age go, however small the total
    old = tmp_path / 'trb_me_19990101T000000_0.mcap'
    old.write_bytes(b'y' * 10)
    os.utime(old, (time.time() - 3600, time.time() - 3600))
    rec2 = McapRecorder(RecordOptions(directory=tmp_path, prefix='trb_me', max_age_s=600.0),
                        serialize=serialize_message, on_delete=lambda path,
                        why: whys.append((path.name, why)))
    rec2.add_channel('/x/levels', 'std_msgs/msg/Float64MultiArray', '')
    rec2.write('/x/levels', Float64MultiArray(data=[1.0]), time.time_ns())
    rec2.close()
    assert not old.exists() and rec2.status().deleted == 1
    assert whys[-1] == (old.name, 'it started more than max_age_s = 600 s ago')
    assert all(p.exists() for p in left)          # young files stay


def test_diagnostics_are_recorded_every_period_and_at_every_change(tmp_path):
    # record.diagnostics_period_s = 10: a 1 Hz report is recorded at 0, 10, 20 s, and at 13 s,
    # where a status turns WARN, and at 14 s, where it is OK again
    from trb_ros.ros.settings import NodeSettings
    from trb_ros.ros.recording import Recording
    rec = Recording({'/diagnostics': '/diagnostics'}, lambda: {})
    rec.configure(NodeSettings().replace(**{'record.directory': str(tmp_path),
                                            'record.topics': ('/diagnostics',),
                                            'record.diagnostics_period_s': 10.0}))

    def report(level, message='ok'):
        return DiagnosticArray(status=[DiagnosticStatus(name='/n: health', level=level,
                                                        message=message)])
    due = [t for t in range(25) if rec.diagnostics_due(
        report(DiagnosticStatus.WARN if t == 13 else DiagnosticStatus.OK,
               'holding' if t == 13 else 'ok'), now=100.0 + t)]
    assert due == [0, 10, 13, 14, 24]
    rec.configure(NodeSettings().replace(**{'record.directory': str(tmp_path),
                                            'record.topics': ('/diagnostics',),
                                            'record.diagnostics_period_s': 0.0}))
    assert all(rec.diagnostics_due(report(DiagnosticStatus.OK), now=200.0) for _ in range(3))
    rec.close()


def test_rotation_by_size_and_by_duration(tmp_path):
    rec = McapRecorder(RecordOptions(directory=tmp_path / 'size', max_file_bytes=40_000,
                                     chunk_size=8_000),
                       serialize=serialize_message)
    rec.add_channel('/x/levels', 'std_msgs/msg/Float64MultiArray', QoS().to_metadata())
    t = time.time_ns()
    rng = np.random.default_rng(0)            # incompressible payloads, 3.2 kB each
    for i in range(60):
        rec.write('/x/levels', Float64MultiArray(data=list(rng.standard_normal(400))), t + i)
    rec.close()
    files = rec.status().files
    assert len(files) >= 3
    total = 0
    for f in files:
        assert _finished(f)
        assert os.path.getsize(f) < 40_000 + 20_000
        r = read_messages(f)
        assert not r.truncated
        total += len(r.messages)
        with AnyReader([Path(f)]) as ar:
            assert sum(c.msgcount for c in ar.connections) == len(r.messages)
    assert total == 60
    rec = McapRecorder(RecordOptions(directory=tmp_path / 'time', max_file_duration_s=1.0),
                       serialize=serialize_message)
    rec.add_channel('/speed', 'geometry_msgs/msg/TwistStamped', QoS().to_metadata())
    for i in range(50):                             # log times 0.1 s apart: 5 s in all
        rec.write('/speed', serialize_message(_twist(1.0, i)), t + i * 100_000_000)
    rec.close()
    files = rec.status().files
    assert len(files) == 5
    for f in files:
        r = read_messages(f)
        assert _finished(f) and len(r.messages) == 10
        span = (r.messages[-1].log_time_ns - r.messages[0].log_time_ns) / 1e9
        assert span < 1.0


class _FullDisk:
    """An opener whose files fail with ENOSPC after ``limit`` bytes, until ``healed``."""

    def __init__(self, limit):
        self.limit, self.healed = limit, False

    def __call__(self, path):
        if self.healed:
            return open(path, 'xb')
        outer = self
        f = open(path, 'xb')

        class W:
            def write(self, b):
                if f.tell() + len(b) > outer.limit:
                    raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), str(path))
                return f.write(b)

            def __getattr__(self, name):
                return getattr(f, name)
        return W()


def test_disk_full_reported_and_resumed(tmp_path):
    opener = _FullDisk(limit=3000)
    rec = McapRecorder(RecordOptions(directory=tmp_path, flush_period_s=0.1),
                       opener=opener, serialize=serialize_message)
    rec.add_channel('/x/levels', 'std_msgs/msg/Float64MultiArray', QoS().to_metadata())
    t = time.time_ns()
    rng = np.random.default_rng(1)
    for i in range(20):
        assert rec.write('/x/levels', Float64MultiArray(data=list(rng.standard_normal(300))),
                         t + i)
    deadline = time.monotonic() + 5
    while rec.status().state != 'error' and time.monotonic() < deadline:
        time.sleep(0.02)
    st = rec.status()
    assert st.state == 'error' and 'No space left on device' in st.reason
    opener.healed = True
    time.sleep(1.2)                                 # the recorder retries once a second
    for i in range(5):
        rec.write('/x/levels', Float64MultiArray(data=[1.0]), t + 100 + i)
    deadline = time.monotonic() + 5
    while rec.status().state != 'recording' and time.monotonic() < deadline:
        time.sleep(0.02)
    assert rec.status().state == 'recording'
    rec.close()
    st = rec.status()
    assert st.dropped > 0 and _finished(st.files[-1])
    assert len(read_messages(st.files[-1]).messages) >= 1


def test_an_idle_recorder_makes_no_fsync_and_notices_a_removed_file(tmp_path, monkeypatch):
    # every section of a fleet has a recorder: one fsync per flush period each, written or
    # not, was 200 a second in an idle 200-section fleet
    calls = []
    real = os.fsync
    monkeypatch.setattr(os, 'fsync', lambda fd: (calls.append(time.monotonic()), real(fd)))
    rec = McapRecorder(RecordOptions(directory=tmp_path, flush_period_s=0.05),
                       serialize=serialize_message)
    rec.add_channel('/x/d', 'diagnostic_msgs/msg/DiagnosticArray', QoS().to_metadata())
    assert rec.write('/x/d', _diag(1), time.time_ns())
    deadline = time.monotonic() + 5
    while not calls and time.monotonic() < deadline:
        time.sleep(0.01)
    assert len(calls) == 1                          # the message made durable in a period
    time.sleep(0.5)                                 # ten periods with nothing written
    assert len(calls) == 1
    assert rec.write('/x/d', _diag(2), time.time_ns())
    deadline = time.monotonic() + 5
    while len(calls) < 2 and time.monotonic() < deadline:
        time.sleep(0.01)
    assert len(calls) == 2
    Path(rec.status().file).unlink()                # and while idle, a removal is seen
    deadline = time.monotonic() + 5
    while rec.status().state != 'error' and time.monotonic() < deadline:
        time.sleep(0.01)
    assert rec.status().state == 'error' and 'removed while recording' in rec.status().reason
    rec.close()


def test_killed_writer_loses_at_most_the_flush_period(tmp_path):
    script = textwrap.dedent(f"""
        import sys, time
        from trb_ros.ros.interface import QoS
        from trb_ros.recording.mcap import McapRecorder, RecordOptions
        from std_msgs.msg import Float64MultiArray
        from rclpy.serialization import serialize_message
        rec = McapRecorder(RecordOptions(directory={str(tmp_path)!r}, flush_period_s=0.2),
                           serialize=serialize_message)
        rec.add_channel('/x/levels', 'std_msgs/msg/Float64MultiArray', QoS().to_metadata())
        i = 0
        while True:
            rec.write('/x/levels', Float64MultiArray(data=[float(i)]), time.time_ns())
            i += 1
            if i == 50:
                print('ready', flush=True)
            time.sleep(0.01)
    """)
    p = subprocess.Popen([sys.executable, '-c', script], stdout=subprocess.PIPE, text=True)
    assert p.stdout.readline().strip() == 'ready'
    time.sleep(1.5)
    p.send_signal(signal.SIGKILL)
    p.wait()
    t_kill = time.time_ns()
    (f,) = list(tmp_path.glob('*.mcap'))
    assert not _finished(f)
    r = read_messages(f)
    assert r.truncated and len(r.messages) > 50
    values = list(r.messages)
    loss_s = (t_kill - values[-1].log_time_ns) / 1e9
    assert loss_s < 0.2 + 0.5                       # flush period plus scheduling slack


# -- files made by the running node ---------------------------------------------------------
@pytest.fixture
def recorded(ros, tmp_path):
    """Record a short session in-process; return (files, bands, speeds sent, third octaves)."""
    node = start_node(ros, tmp_path / 'rec', **{
        'diagnostics.period_s': 0.2})
    probe = ros.node('probe')
    bands, octaves = [], []
    probe.create_subscription(DiagnosticArray, '/trb_spectra/bands', bands.append,
                              EVERY.profile())
    probe.create_subscription(Float64MultiArray, '/trb_spectra/third_octave', octaves.append,
                              EVERY.profile())

    def answered(sec):
        """Tell whether the last bands and third octaves answer the input stamped ``sec``."""
        return (bands and octaves and bands[-1].header.stamp.sec == sec and
                conv.third_octave_from_message(octaves[-1]).stamp ==
                conv.bands_from_message(bands[-1]).stamp)
    sp = probe.create_publisher(TwistStamped, 'speed', 10)
    fp = probe.create_publisher(DiagnosticArray, 'fastener_params', 10)
    rp = probe.create_publisher(DiagnosticArray, 'roughness', 10)
    assert ros.spin_until(lambda: bands and sp.get_subscription_count() and
                          fp.get_subscription_count() and rp.get_subscription_count(), 30)
    sent = []
    for i, v in enumerate((12.0, 16.0, 20.0)):
        m = _twist(v, 500 + i)
        sp.publish(m)
        sent.append(m)
        assert ros.spin_until(lambda: answered(500 + i), 60)
    f = DiagnosticArray(status=[DiagnosticStatus(name='pads', values=[
        KeyValue(key='stiffness_n_per_m', value='3.3e7')])])
    f.header.stamp.sec = 600
    fp.publish(f)                   # new pads: the pad stage and the spectra recompute
    assert ros.spin_until(lambda: answered(600), 60)
    from builtin_interfaces.msg import Time
    rp.publish(conv.roughness_message([0.4, 0.1, 0.03], [14.0, 5.0, -4.0], stamp=Time(sec=700)))
    assert ros.spin_until(lambda: answered(700), 60)
    ros.spin_for(0.5)
    ros.executor.remove_node(node)
    ros.nodes.remove(node)
    node.destroy_node()                                    # finishes the file
    files = sorted((tmp_path / 'rec').glob('*.mcap'))
    return files, bands, sent, octaves


def test_node_recording_read_by_two_readers(recorded):
    files, bands, sent, _ = recorded
    assert len(files) == 1 and _finished(files[0])
    with open(files[0], 'rb') as fh:
        reader = make_reader(fh, decoder_factories=[DecoderFactory()])
        summary = reader.get_summary()
        chans = {c.topic: c for c in summary.channels.values()}
        types = {c.topic: summary.schemas[c.schema_id].name for c in chans.values()}
        assert types == {'/speed': 'geometry_msgs/msg/TwistStamped',
                         '/fastener_params': 'diagnostic_msgs/msg/DiagnosticArray',
                         '/roughness': 'diagnostic_msgs/msg/DiagnosticArray',
                         '/trb_spectra/bands': 'diagnostic_msgs/msg/DiagnosticArray',
                         '/trb_spectra/band_levels': 'std_msgs/msg/Float64MultiArray',
                         '/trb_spectra/third_octave': 'std_msgs/msg/Float64MultiArray',
                         '/trb_spectra/spectra': 'std_msgs/msg/Float64MultiArray',
                         '/diagnostics': 'diagnostic_msgs/msg/DiagnosticArray',
                         '/parameter_events': 'rcl_interfaces/msg/ParameterEvent'}
        for t in ('/trb_spectra/bands', '/trb_spectra/spectra'):
            q = yaml.safe_load(chans[t].metadata['offered_qos_profiles'])[0]
            assert (q['reliability'], q['durability'], q['depth']) == (
                'reliable', 'transient_local', 1)
        q = yaml.safe_load(chans['/speed'].metadata['offered_qos_profiles'])[0]
        assert q['reliability'] == 'best_effort'
        counts = {summary.channels[i].topic: n
                  for i, n in summary.statistics.channel_message_counts.items()}
        assert counts['/speed'] == 3 and counts['/fastener_params'] == 1
        assert counts['/trb_spectra/bands'] == len(bands) == 6
        # spectra: the first, and at each model change (pads at 600, roughness at 700), not
        # at the speed-only recomputes within record.spectra_period_s (60 s)
        assert counts['/trb_spectra/spectra'] == 3
        from trb_ros.ros.messages import spectra_from_message
        stamps = [spectra_from_message(deserialize_message(m.data, Float64MultiArray)).stamp
                  for m in read_messages(files[0]).messages
                  if m.topic == '/trb_spectra/spectra']
        assert [x.split('.')[0] for x in stamps[1:]] == ['600', '700']
        dec = {}
        for _, c, _, m in reader.iter_decoded_messages():
            dec.setdefault(c.topic, []).append(m)
    # decoded inputs equal what was sent, decoded outputs equal what was published
    assert [(m.header.stamp.sec, m.twist.linear.x) for m in dec['/speed']] == \
        [(m.header.stamp.sec, m.twist.linear.x) for m in sent]
    rec_bands = [[(s.name, [(kv.key, kv.value) for kv in s.values]) for s in m.status]
                 for m in dec['/trb_spectra/bands']]
    pub_bands = [[(s.name, [(kv.key, kv.value) for kv in s.values]) for s in m.status]
                 for m in bands]
    assert rec_bands == pub_bands
    changed = [p.name for e in dec['/parameter_events'] if e.node == '/trb_spectra'
               for p in e.changed_parameters]
    assert 'fastener.stiffness_n_per_m' in changed
    with AnyReader([files[0]]) as ar:
        conns = {c.topic: c for c in ar.connections}
        assert conns['/trb_spectra/bands'].msgcount == len(bands)
        got = [ar.deserialize(raw, c.msgtype) for c, _, raw in ar.messages(
            connections=[conns['/trb_spectra/bands']])]
        assert [[(s.name, [(kv.key, kv.value) for kv in s.values]) for s in g.status]
                for g in got] == pub_bands


@pytest.mark.slow
def test_review_summary_recompute_csv_plot(recorded, tmp_path):
    files, bands, _, _ = recorded
    out_csv, out_png = tmp_path / 'bands.csv', tmp_path / 'bands.png'
    r = _run('review', files[0], '--recompute', '--csv', out_csv, '--plot', out_png)
    assert r.returncode == 0, r.stderr
    assert 'speeds seen on the input: 3 messages, 12.000 - 20.000 m/s' in r.stdout
    assert 'K0 = 3.3e+07 N/m' in r.stdout
    assert '-> agreement' in r.stdout
    # the CSV round-trips: same numbers as the published bands
    rows = list(csv.DictReader(out_csv.open()))
    assert len(rows) == 10 * len(bands)
    last = bands[-1]
    for st in last.status:
        _, model, comp = st.name.split('/')
        row = [x for x in rows if x['stamp'] == f'{last.header.stamp.sec}.'
               f'{last.header.stamp.nanosec:09d}' and x['model'] == model
               and x['component'] == comp][0]
        vals = {kv.key: kv.value for kv in st.values}
        for k in ('low_rms_m_s2', 'high_peak_hz', 'medium_level_db'):
            assert float(row[k]) == float(vals[k])
    from matplotlib.image import imread
    img = imread(out_png)
    assert img.shape[0] > 1000 and img.shape[1] > 800 and img[..., :3].std() > 0.05


@pytest.mark.slow
def test_vlz_and_third_octaves_agree_everywhere(recorded, tmp_path):
    # the last recompute (K0 = 3.3e7 N/m at 20 m/s, the measured roughness) as trb-spectra
    # --json, the live topics, the recording and trb-review --csv give it: the same numbers,
    # to 1e-12
    files, bands, _, octaves = recorded
    out = tmp_path / 'case.json'
    r = _run('spectra', '--params', CONFIG, '--set', 'speed_mps=20.0', '--set',
             'fastener.stiffness_n_per_m=3.3e7', '--set',
             'excitation.measured_wavelength_m=[0.4, 0.1, 0.03]', '--set',
             'excitation.measured_level_db=[14.0, 5.0, -4.0]', '--json', out)
    assert r.returncode == 0, r.stderr
    js = json.loads(out.read_text())
    live = conv.bands_from_message(bands[-1])
    live_t = conv.third_octave_from_message(octaves[-1])
    assert live_t.nominal_hz.tolist() == js['third_octave']['nominal_hz']
    rec = read_messages(files[0])
    from rclpy.serialization import deserialize_message
    rec_t = [conv.third_octave_from_message(deserialize_message(m.data, Float64MultiArray))
             for m in rec.messages if m.topic == '/trb_spectra/third_octave']
    rec_b = [conv.bands_from_message(deserialize_message(m.data, DiagnosticArray))
             for m in rec.messages if m.topic == '/trb_spectra/bands']
    # one third-octave message a recompute, recorded as published: the same stamps in turn
    assert [t.stamp for t in rec_t] == [b.stamp for b in rec_b]
    assert rec_b[-1].stamp == live.stamp and rec_t[-1].stamp == live_t.stamp
    csv_out = tmp_path / 'b.csv'
    assert _run('review', files[0], '--csv', csv_out).returncode == 0
    rows = [x for x in csv.DictReader(csv_out.open()) if x['stamp'] == live.stamp]
    for i, m in enumerate(('CS', 'FDS')):
        for j, c in enumerate(('car_body', 'bogie', 'wheelset', 'rail', 'bridge')):
            want = np.array(js['third_octave']['rms_m_s2'][m][c])
            for got in (live_t.rms_m_s2[i, j], rec_t[-1].rms_m_s2[i, j]):
                np.testing.assert_allclose(got, want, rtol=1e-12, atol=0)
            np.testing.assert_allclose(live_t.level_db[i, j],
                                       js['third_octave']['level_db'][m][c], rtol=1e-12)
            row = [x for x in rows if (x['model'], x['component']) == (m, c)][0]
            for k in ('vlz_max_db', 'vlz_db', 'wk_rms_m_s2'):
                want = js['weighted'][m][c][k]
                for got in (live.values[(m, c)][k], rec_b[-1].values[(m, c)][k],
                            float(row[k])):
                    assert got == pytest.approx(want, rel=1e-12, abs=0)
    # the review text shows VLz over time
    r = _run('review', files[0])
    assert 'VLz over time' in r.stdout


def _with_parameter_record(src, path, text):
    """Write ``src``'s messages into ``path`` with ``text`` as its trb_parameters record."""
    from mcap.writer import Writer
    with open(path, 'wb') as fh:
        w = Writer(fh)
        w.start(profile='ros2')
        w.add_metadata('trb_parameters', {'json': text})
        ids = {}
        for m in src.messages:
            if m.topic not in ids:
                sid = w.register_schema(m.type_name, 'ros2msg', b'')
                ids[m.topic] = w.register_channel(m.topic, 'cdr', sid,
                                                  {'offered_qos_profiles': m.qos})
            w.add_message(ids[m.topic], m.log_time_ns, m.data, m.publish_time_ns)
        w.finish()
    return path


def test_review_detects_disagreement(recorded, tmp_path):
    # a recording whose parameter record lies about the case: recompute must disagree
    files, _, _, _ = recorded
    src = read_messages(files[0])
    meta = json.loads(src.metadata['trb_parameters']['json'])
    meta['bridge.span_m'] = 25.0
    meta['vehicle.position_m'] = 12.5
    meta['analysis.output_position_m'] = 12.5
    bad = _with_parameter_record(src, tmp_path / 'lie.mcap', json.dumps(meta))
    r = _run('review', bad, '--recompute')
    assert r.returncode == 1 and 'DISAGREEMENT' in r.stdout


@pytest.mark.parametrize('text', ['not json {', '[1, 2]', '"a string"'])
def test_a_crafted_parameter_record_is_one_line_for_review_and_replay(
        recorded, tmp_path, text):
    # found reading the change: review (and --foxglove) ended in a JSONDecodeError traceback
    files, _, _, _ = recorded
    bad = _with_parameter_record(read_messages(files[0]), tmp_path / 'crafted.mcap', text)
    for tool, *args in (('review', bad), ('review', bad, '--foxglove', tmp_path / 'f.mcap'),
                        ('replay', bad, '--wait', '0')):
        r = _run(tool, *args)
        lines = r.stderr.strip().splitlines()
        assert r.returncode == 2 and 'Traceback' not in r.stderr, (tool, r.stderr[-2000:])
        assert lines[-1].startswith(f'trb-{tool}: error: ') and lines[-1].endswith(
            "its trb_parameters record is not a JSON object of the node's parameters"), lines
    assert not (tmp_path / 'f.mcap').exists()


@pytest.mark.slow
def test_replay_round_trip(tmp_path, ros):
    # every result of a recording is made again by a fresh node fed from it: those of
    # speed, fastener and roughness messages, and those of parameter-service calls (before:
    # 7 of 11, the recorded /parameter_events were not replayed)
    from builtin_interfaces.msg import Time
    from rclpy.parameter_client import AsyncParameterClient
    from trb_ros.ros.messages import roughness_message
    # 1. record a session from a node in its own process
    rec_a = tmp_path / 'a'
    log_a = open(tmp_path / 'node_a.log', 'w+')
    node_a = subprocess.Popen([str(NODE_EXE), '--ros-args', '--params-file', str(CONFIG),
                               '-p', f'record.directory:={rec_a}'], stderr=log_a, text=True)
    probe = ros.node('feeder')
    seen = []
    probe.create_subscription(DiagnosticArray, '/trb_spectra/bands', seen.append,
                              EVERY.profile())      # a count of the answers: drop none
    sp = probe.create_publisher(TwistStamped, 'speed', 10)
    fp = probe.create_publisher(DiagnosticArray, 'fastener_params', 10)
    rp = probe.create_publisher(DiagnosticArray, 'roughness', 10)
    client = AsyncParameterClient(probe, '/trb_spectra')

    def answered(n):
        assert ros.spin_until(lambda: len(seen) == n, 30), len(seen)
        ros.spin_for(1.0)       # gaps the replay keeps: the node coalesces closer inputs

    def set_by_service(*params):
        future = client.set_parameters_atomically(list(params))
        assert ros.spin_until(future.done, 15) and future.result().result.successful
    try:
        assert ros.spin_until(lambda: seen and sp.get_subscription_count() and
                              fp.get_subscription_count() and rp.get_subscription_count()
                              and client.services_are_ready(), 30)
        answered(1)                                                   # start-up
        for i, v in enumerate((11.0, 17.5)):
            sp.publish(_twist(v, 700 + i))
            answered(2 + i)
        f = DiagnosticArray(status=[DiagnosticStatus(name='pads', values=[
            KeyValue(key='stiffness_n_per_m', value='2.8e7'), KeyValue(key='slope',
                                                                       value='0.17')])])
        f.header.stamp.sec = 800
        fp.publish(f)
        answered(4)
        rp.publish(roughness_message([0.4, 0.1, 0.03], [14.0, 5.0, -4.0], stamp=Time(sec=801)))
        answered(5)
        set_by_service(Parameter('fastener.loss_factor', value=0.3))
        answered(6)
        sp.publish(_twist(23.0, 802))
        answered(7)
        set_by_service(Parameter('fastener.slope', value=0.12),
                       Parameter('fastener.stiffness_n_per_m', value=5.0e+7))
        answered(8)
        sp.publish(_twist(14.0, 803))
        answered(9)
    finally:
        node_a.send_signal(signal.SIGTERM)
        code = node_a.wait(20)
        log_a.seek(0)
        assert code == 0, log_a.read()[-3000:]
    (file_a,) = list(rec_a.glob('*.mcap'))
    assert _finished(file_a)
    recorded = [deserialize_message(m.data, DiagnosticArray)
                for m in read_messages(file_a).messages if m.topic == '/trb_spectra/bands']
    assert len(recorded) == 9
    # 2. a fresh node fed from the recording makes every recorded result again
    seen.clear()
    ready = []                  # node B's start-up is over once its eigen solution is built
    probe.create_subscription(DiagnosticArray, '/diagnostics', lambda m: ready.extend(
        st for st in m.status if st.name == '/trb_spectra: health' and any(
            kv.key == 'eigen_solver_state' and kv.value == 'ready' for kv in st.values)), 10)
    node_b = subprocess.Popen([str(NODE_EXE), '--ros-args', '--params-file', str(CONFIG),
                               '-p', 'record.enabled:=false'],
                              stderr=open(tmp_path / 'node_b.log', 'w'), text=True)
    try:
        assert ros.spin_until(lambda: seen and ready, 120)
        replay = subprocess.Popen([sys.executable, '-m', 'trb_ros.cli.replay', str(file_a),
                                   '--topics', '/speed', '/fastener_params', '/roughness',
                                   '--rate', '1'],
                                  stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        done = ros.spin_until(lambda: replay.poll() is not None and len(seen) >= 9, 90)
        if not done and replay.poll() is None:
            replay.kill()
        out, err = replay.communicate()
        assert done, (f'{len(seen)} of 9 results; replay exit {replay.returncode}; '
                      f'{out[-1000:]} {err[-2000:]}')
        assert replay.returncode == 0, err
        assert 'deprecated' not in err, err              # rcl's remap-syntax warning
        # 4 speeds, 1 fastener, 1 roughness; 2 service calls; the 2 changes the node made
        # from its fastener and roughness messages are left to those messages
        assert ('trb-replay: 6 messages on 3 topics and 2 parameter sets in' in out
                and '(2 recorded parameter changes left to the inputs' in out), out
        ros.spin_for(1.0)
    finally:
        node_b.send_signal(signal.SIGTERM)
        node_b.wait(20)
    assert len(seen) == len(recorded)
    for old, new in zip(recorded, seen):
        for s_old, s_new in zip(old.status, new.status, strict=True):
            assert s_old.name == s_new.name
            for a, b in zip(s_old.values, s_new.values, strict=True):
                assert a.key == b.key
                if a.key != 'pad_model':
                    assert float(b.value) == pytest.approx(float(a.value), rel=1e-12)
                else:
                    assert a.value == b.value


@pytest.mark.slow
def test_replay_keeps_latched_topics_latched(tmp_path, ros, recorded):
    files, bands, _, _ = recorded
    replay = subprocess.Popen([sys.executable, '-m', 'trb_ros.cli.replay', str(files[0]),
                               '--topics', '/trb_spectra/bands', '--remap',
                               '/trb_spectra/bands:=/replayed/bands', '--rate', '20',
                               '--linger', '6'], stdout=subprocess.PIPE,
                              stderr=subprocess.PIPE, text=True)
    try:
        time.sleep(3.0)                 # join late: the last message must still come
        probe = ros.node('late')
        got = []
        probe.create_subscription(DiagnosticArray, '/replayed/bands', got.append,
                                  LATCHED.profile())
        assert ros.spin_until(lambda: got, 10)
        assert got[-1].header.stamp == bands[-1].header.stamp
    finally:
        replay.wait(30)


def test_replay_waits_only_for_the_inputs_of_a_node_and_says_how_far_it_got(recorded):
    # issue 33: a replay of /diagnostics waited 10 s for a subscriber nobody needs, then
    # printed nothing while it ran
    files, _, _, _ = recorded
    rec = read_messages(files[0])
    times = [m.log_time_ns for m in rec.messages if m.topic == '/diagnostics']
    span_s = (times[-1] - times[0]) / 1e9
    rate = span_s / 7.0                          # about 7 s of replay: at least one report
    t0 = time.monotonic()
    r = subprocess.run([sys.executable, '-m', 'trb_ros.cli.replay', str(files[0]), '--topics',
                        '/diagnostics', '--rate', f'{rate:.6g}', '--linger', '0', '--wait', '30'],
                       capture_output=True, text=True, timeout=120)
    took = time.monotonic() - t0
    assert r.returncode == 0, r.stderr
    lines = r.stderr.strip().splitlines()
    assert lines[0].startswith(f'trb-replay: {len(times)} messages on 1 topics')
    assert any(re.fullmatch(r'trb-replay: \d+/\d+ sent, [\d.]+ of [\d.]+ s of the recording', x)
               for x in lines), lines
    assert not [x for x in lines if 'no subscriber' in x]
    assert took < 30, took                        # it did not wait the 30 s for a listener


# -- SIGTERM, SIGKILL and faults of the node --------------------------------------------------
def _node_proc(tmp_path, *extra):
    log = open(tmp_path.parent / f'{tmp_path.name}.log', 'w+')
    p = subprocess.Popen([str(NODE_EXE), '--ros-args', '--params-file', str(CONFIG),
                          '-p', f'record.directory:={tmp_path}', *extra], stderr=log, text=True)
    p.log = log
    return p


def _wait_for_file(tmp_path, timeout=30):
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        files = list(Path(tmp_path).glob('*.mcap'))
        if files and files[0].stat().st_size > 2000:
            return files
        time.sleep(0.1)
    raise AssertionError('no recording appeared')


@pytest.mark.slow
def test_sigterm_finishes_the_file(tmp_path):
    p = _node_proc(tmp_path)
    _wait_for_file(tmp_path)
    time.sleep(1.5)
    p.send_signal(signal.SIGTERM)
    code = p.wait(20)
    p.log.seek(0)
    assert code == 0, p.log.read()[-3000:]
    (f,) = list(tmp_path.glob('*.mcap'))
    assert _finished(f) and not read_messages(f).truncated


def _wait_for_recorded(path, topic, timeout=60):
    # the complete chunks of a file still being written, read as a cut file
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        try:
            if any(m.topic == topic for m in read_messages(path).messages):
                return
        except RecordingError:          # no complete chunk yet
            pass
        time.sleep(0.2)
    raise AssertionError(f'{topic} was not recorded within {timeout} s')


@pytest.mark.slow
def test_sigkill_leaves_recoverable_chunks(tmp_path):
    # /diagnostics every 0.1 s, each one recorded: a steady stream up to the kill
    p = _node_proc(tmp_path, '-p', 'record.flush_period_s:=0.2',
                   '-p', 'diagnostics.period_s:=0.1', '-p', 'record.diagnostics_period_s:=0.0')
    (f,) = _wait_for_file(tmp_path)
    _wait_for_recorded(f, '/trb_spectra/bands')      # the start-up results are in the file
    time.sleep(1.0)
    p.send_signal(signal.SIGKILL)
    p.wait(20)
    t_kill = time.time_ns()
    (f,) = list(tmp_path.glob('*.mcap'))
    assert not _finished(f)
    r = read_messages(f)
    assert r.truncated
    topics = {m.topic for m in r.messages}
    assert {'/trb_spectra/bands', '/diagnostics'} <= topics
    assert (t_kill - r.messages[-1].log_time_ns) / 1e9 < 0.2 + 0.6
    review = _run('review', f)
    assert review.returncode == 0 and 'was not finished (cut)' in review.stdout


def _recorder_health(probe_msgs):
    for d in reversed(probe_msgs):
        for s in d.status:
            if s.name == '/trb_spectra: recorder':
                return s
    return None


@pytest.mark.slow
@pytest.mark.parametrize('fault', ['unwritable directory', 'directory removed', 'disk full'])
def test_recorder_faults_keep_the_node_computing(ros, tmp_path, fault):
    target = tmp_path / 'rec'
    if fault == 'unwritable directory':
        target = tmp_path / 'a_file'
        target.write_text('not a directory')
    node = start_node(ros, target, **{
        'record.flush_period_s': 0.1,
        'diagnostics.period_s': 0.1})
    probe = ros.node('probe')
    diag, bands = [], []
    probe.create_subscription(DiagnosticArray, '/diagnostics', diag.append, 10)
    probe.create_subscription(DiagnosticArray, '/trb_spectra/bands', bands.append,
                              LATCHED.profile())
    sp = probe.create_publisher(TwistStamped, 'speed', 10)
    assert ros.spin_until(lambda: bands and sp.get_subscription_count(), 30)
    if fault == 'directory removed':
        assert ros.spin_until(lambda: node.recorder.status().state == 'recording', 10)
        import shutil
        shutil.rmtree(target)
    elif fault == 'disk full':
        assert ros.spin_until(lambda: node.recorder.status().state == 'recording', 10)
        full = _FullDisk(limit=0)
        node.recorder._opener = full
        os.remove(node.recorder.status().file)   # force a new file (on the full disk)
    assert ros.spin_until(lambda: _recorder_health(diag) is not None and
                          _recorder_health(diag).level == DiagnosticStatus.ERROR, 15)
    msg = _recorder_health(diag).message
    expect = {'unwritable directory': 'Not a directory', 'directory removed': 'removed',
              'disk full': 'No space left on device'}[fault]
    stamps = iter(range(2000, 3000))

    def fed_until(condition, timeout_s=15):
        # a monitoring feed goes on: a speed every 0.25 s gives the recorder something to
        # write after its 1 s retry wait (else the next record is /diagnostics', 10 s later)
        end = time.monotonic() + timeout_s
        while time.monotonic() < end:
            sp.publish(_twist(20.0, next(stamps)))
            if ros.spin_until(condition, 0.25):
                return True
        return condition()
    if fault == 'disk full':
        # the file was removed first (like the directory case), then the new file fails
        assert fed_until(lambda: 'No space left' in _recorder_health(diag).message)
    else:
        assert expect in msg, msg
    # the node keeps computing and publishing
    sp.publish(_twist(19.0, 900))
    assert ros.spin_until(lambda: bands[-1].header.stamp.sec == 900, 15)
    # ... and resumes recording when it can
    if fault == 'unwritable directory':
        target.unlink()
    elif fault == 'disk full':
        full.healed = True
    sp.publish(_twist(21.0, 901))
    assert ros.spin_until(lambda: bands[-1].header.stamp.sec == 901, 15)
    assert fed_until(lambda: _recorder_health(diag).level == DiagnosticStatus.OK and
                     'recording to' in _recorder_health(diag).message)


# -- review / replay on bad files ------------------------------------------------------------
@pytest.mark.parametrize('tool', ['review', 'replay'])
def test_tools_on_bad_files(tool, tmp_path):
    text = tmp_path / 'notes.mcap'
    text.write_text('hello')
    foreign = tmp_path / 'foreign.mcap'
    rec = McapRecorder(RecordOptions(directory=tmp_path / 'f'), serialize=serialize_message)
    rec.add_channel('/chatter', 'std_msgs/msg/Float64MultiArray', QoS().to_metadata())
    rec.write('/chatter', Float64MultiArray(data=[1.0]), time.time_ns())
    rec.close()
    os.replace(rec.status().files[0], foreign)
    cases = [(tmp_path / 'missing.mcap', 'no such file'), (text, 'not an MCAP file')]
    if tool == 'review':
        cases.append((foreign, 'no trb_spectra bands topic in the recording'))
    else:
        cases.append((foreign, None))
    for path, message in cases:
        args = [path] if tool == 'review' else [path, '--topics', '/speed']
        r = _run(tool, *args)
        assert r.returncode == 2, (path, r.stdout, r.stderr)
        line = r.stderr.strip()
        assert '\n' not in line and 'Traceback' not in line
        assert line.startswith(f'trb-{tool}: error: ')
        if message:
            assert message in line
        else:
            assert 'topic /speed is not in the recording' in line


def test_truncated_files(tmp_path, recorded):
    files, bands, _, _ = recorded
    data = files[0].read_bytes()
    cut = tmp_path / 'cut.mcap'
    cut.write_bytes(data[: len(data) * 2 // 3])      # cut after some complete chunks
    r = _run('review', cut)
    assert r.returncode == 0, r.stderr
    assert 'was not finished (cut)' in r.stdout
    stub = tmp_path / 'stub.mcap'
    stub.write_bytes(data[:60])                       # cut inside the first records
    for tool, args in (('review', [stub]), ('replay', [stub, '--topics', '/speed'])):
        r = _run(tool, *args)
        assert r.returncode == 2
        line = r.stderr.strip()
        assert '\n' not in line and 'Traceback' not in line
        assert line.startswith(f'trb-{tool}: error: {stub}: truncated before its first '
                               'complete chunk')


def test_node_rotates_files_by_duration(ros, tmp_path):
    node = start_node(ros, tmp_path, **{
        'record.max_file_duration_s': 1.0,
        'diagnostics.period_s': 0.1, 'record.diagnostics_period_s': 0.0})
    ros.spin_for(3.5)
    ros.executor.remove_node(node)
    ros.nodes.remove(node)
    node.destroy_node()
    files = sorted(tmp_path.glob('*.mcap'))
    assert len(files) >= 3
    for f in files:
        assert _finished(f)
        r = read_messages(f)
        span = (r.messages[-1].log_time_ns - r.messages[0].log_time_ns) / 1e9
        assert span < 1.0 and 'trb_parameters' in r.metadata


@pytest.mark.slow
def _review_here(capsys, *args):
    """
    Run trb-review's entry point in this process; give (status, stdout, stderr).

    What the console script runs, without a new interpreter each time: an exception that is
    not a user error leaves ``main`` (the test fails with it, as a traceback would show).
    """
    from trb_ros.cli import review
    capsys.readouterr()
    code = review.main([str(a) for a in args])
    out, err = capsys.readouterr()
    return code, out, err


def test_corrupted_recordings_in_review_and_replay(recorded, tmp_path, capsys):
    # seeded bit flips and truncations of a node recording: trb-review and trb-replay give a
    # warning (exit 0) or one line (exit 2), never a traceback, and every flip is detected
    files, _, _, _ = recorded
    good = files[0].read_bytes()
    rng = np.random.default_rng(9)
    cases = []
    for k in range(10):
        b = bytearray(good)
        j = int(rng.integers(8, len(b) - 8))
        b[j] ^= 1 << int(rng.integers(0, 8))
        cases.append((f'flip{k}', bytes(b), True))
    for frac in (0.1, 0.5, 0.9, 0.999):
        cases.append((f'cut{frac}', good[:int(len(good) * frac)], False))
    for name, data, flipped in cases:
        f = tmp_path / f'{name}.mcap'
        f.write_bytes(data)
        code, out, err = _review_here(capsys, f)
        assert code in (0, 2), (name, code, err[-1000:])
        if code == 2:
            lines = err.strip().splitlines()
            assert len(lines) == 1 and lines[0].startswith('trb-review: error: '), err
        elif flipped:
            assert 'warning:' in out, (name, out[:2000])     # detected, not silent
    # several files, one of them bad: each reported, the good one read
    bad = tmp_path / 'garbage.mcap'
    bad.write_bytes(b'\x89MCAP0\r\n' + bytes(200))
    code, out, err = _review_here(capsys, bad, files[0])
    assert code == 0, err
    assert f'warning: skipped: {bad}' in out and 'band RMS over time' in out
    # the console script itself on a damaged file (its way out, no traceback)
    r = _run('review', tmp_path / 'flip0.mcap')
    assert 'Traceback' not in r.stderr + r.stdout and r.returncode in (0, 2), r.stderr[-2000:]
    # replay of a damaged file: warnings and a clean exit, or one line
    for name, data, _ in cases[:1] + cases[-2:]:
        f = tmp_path / f'{name}.mcap'
        r = _run('replay', f, '--topics', '/speed', '--wait', '0', '--linger', '0',
                 '--rate', '100')
        assert 'Traceback' not in r.stderr, (name, r.stderr[-2000:])
        assert r.returncode in (0, 2), (name, r.returncode, r.stderr[-1000:])


@pytest.mark.slow
def test_a_full_disk_leaves_no_empty_files(tmp_path):
    # every retry (once a second) opens a file that cannot take even its header: none stays
    full, opened = _FullDisk(limit=0), []

    def opener(path):
        opened.append(path)
        return full(path)
    rec = McapRecorder(RecordOptions(directory=tmp_path, flush_period_s=0.1),
                       opener=opener, serialize=serialize_message)
    rec.add_channel('/x/levels', 'std_msgs/msg/Float64MultiArray', QoS().to_metadata())
    end = time.monotonic() + 3.5
    i = 0
    while time.monotonic() < end:
        rec.write('/x/levels', Float64MultiArray(data=[float(i)]), time.time_ns())
        i += 1
        time.sleep(0.05)
    st = rec.status()
    assert st.state == 'error' and 'No space left on device' in st.reason
    assert len(opened) >= 3 and st.dropped > 0        # it retried, and counted the loss
    assert list(tmp_path.glob('*.mcap')) == []        # and left nothing behind
    full.healed = True
    deadline = time.monotonic() + 10
    while rec.status().state != 'recording' and time.monotonic() < deadline:
        rec.write('/x/levels', Float64MultiArray(data=[1.0]), time.time_ns())
        time.sleep(0.05)
    rec.close()
    files = list(tmp_path.glob('*.mcap'))
    assert len(files) == 1 and _finished(files[0])


def test_only_the_nodes_own_parameter_events_are_recorded(ros, tmp_path):
    from rcl_interfaces.msg import ParameterEvent
    node = start_node(ros, tmp_path / 'rec')
    other = ros.node('other_node')
    other.declare_parameter('gain', 1.0)
    spoof = other.create_publisher(ParameterEvent, '/parameter_events', 10)
    raw = other.create_publisher(TwistStamped, '/parameter_events_raw_dummy', 10)
    assert ros.spin_until(lambda: node.last_result is not None and
                          spoof.get_subscription_count() > 0, 30)
    other.set_parameters([Parameter('gain', value=2.0)])          # a foreign event
    spoof.publish(ParameterEvent(node='/somewhere/else'))          # a spoofed one
    spoof.publish(b'\x00\x01\x00\x00' + bytes(40))                  # 44 garbage bytes
    r = node.set_parameters([Parameter('fastener.slope', value=0.2)])[0]
    assert r.successful
    ros.spin_for(1.0)
    del raw
    ros.executor.remove_node(node)
    ros.nodes.remove(node)
    node.destroy_node()
    (f,) = list((tmp_path / 'rec').glob('*.mcap'))
    from rclpy.serialization import deserialize_message
    events = [deserialize_message(m.data, ParameterEvent)
              for m in read_messages(f).messages if m.topic == '/parameter_events']
    assert events and {e.node for e in events} == {'/trb_spectra'}
    assert any(p.name == 'fastener.slope' for e in events for p in e.changed_parameters)


def test_record_directory_is_read_only_after_start_up(ros, tmp_path):
    node = start_node(ros, tmp_path / 'rec')
    r = node.set_parameters([Parameter('record.directory', value='/etc')])[0]
    assert not r.successful and 'record.directory is read-only after start-up' in r.reason
    assert node.get_parameter('record.directory').value == str(tmp_path / 'rec')
    assert node.health.rejected == 1


@pytest.mark.slow
def test_six_coach_train_live_recorded_and_recomputed(ros, tmp_path):
    # issue 11: a train of 6 coaches on the live node (the sweep solver and a 0.5 Hz grid to
    # keep the test short), its bands equal to the core's, recorded, and trb-review
    # --recompute agreeing with the recording
    from trb_ros.model import compute_spectra, TRBParameters
    case = {'vehicle.coaches': 6, 'bridge.approach_length_m': 55.0, 'analysis.coach': 3,
            'excitation.track_irregularity': 'german_low',
            'analysis.df_hz': 0.5, 'analysis.f_min_hz': 2.0,
            'analysis.band_edges_hz': [2.0, 10.0, 60.0, 200.0]}
    node = start_node(ros, tmp_path / 'rec', **{
        'model.pad_solver': 'sweep',
        **case})
    probe = ros.node('probe')
    bands = []
    probe.create_subscription(DiagnosticArray, '/trb_spectra/bands', bands.append,
                              LATCHED.profile())
    sp = probe.create_publisher(TwistStamped, 'speed', 10)
    assert ros.spin_until(lambda: bands and sp.get_subscription_count(), 60)
    sp.publish(_twist(15.0, 900))
    assert ros.spin_until(lambda: bands[-1].header.stamp.sec == 900, 30)
    live = {st.name: {kv.key: kv.value for kv in st.values} for st in bands[-1].status}
    ref = compute_spectra(TRBParameters().replace(**case, speed_mps=15.0))
    for m in ('CS', 'FDS'):
        for c in ('car_body', 'wheelset', 'rail'):
            v = live[f'trb_spectra/{m}/{c}']
            for b in ('low', 'medium', 'high'):
                assert float(v[f'{b}_rms_m_s2']) == pytest.approx(
                    ref.band(m, c, b)['rms_m_s2'], rel=1e-9)
    ros.spin_for(0.3)
    ros.executor.remove_node(node)
    ros.nodes.remove(node)
    node.destroy_node()                                    # finishes the file
    (f,) = sorted((tmp_path / 'rec').glob('*.mcap'))
    r = _run('review', f, '--recompute')
    assert r.returncode == 0, r.stderr
    assert '-> agreement' in r.stdout and 'DISAGREEMENT' not in r.stdout


def test_node_retention_counts_deletions_in_diagnostics(ros, tmp_path):
    rec_dir = tmp_path / 'rec'
    node = start_node(ros, rec_dir, **{
        'record.max_file_bytes': 300_000,     # a new file every ~2 results
        'record.max_total_bytes': 700_000,
        'record.spectra_period_s': 0.0,       # spectra at every recompute
        'diagnostics.period_s': 0.2})
    probe = ros.node('probe')
    bands, rec_status = [], []
    probe.create_subscription(DiagnosticArray, '/trb_spectra/bands', bands.append,
                              LATCHED.profile())
    probe.create_subscription(DiagnosticArray, '/diagnostics', lambda m: rec_status.extend(
        {kv.key: kv.value for kv in s.values} for s in m.status
        if s.name == '/trb_spectra: recorder'), 10)
    sp = probe.create_publisher(TwistStamped, 'speed', 10)
    assert ros.spin_until(lambda: bands and sp.get_subscription_count(), 30)
    for i in range(10):
        sp.publish(_twist(10.0 + i, 1100 + i))
        assert ros.spin_until(lambda: bands[-1].header.stamp.sec == 1100 + i, 15)
    assert ros.spin_until(lambda: rec_status and int(rec_status[-1]['deleted_files']) > 0, 15)
    assert rec_status[-1]['last_deleted'].startswith(str(rec_dir))
    ros.executor.remove_node(node)
    ros.nodes.remove(node)
    node.destroy_node()
    assert sum(p.stat().st_size for p in rec_dir.glob('*.mcap')) <= 700_000 + 300_000 + 200_000


def test_a_recorder_without_a_serializer_takes_only_bytes(tmp_path):
    # the file format knows no ROS: message objects need the serialize callable the ROS side
    # passes; without one, write() says so at the call instead of failing in the thread
    rec = McapRecorder(RecordOptions(directory=tmp_path))
    rec.add_channel('/x/levels', 'std_msgs/msg/Float64MultiArray', QoS().to_metadata())
    with pytest.raises(TypeError, match='no serialize callable'):
        rec.write('/x/levels', Float64MultiArray(data=[1.0]), time.time_ns())
    assert rec.write('/x/levels', serialize_message(Float64MultiArray(data=[2.0])),
                     time.time_ns())
    rec.close()
    got = read_messages(rec.status().files[0]).messages
    assert [deserialize_message(m.data, Float64MultiArray).data.tolist() for m in got] == [[2.0]]
