"""
trb-foxglove as an operator runs it (issue 35), with a real Foxglove client.

The bridge is a child process; the client speaks the Foxglove WebSocket protocol
(test/foxglove_client.py, not a mock of the server); the sections are in this test's graph.
"""
import json
import os
import subprocess
import sys
import time

from foxglove_client import FoxgloveClient
import pytest
from trb_ros.ros.interface import TOPICS
from trb_ros.ros.messages import twist_message
from trb_ros.ros.sections import Section
from trb_ros.testing import start_fleet, start_node

SWEEP = {'model.pad_solver': 'sweep'}
CHAINAGES = (12000.0, 12040.0, 12080.0)


def start_bridge(*args):
    """Start trb-foxglove on a free port; give (process, port) once it says it serves."""
    p = subprocess.Popen([sys.executable, '-m', 'trb_ros.cli.foxglove', '--port', '0', *args],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                         env=dict(os.environ))
    line = p.stdout.readline()
    assert line.startswith('trb-foxglove: serving ws://'), (line, p.stderr.read())
    return p, int(line.split('ws://')[1].split()[0].rsplit(':', 1)[1])


def stop(p):
    p.send_signal(2)
    out, err = p.communicate(timeout=20)
    assert p.returncode == 0, err
    return out, err


@pytest.fixture
def line(ros, tmp_path):
    """One node (/solo) and a fleet of three sections on a line, one train_position feed."""
    node = start_node(ros, tmp_path / 'solo', namespace='/solo', **SWEEP)
    sections = [Section(namespace=f'/line1/bridge_{i:03d}',
                        parameters={**SWEEP, 'section_id': f'bridge_{i:03d}',
                                    'section.chainage_m': c,
                                    **({'bridge.span_m': 24.0} if i == 2 else {})},
                        remap={'train_position': '/line1/train_position'})
                for i, c in enumerate(CHAINAGES)]
    fleet = start_fleet(ros, tmp_path / 'fleet', sections, workers=2)
    assert ros.spin_until(lambda: node.last_result is not None, 60)
    return node, fleet


