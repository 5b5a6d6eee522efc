"""Message <-> model conversions, without a ROS graph (no rclpy Context)."""
import math

from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import TwistStamped
import numpy as np
import pytest
from trb_ros.live.alarms import Level, thresholds
from trb_ros.model import compute_spectra, fit_fds_law, TRBParameters
from trb_ros.ros import messages as conv
from trb_ros.ros.settings import NODE_PARAMETER_SPECS, NodeSettings, validate_node_values


@pytest.fixture(scope='module')
def result():
    return compute_spectra(TRBParameters())


def _diag(**kv):
    st = DiagnosticStatus(name='fastener', values=[KeyValue(key=k, value=str(v))
                                                   for k, v in kv.items()])
    return DiagnosticArray(status=[st])


def test_speed_magnitude_and_nan():
    m = TwistStamped()
    m.twist.linear.x = -12.5
    assert conv.speed_from_twist(m) == 12.5
    m.twist.linear.x = math.nan
    with pytest.raises(conv.InputError, match='not a finite speed'):
        conv.speed_from_twist(m)


def test_fit_recovers_eq28_exactly():
    # synthetic curve from Eq. (28): K = K0 (f/f0)^k with K0 = 5e7 N/m, k = 0.15, f0 = 4 Hz
    f = np.array([2.0, 5.0, 10.0, 40.0, 100.0])
    K = 5e7 * (f / 4.0) ** 0.15
    fit = fit_fds_law(f, K, 4.0)
    assert fit.stiffness_n_per_m == pytest.approx(5e7, rel=1e-10)
    assert fit.slope == pytest.approx(0.15, rel=1e-10)
    assert fit.r_squared == pytest.approx(1.0) and fit.rms_log10_residual < 1e-12


def test_fit_quality_reported_for_noisy_data():
    rng = np.random.default_rng(1)
    f = np.geomspace(2, 200, 30)
    K = 4e7 * (f / 4) ** 0.13 * 10 ** rng.normal(0, 0.02, f.size)
    fit = fit_fds_law(f, K, 4.0)
    assert 0.1 < fit.slope < 0.16 and 0.8 < fit.r_squared < 1.0
    assert fit.rms_log10_residual == pytest.approx(0.02, rel=0.4)


@pytest.mark.parametrize('f, K, message', [
    ([4.0], [4e7], 'a fit needs at least 2'),
    ([4.0, 8.0], [4e7, -1.0], 'must be > 0'),
    ([4.0, 4.0], [4e7, 5e7], 'all points at one frequency'),
    ([4.0, math.nan], [4e7, 5e7], 'finite'),
    ([4.0, 8.0, 16.0], [4e7, 5e7], '3 frequencies but 2 stiffness'),
])
def test_fit_rejects_bad_curves(f, K, message):
    with pytest.raises(ValueError, match=message):              # the model's: ValueError
        fit_fds_law(f, K, 4.0)
    msg = conv.fastener_message(measured_frequency_hz=','.join(map(str, f)),
                                measured_stiffness_n_per_m=','.join(map(str, K)))
    with pytest.raises(conv.InputError, match=message):         # the input's refusal
        conv.fastener_update_from_diagnostics(msg, 4.0)


def test_fastener_message_to_changes():
    upd = conv.fastener_update_from_diagnostics(
        _diag(stiffness_n_per_m='3.5e7', slope='0.2', loss_factor='0.3'), 4.0)
    assert upd.changes == {'fastener.stiffness_n_per_m': 3.5e7, 'fastener.slope': 0.2,
                           'fastener.loss_factor': 0.3}
    f = [2.0, 8.0, 32.0]
    curve = conv.fastener_update_from_diagnostics(
        _diag(measured_frequency_hz=','.join(map(str, f)),
              measured_stiffness_n_per_m=','.join(str(6e7 * (x / 5.0) ** 0.1) for x in f),
              reference_frequency_hz='5.0'), 4.0)
    assert curve.changes['fastener.reference_frequency_hz'] == 5.0
    assert curve.changes['fastener.stiffness_n_per_m'] == pytest.approx(6e7)
    assert curve.changes['fastener.slope'] == pytest.approx(0.1)


