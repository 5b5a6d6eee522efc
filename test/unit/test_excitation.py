"""
Excitation (issue 11): track-irregularity spectra, measured roughness, the power sum.

Hand values: the formulas of docs/default-case.md evaluated by hand (a separate
five-line computation, typed here): r_track(λ) = sqrt(0.2308 n 2π S(2πn)), n = 1/λ.
"""
import numpy as np
import pytest
from trb_ros.model import compute_spectra, ParameterError, TRBModel, TRBParameters
from trb_ros.model._irregularity import (irregularity_amplitude_m, roughness_level_db,
                                         track_amplitude_m)

# German: S = A Oc^2/((O^2+Or^2)(O^2+Oc^2)), Oc = 0.8246, Or = 0.0206 rad/m, A = 4.032e-7 (low),
# 1.080e-6 (high) m rad; FRA: S = 0.25 A Oc^2/(O^2 (O^2+Oc^2)) cm^2/(rad/m), Oc = 0.8245,
# A = 1.2107, 1.0181, 0.6816, 0.5376, 0.2095, 0.0339 cm^2 rad/m (classes 1-6)
HAND = {  # wavelength (m): 0.5, 5, 50 -> r_track (m)
    'german_low': (5.634730e-06, 1.492761e-04, 8.395171e-04),
    'german_high': (9.221991e-06, 2.443104e-04, 1.373982e-03),
    'fra_class_1': (4.881455e-05, 1.293421e-03, 7.370802e-03),
    'fra_class_2': (4.476372e-05, 1.186088e-03, 6.759144e-03),
    'fra_class_3': (3.662653e-05, 9.704795e-04, 5.530460e-03),
    'fra_class_4': (3.252824e-05, 8.618887e-04, 4.911635e-03),
    'fra_class_5': (2.030594e-05, 5.380388e-04, 3.066115e-03),
    'fra_class_6': (8.168284e-06, 2.164320e-04, 1.233378e-03),
}


@pytest.mark.parametrize('name', sorted(HAND))
def test_track_spectra_hand_values(name):
    got = track_amplitude_m([0.5, 5.0, 50.0], name)
    np.testing.assert_allclose(got, HAND[name], rtol=1e-6)


def test_track_spectra_ordering_and_units():
    lam = np.array([1.0, 10.0, 30.0])
    # German high disturbance is the rougher track, by sqrt(1.080/0.4032) in amplitude
    ratio = track_amplitude_m(lam, 'german_high') / track_amplitude_m(lam, 'german_low')
    np.testing.assert_allclose(ratio, np.sqrt(1.080e-6 / 4.032e-7))
    # FRA class 1 (worst) to 6 (best): amplitude falls with the class
    amps = [track_amplitude_m(lam, f'fra_class_{i}') for i in range(1, 7)]
    assert all(np.all(a > b) for a, b in zip(amps, amps[1:]))
    assert np.all(track_amplitude_m(lam, 'none') == 0.0)
    # long waves are larger: millimetres at 30 m, fractions of a millimetre at 1 m (metres)
    a = track_amplitude_m(lam, 'german_low')
    assert 1e-4 < a[2] < 1e-2 and a[0] < a[1] < a[2]


def test_power_sum_of_roughness_and_track():
    p = TRBParameters().replace(**{'excitation.track_irregularity': 'fra_class_4'})
    f = np.array([2.0, 20.0, 150.0])
    V = p.speed_mps
    lam = V / f
    rough = 1e-6 * 10 ** (roughness_level_db(lam) / 20)
    expect = np.sqrt(rough ** 2 + track_amplitude_m(lam, 'fra_class_4') ** 2)
    np.testing.assert_allclose(irregularity_amplitude_m(f, V, p.excitation), expect, rtol=1e-14)
    # roughness 'none' leaves the track alone
    q = p.replace(**{'excitation.roughness': 'none'})
    np.testing.assert_allclose(irregularity_amplitude_m(f, V, q.excitation),
                               track_amplitude_m(lam, 'fra_class_4'), rtol=1e-14)


