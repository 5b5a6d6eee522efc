"""
The measurement loop live (issue 22): measured passages in, ``~/pad_estimate`` out.

The passages are the FE reference's (test/data/fe_passages, never the model under test),
with seeded 1 dB noise and an unknown +4 dB excitation offset.
"""

from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from fe_data import fe_passages, measured
from geometry_msgs.msg import TwistStamped
import numpy as np
import pytest
from rcl_interfaces.msg import ParameterEvent
from sensor_msgs.msg import Imu
from trb_ros.recording.mcap import read_messages
from trb_ros.ros import messages as conv
from trb_ros.ros.interface import LATCHED, SENSOR_DATA
from trb_ros.testing import start_node

K0 = 'fastener.stiffness_n_per_m'
TRUTH_K0 = 2.5e7
#: declared so that the FE truth (25 kN/mm) is 35 % softer
DECLARED_K0 = TRUTH_K0 / 0.65


class MeasuringProbe:
    """Publishes measured passages, collects ``~/pad_estimate``, ``~/residual``, ``~/bands``."""

    def __init__(self, ros):
        self.ros = ros
        self.n = ros.node('monitor')
        self.estimates, self.residuals, self.bands, self.events = [], [], [], []
        self.n.create_subscription(DiagnosticArray, '/trb_spectra/pad_estimate',
                                   self.estimates.append, LATCHED.profile())
        self.n.create_subscription(DiagnosticArray, '/trb_spectra/residual',
                                   self.residuals.append, LATCHED.profile())
        self.n.create_subscription(DiagnosticArray, '/trb_spectra/bands', self.bands.append,
                                   LATCHED.profile())
        self.n.create_subscription(ParameterEvent, '/parameter_events', self.events.append, 100)
        self.pub = self.n.create_publisher(DiagnosticArray, 'measured_vibration', 10)
        self.speed = self.n.create_publisher(TwistStamped, 'speed', 10)

    def wait_connected(self):
        assert self.ros.spin_until(lambda: self.pub.get_subscription_count() > 0 and
                                   self.speed.get_subscription_count() > 0, 30)

    def send(self, passage, sec):
        self.pub.publish(conv.measured_vibration_message(passage, Time(sec=sec)))

    def estimate(self):
        return conv.pad_estimate_from_message(self.estimates[-1])


def noisy(seed, k0=TRUTH_K0, slope=0.1306):
    return measured(fe_passages(k0, slope), rng=np.random.default_rng(seed))


def k0_changes(events):
    return [p.value.double_value for e in events if e.node == '/trb_spectra'
            for p in e.changed_parameters if p.name == K0]


@pytest.mark.slow
def test_a_flood_of_measured_messages_is_coalesced_with_the_executor_free(ros, tmp_path):
    # three parameters a fit (about a second each): the fits outlast the speed's answer
    node = start_node(ros, tmp_path / 'rec', **{K0: DECLARED_K0, 'identify.parameters': [
        K0, 'fastener.slope', 'fastener.loss_factor']})
    probe = MeasuringProbe(ros)
    probe.wait_connected()
    assert ros.spin_until(lambda: probe.bands, 30)
    passages = noisy(seed=5) * 20                            # 60 passages at once
    for i, p in enumerate(passages):
        probe.send(p, 1_800_000_000 + i)
    # while the fits run, a speed message is answered at once
    answered = len(probe.bands)
    m = TwistStamped()
    m.header.stamp = Time(sec=1_800_000_999)
    m.twist.linear.x = 15.0
    probe.speed.publish(m)
    assert ros.spin_until(lambda: len(probe.bands) > answered, 10)
    assert not node.identify_idle                    # the fits were still running meanwhile
    assert ros.spin_until(lambda: node.identify_idle and probe.estimates and
                          probe.estimates[-1].header.stamp.sec == 1_800_000_059, 120)
    st = node.identify_stats
    received = node.health.measured.count           # QoS depth 10: the rest never arrive
    assert st.fits < received and st.superseded > 0
    assert st.fits + st.superseded == received
    assert probe.estimate()['passages'] == 5                    # identify.passages


