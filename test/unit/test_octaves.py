"""Third octaves, Wk, VLz and level differences, against the standards and closed forms."""
import math

import numpy as np
import pytest

from trb_ros.model import compute_spectra, ParameterError, TRBParameters
from trb_ros.model._octaves import (comfort_reaction, third_octave_summary, ThirdOctaveBands,
                                    ThirdOctaveWeights, wk_weighting)

# IEC 61260-1:2014, Table E.1 (base 10, one-third octave): nominal mid-band frequencies and
# exact mid-band frequencies 1000 * 10^(x/10), typed from the standard to 5 significant digits
IEC_NOMINAL = [1.25, 1.6, 2, 2.5, 3.15, 4, 5, 6.3, 8, 10, 12.5, 16, 20, 25, 31.5, 40, 50, 63,
               80, 100, 125, 160]
IEC_EXACT = [1.2589, 1.5849, 1.9953, 2.5119, 3.1623, 3.9811, 5.0119, 6.3096, 7.9433, 10.000,
             12.589, 15.849, 19.953, 25.119, 31.623, 39.811, 50.119, 63.096, 79.433, 100.00,
             125.89, 158.49]
# IEC 61260-1, Table E.1: band-edge frequencies (lower, upper) of some bands (Hz)
IEC_EDGES = {1.25: (1.1220, 1.4125), 10: (8.9125, 11.220), 100: (89.125, 112.20),
             160: (141.25, 177.83)}
# ISO 2631-1:1997, Table 3: Wk factors (the standard prints them x 1000) at the nominal
# frequencies; the ones the issue lists, and 8 Hz
ISO_WK = {1: 0.482, 4: 0.967, 6.3: 1.054, 8: 1.036, 10: 0.988, 16: 0.768, 31.5: 0.405,
          63: 0.186, 80: 0.132}


def test_bands_of_1_to_200_hz_match_iec_61260():
    b = ThirdOctaveBands.within(1.0, 200.0)
    assert b.nominal_hz.tolist() == IEC_NOMINAL          # the 22 bands 1.25 ... 160 Hz
    np.testing.assert_allclose(b.centre_hz, IEC_EXACT, rtol=5e-5)
    for nom, (lo, hi) in IEC_EDGES.items():
        k = IEC_NOMINAL.index(nom)
        np.testing.assert_allclose([b.lower_hz[k], b.upper_hz[k]], [lo, hi], rtol=5e-5)
    # a band is kept only when both its edges are in range: 1 Hz (0.891-1.122) and 200 Hz
    # (178-224) are not
    assert 1.0 not in b.nominal_hz and 200.0 not in b.nominal_hz


def _flat(f, s0):
    """A(f) whose PSD A^2/(0.2308 f) is s0 everywhere (m^2/s^4/Hz)."""
    return np.sqrt(s0 * 0.2308 * f)


def test_band_rms_of_flat_and_linear_psds_equal_their_closed_forms():
    f = np.arange(1.0, 200.0 + 1e-9, 0.125)
    b = ThirdOctaveBands.within(1.0, 200.0)
    s0 = 2.5e-3
    A = np.broadcast_to(_flat(f, s0), (2, 5, f.size))
    t = third_octave_summary(f, A)
    # integral of a flat PSD over the exact edges: s0 (f_hi - f_lo)
    want = np.sqrt(s0 * (b.upper_hz - b.lower_hz))
    np.testing.assert_allclose(t.rms_m_s2[0, 0], want, rtol=1e-12)
    np.testing.assert_allclose(t.level_db[1, 3], 20 * np.log10(want / 1e-6), rtol=1e-12)
    # a PSD linear in f is integrated exactly by the trapezoid with linearly interpolated
    # edges: c (f_hi^2 - f_lo^2) / 2
    c = 1e-4
    A = np.broadcast_to(np.sqrt(c * f * 0.2308 * f), (2, 5, f.size))
    t = third_octave_summary(f, A)
    np.testing.assert_allclose(t.rms_m_s2[1, 4], np.sqrt(c * (b.upper_hz ** 2 - b.lower_hz ** 2)
                                                         / 2), rtol=1e-12)
    assert np.all(t.delta_db == 0)                       # the same spectra: no difference


def test_a_band_without_a_grid_point_names_df():
    f = np.arange(1.0, 200.0 + 1e-9, 0.5)                # 1.122-1.413 Hz holds no point
    with pytest.raises(ValueError, match=r'analysis\.df_hz = 0\.5 Hz leaves the 1\.25 Hz'):
        ThirdOctaveWeights.for_grid(f)
    with pytest.raises(ParameterError) as e:
        TRBParameters().replace(**{'analysis.df_hz': 0.5})
    assert e.value.name == 'analysis.df_hz'
    assert str(e.value).startswith('analysis.df_hz = 0.5 Hz leaves the 1.25 Hz third-octave')


@pytest.mark.slow
def test_third_octave_rms_converges_as_df_shrinks():
    # the default case at 0.125, 0.0625 and 0.03125 Hz
    p = TRBParameters()
    a, b, c = (compute_spectra(p.replace(**{'analysis.df_hz': df})).third_octave
               for df in (0.125, 0.0625, 0.03125))
    assert a.rms_m_s2.shape == (2, 5, 22)
    # from the 10 Hz band up (18 or more grid points a band) 0.125 Hz is within 0.5 % of
    # 0.03125 Hz, the figure
    hi = a.nominal_hz >= 10
    np.testing.assert_allclose(a.rms_m_s2[..., hi], c.rms_m_s2[..., hi], rtol=5e-3)
    # below, a band holds 2-17 points of the 0.125 Hz grid and the car body, rail and deck
    # spectra change fast there (bounce at 1 Hz, the interference of the wheel spacings):
    # up to 5.5 % (docs/spectra.md).  The rule converges at second order, as a trapezoid must: each
    # halving of df divides the change by about 4 (Richardson; never by less than 3: it
    # converges everywhere), where the change is not already at rounding level
    d1, d2 = a.rms_m_s2 - b.rms_m_s2, b.rms_m_s2 - c.rms_m_s2
    big = np.abs(d1) > 1e-3 * c.rms_m_s2
    assert big.sum() >= 10
    ratio = d1[big] / d2[big]
    assert 3.5 < np.median(ratio) < 4.5 and np.all(ratio > 3.0), np.sort(ratio)
    np.testing.assert_allclose(b.rms_m_s2, c.rms_m_s2, rtol=0.015)


