"""Many sections in one process: the sections file, shared geometry, the fleet (issue 12)."""
import gc
import os
from pathlib import Path
import subprocess
import sys
import tempfile
import threading
import time

from diagnostic_msgs.msg import DiagnosticArray
import numpy as np
import pytest
from trb_ros.live.worker import ComputeShare, ModelPool
from trb_ros.model import GeometryCache, TRBModel, TRBParameters
from trb_ros.recording.mcap import read_messages
from trb_ros.ros.interface import LATCHED, TOPICS
from trb_ros.ros.messages import fastener_message, twist_message
from trb_ros.ros.sections import record_budget_warnings, Section, SectionsError, SectionsFile
from trb_ros.testing import start_fleet

ROOT = Path(__file__).resolve().parents[2]
CONFIG = ROOT / 'config' / 'nanchang_metro.yaml'
FLEET_EXE = Path(sys.executable).with_name('trb_spectra_fleet')
SWEEP = {'model.pad_solver': 'sweep'}       # no background eigen builds: a quicker test


# -- the sections file (no ROS) -------------------------------------------------------------
def test_sections_file_round_trip_and_resolve(tmp_path):
    spec = SectionsFile(base='nanchang_metro.yaml', workers=2, directory=tmp_path, sections=(
        Section(namespace='/line1/bridge_017',
                parameters={'section_id': 'b17', 'fastener.stiffness_n_per_m': 3.0e+7,
                            'excitation.measured_wavelength_m': [0.1, 1.0],
                            'excitation.measured_level_db': [0.0, 10.0]},
                remap={'speed': '/line1/train/speed'}),
        Section(namespace='/line1/bridge_018')))
    (tmp_path / 'nanchang_metro.yaml').write_text(CONFIG.read_text())
    spec.write(tmp_path / 'line.yaml')
    back = SectionsFile.read(tmp_path / 'line.yaml')
    assert back.sections == spec.sections and back.base == spec.base and back.workers == 2
    a, b = SectionsFile(base=spec.base, directory=tmp_path, sections=spec.sections[:1] + (
        Section(namespace='/line1/bridge_018'),)).resolve()
    # the section's values over the base file's: the base (config/nanchang_metro.yaml) says
    # record.directory: trb_recordings and 4.0e+7 N/m pads
    assert a.parameters['fastener.stiffness_n_per_m'] == 3.0e+7
    assert b.parameters['fastener.stiffness_n_per_m'] == 4.0e+7
    assert (a.section_id, b.section_id) == ('b17', 'bridge_018')    # default: last name
    assert a.parameters['record.directory'] == str(Path('trb_recordings') / 'b17')
    assert b.parameters['record.directory'] == str(Path('trb_recordings') / 'bridge_018')
    assert a.node_name == '/line1/bridge_017/trb_spectra'
    assert a.ros_arguments() == ['--ros-args', '-r', 'speed:=/line1/train/speed']
    assert b.ros_arguments() == []


@pytest.mark.parametrize('sections, expected', [
    ([{'namespace': '/a/b1'},
      {'namespace': '/a/b2', 'parameters': {'fastener.stifness_n_per_m': 3.0e+7}}],
     "section 2 (/a/b2): unknown parameter 'fastener.stifness_n_per_m'; did you mean "
     "'fastener.stiffness_n_per_m'?"),
    ([{'namespace': '/a/b1', 'parameters': {'fastener.loss_factor': 1.5}}],
     'section 1 (/a/b1): fastener.loss_factor = 1.5 is out of range; allowed: [0, 1)'),
    ([{'namespace': '/a/b1', 'parameters': {'input.min_speed_mps': -1.0}}],
     'section 1 (/a/b1): input.min_speed_mps = -1 is out of range; allowed: [0, 150] m/s'),
    ([{'namespace': '/a/b1'}, {'namespace': '/a/b1'}],
     "section 2 (/a/b1): namespace /a/b1 is section 1's too"),
    ([{'namespace': '/a/b1'}, {'namespace': '/c/b1'}],
     "section 2 (/c/b1): section_id 'b1' is section 1's too"),
    ([{'namespace': 'a/b1'}], "section 1 (a/b1): namespace 'a/b1'; allowed: /name"),
    ([{'namespace': '/a/1b'}], "section 1 (/a/1b): namespace '/a/1b'"),
    ([{'namespace': '/a/b', 'parameters': {'section_id': '../up'}}],
     "section 1 (/a/b): section_id = '../up' is not allowed; allowed: 1-64 letters"),
    ([{'namespace': '/a/b', 'remap': {'speed': 'bad topic'}}],
     "section 1 (/a/b): remap 'speed': 'bad topic'"),
    ([{'namespace': '/a/b1'}, {'namespace': '/a/b2', 'parameters': {'model.math_threads': 2}}],
     "section 2 (/a/b2): model.math_threads = 2 differs from section 1's"),
    ([{'namespace': '/a/b', 'parameters': {'analysis.df_hz': 0.001}}],
     'section 1 (/a/b): analysis.df_hz = 0.001 makes the case too large'),   # check_cost
])
def test_a_bad_section_is_one_line_naming_it(tmp_path, sections, expected):
    spec = SectionsFile.from_yaml(
        SectionsFile(sections=tuple(Section(**s) for s in sections)).to_yaml(), tmp_path)
    with pytest.raises(SectionsError) as e:
        spec.resolve()
    text = str(e.value)
    assert text.startswith(expected) and '\n' not in text, text


