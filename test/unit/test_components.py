"""Coach, deck, contact, pads and irregularity against closed forms and published values."""
import numpy as np
import pytest
import scipy.linalg as sl
from trb_ros.model import Bridge, Fastener, Vehicle
from trb_ros.model._bridge import bridge_modes, simply_supported_hz, yang_fundamental_hz
from trb_ros.model._contact import contact_stiffness, hertz_coefficient
from trb_ros.model._irregularity import roughness_amplitude_m, roughness_level_db
from trb_ros.model._pads import pad_stiffness
from trb_ros.model._vehicle import vehicle_matrices, vehicle_receptance


def test_coach_bounce_frequencies():
    # docs/model.md §1: car-body bounce ≈ 1.1 Hz, bogie bounce ≈ 7 Hz (wheelsets on rigid track)
    M, C, K = vehicle_matrices(Vehicle(), share=0.5)
    f = np.sqrt(sl.eigh(K[:6, :6], M[:6, :6], eigvals_only=True)) / (2 * np.pi)
    assert f[0] == pytest.approx(1.05, abs=0.1)
    v = Vehicle()
    # bogie bounce with the car body held: √((2k_p + k_s)/m_t)/2π (closed form)
    f_bogie = np.sqrt((2 * v.primary_stiffness_n_per_m + v.secondary_stiffness_n_per_m)
                      / v.bogie_mass_kg) / (2 * np.pi)
    assert 6.0 < f_bogie < 7.5         # 6.38 Hz on rigid track; ~7 Hz in the coupled spectra
    assert np.min(np.abs(f - f_bogie)) < 0.02 * f_bogie


def test_vehicle_share_and_reciprocity():
    v = Vehicle()
    w = 2 * np.pi * np.array([1.0, 7.0, 50.0])
    H_half = vehicle_receptance(*vehicle_matrices(v, 0.5), w)
    H_whole = vehicle_receptance(*vehicle_matrices(v, 1.0), w)
    np.testing.assert_allclose(H_half, 2 * H_whole, rtol=1e-12)
    beta_v = H_half[:, 6:, :]
    np.testing.assert_allclose(beta_v, np.swapaxes(beta_v, 1, 2), rtol=1e-10, atol=0)


def test_wheelset_high_frequency_is_mass_like():
    # well above the primary suspension, β^V_11 -> -1/(m_w ω²) (per rail: m_w/2)
    v = Vehicle()
    w = 2 * np.pi * 2000.0
    H = vehicle_receptance(*vehicle_matrices(v, 0.5), np.array([w]))
    assert H[0, 6, 0].real == pytest.approx(-1 / (0.5 * v.wheelset_mass_kg * w ** 2), rel=1e-3)


@pytest.mark.parametrize('kappa, ratio', [(0.01, 0.9937), (0.1, 0.9404), (0.5, 0.7682),
                                          (1.0, 0.6402), (5.0, 0.3400)])
def test_yang_formula_and_ritz_table(kappa, ratio):
    # docs/model.md §8: f₁/f_ss of Yang's Eq. (26) vs a two-term Ritz solution
    b0 = Bridge()
    kb = b0.bending_stiffness_n_m2 * np.pi ** 3 / (kappa * b0.span_m ** 3)
    b = Bridge(bearing_stiffness_n_per_m=kb)
    assert yang_fundamental_hz(b) / simply_supported_hz(b) == pytest.approx(ratio, abs=1e-4)
    # our deck (free-free modes + bearing springs) is an exact-in-the-limit Ritz model:
    # its fundamental agrees with the table within 0.3 %
    f1 = bridge_modes(b, 1000.0).natural_frequencies_hz()[0]
    assert f1 / simply_supported_hz(b) == pytest.approx(ratio, rel=3e-3)


def test_default_bridge_fundamental():
    b = Bridge()
    assert simply_supported_hz(b) == pytest.approx(6.96, abs=0.01)   # docs/default-case.md
    assert yang_fundamental_hz(b) == pytest.approx(6.60, abs=0.01)
    assert bridge_modes(b, 1000.0).natural_frequencies_hz()[0] == pytest.approx(6.6, abs=0.1)
    # the same with the whole deck as one beam (per-rail scaling cancels)
    assert bridge_modes(b, 1000.0, rails=1).natural_frequencies_hz()[0] == pytest.approx(
        bridge_modes(b, 1000.0).natural_frequencies_hz()[0], rel=1e-12)


def test_free_free_modes_normalised_and_orthogonal():
    modes = bridge_modes(Bridge(), 1000.0)
    x = np.linspace(0, 30, 30001)
    phi = modes.shapes(x)
    gram = np.trapezoid(phi[:, :, None] * phi[:, None, :] * modes.mass_per_length_kg_m, x, axis=0)
    np.testing.assert_allclose(gram, np.eye(phi.shape[1]), atol=2e-5)


