"""A section on a line, live (issue 24): train positions in, one ~/passage per passage out."""
from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray
from nav_msgs.msg import Odometry
import pytest
from trb_ros.ros import messages as conv
from trb_ros.ros.interface import LATCHED
from trb_ros.ros.launch import StartupError
from trb_ros.testing import start_node

CHAINAGE = 1000.0                   # the default 30 m span: 1000-1030 m


class LineProbe:
    def __init__(self, ros):
        self.ros = ros
        self.n = ros.node('line_feed')
        self.passages, self.bands = [], []
        self.n.create_subscription(DiagnosticArray, '/trb_spectra/passage',
                                   self.passages.append, LATCHED.profile())
        self.n.create_subscription(DiagnosticArray, '/trb_spectra/bands', self.bands.append,
                                   LATCHED.profile())
        self.pub = self.n.create_publisher(Odometry, 'train_position', 10)

    def wait_connected(self):
        assert self.ros.spin_until(lambda: self.pub.get_subscription_count() > 0, 30)
        assert self.ros.spin_until(lambda: self.bands, 30)          # the start-up result

    def drive(self, train, x0, v, t0, steps, dt=0.5):
        """Publish a train's positions, one every ``dt`` s of its time (sent at once)."""
        for k in range(steps):
            t = t0 + k * dt
            sec = int(t)
            self.pub.publish(conv.odometry_message(train, x0 + v * k * dt, v,
                                                   Time(sec=sec, nanosec=int((t - sec) * 1e9))))
            self.ros.spin_for(0.02)


def values(st):
    return conv.status_values(st)


def test_trains_elsewhere_do_nothing(ros, tmp_path):
    node = start_node(ros, tmp_path / 'rec', **{'section.chainage_m': CHAINAGE})
    probe = LineProbe(ros)
    probe.wait_connected()
    recomputes = node.worker_stats.recomputes
    probe.drive('T7', 3000.0, -20.0, t0=1_800_000_000.0, steps=40)    # 3000 -> 2620 m
    assert ros.spin_until(lambda: node.health.position.count == 40, 10)
    ros.spin_for(0.3)
    assert node.worker_stats.recomputes == recomputes and not probe.passages


def test_a_silent_position_feed_closes_the_passage_as_incomplete(ros, tmp_path):
    node = start_node(ros, tmp_path / 'rec', **{'section.chainage_m': CHAINAGE,
                                                'input.position_timeout_s': 1.0})
    probe = LineProbe(ros)
    probe.wait_connected()
    probe.drive('T9', 990.0, 20.0, t0=1_800_000_000.0, steps=3)       # enters, then silence
    assert ros.spin_until(lambda: probe.passages, 10)
    ws = {s.name: values(s) for s in probe.passages[-1].status}['trb_spectra/CS/wheelset']
    assert ws['complete'] == 'false' and ws['train_id'] == 'T9'
    assert node.passages_published == 1


@pytest.mark.parametrize('value, match', [
    (-0.5, r'section.chainage_m = -0.5 is not allowed; allowed: >= 0 m, or -1 \(not on a line\)'),
])
def test_a_bad_chainage_is_refused_in_one_line_before_the_node_starts(ros, tmp_path, value,
                                                                      match):
    with pytest.raises(StartupError, match=match):
        start_node(ros, tmp_path / 'rec', **{'section.chainage_m': value})


# -- a line of sections in one fleet ----------------------------------------------------------
def line_sections(n, spacing_m=35.0, **extra):
    from trb_ros.ros.sections import Section
    return [Section(namespace=f'/line1/bridge_{i:03d}',
                    parameters={'section.chainage_m': spacing_m * i, 'record.enabled': False,
                                'model.pad_solver': 'sweep', **extra},
                    remap={'train_position': '/line1/train_position'}) for i in range(n)]


@pytest.mark.parametrize('n', [12, 48])
def test_a_fleet_routes_each_position_to_the_sections_it_concerns_whatever_the_line(ros,
                                                                                    tmp_path, n):
    # a counting test, not a timing: a train over sections 5 and 6 of a line of n sections;
    # what the fleet does per report is the same for 12 and 48 sections
    from trb_ros.line import PositionReport
    from trb_ros.testing import start_fleet
    fleet = start_fleet(ros, tmp_path / 'rec', line_sections(n))
    (line,) = fleet.lines.values()
    assert set(fleet.lines) == {'/line1/train_position'}
    touched = set()
    for k in range(60):            # the front from 170 m to 288 m at 20 m/s
        x = 170.0 + 2.0 * k
        touched.update(line.route(PositionReport('T1', x, 20.0, 1.8e9 + 0.1 * k, 0.1 * k),
                                  Time(sec=1_800_000_000)))
    assert touched == {f'bridge_{i:03d}' for i in (4, 5, 6, 7, 8)}
    assert line.routed <= 4 * 60 and line.index.visited <= 4 * 60
    by_id = {n_.span.name: n_ for n_ in fleet.nodes}
    assert by_id['bridge_005'].passages_published == 1
    assert all(by_id[f'bridge_{i:03d}'].health.position.count == 0
               for i in range(n) if i not in (4, 5, 6, 7, 8))