@pytest.mark.parametrize('text, expected', [
    ('sections: []', 'x.yaml: 0 sections; allowed: 1 to 1000'),
    ('section: []', 'x.yaml: expected a mapping with "sections: [...]"'),
    ('sections: [{namespace: /a}]\nbases: x', "x.yaml: unknown key 'bases'"),
    ('sections: [{namespace: /a, params: {}}]', "x.yaml: section 1 (/a): unknown key 'params'"),
    ('workers: -1\nsections: [{namespace: /a}]', 'x.yaml: workers = -1; allowed'),
    ('sections: [{namespace: /a}]\nbase: missing.yaml', 'base: '),
    ('sections: [{namespace: /a, parameters: [1]}]', 'x.yaml: section 1 (/a): parameters'),
])
def test_a_bad_sections_file_is_one_line(tmp_path, text, expected):
    path = tmp_path / 'x.yaml'
    path.write_text(text)
    with pytest.raises(SectionsError) as e:
        SectionsFile.read(path).resolve()
    assert expected in str(e.value) and '\n' not in str(e.value), str(e.value)
    assert str(e.value).startswith('base: ') or str(e.value).startswith(str(path))


def test_record_budgets_over_the_disk_are_a_warning():
    def line(**p):
        return SectionsFile(sections=tuple(
            Section(namespace=f'/l/b{i}', parameters=p) for i in range(3))).resolve()
    # the default 200 GB each: 600 GB on a 500 GB disk
    (w,) = record_budget_warnings(line(), room_bytes=lambda d: 500e9)
    assert w == ('record.max_total_bytes of the 3 sections recording on the disk of '
                 f'{Path("trb_recordings") / "b0"} add up to 600 GB, more than the 500 GB they '
                 'may use there (its free space and what their recordings already hold): set '
                 'record.max_total_bytes to at most 167 GB (e.g. in the base file)')
    assert record_budget_warnings(line(), room_bytes=lambda d: 1000e9) == []
    assert 'add up to no limit' in record_budget_warnings(
        line(**{'record.max_total_bytes': 0}), room_bytes=lambda d: 1e15)[0]
    assert record_budget_warnings(line(**{'record.enabled': False}),
                                  room_bytes=lambda d: 1.0) == []


def test_the_budget_check_counts_free_space_and_what_the_recordings_hold(tmp_path,
                                                                         monkeypatch):
    # before: it compared with the disk's total size (271 GB where 77 GB were free), so it
    # fired on the shipped example yet its advice would still fill the disk.  A disk of
    # 1000 GB with 100 GB free, and 30 GB of one section's own recordings on it
    import os
    from types import SimpleNamespace
    monkeypatch.setattr(os, 'statvfs', lambda p: SimpleNamespace(
        f_blocks=1000, f_bavail=100, f_frsize=10 ** 9, f_fsid=7))
    import trb_ros.recording.mcap as mcap
    real = mcap.own_files
    monkeypatch.setattr(mcap, 'own_files', lambda d, prefix: [
        ('20260101T000000', 0, Path(d) / f'{prefix}_20260101T000000_0.mcap', 30 * 10 ** 9)]
        if prefix == 'trb_b0' else real(d, prefix))

    def line(budget_gb):
        return SectionsFile(sections=tuple(
            Section(namespace=f'/l/b{i}',
                    parameters={'record.max_total_bytes': int(budget_gb * 1e9)})
            for i in range(2))).resolve(record_root=tmp_path)
    (w,) = record_budget_warnings(line(70))          # 140 GB > 100 free + 30 held
    assert 'add up to 140 GB, more than the 130 GB they may use there' in w
    assert 'at most 65 GB' in w
    assert record_budget_warnings(line(60)) == []    # 120 GB: fits (the total was 1000)