@pytest.mark.parametrize('kv, message', [
    ({'stiffnes_n_per_m': '4e7'}, "unknown key 'stiffnes_n_per_m'"),
    ({'stiffness_n_per_m': 'stiff'}, "stiffness_n_per_m = 'stiff' is not a number"),
    ({'slope': 'nan'}, 'not a finite number'),
    ({'measured_frequency_hz': '4,8'}, 'measured_stiffness_n_per_m missing'),
    ({}, 'no fastener values'),
])
def test_fastener_message_rejections(kv, message):
    with pytest.raises(conv.InputError, match=message):
        conv.fastener_update_from_diagnostics(_diag(**kv), 4.0)


def test_bands_message(result):
    nv = validate_node_values({n: s.default for n, s in NODE_PARAMETER_SPECS.items()})
    lim = thresholds(nv)
    lim.warn_rms[2] = [0.1, 1.0, 0.0]    # wheelset: low band never reached, medium band passed
    lim.error_rms[2] = [0.0, 5.0, 0.0]
    msg = conv.bands_message(result, stamp=TwistStamped().header.stamp, section_id='span-7',
                             limits=lim)
    names = [s.name for s in msg.status]
    assert names == [f'trb_spectra/{m}/{c}' for m in ('CS', 'FDS')
                     for c in ('car_body', 'bogie', 'wheelset', 'rail', 'bridge')]
    assert all(s.hardware_id == 'span-7' for s in msg.status)
    ws = msg.status[2]
    vals = {kv.key: kv.value for kv in ws.values}
    assert float(vals['medium_rms_m_s2']) == result.band('CS', 'wheelset', 'medium')['rms_m_s2']
    assert float(vals['speed_mps']) == pytest.approx(80 / 3.6)
    assert float(vals['pad_stiffness_n_per_m']) == 4.0e7
    assert set(vals) >= {f'{b}_{q}' for b in ('low', 'medium', 'high')
                         for q in ('rms_m_s2', 'peak_m_s2', 'peak_hz', 'level_db')}
    # CS wheelset medium RMS 5.17 m/s² >= error 5.0 -> ERROR, message names the band
    assert ws.level == DiagnosticStatus.ERROR
    assert ws.message.startswith('medium band RMS 5.17 m/s2 >= error 5')
    assert msg.status[0].level == DiagnosticStatus.OK and msg.status[0].message == 'OK'


def test_every_status_carries_the_declared_figures_then_the_case(result):
    # the one figure schema (model.figure_names) and the case keys (CASE_VALUE_KEYS) are
    # the ~/bands values, in order; the decoder gives the case back as model parameters
    from trb_ros.model import figure_names
    nv = validate_node_values({n: s.default for n, s in NODE_PARAMETER_SPECS.items()})
    msg = conv.bands_message(result, stamp=TwistStamped().header.stamp, section_id='s',
                             limits=thresholds(nv))
    want = [*figure_names(result.band_names), *conv.CASE_VALUE_KEYS, 'pad_model']
    assert want[:4] == ['low_rms_m_s2', 'low_peak_m_s2', 'low_peak_hz', 'low_level_db']
    assert want[12:15] == ['vlz_max_db', 'vlz_db', 'wk_rms_m_s2']
    for st in msg.status:
        assert [kv.key for kv in st.values] == want
    decoded = conv.bands_from_message(msg)
    case = conv.case_parameters(decoded.values[('FDS', 'rail')])
    p = TRBParameters()          # the paper's pads: K0 = 40 kN/mm at f0 = 4 Hz, k = 0.1306
    assert case == {'speed_mps': p.speed_mps, 'fastener.stiffness_n_per_m': 4.0e7,
                    'fastener.slope': 0.1306,
                    'fastener.loss_factor': p.fastener.loss_factor,
                    'fastener.reference_frequency_hz': 4.0,
                    'fastener.temperature_c': 20.0,          # the pads' temperature (issue 34)
                    # the geometry (issue 23: a consumer can tell a span change)
                    'bridge.span_m': p.bridge.span_m, 'fastener.spacing_m': 0.6,
                    'vehicle.coaches': 1, 'analysis.f_min_hz': p.analysis.f_min_hz,
                    'analysis.f_max_hz': p.analysis.f_max_hz,
                    'analysis.df_hz': p.analysis.df_hz}
    assert TRBParameters.from_flat(case) == p
    # a recording made before the geometry keys: the speed and the pads only
    old = {k: v for k, v in decoded.values[('FDS', 'rail')].items()
           if k in ('speed_mps', 'pad_stiffness_n_per_m', 'pad_slope', 'pad_loss_factor',
                    'pad_reference_frequency_hz')}
    assert set(conv.case_parameters(old)) == {'speed_mps', 'fastener.stiffness_n_per_m',
                                              'fastener.slope', 'fastener.loss_factor',
                                              'fastener.reference_frequency_hz'}


