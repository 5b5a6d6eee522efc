"""
What the Foxglove channels carry (issue 35), without a server or a graph: numbers, units, axes.

The inputs are the node's own messages, encoded and decoded by trb_ros.ros.messages from a
result of the model; the view must turn every KeyValue string into a JSON number.
"""
import json
import math

import pytest
from trb_ros.live.alarms import Level
from trb_ros.model import figure_names, TRBModel, TRBParameters
from trb_ros.ros import messages as conv
from trb_ros.ros.settings import NodeSettings
from trb_ros.view import (figure_along_line, line_scene, LineState, render, schema_of,
                          SectionView, unit_of)


@pytest.fixture(scope='module')
def result():
    return TRBModel(pad_solver='sweep').compute(TRBParameters())


def _time():
    from builtin_interfaces.msg import Time
    return Time(sec=1_800_000_000, nanosec=5)


def test_every_band_figure_is_a_json_number_with_its_unit(result):
    from trb_ros.live.alarms import thresholds
    msg = conv.bands_message(result, stamp=_time(), section_id='b1',
                             limits=thresholds(NodeSettings()))
    obj = render('bands', conv.bands_from_message(msg), section='/a/trb_spectra')
    json.dumps(obj, allow_nan=False)                        # JSON, no NaN
    for model in ('CS', 'FDS'):
        for comp in ('car_body', 'bogie', 'wheelset', 'rail', 'bridge'):
            figs = obj[model][comp]
            for name in figure_names():
                assert isinstance(figs[name], float) or figs[name] is None, (model, comp, name)
            # the same number as the model's result, not a rounded text
            assert figs['vlz_max_db'] == pytest.approx(result.figures(model, comp)['vlz_max_db'],
                                                       rel=1e-12)
    assert obj['speed_mps'] == TRBParameters().speed_mps and obj['stamp_s'] == 1800000000.000000005
    assert obj['pad_temperature_c'] == 20.0 and obj['level'] in (0, 1, 2)
    schema = schema_of('bands', obj)
    rail = schema['properties']['FDS']['properties']['rail']['properties']
    assert rail['vlz_max_db']['description'] == 'vlz_max_db (dB re 1e-6 m/s^2)'
    assert rail['high_rms_m_s2']['description'] == 'high_rms_m_s2 (m/s^2)'
    assert rail['high_peak_hz']['description'] == 'high_peak_hz (Hz)'
    assert schema['properties']['speed_mps']['description'] == 'speed_mps (m/s)'
    assert schema['properties']['pad_temperature_c']['description'] == 'pad_temperature_c (degC)'


def test_a_spectrum_carries_its_axis_beside_its_levels(result):
    s = render('spectra', conv.spectra_from_message(conv.spectra_message(result, _time())),
               section='/a/trb_spectra')
    assert s['frequency_hz'] == pytest.approx(list(result.frequency_hz))
    assert len(s['FDS']['rail']) == len(s['CS']['car_body']) == result.frequency_hz.size
    i, j = result.models.index('FDS'), result.components.index('rail')
    assert s['FDS']['rail'] == pytest.approx(list(result.acceleration_m_s2[i, j]), rel=1e-12)
    t = render('third_octave', conv.third_octave_from_message(
        conv.third_octave_message(result, _time())), section='/a/trb_spectra')
    assert t['band_hz'][0] == 1.25 and len(t['FDS']['bridge']) == len(t['band_hz'])
    level = [v for v in t['FDS']['bridge'] if v is not None]
    assert level and all(isinstance(v, float) for v in level)


def test_a_pad_estimate_is_numbers_and_its_interval_two_numbers():
    from test_conversions import _estimate
    e = _estimate()
    msg = conv.pad_estimate_message(e, stamp=_time(), section_id='b1', level=Level.WARN,
                                    message='m', passage_ids=('p0', 'p1'))
    obj = render('pad_estimate', conv.pad_estimate_from_message(msg), section='/a/trb_spectra')
    k = 'fastener.stiffness_n_per_m'
    assert obj[k] == e.estimate[k] and obj['k0_ci90'] == list(e.ci90[k])
    assert obj['drift_ratio'] == pytest.approx(0.3) and obj[f'{k}.identifiable'] is True
    assert obj['passage_temperature_c'] == [15.0, -5.0] and obj['level'] == 'WARN'
    assert obj['band_hz'] == [20.0, 25.0]