def test_the_shipped_line_example_puts_its_spans_on_one_feed():
    a, b, c = SectionsFile.read(ROOT / 'config' / 'fleets' / 'line1_on_a_line.yaml').resolve()
    assert [s.settings.section.chainage_m for s in (a, b, c)] == [12000.0, 12040.0, 12080.0]
    assert {s.remap['train_position'] for s in (a, b, c)} == {'/line1/train_position'}
    assert c.parameters['bridge.span_m'] == 24.0


def test_command_line_parameters_apply_to_every_section_over_the_file(tmp_path):
    # issue 33: `trb_spectra_fleet ... --ros-args -p fastener.slope:=0.2` was not applied
    # to the sections (each got its file's values as explicit overrides, which beat -p)
    example = ROOT / 'config' / 'fleets' / 'line1_example.yaml'
    spec = SectionsFile.read(example)
    a, b, c = spec.resolve(overrides={'fastener.slope': 0.2, 'fastener.stiffness_n_per_m':
                                      5.0e+7, 'record.directory': str(tmp_path)})
    assert {s.parameters['fastener.slope'] for s in (a, b, c)} == {0.2}
    assert {s.parameters['fastener.stiffness_n_per_m'] for s in (a, b, c)} == {5.0e+7}
    assert a.parameters['record.directory'] == str(tmp_path / 'bridge_017')   # the root
    with pytest.raises(SectionsError, match="--ros-args -p: unknown parameter 'fastener.slpe'; "
                       "did you mean 'fastener.slope'"):
        spec.resolve(overrides={'fastener.slpe': 0.2})
    with pytest.raises(SectionsError, match='-p section_id: each section has its own'):
        spec.resolve(overrides={'section_id': 'x'})
    with pytest.raises(SectionsError, match=r'section 1 \(/line1/bridge_017\): '
                       'fastener.slope = 2'):
        spec.resolve(overrides={'fastener.slope': 2.0})


def test_the_shipped_example_is_the_docs_and_starts():
    example = ROOT / 'config' / 'fleets' / 'line1_example.yaml'
    page = (ROOT / 'docs' / 'fleet.md').read_text()
    block = page.split('<!-- begin fleet example: config/fleets/line1_example.yaml -->\n')[1]
    block = block.split('<!-- end fleet example -->')[0]
    assert block == '```yaml\n' + example.read_text() + '```\n'
    a, b, c = SectionsFile.read(example).resolve()
    assert (a.parameters['fastener.stiffness_n_per_m'], b.parameters['fastener.stiffness_n_per_m'],
            c.parameters['bridge.span_m']) == (3.0e+7, 4.0e+7, 24.0)
    assert {s.remap['speed'] for s in (a, b, c)} == {'/line1/train/speed'}