BAD = [
    ('unknown component', [('axle_box', '50,63,80', '1,2,3', '20')],
     "component = 'axle_box'; allowed: car_body"),
    ('unequal lists', [('rail', '50,63,80', '1,2', '20')], '3 band_hz but 2 level_db'),
    ('non-finite', [('rail', '50,63,80', '1,nan,3', '20')], "level_db = 'nan' is not a finite"),
    ('bands outside the analysis range', [('rail', '125,160,200', '1,2,3', '20')],
     'band_hz 200 Hz is not a third-octave band of the analysis range'),
    ('fewer than 3 bands', [('rail', '50,63', '1,2', '20')], 'rail: 2 bands; allowed: at least 3'),
    ('two speeds', [('rail', '50,63,80', '1,2,3', '20'), ('bridge', '50,63,80', '1,2,3', '21')],
     'in one passage; allowed: the same in every status'),
]


def test_malformed_measured_inputs_are_counted_refused_and_not_recorded(ros, tmp_path):
    node = start_node(ros, tmp_path / 'rec')
    probe = MeasuringProbe(ros)
    probe.wait_connected()
    good = noisy(seed=3, k0=4.0e7)[0]
    probe.send(good, 1_800_000_000)
    assert ros.spin_until(lambda: probe.estimates, 60)
    before = probe.estimate()
    rejected = node.health.rejected
    for i, (_, statuses, _) in enumerate(BAD):
        m = DiagnosticArray()
        m.header.stamp = Time(sec=1_800_000_100 + i)
        m.status = [DiagnosticStatus(name=n, values=[
            KeyValue(key='band_hz', value=b), KeyValue(key='level_db', value=lv),
            KeyValue(key='speed_mps', value=v)]) for n, b, lv, v in statuses]
        probe.pub.publish(m)
    assert ros.spin_until(lambda: node.health.rejected == rejected + len(BAD), 30)
    assert BAD[-1][2] in node.health.last_rejection
    assert node.identify_idle and len(probe.estimates) == 1     # nothing fitted on them
    assert probe.estimate()[K0] == before[K0]                   # the last results kept
    node.finish()
    kept = [m for f in (tmp_path / 'rec').glob('*.mcap') for m in read_messages(f).messages
            if m.topic == '/measured_vibration']
    assert len(kept) == 1                                       # only the good one


@pytest.mark.parametrize('bad', BAD, ids=[b[0] for b in BAD])
def test_each_malformed_measured_input_gets_its_one_line(bad):
    _, statuses, reason = bad
    m = DiagnosticArray()
    m.status = [DiagnosticStatus(name=n, values=[
        KeyValue(key='band_hz', value=b), KeyValue(key='level_db', value=lv),
        KeyValue(key='speed_mps', value=v)]) for n, b, lv, v in statuses]
    from trb_ros.measurement import check_bands
    from trb_ros.model import TRBParameters
    with pytest.raises((conv.InputError, ValueError), match=reason.replace('(', r'\(')):
        check_bands(conv.passage_from_diagnostics(m), TRBParameters())


def test_identify_apply_applies_an_estimate_once(ros, tmp_path):
    node = start_node(ros, tmp_path / 'rec', **{K0: DECLARED_K0, 'identify.apply': True})
    probe = MeasuringProbe(ros)
    probe.wait_connected()
    passages = noisy(seed=9)
    for i, p in enumerate(passages):
        probe.send(p, 1_800_000_000 + i)
    assert ros.spin_until(lambda: k0_changes(probe.events), 60)
    applied = node.get_parameter(K0).value
    assert abs(applied / TRUTH_K0 - 1) < 0.05
    assert ros.spin_until(lambda: node.last_result.parameters.fastener.stiffness_n_per_m ==
                          applied, 30)                          # one recompute with it
    # more passages of the same pads: the declared value is now inside the interval
    for i, p in enumerate(noisy(seed=10)):
        probe.send(p, 1_800_000_100 + i)
    assert ros.spin_until(lambda: node.identify_idle and probe.estimates and
                          probe.estimates[-1].header.stamp.sec == 1_800_000_102, 60)
    assert ros.spin_until(lambda: len(probe.estimates) >= 2, 10)
    assert k0_changes(probe.events) == [applied]
    assert probe.estimate()['applied'] == 'false'