def test_text_that_is_not_a_number_stays_text_and_non_finite_is_null():
    obj = render('health', {'rejected': '3', 'last_rejection': 'speed: bad', 'rate_hz': 'nan',
                            'holding': 'false'}, section='/a')
    assert obj == {'section': '/a', 'rejected': 3.0, 'last_rejection': 'speed: bad',
                   'rate_hz': None, 'holding': False}
    assert (unit_of('x_n_per_m'), unit_of('passages'), unit_of('compute_s')) == ('N/m', '', 's')
    with pytest.raises(ValueError, match="output kind 'nope'; allowed: bands"):
        render('nope', {}, section='/a')


def _decoded(update):
    """Decode an SDK SceneUpdate as a Foxglove client does: its protobuf schema."""
    from google.protobuf import descriptor_pb2, descriptor_pool, message_factory
    schema = type(update).get_schema()
    pool = descriptor_pool.DescriptorPool()
    for f in descriptor_pb2.FileDescriptorSet.FromString(schema.data).file:
        pool.Add(f)
    cls = message_factory.GetMessageClass(pool.FindMessageTypeByName(schema.name))
    return cls.FromString(update.encode())


def test_the_line_picture_puts_each_span_at_its_chainage_coloured_by_its_level():
    state = LineState(sections={
        '/l/b1/trb_spectra': SectionView(chainage_m=100.0, span_m=30.0, level=0, pad_level=1,
                                         figure=110.0),
        '/l/b2/trb_spectra': SectionView(chainage_m=130.0, span_m=24.0, level=2, figure=120.5),
        '/solo/trb_spectra': SectionView()},                      # off the line: not drawn
        trains={'T1': 115.0})
    scene = _decoded(line_scene(state))
    ents = {e.id: e for e in scene.entities}
    assert set(ents) == {'section:/l/b1/trb_spectra', 'section:/l/b2/trb_spectra', 'train:T1'}
    b1, b2 = ents['section:/l/b1/trb_spectra'], ents['section:/l/b2/trb_spectra']
    assert (b1.cubes[0].pose.position.x, b1.cubes[0].size.x) == (115.0, 30.0)
    assert (b2.cubes[0].pose.position.x, b2.cubes[0].size.x) == (142.0, 24.0)
    assert (b1.cubes[0].color.g, b2.cubes[0].color.r) == (pytest.approx(0.7), pytest.approx(0.85))
    assert b1.cubes[1].color.r == pytest.approx(1.0)           # pad drift WARN: amber
    assert b1.texts[0].text == 'b1'
    assert ents['train:T1'].spheres[0].pose.position.x == 115.0
    along = figure_along_line(state, 'vlz_max_db')
    assert along == {'figure': 'vlz_max_db', 'chainage_m': [115.0, 142.0],
                     'value': [110.0, 120.5], 'section': ['/l/b1/trb_spectra',
                                                          '/l/b2/trb_spectra']}
    assert math.isnan(SectionView().chainage_m)


def _resolve(obj, path):
    """Follow a Foxglove message path's fields (``a.b.c`` or ``a.b[:]``) through ``obj``."""
    for part in path.removesuffix('[:]').split('.'):
        obj = obj[part]
    return obj