# -- shared geometry (no ROS) ---------------------------------------------------------------
def test_identical_geometries_share_one_solve_and_nothing_else():
    cache = GeometryCache()
    a, b = TRBModel(geometry_cache=cache), TRBModel(geometry_cache=cache)
    p = TRBParameters()
    ra, rb_ = a.compute(p), b.compute(p)
    # one rail-bridge solution, and (same coach, same pads) one pad stage
    assert cache.builds == {'geometry': 1, 'pads': 1} and cache.hits == cache.builds
    assert a._s.geometry[2] is b._s.geometry[2] and a._s.pads is b._s.pads
    alone = TRBModel().compute(p)                           # a model of its own
    assert np.array_equal(ra.acceleration_m_s2, alone.acceleration_m_s2)
    assert np.array_equal(rb_.acceleration_m_s2, alone.acceleration_m_s2)
    # a pad change and a speed change in a leave b's next result exactly as it was
    soft = a.compute(p.replace(**{'fastener.stiffness_n_per_m': 2.0e+7}))
    assert cache.builds['pads'] == 2 and a._s.pads is not b._s.pads
    assert np.array_equal(soft.acceleration_m_s2, TRBModel().compute(
        p.replace(**{'fastener.stiffness_n_per_m': 2.0e+7})).acceleration_m_s2)
    a.compute(p.replace(speed_mps=25.0))
    assert np.array_equal(b.compute(p).acceleration_m_s2, alone.acceleration_m_s2)
    # another geometry is its own entry; an entry goes with its last model
    c = TRBModel(geometry_cache=cache)
    c.compute(p.replace(**{'bridge.span_m': 24.0}))
    assert cache.builds == {'geometry': 2, 'pads': 3}
    assert len(cache) == 4          # two geometries, the pads of a and b, and of c
    del c
    gc.collect()
    assert len(cache) == 2


def test_a_geometry_asked_for_by_two_threads_is_built_once():
    cache = GeometryCache()
    models = [TRBModel(geometry_cache=cache) for _ in range(3)]
    threads = [threading.Thread(target=m.compute, args=(TRBParameters(),)) for m in models]
    for t in threads:
        t.start()
    for t in threads:
        t.join(120)
    assert cache.builds == {'geometry': 1, 'pads': 1}
    assert cache.hits == {'geometry': 2, 'pads': 2}
    assert models[0]._s.geometry[2] is models[2]._s.geometry[2]


@pytest.mark.slow
def test_a_pool_adopts_the_eigen_solution_another_pool_built():
    share = ComputeShare(slots=2)
    first = ModelPool(background=False, share=share)
    second = ModelPool(background=False, share=share)
    p = TRBParameters()
    assert first.compute(p, 'eigen')[1] == 'sweep'      # then builds eigen in the caller
    assert first.eigen_state == 'ready'
    built = dict(share.geometries.builds)
    result, solver = second.compute(p, 'eigen')
    assert solver == 'eigen' and second.eigen_state == 'ready'
    assert share.geometries.builds == built                  # nothing built for it
    assert np.array_equal(result.acceleration_m_s2,
                          first.compute(p, 'eigen')[0].acceleration_m_s2)
    alone = TRBModel(pad_solver='eigen').compute(p)
    assert np.array_equal(result.acceleration_m_s2, alone.acceleration_m_s2)


def test_the_compute_share_bounds_parallel_work():
    share = ComputeShare(slots=2)
    inside, peak, lock = [0], [0], threading.Lock()

    def work():
        with share.compute_slot():
            with lock:
                inside[0] += 1
                peak[0] = max(peak[0], inside[0])
            time.sleep(0.05)
            with lock:
                inside[0] -= 1
    threads = [threading.Thread(target=work) for _ in range(8)]
    for t in threads:
        t.start()
    for t in threads:
        t.join(30)
    assert peak[0] == 2 and share.peak_active == 2 and share.active == 0
    with pytest.raises(ValueError, match='slots = 0'):
        ComputeShare(slots=0, builds=0)


# -- the fleet in one Context --------------------------------------------------------------
def _bands_sub(ros, probe, topic, got):
    probe.create_subscription(DiagnosticArray, topic, got.append, LATCHED.profile())