# -- raw accelerations -----------------------------------------------------------------------
def imu(t, z, frame='axlebox_3'):
    m = Imu()
    m.header.stamp = Time(sec=int(t), nanosec=int(round((t - int(t)) * 1e9)))
    m.header.frame_id = frame
    m.linear_acceleration.z = float(z)
    return m


def test_a_speed_gated_window_of_raw_accelerations_becomes_a_measured_passage():
    from trb_ros.model import TRBParameters
    from trb_ros.live.acceleration import AccelerationWindows
    from trb_ros.ros.settings import NodeSettings
    s = NodeSettings.from_flat({'measure.acceleration': ['wheelset']})
    w = AccelerationWindows(s)
    fs, t0 = 512.0, 1_800_000_000.0
    t = t0 + np.arange(int(40 * fs)) / fs
    a = 9.81 + 0.1 * np.sqrt(2) * np.sin(2 * np.pi * 63.0 * (t - t0))   # 100 dB at 63 Hz
    p = TRBParameters()
    out = []
    for ti, ai in zip(t, a):
        sample = conv.sample_from_imu(imu(ti, ai), 'wheelset')
        out += w.add('wheelset', sample, 20.0 if ti < t0 + 30 else 0.0, p)
    (passage, stamp), = out
    assert stamp.sec == int(t0) and passage.speed_mps == 20.0
    (spec,) = passage.spectra
    assert spec.component == 'wheelset' and spec.sensor_id == 'axlebox_3'
    level = dict(zip(spec.band_hz, spec.level_db))
    assert abs(level[63.0] - 100.0) < 0.3
    assert max(v for b, v in level.items() if b not in (50.0, 63.0, 80.0)) < 60.0


def test_a_raw_window_with_a_gap_is_refused():
    from trb_ros.measurement import MeasurementError
    from trb_ros.model import TRBParameters
    from trb_ros.live.acceleration import AccelerationWindows
    from trb_ros.ros.settings import NodeSettings
    w = AccelerationWindows(NodeSettings.from_flat({'measure.acceleration': ['rail'],
                                                    'measure.window_s': 10.0}))
    t = 1_800_000_000.0 + np.arange(6000) / 512.0
    t[3000:] += 0.5                                            # half a second lost
    with pytest.raises(MeasurementError, match='acceleration/rail: a gap of 0.502 s'):
        for ti in t:
            w.add('rail', conv.sample_from_imu(imu(ti, 0.0), 'rail'), 20.0, TRBParameters())


def test_the_raw_acceleration_inputs_are_made_where_measure_acceleration_lists_them(
        ros, tmp_path):
    start_node(ros, tmp_path / 'rec', **{'measure.acceleration': ['wheelset', 'bridge']})
    probe = ros.node('inspector')

    def subs(c):
        return [e for e in probe.get_subscriptions_info_by_topic(f'/acceleration/{c}')
                if e.node_name == 'trb_spectra']
    assert ros.spin_until(lambda: subs('wheelset') and subs('bridge'), 30)
    assert not subs('rail')
    (e,) = subs('wheelset')
    assert e.topic_type == 'sensor_msgs/msg/Imu'
    from rclpy.qos import ReliabilityPolicy
    assert SENSOR_DATA.reliability == 'best_effort'
    assert e.qos_profile.reliability == ReliabilityPolicy.BEST_EFFORT