def test_wk_matches_the_iso_2631_table():
    # the standard tabulates |Wk| at the nominal frequencies: the filters agree to 1 %
    for f, v in ISO_WK.items():
        assert abs(abs(wk_weighting(f)) / v - 1) < 0.01, (f, abs(wk_weighting(f)), v)
    # and the band factors used for VLz are those (the nominal frequencies, 1 to 80 Hz)
    w = ThirdOctaveWeights.for_grid(np.arange(1.0, 200.0 + 1e-9, 0.125))
    for f, v in ISO_WK.items():
        if f in w.bands.nominal_hz:
            k = list(w.bands.nominal_hz).index(f)
            assert abs(w.wk[k] / v - 1) < 0.01
    assert list(w.bands.nominal_hz[w.weighted]) == IEC_NOMINAL[:IEC_NOMINAL.index(80) + 1]
    # Wk is a band-pass: it vanishes at 0 and at high frequency (units: f in Hz, not rad/s)
    assert abs(wk_weighting(0.01)) < 1e-3 and abs(wk_weighting(1000.0)) < 5e-3


def _tones(f, tones):
    """A(f) of pure tones {f_t: RMS (m/s^2)} on grid f: PSD a^2/df at the tone's grid point."""
    df = f[1] - f[0]
    psd = np.zeros(f.size)
    for ft, a in tones.items():
        psd[np.argmin(np.abs(f - ft))] = a ** 2 / df
    return np.broadcast_to(np.sqrt(psd * 0.2308 * f), (2, 5, f.size))


def test_vlz_of_pure_tones_by_hand():
    f = np.arange(1.0, 200.0 + 1e-9, 0.125)
    # one tone of 0.01 m/s^2 at 8 Hz: VL = 20 lg(1.036 * 0.01 / 1e-6) = 80.307 dB (by hand,
    # with the ISO 2631-1 Table 3 factor 1.036), a_w = 1.036e-2 m/s^2
    t = third_octave_summary(f, _tones(f, {8.0: 0.01}))
    k = list(t.nominal_hz).index(8.0)
    assert t.rms_m_s2[0, 0, k] == pytest.approx(0.01, rel=1e-12)
    w = t.weighted
    assert w.vlz_max_db[0, 0] == pytest.approx(80.307, abs=0.05)
    assert w.vlz_db[0, 0] == pytest.approx(80.307, abs=0.05)
    assert w.wk_rms_m_s2[0, 0] == pytest.approx(1.036e-2, rel=5e-3)
    # tones at 8 Hz (0.01), 31.5 Hz (0.05) and 125 Hz (1.0, outside 1-80 Hz: not in VLz)
    t = third_octave_summary(f, _tones(f, {8.0: 0.01, 31.5: 0.05, 125.0: 1.0}))
    vl1 = 20 * math.log10(1.036 * 0.01 / 1e-6)              # 80.31 dB
    vl2 = 20 * math.log10(0.405 * 0.05 / 1e-6)              # 86.13 dB
    w = t.weighted
    assert w.vlz_max_db[1, 2] == pytest.approx(vl2, abs=0.05)
    assert w.vlz_db[1, 2] == pytest.approx(10 * math.log10(10 ** (vl1 / 10) + 10 ** (vl2 / 10)),
                                           abs=0.05)
    assert w.wk_rms_m_s2[1, 2] == pytest.approx(math.hypot(1.036 * 0.01, 0.405 * 0.05),
                                                rel=5e-3)


def test_no_vlz_band_gives_no_weighted_figures():
    f = np.arange(100.0, 400.0 + 1e-9, 0.5)
    t = third_octave_summary(f, np.ones((2, 5, f.size)))
    assert t.weighted is None and t.nominal_hz[0] == 125.0


def test_level_difference_is_fds_minus_cs():
    # FDS with slope 0 is the CS pad: no difference anywhere
    r = compute_spectra(TRBParameters().replace(**{'fastener.slope': 0.0}))
    assert np.max(np.abs(r.third_octave.delta_db)) < 1e-9
    # the default case: the paper's wheelset is lower with FDS below 56 Hz and higher above
    # (Fig. 5), so the difference is negative at 31.5-40 Hz and positive at 63-80 Hz
    r = compute_spectra(TRBParameters())
    t = r.third_octave
    d = dict(zip(t.nominal_hz, t.delta_db[r.components.index('wheelset')]))
    assert d[31.5] < 0 and d[40] < 0 and d[63] > 0 and d[80] > 0
    # and it is the difference of the two levels, in dB
    np.testing.assert_allclose(t.delta_db, t.level_db[1] - t.level_db[0], rtol=0, atol=1e-12)


def test_comfort_words_of_iso_2631_annex_c():
    assert comfort_reaction(0.02) == 'not uncomfortable'
    assert comfort_reaction(0.4) == 'a little uncomfortable'
    assert comfort_reaction(0.55) == 'a little uncomfortable / fairly uncomfortable'
    assert comfort_reaction(3.0) == 'extremely uncomfortable'