def test_a_fleet_shares_geometry_and_keeps_sections_apart(ros, tmp_path):
    sections = [Section(namespace='/line1/bridge_a', parameters=dict(SWEEP),
                        remap={'speed': '/line1/train/speed'}),
                Section(namespace='/line1/bridge_b', parameters=dict(SWEEP),
                        remap={'speed': '/line1/train/speed'}),
                Section(namespace='/line1/bridge_c',
                        parameters={**SWEEP, 'bridge.span_m': 24.0})]
    fleet = start_fleet(ros, tmp_path, sections, workers=2)
    a, b, c = fleet.nodes
    assert [n.get_fully_qualified_name() for n in fleet.nodes] == [
        '/line1/bridge_a/trb_spectra', '/line1/bridge_b/trb_spectra',
        '/line1/bridge_c/trb_spectra']
    assert ros.spin_until(lambda: all(n.last_result is not None for n in fleet.nodes), 60)
    # a and b have one geometry: it was solved once; c's is its own
    assert fleet.share.geometries.builds == {'geometry': 2, 'pads': 2}
    assert fleet.share.geometries.hits == {'geometry': 1, 'pads': 1}
    # each records into <record_dir>/<section_id>, and has its own diagnostics names
    assert [n.get_parameter('record.directory').value for n in fleet.nodes] == [
        str(tmp_path / s) for s in ('bridge_a', 'bridge_b', 'bridge_c')]
    probe = ros.node('fleet_probe')
    diags, bands_a, bands_b = [], [], []
    probe.create_subscription(DiagnosticArray, '/diagnostics', diags.append, 10)
    _bands_sub(ros, probe, '/line1/bridge_a/trb_spectra/bands', bands_a)
    _bands_sub(ros, probe, '/line1/bridge_b/trb_spectra/bands', bands_b)
    names = set()
    assert ros.spin_until(lambda: names.update(
        st.name for d in diags for st in d.status) or len(names) >= 6, 30), names
    assert {f'/line1/bridge_{x}/trb_spectra: {k}' for x in 'abc'
            for k in ('health', 'recorder')} <= names
    assert ros.spin_until(lambda: bands_a and bands_b, 30)
    assert bands_a[-1].status[0].hardware_id == 'bridge_a'
    # a pad change in a: a recomputes, b's results stay as they were
    b_before = b.last_result
    fp = probe.create_publisher(TOPICS['fastener_params'].message_class(),
                                '/line1/bridge_a/fastener_params',
                                TOPICS['fastener_params'].qos.profile())
    assert ros.spin_until(lambda: fp.get_subscription_count(), 20)
    fp.publish(fastener_message(probe.get_clock().now().to_msg(),
                                stiffness_n_per_m=2.5e+7))
    assert ros.spin_until(lambda: a.last_result.parameters.fastener.stiffness_n_per_m == 2.5e+7,
                          30)
    ros.spin_for(0.5)
    assert b.last_result is b_before
    ref = TRBModel().compute(a.last_result.parameters)        # a model of its own
    assert np.array_equal(a.last_result.acceleration_m_s2, ref.acceleration_m_s2)
    # one speed feed remapped to a and b: both recompute at that speed, c does not
    sp = probe.create_publisher(TOPICS['speed'].message_class(), '/line1/train/speed',
                                TOPICS['speed'].qos.profile())
    assert ros.spin_until(lambda: sp.get_subscription_count() == 2, 20)
    c_before = c.last_result

    def sped():
        sp.publish(twist_message(21.5, probe.get_clock().now().to_msg()))
        return all(n.last_result.parameters.speed_mps == 21.5 for n in (a, b))
    assert ros.spin_until(sped, 30)
    assert c.last_result is c_before
    ref_b = TRBModel().compute(TRBParameters().replace(speed_mps=21.5))
    assert np.array_equal(b.last_result.acceleration_m_s2, ref_b.acceleration_m_s2)


def test_one_pad_temperature_sensor_remapped_to_two_sections_sets_both(ros, tmp_path):
    # issue 34: a section's pad_temperature is remappable, so one sensor serves two spans;
    # the third section keeps its own topic and its temperature
    sensor = '/line1/deck_sensor/temperature'
    sections = [Section(namespace=f'/line1/bridge_{x}', parameters=dict(SWEEP),
                        remap={'pad_temperature': sensor}) for x in 'ab']
    sections.append(Section(namespace='/line1/bridge_c', parameters=dict(SWEEP)))
    fleet = start_fleet(ros, tmp_path, sections, workers=2)
    a, b, c = fleet.nodes
    assert ros.spin_until(lambda: all(n.last_result is not None for n in fleet.nodes), 60)
    probe = ros.node('temperature_probe')
    from trb_ros.ros.messages import temperature_message
    pub = probe.create_publisher(TOPICS['pad_temperature'].message_class(), sensor,
                                 TOPICS['pad_temperature'].qos.profile())
    assert ros.spin_until(lambda: pub.get_subscription_count() == 2, 20)
    pub.publish(temperature_message(-8.0, probe.get_clock().now().to_msg()))
    assert ros.spin_until(lambda: all(
        n.last_result.parameters.fastener.temperature_c == -8.0 for n in (a, b)), 30)
    assert c.last_result.parameters.fastener.temperature_c == 20.0
    assert c.get_parameter('fastener.temperature_c').value == 20.0