def test_a_fleet_line_takes_positions_from_its_one_subscription(ros, tmp_path):
    from trb_ros.testing import start_fleet
    fleet = start_fleet(ros, tmp_path / 'rec', line_sections(6))
    feed = ros.node('line_feed')
    pub = feed.create_publisher(Odometry, '/line1/train_position', 10)
    assert ros.spin_until(lambda: pub.get_subscription_count() == 1, 30)   # one, not six
    # each start-up compute counted (the worker counts it after it set last_result: under
    # two suites at once a count taken between the two was one short)
    assert ros.spin_until(lambda: all(n.worker_stats.recomputes >= 1 for n in fleet.nodes), 60)
    before = [n.worker_stats.recomputes for n in fleet.nodes]
    pub.publish(conv.odometry_message('T1', 85.0, 15.0, Time(sec=1_800_000_000)))
    assert ros.spin_until(lambda: fleet.nodes[2].worker_stats.recomputes == before[2] + 1, 30)
    ros.spin_for(0.3)
    after = [n.worker_stats.recomputes for n in fleet.nodes]
    # the train over 67.5-85 m: on section 2 (70-100 m) only
    assert [a - b for a, b in zip(after, before)] == [0, 0, 1, 0, 0, 0]


def test_overlapping_spans_are_refused_in_one_line_before_any_section_starts(tmp_path):
    from trb_ros.ros.sections import SectionsError, SectionsFile
    sections = line_sections(3, spacing_m=25.0)           # 30 m spans every 25 m
    with pytest.raises(SectionsError, match=r'/line1/train_position: sections section 1 '
                       r'\(/line1/bridge_000\) \(0-30 m\) and section 2 \(/line1/bridge_001\) '
                       r'\(25-55 m\) overlap'):
        SectionsFile(sections=tuple(sections), directory=tmp_path).resolve(record_root=tmp_path)


# -- all the cores, then more machines ---------------------------------------------------------
def _resolved(n, spans):
    from trb_ros.ros.sections import Section, SectionsFile
    return SectionsFile(sections=tuple(
        Section(namespace=f'/line1/b{i:02d}',
                parameters={'bridge.span_m': spans[i % len(spans)], 'record.enabled': False})
        for i in range(n))).resolve()


def test_shards_are_balanced_deterministic_and_keep_identical_geometries_together():
    from trb_ros.ros.sections import assign_shards, geometry_key
    resolved = _resolved(12, [30.0, 30.0, 30.0, 24.0])          # 9 of one span, 3 of another
    parts = assign_shards(resolved, 2)
    assert [len(p) for p in parts] == [6, 6]
    assert sorted(s.index for p in parts for s in p) == list(range(1, 13))   # each once
    assert parts == assign_shards(_resolved(12, [30.0, 30.0, 30.0, 24.0]), 2)
    geoms = [{geometry_key(s) for s in p} for p in parts]
    assert len(geoms[0]) == 1 and len(geoms[1]) == 2             # the 9 split only where full
    three = assign_shards(resolved, 3)
    assert [len(p) for p in three] == [4, 4, 4]
    assert [len({geometry_key(s) for s in p}) for p in three] == [1, 1, 2]
    assert [len(p) for p in assign_shards(resolved[:1], 3)] == [1, 0, 0]


@pytest.mark.parametrize('speed', [200.0, 1e308])
def test_a_position_at_a_speed_the_model_refuses_leaves_a_fleet_line_answering(ros, tmp_path,
                                                                               speed):
    # issue 32: such a train_position on a span reached dataclasses.replace(core,
    # speed_mps=200), whose ParameterError killed the fleet's own executor thread: no
    # section answered a train any more
    from trb_ros.testing import start_fleet
    fleet = start_fleet(ros, tmp_path / 'rec', line_sections(6))
    feed = ros.node('line_feed')
    pub = feed.create_publisher(Odometry, '/line1/train_position', 10)
    assert ros.spin_until(lambda: pub.get_subscription_count() == 1, 30)
    assert ros.spin_until(lambda: all(n.last_result is not None for n in fleet.nodes), 60)
    section = fleet.nodes[2]
    pub.publish(conv.odometry_message('T1', 85.0, speed, Time(sec=1_800_000_000)))
    assert ros.spin_until(lambda: section.health.rejected == 1, 30)
    assert 'train_position rejected: train_position: twist.twist.linear.x' in \
        section.health.last_rejection and 'allowed' in section.health.last_rejection
    before = section.worker_stats.recomputes
    pub.publish(conv.odometry_message('T2', 85.0, 15.0, Time(sec=1_800_000_001)))
    assert ros.spin_until(lambda: section.worker_stats.recomputes == before + 1, 30)
    assert fleet.unexpected_errors == 0 and section.health.unexpected_errors == 0