def test_band_levels_layout(result):
    msg = conv.band_levels_message(result)
    dims = msg.layout.dim
    assert [d.label for d in dims] == ['model:CS,FDS',
                                       'component:car_body,bogie,wheelset,rail,bridge',
                                       'band:low,medium,high']
    assert [d.size for d in dims] == [2, 5, 3] and [d.stride for d in dims] == [30, 15, 3]
    i, j, k = 1, 2, 1                                     # FDS, wheelset, medium
    assert msg.data[i * dims[1].stride + j * dims[2].stride + k] == \
        result.band('FDS', 'wheelset', 'medium')['rms_m_s2']


def test_spectra_layout(result):
    msg = conv.spectra_message(result)
    rows, cols = msg.layout.dim
    n = result.frequency_hz.size
    assert rows.size == 11 and cols.size == n and rows.stride == 11 * n and cols.stride == n
    labels = rows.label.split(':', 1)[1].split(',')
    assert labels[0] == 'frequency_hz' and labels[7] == 'FDS/bogie_m_s2'
    data = np.array(msg.data).reshape(11, n)
    np.testing.assert_array_equal(data[0], result.frequency_hz)
    np.testing.assert_array_equal(data[7], result.spectrum('FDS', 'bogie'))


def test_float64_outputs_carry_the_stamp(result):
    # Float64MultiArray has no header: a trailing size-1 dim 'stamp:<sec>.<nanosec>' carries
    # the recompute's stamp; data, strides of the other dims and the decoded arrays unchanged
    from builtin_interfaces.msg import Time
    t = Time(sec=1234, nanosec=5)
    for enc, dec in ((conv.band_levels_message, conv.band_levels_from_message),
                     (conv.third_octave_message, conv.third_octave_from_message),
                     (conv.spectra_message, conv.spectra_from_message)):
        plain, stamped = enc(result), enc(result, stamp=t)
        d = stamped.layout.dim
        assert d[-1].label == 'stamp:1234.000000005' and d[-1].size == 1 and d[-1].stride == 1
        assert [x.stride for x in d[:-1]] == [x.stride for x in plain.layout.dim]
        assert list(stamped.data) == list(plain.data)
        a, b = dec(plain), dec(stamped)
        if isinstance(a, tuple):                          # band levels: (labels, rms)
            assert b[0]['stamp'] == '1234.000000005' and 'stamp' not in a[0]
            np.testing.assert_array_equal(a[1], b[1])
        else:
            assert (a.stamp, b.stamp) == ('', '1234.000000005')
            arr = 'rms_m_s2' if hasattr(a, 'rms_m_s2') else 'acceleration_m_s2'
            np.testing.assert_array_equal(getattr(a, arr), getattr(b, arr))


def test_node_values_validation():
    base = {n: s.default for n, s in NODE_PARAMETER_SPECS.items()}
    bad = dict(base, **{'alarm.rail.warn_rms_m_s2': [1.0, 1.0, 1.0],
                        'alarm.rail.error_rms_m_s2': [0.5, 0.0, 0.0]})
    with pytest.raises(ValueError, match='below the warning threshold'):
        validate_node_values(bad)
    with pytest.raises(ValueError, match='input.min_speed_mps = -1 is out of range'):
        validate_node_values(dict(base, **{'input.min_speed_mps': -1.0}))