@pytest.mark.slow
def test_a_slow_section_does_not_stall_the_others(ros, tmp_path):
    # "slow": a frequency step of 0.03 Hz (6633 frequencies) costs several seconds
    slow = {**SWEEP, 'analysis.df_hz': 0.03, 'model.max_memory_bytes': 2 << 30}
    fleet = start_fleet(ros, tmp_path, [Section(namespace='/s/slow', parameters=slow),
                                        Section(namespace='/s/fast', parameters=dict(SWEEP))],
                        workers=2)
    s, f = fleet.nodes
    assert ros.spin_until(lambda: f.last_result is not None, 60)
    probe = ros.node('slow_probe')
    sp = probe.create_publisher(TOPICS['speed'].message_class(), '/s/fast/speed',
                                TOPICS['speed'].qos.profile())
    assert ros.spin_until(lambda: sp.get_subscription_count(), 20)
    answered_while_slow_computed = []

    def fast_answers():
        sp.publish(twist_message(23.0, probe.get_clock().now().to_msg()))
        if f.last_result.parameters.speed_mps == 23.0:
            answered_while_slow_computed.append(s.last_result is None)
            return True
        return False
    assert ros.spin_until(fast_answers, 30)
    assert answered_while_slow_computed == [True], 'the fast section waited for the slow one'
    assert ros.spin_until(lambda: s.last_result is not None, 120)
    assert fleet.share.peak_active <= 2


# -- the fleet as users run it ------------------------------------------------------------
def _write_line(tmp_path, n=2, remap=None, **extra):
    spec = SectionsFile(base=str(CONFIG), directory=tmp_path, sections=tuple(
        Section(namespace=f'/line1/bridge_{i:03d}', parameters={**SWEEP, **extra},
                remap=remap or {})
        for i in range(n)))
    path = tmp_path / 'line.yaml'
    spec.write(path)
    return path


def _start(path, cwd, *extra):
    out = tempfile.TemporaryFile('w+')
    p = subprocess.Popen([str(FLEET_EXE), '--sections', str(path), *extra], cwd=cwd,
                         stdout=out, stderr=out, text=True, env=os.environ.copy())
    p.out = out
    return p


def test_each_section_records_its_own_parameter_events_through_one_subscription(ros, tmp_path):
    # before: every section subscribed to /parameter_events, so each of the ~90 events a
    # section publishes as it declares its parameters was delivered to every other section:
    # 100 sections took 22 s to start (6 s now), 200 took 106 s (15 s)
    from rcl_interfaces.msg import ParameterEvent
    from rclpy.parameter import Parameter
    from rclpy.serialization import deserialize_message
    sections = [Section(namespace=f'/line1/bridge_{x}', parameters=dict(SWEEP)) for x in 'abc']
    fleet = start_fleet(ros, tmp_path, sections)
    assert ros.spin_until(lambda: all(n.last_result is not None for n in fleet.nodes), 60)
    own = [n for n in fleet.nodes for s in n.subscriptions if s.topic_name == '/parameter_events']
    assert own == []                                    # no section subscribes itself ...
    assert [s.topic_name for s in fleet.node.subscriptions].count('/parameter_events') == 1
    # ... the fleet's own node does, once
    a, b, c = fleet.nodes
    assert b.set_parameters([Parameter('fastener.slope', value=0.2)])[0].successful
    assert c.set_parameters([Parameter('fastener.loss_factor', value=0.3)])[0].successful
    ros.spin_for(1.0)
    for n in fleet.nodes:
        ros.executor.remove_node(n)
        ros.nodes.remove(n)
        n.destroy_node()
    events = {}
    for x in 'abc':
        (f,) = list((tmp_path / f'bridge_{x}').glob('*.mcap'))
        events[x] = [deserialize_message(m.data, ParameterEvent)
                     for m in read_messages(f).messages if m.topic == '/parameter_events']
    assert {e.node for e in events['b']} == {'/line1/bridge_b/trb_spectra'}
    assert {e.node for e in events['c']} == {'/line1/bridge_c/trb_spectra'}
    assert any(p.name == 'fastener.slope' for e in events['b'] for p in e.changed_parameters)
    assert any(p.name == 'fastener.loss_factor' for e in events['c']
               for p in e.changed_parameters)
    assert not any(e.node != '/line1/bridge_a/trb_spectra' for e in events['a'])


