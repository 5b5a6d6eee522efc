"""The flexibility model against the independent finite-element reference (issue item 4)."""
import numpy as np
import pytest
from trb_ros.model import COMPONENTS, compute_spectra, MODELS, Rail, TRBParameters
from trb_ros.model._rail import rail_waves
from trb_ros.reference import fe_spectra, semi_infinite_stiffness, timoshenko_element

CASES = {
    'default': {},
    'speed 15 m/s': {'speed_mps': 15.0},
    'span 24 m': {'bridge.span_m': 24.0, 'vehicle.position_m': 12.0,
                  'analysis.output_position_m': 12.0},
    'soft pads 20 kN/mm': {'fastener.stiffness_n_per_m': 2.0e7},
    # trains (issue 11), on a 0.5 Hz grid from 2 Hz to keep the reference's time down
    'three coaches, the middle one reported': {
        'vehicle.coaches': 3, 'bridge.approach_length_m': 20.0, 'analysis.coach': 2,
        'analysis.df_hz': 0.5, 'analysis.f_min_hz': 2.0,
        'analysis.band_edges_hz': [2.0, 10.0, 60.0, 200.0]},
    # excitations (issue 11): track geometry and a measured roughness over the ISO curve
    'German high track, measured roughness on ISO 3095': {
        'excitation.track_irregularity': 'german_high', 'excitation.roughness': 'iso3095_limit',
        'excitation.measured_wavelength_m': [0.6, 0.2, 0.05],
        'excitation.measured_level_db': [20.0, 12.0, 0.0],
        'analysis.df_hz': 0.5, 'analysis.f_min_hz': 2.0,
        'analysis.band_edges_hz': [2.0, 10.0, 60.0, 200.0]},
    'two coaches off-centre': {
        'vehicle.coaches': 2, 'vehicle.position_m': 9.0, 'bridge.approach_length_m': 15.0,
        'analysis.df_hz': 0.5, 'analysis.f_min_hz': 2.0,
        'analysis.band_edges_hz': [2.0, 10.0, 60.0, 200.0]},
}


def _rail_props(r=Rail()):
    eta = r.loss_factor
    EI = r.youngs_modulus_pa * r.second_moment_m4 * (1 + 1j * eta)
    kGA = r.shear_coefficient * r.shear_modulus_pa * r.area_m2 * (1 + 1j * eta)
    return EI, kGA, r.density_kg_m3 * r.area_m2, r.density_kg_m3 * r.second_moment_m4


def test_timoshenko_element_static_cantilever():
    # tip load P on a cantilever: PL³/(3EI) + PL/(κGA) (Timoshenko statics), one element
    EI, kGA, rA, rI = (v.real for v in _rail_props())
    L = 2.0
    K, _ = timoshenko_element(L, EI, kGA, rA, rI)
    w = np.linalg.solve(K[2:, 2:], [1.0, 0.0])[0]
    assert w == pytest.approx(L ** 3 / (3 * EI) + L / kGA, rel=1e-12)


def test_timoshenko_element_mass_is_consistent():
    EI, kGA, rA, rI = (v.real for v in _rail_props())
    _, M = timoshenko_element(0.3, EI, kGA, rA, rI)
    rigid = np.array([1.0, 0.0, 1.0, 0.0])           # rigid translation: total mass ρA·L
    assert rigid @ M @ rigid == pytest.approx(rA * 0.3, rel=1e-12)


def test_two_semi_infinite_ends_give_the_infinite_rail_receptance():
    # both half-rails joined at the load point: w = [D_L + D_R]⁻¹ F equals β_r(0) of Eq. (4)
    for f in (5.0, 80.0, 700.0):
        w = 2 * np.pi * f
        props = _rail_props()
        D = semi_infinite_stiffness(w, *props, 'left') + semi_infinite_stiffness(w, *props,
                                                                                 'right')
        disp = np.linalg.solve(D, [1.0, 0.0])
        beta = rail_waves(Rail(), np.array([w])).receptance(0.0)[0]
        assert disp[0] == pytest.approx(beta, rel=1e-10)
        assert abs(disp[1]) < 1e-10 * abs(disp[0])   # no rotation under the load (symmetry)


#: the default case on a 0.5 Hz grid from 2 Hz: the fast tier's comparison (the full grid of
#: every case stays, in the slow tier)
COARSE = {'analysis.df_hz': 0.5, 'analysis.f_min_hz': 2.0,
          'analysis.band_edges_hz': [2.0, 10.0, 60.0, 200.0]}


@pytest.fixture(scope='module', params=list(CASES), ids=list(CASES))
def pair(request):
    p = TRBParameters().replace(**CASES[request.param])
    return compute_spectra(p), fe_spectra(p)


@pytest.fixture(scope='module')
def coarse_pair():
    p = TRBParameters().replace(**COARSE)
    return compute_spectra(p), fe_spectra(p)


def test_the_coarse_default_case_agrees_with_the_reference(coarse_pair):
    _median_within_one_percent(coarse_pair)
    _band_rms_within_two_percent(coarse_pair)


@pytest.mark.slow
def test_median_difference_below_one_percent(pair):
    _median_within_one_percent(pair)


@pytest.mark.slow
def test_band_rms_within_two_percent(pair):
    _band_rms_within_two_percent(pair)


def _median_within_one_percent(pair):
    flex, fe = pair
    for i, m in enumerate(MODELS):
        for j, c in enumerate(COMPONENTS):
            a, b = flex.displacement_m[i, j], fe.displacement_m[i, j]
            med = np.median(np.abs(a - b) / np.abs(b))
            assert med < 0.01, f'{m} {c}: median relative difference {med:.2%}'


def _band_rms_within_two_percent(pair):
    flex, fe = pair
    a, b = flex.bands.rms_m_s2, fe.bands.rms_m_s2
    for i, m in enumerate(MODELS):
        for j, c in enumerate(COMPONENTS):
            # bands ≥ 1 % of the largest of that component
            big = b[i, j] >= 0.01 * b[i, j].max()
            rel = np.abs(a[i, j] - b[i, j]) / b[i, j]
            assert np.all(rel[big] < 0.02), f'{m} {c}: band RMS differences {rel}'


@pytest.mark.parametrize('values', [
    {}, {'excitation.roughness': 'iso3095_limit'},
    {'excitation.track_irregularity': 'fra_class_3', 'excitation.roughness': 'none'},
    {'excitation.track_irregularity': 'german_low',
     'excitation.measured_wavelength_m': [0.02, 0.3, 0.08],
     'excitation.measured_level_db': [-5.0, 15.0, 6.0]},
])
def test_reference_excitation_equals_the_models(values):
    # the two implementations of the input (written apart) give the same r(f)
    from trb_ros.model._irregularity import irregularity_amplitude_m
    from trb_ros.reference import irregularity_m
    p = TRBParameters().replace(**values)
    f = np.linspace(1.0, 200.0, 400)
    np.testing.assert_allclose(irregularity_m(f, p.speed_mps, p.excitation),
                               irregularity_amplitude_m(f, p.speed_mps, p.excitation),
                               rtol=1e-12)