@pytest.mark.slow
def test_a_foxglove_client_sees_numbers_spectra_against_hz_and_the_line(ros, line):
    node, fleet = line
    bridge, port = start_bridge()
    client = FoxgloveClient(port, spin=lambda: ros.spin_for(0.05))
    try:
        solo = '/solo/trb_spectra'
        wanted = [f'{solo}/{k}' for k in ('bands', 'spectra', 'third_octave')]
        # the channels, named after the ROS topics, each with its JSON schema
        client.wait_for(lambda: all(t in client.channels for t in wanted), 30,
                        what=lambda: sorted(client.channels))
        bands = client.channels[f'{solo}/bands']
        assert bands['encoding'] == 'json' and bands['schemaEncoding'] == 'jsonschema'
        schema = json.loads(bands['schema'])
        rail = schema['properties']['FDS']['properties']['rail']['properties']
        assert rail['vlz_max_db']['type'] == ['number', 'null']
        assert 'dB' in rail['vlz_max_db']['description']
        assert 'm/s^2' in rail['high_rms_m_s2']['description']
        client.subscribe(*wanted)
        # latched: the last results arrive at once, as numbers
        client.wait_for(lambda: client.messages(f'{solo}/bands'), 30)
        b = client.messages(f'{solo}/bands')[-1]
        assert isinstance(b['FDS']['rail']['vlz_max_db'], float)
        assert isinstance(b['speed_mps'], float) and b['section'] == solo
        # a speed change arrives as a new message within a second of its result
        probe = ros.node('fox_probe')
        sp = probe.create_publisher(TOPICS['speed'].message_class(), '/solo/speed',
                                    TOPICS['speed'].qos.profile())
        assert ros.spin_until(lambda: sp.get_subscription_count() > 0, 20)
        sp.publish(twist_message(21.5, probe.get_clock().now().to_msg()))
        assert ros.spin_until(lambda: node.last_result.parameters.speed_mps == 21.5, 30)
        computed = time.monotonic()
        got = client.wait_for(lambda: [(t, m) for t, tp, _, m in client.received
                                       if tp == f'{solo}/bands'
                                       and json.loads(m)['speed_mps'] == 21.5], 10)
        assert got[0][0] - computed < 1.0, got[0][0] - computed
        # the section's health, as numbers
        client.wait_for(lambda: f'{solo}/health' in client.channels, 30)
        client.subscribe(f'{solo}/health')
        health = client.wait_for(lambda: client.messages(f'{solo}/health'), 30)[-1]
        assert isinstance(health['rejected'], float) and health['section'] == solo
        # a spectrum's axis is as long as its levels: Plot draws level against Hz
        client.wait_for(lambda: client.messages(f'{solo}/spectra'), 10)
        s = client.messages(f'{solo}/spectra')[-1]
        assert len(s['frequency_hz']) == len(s['FDS']['rail']) == len(s['CS']['bridge']) > 100
        t = client.messages(f'{solo}/third_octave')[-1]
        assert t['band_hz'][:3] == [1.25, 1.6, 2.0] and len(t['FDS']['rail']) == len(t['band_hz'])
        # the line picture: one entity per section at its chainage, a train where reported
        client.wait_for(lambda: '/trb_foxglove/line' in client.channels, 30)
        client.subscribe('/trb_foxglove/line')
        from nav_msgs.msg import Odometry
        pos = probe.create_publisher(Odometry, '/line1/train_position',
                                     TOPICS['train_position'].qos.profile())
        assert ros.spin_until(lambda: pos.get_subscription_count() >= 2, 20)   # fleet, bridge

        def scene_with_train():
            m = Odometry()
            m.header.stamp = probe.get_clock().now().to_msg()
            m.child_frame_id = 'T1'
            m.pose.pose.position.x = 12050.0
            m.twist.twist.linear.x = 20.0
            pos.publish(m)
            ros.spin_for(0.1)
            client.pump(0.2)
            scenes = client.messages('/trb_foxglove/line')
            return scenes and {e.id for e in scenes[-1].entities} >= {
                'train:T1', *(f'section:/line1/bridge_{i:03d}/trb_spectra' for i in range(3))}
        client.wait_for(scene_with_train, 30)
        scene = client.messages('/trb_foxglove/line')[-1]
        ents = {e.id: e for e in scene.entities}
        for i, c in enumerate(CHAINAGES):
            cube = ents[f'section:/line1/bridge_{i:03d}/trb_spectra'].cubes[0]
            span = 24.0 if i == 2 else 30.0
            assert cube.pose.position.x == pytest.approx(c + span / 2)
            assert cube.size.x == pytest.approx(span)
        assert ents['train:T1'].spheres[0].pose.position.x == pytest.approx(12050.0)
        assert 'section:/solo/trb_spectra' not in ents          # off the line: no chainage
    finally:
        client.close()
        stop(bridge)


def _speed_publisher(ros, topic='/solo/speed'):
    probe = ros.node('fox_speed')
    sp = probe.create_publisher(TOPICS['speed'].message_class(), topic,
                                TOPICS['speed'].qos.profile())
    assert ros.spin_until(lambda: sp.get_subscription_count() > 0, 20)
    return lambda v: sp.publish(twist_message(v, probe.get_clock().now().to_msg()))