def _estimate():
    from trb_ros.measurement import PadEstimate
    k, s = 'fastener.stiffness_n_per_m', 'fastener.slope'
    return PadEstimate(
        fitted=(k, s), declared={k: 4.0e7, s: 0.15}, estimate={k: 2.8e7, s: 0.2},
        ci90={k: (2.5e7, 3.1e7), s: (0.1, 0.3)}, identifiable={k: True, s: False},
        correlation=np.array([[1.0, -0.4], [-0.4, 1.0]]), identified_frequency_hz=77.0,
        stiffness_at_identified_n_per_m=3.5e7, declared_stiffness_at_identified_n_per_m=5.0e7,
        stiffness_at_identified_ci90=(3.2e7, 3.8e7), excitation_offset_db={'p1': 0.0},
        residual_rms_db={'declared': 2.0, 'fitted': 0.5, 'CS': 2.5, 'FDS': 2.0},
        better_model='FDS', passages=3, bands=12, levels=72, band_hz=(20.0, 25.0),
        evaluations=9, compute_s=0.25, converged=True, per_component=(), sensitivity_db=0.8,
        reference_temperature_c=20.0, passage_temperature_c={'p0': 15.0, 'p1': -5.0},
        stiffness_at_passage_n_per_m={'p0': 4.0e7, 'p1': 7.0e7})


def test_a_pad_estimate_has_one_flat_schema_that_the_message_and_review_render():
    from trb_ros.measurement import PAD_ESTIMATE_FIELDS, PAD_PARAMETER_FIELDS
    from trb_ros.ros.review import PAD_COLUMNS
    e = _estimate()
    flat = e.flat()
    k, s = e.fitted
    assert list(flat) == ([f'{n}{x}' for n in e.fitted for x, _ in PAD_PARAMETER_FIELDS]
                          + [f for f, _ in PAD_ESTIMATE_FIELDS] + [f'correlation.{k}|{s}'])
    assert flat['drift_ratio'] == pytest.approx(0.3)          # |3.5 / 5.0 - 1|, by hand
    assert flat[f'{s}.identifiable'] is False and flat['band_hz'] == '20,25'
    assert (flat['temperature_c'], flat['stiffness_at_temperature_n_per_m']) == (-5.0, 7.0e7)
    assert (flat['temperature_min_c'], flat['temperature_max_c']) == (-5.0, 15.0)
    assert flat['passage_temperature_c'] == '15,-5'          # the passages' order
    assert flat['passage_stiffness_at_identified_n_per_m'] == '40000000.0,70000000.0'
    msg = conv.pad_estimate_message(e, stamp=Time(), section_id='b1',
                                    level=Level.WARN, message='m', passage_ids=('p1',))
    back = conv.pad_estimate_from_message(msg)
    for key, value in flat.items():                  # every figure once, as the schema says
        want = ('true' if value else 'false') if isinstance(value, bool) else value
        assert back[key] == (pytest.approx(want) if isinstance(want, float) else want), key
    assert back['passage_ids'] == 'p1' and back['applied'] == 'false'
    assert [v.key for v in msg.status[0].values] == [*flat, 'passage_ids', 'applied']
    assert set(PAD_COLUMNS) >= {f for f, _ in PAD_ESTIMATE_FIELDS}   # the CSV's columns