def test_deck_static_limit():
    # unit load at mid-span of the deck on bearings: L³/(48 EI) + 1/(2 k_z) (statics)
    b = Bridge(loss_factor=0.0, bearing_loss_factor=0.0)
    modes = bridge_modes(b, 20000.0)
    w = np.array([2 * np.pi * 1e-3])
    Dq = modes.modal_dynamic_stiffness(w)[0]
    ph = modes.shapes([15.0])[0]
    h = ph @ np.linalg.solve(Dq, ph)
    EI, kz = b.bending_stiffness_n_m2 / 2, b.bearing_stiffness_n_per_m / 2
    assert h.real == pytest.approx(30 ** 3 / (48 * EI) + 1 / (2 * kz), rel=1e-3)


def test_contact_stiffness():
    # docs/model.md §4: R = 0.42 m gives G = 5.20e-8 m/N^(2/3)
    assert hertz_coefficient(0.42, 'tapered') == pytest.approx(5.20e-8, rel=2e-3)
    assert hertz_coefficient(0.42, 'worn') == pytest.approx(3.86 * 0.42 ** -0.115 * 1e-8)
    v = Vehicle()
    p0 = (46e3 + 2 * 4.36e3 + 4 * 1.77e3) * 9.81 / 8           # coach weight / 8
    assert v.static_wheel_load_n() == pytest.approx(p0)
    assert contact_stiffness(v) == pytest.approx(1.5 / 5.20e-8 * p0 ** (1 / 3), rel=3e-3)


def test_pad_laws():
    fa = Fastener()
    f = np.array([1.0, 4.0, 40.0, 400.0])
    cs = pad_stiffness(fa, f, 'CS')
    fds = pad_stiffness(fa, f, 'FDS')
    np.testing.assert_allclose(cs, 4.0e7 * (1 + 0.25j))
    # Eq. (28): log K = k (log f - log f0) + log K0; one decade above f0 -> ×10^k
    np.testing.assert_allclose(fds.real, 4.0e7 * np.array([1, 1, 10 ** 0.1306, 100 ** 0.1306]))
    np.testing.assert_allclose(fds.imag / fds.real, 0.25)
    free = pad_stiffness(Fastener(hold_below_reference=False), f, 'FDS')
    assert free.real[0] == pytest.approx(4.0e7 * 0.25 ** 0.1306)


def test_irregularity_eq27():
    assert roughness_level_db(1.0) == pytest.approx(27.20)
    assert roughness_level_db(10.0) == pytest.approx(45.65)
    assert roughness_level_db(0.005) == pytest.approx(-9.70)
    assert roughness_level_db(0.01) == pytest.approx(-9.70, abs=0.01)   # continuous at 1 cm
    # λ = V/f: at 80 km/h and 22.2 Hz the wavelength is 1 m -> r = 10^(27.2/20) µm
    r = roughness_amplitude_m([80 / 3.6], 80 / 3.6)
    assert r[0] == pytest.approx(1e-6 * 10 ** (27.2 / 20))


def test_irregularity_iso3095():
    assert roughness_level_db(0.10, 'iso3095_limit') == pytest.approx(4.9)
    assert roughness_level_db(0.04, 'iso3095_limit') == pytest.approx(-3.2)
    between = roughness_level_db(np.sqrt(0.1 * 0.08), 'iso3095_limit')
    assert between == pytest.approx((4.9 + 2.9) / 2)


def test_stored_free_free_roots_are_brentqs():
    # the roots of cos(x) cosh(x) = 1 (Euler-Bernoulli free-free beam; e.g. Blevins,
    # Formulas for natural frequency and mode shape, Table 8-1: 4.73004, 7.85320, 10.9956,
    # 14.1372, 17.2788, 20.4204), found as the model found them before they were stored
    from scipy.optimize import brentq

    from trb_ros.model._bridge import FREE_FREE_ROOTS
    for j, stored in enumerate(FREE_FREE_ROOTS, start=1):
        guess = (j + 0.5) * np.pi
        assert stored == brentq(lambda x: np.cos(x) - 1 / np.cosh(x), guess - 0.4, guess + 0.4)
        assert abs(np.cos(stored) * np.cosh(stored) - 1) < 1e-6 * np.cosh(stored)
    np.testing.assert_allclose(FREE_FREE_ROOTS, [4.73004, 7.85320, 10.9956, 14.1372, 17.2788,
                                                 20.4204], atol=6e-5)