def test_the_shipped_layout_reads_fields_the_channels_write(result):
    # docs/foxglove/line1_bridge_017.json is line_layout's (trb-foxglove --layout), and each
    # of its plots' paths names a channel the bridge serves and a field it writes: an array
    # where the path slices ([:]), a number where it plots over time
    from pathlib import Path
    from test_conversions import _estimate
    from trb_ros.live.alarms import thresholds
    from trb_ros.view import ALONG_LINE_TOPIC, layout_paths, line_layout
    root = Path(__file__).resolve().parents[2]
    section = '/line1/bridge_017/trb_spectra'
    shipped = (root / 'docs' / 'foxglove' / 'line1_bridge_017.json').read_text()
    assert shipped == line_layout(section).to_json() + '\n'
    stamp = _time()
    objects = {
        f'{section}/bands': render('bands', conv.bands_from_message(conv.bands_message(
            result, stamp=stamp, section_id='b', limits=thresholds(NodeSettings()))),
            section=section),
        f'{section}/spectra': render('spectra', conv.spectra_from_message(
            conv.spectra_message(result, stamp)), section=section),
        f'{section}/third_octave': render('third_octave', conv.third_octave_from_message(
            conv.third_octave_message(result, stamp)), section=section),
        f'{section}/pad_estimate': render('pad_estimate', conv.pad_estimate_from_message(
            conv.pad_estimate_message(_estimate(), stamp=stamp, section_id='b',
                                      level=Level.OK, message='')), section=section),
        ALONG_LINE_TOPIC: figure_along_line(LineState(sections={section: SectionView(
            chainage_m=0.0, span_m=30.0, figure=1.0)}), 'vlz_max_db')}
    paths = layout_paths(shipped)
    assert len(paths) >= 20
    for p in paths:
        topic, _, field_path = p.partition('.')
        value = _resolve(objects[topic], field_path)
        if p.endswith('[:]'):
            assert isinstance(value, list) and value, p
        else:
            assert isinstance(value, float), p
    assert '"/trb_foxglove/line":{"visible":true}' in shipped


def test_a_passage_is_numbers_with_its_train(result):
    from trb_ros.line import TrainPassage
    from trb_ros.live.alarms import thresholds
    bands = conv.bands_message(result, stamp=_time(), section_id='b1',
                               limits=thresholds(NodeSettings()))
    p = TrainPassage(train_id='T7', direction=1, entry_stamp_s=1.0, last_stamp_s=2.0,
                     last_received_s=0.0, exit_stamp_s=3.0)
    msg = conv.passage_message(p, bands.status, stamp=_time())
    obj = render('passage', conv.passage_from_message(msg), section='/l/b1/trb_spectra')
    assert obj['train_id'] == 'T7' and obj['direction'] == 1.0 and obj['complete'] is False
    assert isinstance(obj['FDS']['bridge']['vlz_max_db'], float)
    assert obj['FDS']['bridge']['results'] == 'own'


def test_the_case_is_at_the_top_and_a_residual_is_arrays_of_numbers(result):
    from test_conversions import _estimate
    from trb_ros.live.alarms import thresholds
    from trb_ros.measurement import ComponentLevels
    import dataclasses
    import numpy as np
    msg = conv.bands_message(result, stamp=_time(), section_id='b1',
                             limits=thresholds(NodeSettings()))
    obj = render('bands', conv.bands_from_message(msg), section='/a')
    case = {k: obj[k] for k in conv.CASE_VALUE_KEYS}              # speed, pads, geometry
    p = TRBParameters()
    assert (case['span_m'], case['coaches']) == (p.bridge.span_m, p.vehicle.coaches)
    assert case['df_hz'] == p.analysis.df_hz
    assert obj['pad_model'] == 'FDS' and 'vlz_max_db' not in obj
    levels = ComponentLevels(passage_id='p1', component='rail', band_hz=(50.0, 63.0, 80.0),
                             measured_db=np.array([1.0, 2.0, 3.0]), cs_db=np.zeros(3),
                             fds_db=np.ones(3), fitted_db=np.full(3, 2.0))
    e = dataclasses.replace(_estimate(), per_component=(levels,))
    res = conv.residual_message(e, 'p1', stamp=_time(), section_id='b1')
    r = render('residual', conv.residual_from_message(res), section='/a')['rail']
    assert r['band_hz'] == [50.0, 63.0, 80.0] and r['measured_db'] == [1.0, 2.0, 3.0]
    assert r['fitted_db'] == [2.0, 2.0, 2.0] and isinstance(r['residual_rms_fitted_db'], float)