@pytest.mark.slow
def test_bad_clients_are_refused_or_dropped_and_the_others_are_served(ros, tmp_path):
    import socket
    from websockets.sync.client import connect
    node = start_node(ros, tmp_path / 'solo', namespace='/solo', **SWEEP)
    assert ros.spin_until(lambda: node.last_result is not None, 60)
    bridge, port = start_bridge()
    bad = []
    try:
        # another subprotocol than Foxglove's: the handshake is refused
        from websockets.exceptions import InvalidStatus
        with pytest.raises(InvalidStatus, match='HTTP 400'):
            connect(f'ws://127.0.0.1:{port}', subprotocols=['chat'], open_timeout=5)
        # garbage, an unknown op, a subscription to a channel that does not exist
        for frame in ('{{{', 'not json', json.dumps({'op': 'launch'}), b'\x99\x00\xff',
                      json.dumps({'op': 'subscribe',
                                  'subscriptions': [{'id': 1, 'channelId': 999999}]}),
                      json.dumps({'op': 'subscribe', 'subscriptions': 'all'})):
            c = FoxgloveClient(port)
            try:
                c.ws.send(frame)
                c.pump(0.2)
            except Exception:           # noqa: BLE001 - dropped by the server: as it may
                pass
            bad.append(c)
        # a hundred connections at once, never read
        many = [FoxgloveClient(port) for _ in range(100)]
        # half a handshake and half a frame, then gone
        s = socket.create_connection(('127.0.0.1', port))
        s.sendall(b'GET / HTTP/1.1\r\nHost: x\r\nUpgrade: websock')
        s.close()
        c = FoxgloveClient(port)
        c.ws.socket.sendall(b'\x81\xfe\x01')            # a text frame's first bytes only
        c.ws.socket.close()
        # the bridge still serves a good client: latest at once, then a new speed's result
        good = FoxgloveClient(port, spin=lambda: ros.spin_for(0.05))
        topic = '/solo/trb_spectra/bands'
        good.wait_for(lambda: topic in good.channels, 30)
        good.subscribe(topic)
        good.wait_for(lambda: good.messages(topic), 10)
        send = _speed_publisher(ros)
        send(17.5)
        good.wait_for(lambda: any(m['speed_mps'] == 17.5 for m in good.messages(topic)), 20)
        assert bridge.poll() is None
        for c in many:
            c.close()
    finally:
        for c in bad:
            try:
                c.close()
            except Exception:           # noqa: BLE001 - already dropped
                pass
        out, err = stop(bridge)
    assert 'Traceback' not in err


def test_another_address_than_loopback_is_said_in_one_line(ros):
    bridge, port = start_bridge('--host', '0.0.0.0')
    out, err = stop(bridge)
    assert 'trb-foxglove: warning: bound to 0.0.0.0, not 127.0.0.1: anyone who can reach ' \
        'this address sees the line' in err


@pytest.mark.parametrize('args, said', [
    (['--figure', 'vlz'], "--figure = 'vlz'; allowed: low_rms_m_s2"),
    (['--port', '70000'], '--port = 70000; allowed: 0 to 65535'),
    (['--namespace', 'line1'], "--namespace = 'line1'; allowed: an absolute name"),
    (['--backlog', '0'], '--backlog = 0; allowed: 1 to 100000')])
def test_a_bad_option_is_one_line_and_exit_2(args, said):
    r = subprocess.run([sys.executable, '-m', 'trb_ros.cli.foxglove', *args],
                       capture_output=True, text=True, timeout=60)
    assert r.returncode == 2 and r.stderr.startswith(f'trb-foxglove: error: {said}'), r.stderr
    assert len(r.stderr.splitlines()) == 1


