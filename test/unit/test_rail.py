"""Rail Green's function (Eqs. 4-7) and the rail on discrete pads, against closed forms."""
import numpy as np
import pytest
from trb_ros.model import Rail, TRBParameters
from trb_ros.model._bridge import bridge_modes
from trb_ros.model._coupling import RailBridge
from trb_ros.model._rail import rail_waves

RAIL = Rail()


def test_wavenumbers_decay():
    w = 2 * np.pi * np.linspace(1, 2000, 300)
    wv = rail_waves(RAIL, w)
    assert np.all(wv.k1.imag <= 0) and np.all(wv.k2.imag <= 0)
    # below the shear cut-on (~5 kHz) the second wave is evanescent: k2 nearly imaginary
    assert np.all(np.abs(wv.k2.real) < 0.05 * np.abs(wv.k2.imag))


def test_euler_bernoulli_limit():
    # κG -> ∞ and negligible rotary inertia: β_r(0) = -(1+i)/(4 E I k_b³), k_b = (mω²/EI)^¼
    # (docs/model.md §2).  At 1-20 Hz rotary inertia changes β by < 1e-3 (ρIω² k² ≪ ρAω²).
    r = Rail(shear_modulus_pa=1e22, loss_factor=0.0)
    f = np.linspace(1, 20, 20)
    w = 2 * np.pi * f
    beta = rail_waves(r, w).receptance(0.0)
    EI = r.youngs_modulus_pa * r.second_moment_m4
    kb = (r.density_kg_m3 * r.area_m2 * w ** 2 / EI) ** 0.25
    closed = -(1 + 1j) / (4 * EI * kb ** 3)
    np.testing.assert_allclose(beta, closed, rtol=1e-3)
    # a transfer receptance too: EB β(x) = -(i e^{-ik_b x} + e^{-k_b x})/(4EIk_b³)
    x = 2.0
    closed_x = -(1j * np.exp(-1j * kb * x) + np.exp(-kb * x)) / (4 * EI * kb ** 3)
    np.testing.assert_allclose(rail_waves(r, w).receptance(x), closed_x, rtol=1e-3)


def test_reciprocity_and_even_in_distance():
    wv = rail_waves(RAIL, 2 * np.pi * np.array([10.0, 100.0, 500.0]))
    np.testing.assert_allclose(wv.receptance(1.3), wv.receptance(-1.3))


def _ground_track(K=4.0e7, eta=0.25, n_pads=241, f=None, wheel_offset=0.0, rail=None):
    """Rail on n identical pads on rigid ground; 'wheel 1' at the middle pad + offset."""
    p = TRBParameters().replace(**{'fastener.stiffness_n_per_m': K, 'fastener.loss_factor': eta})
    if rail is not None:
        import dataclasses
        p = dataclasses.replace(p, rail=rail)
    a = p.fastener.spacing_m
    x_p = a * np.arange(n_pads)
    mid = x_p[n_pads // 2]
    x_w = [mid + wheel_offset, mid + 40.0, mid - 40.0, mid + 50.0]
    w = 2 * np.pi * f
    modes = bridge_modes(p.bridge, 100.0)
    rb = RailBridge(rail_waves(p.rail, w), modes, x_p, np.zeros(n_pads, bool), x_w,
                    mid, w)
    s = 1.0 / (K * (1 + 1j * eta)) * np.ones(w.size)
    return rb.solve(s).beta_tb[:, 0, 0]


def test_quasi_static_receptance_over_a_pad():
    # docs/model.md §8: ≈ 9.7e-9 m/N (Timoshenko, κ = 0.4, 40 kN/mm at 0.6 m, rigid ground).
    # Independent lower bound: Euler-Bernoulli on a continuous foundation s = K/a:
    # β/(2s) with β = (s/4EI)^¼ = 9.40e-9 m/N (Hetényi).
    b = _ground_track(eta=0.0, f=np.array([0.5]))[0]
    assert abs(b.imag) < 5e-3 * abs(b)          # only the rail loss factor 0.01 remains
    assert b.real == pytest.approx(9.7e-9, rel=0.02)
    s = 4.0e7 / 0.6
    EI = RAIL.youngs_modulus_pa * RAIL.second_moment_m4
    beta = (s / (4 * EI)) ** 0.25
    assert b.real > beta / (2 * s)


def test_shear_raises_the_quasi_static_deflection():
    # docs/model.md §2: with κ = 0.4 the quasi-static deflection over a pad at 0.6 m spacing is
    # several percent above Euler-Bernoulli (the same pads, κG -> ∞)
    timo = _ground_track(eta=0.0, f=np.array([0.5]))[0].real
    eb = _ground_track(eta=0.0, f=np.array([0.5]), rail=Rail(shear_modulus_pa=1e22))[0].real
    assert 1.02 < timo / eb < 1.10


def test_rail_on_pad_resonance():
    # (1/2π)√((K/a)/m) = 166.7 Hz for 40 kN/mm at 0.6 m, m = 60.8 kg/m (docs/model.md §8).
    f = np.arange(120.0, 220.0, 0.25)
    b = _ground_track(eta=0.02, f=f)
    m = RAIL.density_kg_m3 * RAIL.area_m2
    f_closed = np.sqrt(4.0e7 / 0.6 / m) / (2 * np.pi)
    assert f_closed == pytest.approx(166.7, abs=0.3)
    assert f[np.argmax(np.abs(b))] == pytest.approx(f_closed, rel=0.05)


def test_pinned_pinned_frequency():
    # docs/model.md §8: ≈ 1070 Hz at 0.6 m spacing, stiff pads, Timoshenko: the receptance
    # midway between pads peaks there (the rail bends in one bay as if pinned at the pads).
    f = np.arange(900.0, 1250.0, 1.0)
    b = _ground_track(K=1e10, eta=0.02, f=f, wheel_offset=0.3)
    assert f[np.argmax(np.abs(b))] == pytest.approx(1070, rel=0.03)