def test_a_passage_record_says_whose_results_it_holds_and_keeps_the_spans_apart():
    from trb_ros.line import TrainPassage
    p = TrainPassage(train_id='T2', direction=1, entry_stamp_s=1.0, last_stamp_s=2.0,
                     last_received_s=0.0, exit_stamp_s=3.0, others=('T1',))
    p.add_speed(15.0)
    own = DiagnosticStatus(name='trb_spectra/FDS/bridge', values=[KeyValue(key='vlz_max_db',
                                                                           value='116.9')])
    span = DiagnosticStatus(name='trb_spectra/FDS/bridge', values=[KeyValue(key='vlz_max_db',
                                                                            value='120.1')])
    msg = conv.passage_message(p, [own], stamp=Time(), own=True, span_worst=[span])
    values = {v.key: v.value for v in msg.status[0].values}
    assert values['vlz_max_db'] == '116.9' and values['span_worst.vlz_max_db'] == '120.1'
    assert values['results'] == 'own' and values['other_trains'] == 'T1'
    alone = TrainPassage(train_id='T3', direction=1, entry_stamp_s=1.0, last_stamp_s=2.0,
                         last_received_s=0.0, exit_stamp_s=3.0)
    values = {v.key: v.value for v in conv.passage_message(
        alone, [span], stamp=Time(), own=False, span_worst=[span]).status[0].values}
    assert values['results'] == 'span' and values['other_trains'] == ''
    assert not [k for k in values if k.startswith('span_worst.')]


def test_a_pad_estimates_line_leads_with_k0_and_names_the_stiffness_at_f_star():
    # issue 33: the headline was the stiffness at the identified frequency (77 Hz) with no
    # word of which it was; now K0 (the datasheet stiffness) first, both named
    import dataclasses
    from trb_ros.live.alarms import pad_estimate_level
    e = _estimate()
    level, line = pad_estimate_level(e, NodeSettings().alarm)
    assert level == Level.WARN                          # |35 / 50 - 1| = 0.3 >= warn 0.2
    assert line.startswith('pad K0 at 20 degC 28 kN/mm (90 %: 25 - 31), declared 40 '
                           '(-30.0 %); stiffness at the identified frequency 77 Hz 35 kN/mm, '
                           "declared 50 (-30.0 %), 70 kN/mm at the newest passage's -5 degC; "
                           'residual 0.50 dB RMS'), line
    k = 'fastener.stiffness_n_per_m'
    blind = dataclasses.replace(e, identifiable={**e.identifiable, k: False},
                                stiffness_at_identified_ci90=(1e6, 1e9))
    level, line = pad_estimate_level(blind, NodeSettings().alarm)
    assert level == Level.OK and line.startswith(
        'pad K0 not identifiable (declared 40 kN/mm); stiffness at the identified frequency '
        'not identifiable from these passages')


@pytest.mark.parametrize('value', [float('nan'), float('inf'), -70.0, 95.0])
def test_a_pad_temperature_that_is_not_plausible_is_refused_in_one_line(value):
    m = conv.temperature_message(value)
    with pytest.raises(conv.InputError, match=r'^temperature = .* degC; allowed: a finite '
                       r'number in \[-60, 90\] degC$'):
        conv.temperature_from_message(m)
    assert conv.temperature_from_message(conv.temperature_message(-12.5)) == -12.5


def test_a_measured_passage_carries_its_pads_temperature_or_none():
    # issue 34: measured_vibration's optional temperature_c (degC), the same in every status
    from trb_ros.measurement import MeasuredSpectrum, Passage
    spec = [MeasuredSpectrum(component=c, band_hz=(50.0, 63.0, 80.0), level_db=(1.0, 2.0, 3.0))
            for c in ('rail', 'bridge')]
    p = Passage(passage_id='a', speed_mps=20.0, spectra=spec, temperature_c=-7.5)
    assert conv.passage_from_diagnostics(conv.measured_vibration_message(p)).temperature_c \
        == -7.5
    bare = Passage(passage_id='a', speed_mps=20.0, spectra=spec)
    m = conv.measured_vibration_message(bare)
    assert 'temperature_c' not in {kv.key for st in m.status for kv in st.values}
    assert conv.passage_from_diagnostics(m).temperature_c is None
    m = conv.measured_vibration_message(p)
    m.status[1].values[-1].value = '-7'
    with pytest.raises(conv.InputError, match=r'^measured_vibration: temperature_c -7.5 and -7 '
                       r'degC in one passage; allowed: the same in every status$'):
        conv.passage_from_diagnostics(m)
    for st in m.status:
        st.values[-1].value = '120'
    with pytest.raises(conv.InputError, match=r'^measured_vibration: passage .*: '
                       r'fastener.temperature_c = 120 .*allowed: .*-60.*90'):
        conv.passage_from_diagnostics(m)