@pytest.mark.slow
def test_a_recording_becomes_the_same_channels_for_foxglove(ros, tmp_path):
    # issue 35 item 4: trb-review --foxglove writes a recording as the bridge serves the live
    # line, at the recorded log times, so that Foxglove scrubs it in the same layout
    from mcap.reader import make_reader
    from trb_ros.recording.mcap import read_messages
    node = start_node(ros, tmp_path / 'rec', namespace='/solo', **SWEEP)
    assert ros.spin_until(lambda: node.last_result is not None, 60)
    send = _speed_publisher(ros)
    for v in (12.0, 18.0, 24.0):
        send(v)
        assert ros.spin_until(lambda: node.last_result.parameters.speed_mps == v, 30)
    node.finish()
    files = sorted((tmp_path / 'rec').glob('*.mcap'))
    recorded = [m for f in files for m in read_messages(f).messages
                if m.topic == '/solo/trb_spectra/bands']
    out = tmp_path / 'day.mcap'
    review = [sys.executable, '-m', 'trb_ros.cli.review', str(tmp_path / 'rec'), '--foxglove',
              str(out)]
    r = subprocess.run(review, capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    assert f'wrote {out}: ' in r.stdout
    with open(out, 'rb') as fh:
        reader = make_reader(fh)
        got = {}
        for schema, channel, message in reader.iter_messages():
            got.setdefault(channel.topic, []).append((schema, channel, message))
    bands = got['/solo/trb_spectra/bands']
    assert [m.log_time for _, _, m in bands] == [m.log_time_ns for m in recorded]
    schema, channel, message = bands[-1]
    assert channel.message_encoding == 'json' and schema.name == 'trb_ros.bands'
    assert json.loads(message.data)['speed_mps'] == 24.0
    assert isinstance(json.loads(message.data)['FDS']['rail']['vlz_max_db'], float)
    s = json.loads(got['/solo/trb_spectra/spectra'][-1][2].data)
    assert len(s['frequency_hz']) == len(s['FDS']['rail'])
    assert got['/trb_foxglove/line'][0][0].name == 'foxglove.SceneUpdate'
    # a new file only: the same command again refuses to overwrite it, in one line
    before = out.read_bytes()
    r = subprocess.run(review, capture_output=True, text=True, timeout=300)
    assert r.returncode == 2 and 'the file exists; allowed: a new file' in r.stderr
    assert out.read_bytes() == before
    # a crafted file beside the recording is left out with its line, the rest is written
    (tmp_path / 'rec' / 'trb_x_20260101T000000_0.mcap').write_bytes(b'\x89MCAP0\r\n' + b'x' * 64)
    again = tmp_path / 'again.mcap'
    r = subprocess.run(review[:-1] + [str(again)], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0 and 'skipped: ' in r.stdout + r.stderr, r.stderr
    assert again.stat().st_size > 0 and 'Traceback' not in r.stderr


@pytest.mark.slow
def test_a_stalled_client_costs_the_bridge_a_bounded_amount(ros, tmp_path):
    # issue 35 item 2: a client that subscribes to everything and never reads; the node
    # answers about 8 speeds a second for 12 s (a 359 kB spectra message each); the bridge
    # queues at most --backlog 8 messages for it (the oldest dropped), so its memory stays
    # flat where an unbounded queue grows by 30 MB (measured with --backlog 100000); and a
    # reading client still gets the newest speed's bands
    import psutil
    from websockets.sync.client import connect
    node = start_node(ros, tmp_path / 'solo', namespace='/solo', **SWEEP,
                      **{'record.enabled': False})
    assert ros.spin_until(lambda: node.last_result is not None, 60)
    bridge, port = start_bridge('--backlog', '8')
    reader = FoxgloveClient(port, spin=lambda: ros.spin_for(0.02))
    topics = [f'/solo/trb_spectra/{k}' for k in ('bands', 'spectra', 'third_octave')]
    reader.wait_for(lambda: all(t in reader.channels for t in topics), 30)
    stalled = connect(f'ws://127.0.0.1:{port}', subprotocols=['foxglove.sdk.v1'], max_queue=1,
                      close_timeout=1, ping_interval=None)
    ids = []
    while len(ids) < len(topics):
        d = json.loads(stalled.recv(timeout=10))
        if d.get('op') == 'advertise':
            ids += [c['id'] for c in d['channels'] if c['topic'] in topics]
    stalled.send(json.dumps({'op': 'subscribe', 'subscriptions': [
        {'id': i + 1, 'channelId': c} for i, c in enumerate(ids)]}))
    reader.subscribe(*topics)
    send = _speed_publisher(ros)
    proc = psutil.Process(bridge.pid)
    rss, t0, i = [], time.monotonic(), 0
    try:
        while time.monotonic() - t0 < 12:
            v = 10.0 + (i % 50) * 0.3
            send(v)
            i += 1
            ros.spin_for(0.1)
            reader.pump(0.01)
            reader.received = reader.received[-20:]         # a reader keeps nothing
            if time.monotonic() - t0 > 2:
                rss.append(proc.memory_info().rss)
        growth = (max(rss[len(rss) // 2:]) - rss[0]) / 2 ** 20
        assert ros.spin_until(lambda: node.last_result.parameters.speed_mps == v, 10)
        reader.wait_for(lambda: any(json.loads(p).get('speed_mps') == v
                                    for _, t, _, p in reader.received if t == topics[0]), 10)
        assert i >= 70, i                                     # it was fed: >= 70 speeds
        assert growth < 15.0, f'{growth:.1f} MB in {i} speeds'
    finally:
        reader.close()
        try:
            stalled.close()
        except Exception:               # noqa: BLE001 - it is stalled: the close times out
            pass
        stop(bridge)


@pytest.mark.slow
def test_a_section_whose_chainage_answer_is_lost_is_asked_again_and_drawn(ros):
    # found by CI: a service's answer to another process is dropped when the server has not
    # matched the caller's response reader yet (trb_ros.ros.service_call).  The bridge asked
    # a section's chainage once, so such a section was never drawn on the line.  Here the
    # first section takes the bridge's request and never answers, then goes; the section
    # that takes its place (the same name: a restart) answers the bridge's next request.
    import rclpy
    from diagnostic_msgs.msg import DiagnosticArray
    from lost_answers import Dropped, take_without_answering
    from rcl_interfaces import srv
    from rclpy.parameter import Parameter
    from trb_ros.testing import RosHarness
    taken = []

    def drop(request, response):
        taken.append(type(request).__name__)
        raise Dropped
    lost = RosHarness()
    lossy = lost.add(rclpy.create_node('trb_spectra', namespace='/lost', context=lost.context,
                                       start_parameter_services=False))
    for name, kind in (('get_parameters', srv.GetParameters),
                       ('set_parameters', srv.SetParameters),
                       ('list_parameters', srv.ListParameters),
                       ('describe_parameters', srv.DescribeParameters),
                       ('get_parameter_types', srv.GetParameterTypes),
                       ('set_parameters_atomically', srv.SetParametersAtomically)):
        lossy.create_service(kind, f'/lost/trb_spectra/{name}', drop)
    bands = TOPICS['~/bands']
    lossy.create_publisher(DiagnosticArray, '/lost/trb_spectra/bands', bands.qos.profile())
    bridge, port = start_bridge('--namespace', '/lost')
    client = FoxgloveClient(port, spin=lambda: ros.spin_for(0.05))
    try:
        take_without_answering(lost, taken)
        assert taken == ['GetParameters_Request'], taken     # asked, and never answered
        ros.add(rclpy.create_node('trb_spectra', namespace='/lost', context=ros.context,
                                  parameter_overrides=[Parameter('section.chainage_m',
                                                                 value=500.0),
                                                       Parameter('bridge.span_m', value=20.0)],
                                  automatically_declare_parameters_from_overrides=True))

        def drawn():
            if '/trb_foxglove/line' not in client.channels:
                return None
            if not client.by_sub:
                client.subscribe('/trb_foxglove/line')
            scenes = client.messages('/trb_foxglove/line')
            ents = {e.id: e for e in scenes[-1].entities} if scenes else {}
            return ents.get('section:/lost/trb_spectra')
        section = client.wait_for(drawn, 60)
        assert section.cubes[0].pose.position.x == pytest.approx(510.0)
        assert section.cubes[0].size.x == pytest.approx(20.0)
    finally:
        lost.close()                        # closed already, unless the test failed first
        client.close()
        stop(bridge)


def test_a_stop_at_once_after_the_start_is_a_clean_end():
    # found by CI: a Ctrl-C between the "serving" line and the executor's spin was exit 130;
    # now the line comes once the node spins, and every stop says "stopped" and exits 0
    p = subprocess.Popen([sys.executable, '-m', 'trb_ros.cli.foxglove', '--port', '0'],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    line = p.stdout.readline()
    assert line.startswith('trb-foxglove: serving ws://'), line
    out, err = stop(p)
    assert out.strip().endswith('trb-foxglove: stopped') and 'Traceback' not in err