def test_measured_roughness_interpolation_and_fallback():
    # EN 15610-style points: 5 dB at 0.1 m, -5 dB at 0.01 m (given in decreasing order)
    p = TRBParameters().replace(**{'excitation.measured_wavelength_m': [0.1, 0.01],
                                   'excitation.measured_level_db': [5.0, -5.0]})
    V = 20.0
    lam = np.array([0.1, np.sqrt(0.1 * 0.01), 0.01, 0.5, 0.005])
    r = irregularity_amplitude_m(V / lam, V, p.excitation)
    level = 20 * np.log10(r / 1e-6)
    # inside: the points, and the midpoint in lg(lambda) halfway in dB
    np.testing.assert_allclose(level[:3], [5.0, 0.0, -5.0], atol=1e-9)
    # outside: Eq. (27), 18.45 lg(lambda) + 27.20 at 0.5 m and -9.70 below 1 cm
    np.testing.assert_allclose(level[3:], [18.45 * np.log10(0.5) + 27.20, -9.70], atol=1e-9)


@pytest.mark.parametrize('values, words', [
    ({'excitation.measured_wavelength_m': [0.1, 0.05],
      'excitation.measured_level_db': [1.0]}, 'has 1 values but'),
    ({'excitation.measured_wavelength_m': [0.1],
      'excitation.measured_level_db': [1.0]}, 'has 1 point'),
    ({'excitation.measured_wavelength_m': [0.1, 0.1],
      'excitation.measured_level_db': [1.0, 2.0]}, 'repeats 0.1 m'),
    ({'excitation.measured_wavelength_m': [0.1, -0.05],
      'excitation.measured_level_db': [1.0, 2.0]}, 'out of range'),
    ({'excitation.measured_wavelength_m': [0.1, 0.05],
      'excitation.measured_level_db': [1.0, float('nan')]}, 'finite'),
    ({'excitation.roughness': 'none'}, 'leaves no excitation'),
    ({'excitation.track_irregularity': 'fra_class_7'}, "is unknown (did you mean 'fra_class_"),
])
def test_bad_excitation_one_line(values, words):
    with pytest.raises(ParameterError) as e:
        TRBParameters().replace(**values)
    assert words in str(e.value) and '\n' not in str(e.value)
    assert str(e.value).startswith('excitation.')


def test_default_case_unchanged_by_the_new_parameters():
    # the new parameters at their defaults change nothing: the stored regression values
    # (test_regression.py) cover the default case; here the explicit defaults equal it
    p = TRBParameters().replace(**{'excitation.track_irregularity': 'none',
                                   'excitation.measured_wavelength_m': [],
                                   'excitation.measured_level_db': []})
    a, b = compute_spectra(p), compute_spectra()
    np.testing.assert_array_equal(a.acceleration_m_s2, b.acceleration_m_s2)


def test_excitation_change_reuses_the_solved_system():
    # a new roughness is a speed-stage change: no geometry, vehicle or pad stage is redone
    m = TRBModel()
    p = TRBParameters().replace(**{'analysis.f_min_hz': 2.0, 'analysis.f_max_hz': 50.0,
                                   'analysis.df_hz': 0.5,
                                   'analysis.band_edges_hz': (2.0, 10.0, 30.0, 50.0)})
    m.compute(p)
    pads = m._s.pads
    r = m.compute(p.replace(**{'excitation.measured_wavelength_m': [1.0, 0.1],
                               'excitation.measured_level_db': [20.0, 5.0],
                               'excitation.track_irregularity': 'german_low'}))
    assert m._s.pads is pads
    # linear model: the response to the excitation equals a cold model's
    cold = TRBModel().compute(r.parameters)
    np.testing.assert_allclose(r.acceleration_m_s2, cold.acceleration_m_s2, rtol=1e-12)