def test_a_stop_after_the_sections_started_finishes_every_file_and_thread(ros, tmp_path,
                                                                          monkeypatch):
    # before: a stop signal as the fleet made its own node, its sections built and
    # recording, passed the constructor's clean-up: the process ended with every file cut
    # (a 200-section fleet, CI).  Here the stop comes as an exception at that moment.
    import trb_ros.ros.fleet as fleet_module
    sections = [Section(namespace=f'/line1/bridge_{x}', parameters=dict(SWEEP)) for x in 'ab']
    writers = {t for t in threading.enumerate() if t.name == 'trb-mcap-writer'}

    def stopped_at_the_fleets_own_node(*args, **kwargs):
        end = time.monotonic() + 60
        while len(list(tmp_path.rglob('*.mcap'))) < 2 and time.monotonic() < end:
            time.sleep(0.05)            # both sections have opened their files
        raise KeyboardInterrupt
    monkeypatch.setattr(fleet_module, 'Node', stopped_at_the_fleets_own_node)
    monkeypatch.setattr(fleet_module, 'ignore_stop_signals', lambda: None)  # pytest's own
    with pytest.raises(KeyboardInterrupt):
        start_fleet(ros, tmp_path, sections)
    files = sorted(tmp_path.rglob('*.mcap'))
    assert len(files) == 2 and not [f for f in files if read_messages(f).truncated]
    assert {t for t in threading.enumerate() if t.name == 'trb-mcap-writer'} <= writers


@pytest.mark.parametrize('fails', ['at its parameters', 'midway'])
def test_a_node_that_cannot_start_leaves_nothing_on_the_graph(ros, tmp_path, monkeypatch,
                                                              fails):
    # a node whose start-up failed was left to the garbage collector with its subscriptions
    # and parameter services on the graph, never answering: after the midway case, a
    # trb-publish process counted its /speed reader with no node running, and the section_id
    # tests of test_parameter_policy left four nodes' parameter services (the likely cause of
    # a CI failure: 2 /speed readers in a later test, and a parameter get timed out).  Both
    # cases fail on the old constructor.
    import trb_ros.ros.node as node_module
    from trb_ros.ros.launch import StartupError
    from trb_ros.testing import start_node
    probe = ros.node('graph_probe')
    if fails == 'midway':               # the section and its subscriptions made, then a stop
        def stopped(*args, **kwargs):
            raise KeyboardInterrupt
        monkeypatch.setattr(node_module, 'record_budget_warnings', stopped)
        with pytest.raises(KeyboardInterrupt) as failed:
            start_node(ros, tmp_path)
    else:
        with pytest.raises(StartupError) as failed:
            start_node(ros, tmp_path, section_id='../victim')
    # the caller still holds the exception (its traceback, the half-made node), as pytest does

    def on_the_graph():
        return ([n for n in probe.get_node_names() if n == 'trb_spectra'],
                probe.count_subscribers('/speed'),
                # rclpy (jazzy) leaves get_type_description of any node it destroyed
                [s for s, _ in probe.get_service_names_and_types()
                 if '/trb_spectra/' in s and not s.endswith('/get_type_description')])
    assert ros.spin_until(lambda: on_the_graph() == ([], 0, []), 10), on_the_graph()
    assert failed.value is not None


def test_a_node_whose_start_up_fails_midway_leaves_no_thread_running(ros, tmp_path,
                                                                     monkeypatch):
    # a failure after the section and its recorder started (here: the budget check) stops
    # both before the exception leaves the constructor
    import trb_ros.ros.node as node_module
    before = set(threading.enumerate())

    def fails(*args, **kwargs):
        raise KeyboardInterrupt
    monkeypatch.setattr(node_module, 'record_budget_warnings', fails)
    with pytest.raises(KeyboardInterrupt):
        node_module.TRBSpectraNode(context=ros.context, parameter_overrides=[])
    left = [t.name for t in set(threading.enumerate()) - before if t.is_alive()]
    assert left == []
