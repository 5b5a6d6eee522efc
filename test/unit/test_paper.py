"""
The paper's results (Sec. IV, Figs. 3-7) from the calibrated case, and the calibration itself.

Every expected number here is the paper's (its section IV, quoted at each test) or
a closed form; the peaks are read off the spectra in this file (argmax on the case's grid),
not with the calibration's own read-out.
"""
from pathlib import Path

import numpy as np
import pytest
from trb_ros.model import load_parameter_file, TRBModel, TRBParameters
from trb_ros.model._bridge import yang_fundamental_hz
from trb_ros.model._paramfile import read_parameter_file, replace_parameter_values, yaml_number
from trb_ros.ros.settings import NODE_ONLY_PARAMETERS

ROOT = Path(__file__).resolve().parents[2]
DEFAULT = ROOT / 'config' / 'nanchang_metro.yaml'
CALIBRATED = ROOT / 'config' / 'paper_calibrated.yaml'
FITTED = ('fastener.loss_factor', 'fastener.spacing_m', 'vehicle.position_m')


def _case(path):
    return load_parameter_file(path, ignore=NODE_ONLY_PARAMETERS)


@pytest.fixture(scope='module')
def cal():
    """Spectra of the calibrated case on its own grid (1-200 Hz at 0.125 Hz)."""
    return TRBModel().compute(_case(CALIBRATED)).check_finite()


def peak(r, model, comp, lo, hi):
    """(frequency, value) of the largest spectral value in [lo, hi] Hz."""
    f = r.frequency_hz
    sel = (f >= lo) & (f <= hi)
    A = r.spectrum(model, comp)[sel]
    i = int(np.argmax(A))
    return f[sel][i], A[i]


def rms(r, model, comp, lo, hi):
    """RMS of the spectrum over [lo, hi] Hz (trapezoid of A^2/f; only ratios are used)."""
    f = r.frequency_hz
    sel = (f >= lo) & (f <= hi)
    return np.sqrt(np.trapezoid(r.spectrum(model, comp)[sel] ** 2 / f[sel], f[sel]))


# -- the calibrated case against the paper's anchors (issue 14, "Done means") ---------------
@pytest.mark.parametrize('model, comp, f_paper, a_paper', [
    ('CS', 'wheelset', 54.0, 4.087),      # Sec. IV.3(b): 4.087 m/s2 at 54 Hz
    ('FDS', 'wheelset', 61.0, 5.147),     # Sec. IV.3(b): 5.147 m/s2 at 61 Hz
    ('CS', 'rail', 54.0, 0.271),          # Sec. IV.4: 0.271 m/s2 at 54 Hz
    ('FDS', 'rail', 61.0, 0.325),         # Sec. IV.4: 0.325 m/s2 at 61 Hz
])
def test_peak_amplitudes_within_10_percent(cal, model, comp, f_paper, a_paper):
    # the largest value in 40-80 Hz (Sec. IV.3(a): the peaks lie in 40-80 Hz)
    f, a = peak(cal, model, comp, 40.0, 80.0)
    assert a == pytest.approx(a_paper, rel=0.10)


@pytest.mark.parametrize('model, comp, f_paper', [
    ('CS', 'wheelset', 54.0), ('CS', 'rail', 54.0), ('FDS', 'rail', 61.0)])
def test_peak_frequencies_within_1_hz(cal, model, comp, f_paper):
    f, _ = peak(cal, model, comp, 40.0, 80.0)
    assert abs(f - f_paper) <= 1.0


def test_fds_wheelset_peak_best_reachable(cal):
    # Not met within 1 Hz (docs/paper.md says why): the FDS wheelset's
    # highest lobe is at 63.1 Hz, 2.1 Hz above the paper's 61 Hz, on the lobe the paper means
    # (the shifted P2 peak above 56 Hz, Sec. IV.3(b)), while its height is within 10 %.
    f, a = peak(cal, 'FDS', 'wheelset', 40.0, 80.0)
    assert 61.0 < f <= 63.25
    f_cs, a_cs = peak(cal, 'CS', 'wheelset', 40.0, 80.0)
    assert f > f_cs + 5.0 and a > a_cs            # shifted up and grown (Sec. IV.3(b))


@pytest.mark.slow
def test_reaching_61_hz_costs_the_amplitudes(calibration):
    # the why of the test above: among the calibration's coarse-grid points, the few whose
    # FDS wheelset peak lies within 1 Hz of 61 Hz all miss some amplitude by more than 40 %
    hits = [rds for _, _, rds in calibration.grid if abs(rds[1].peak_hz - 61.0) <= 1.0]
    assert hits
    assert min(max(abs(rd.amplitude_error) for rd in rds) for rds in hits) > 0.40


def test_car_body_peaks_1_and_7_hz_identical(cal):
    # Sec. IV.1, Fig. 3 (1-20 Hz): CS and FDS identical; peaks at 1 Hz and 7 Hz
    f = cal.frequency_hz
    sel = f <= 20.0
    cs, fds = cal.spectrum('CS', 'car_body')[sel], cal.spectrum('FDS', 'car_body')[sel]
    assert np.max(np.abs(fds - cs)) < 0.01 * cs.max()
    assert peak(cal, 'CS', 'car_body', 1.0, 20.0)[0] == pytest.approx(1.0, abs=0.25)
    assert peak(cal, 'CS', 'car_body', 5.0, 10.0)[0] == pytest.approx(7.0, abs=0.5)


def test_bogie(cal):
    # Sec. IV.2, Fig. 4 (a) first peak 7 Hz, identical
    f7, a7 = peak(cal, 'CS', 'bogie', 1.0, 20.0)
    assert f7 == pytest.approx(7.0, abs=0.5)
    assert peak(cal, 'FDS', 'bogie', 1.0, 20.0)[1] == pytest.approx(a7, rel=0.01)
    # (b) second peak 54 Hz (CS) shifted to 61 Hz (FDS)
    assert peak(cal, 'CS', 'bogie', 20.0, 200.0)[0] == pytest.approx(54.0, abs=1.0)
    assert peak(cal, 'FDS', 'bogie', 20.0, 200.0)[0] == pytest.approx(61.0, abs=1.0)
    # (c) FDS below CS over 24-56 Hz, (d) above it over 57-120 Hz and at 61 Hz
    assert rms(cal, 'FDS', 'bogie', 24.0, 56.0) < rms(cal, 'CS', 'bogie', 24.0, 56.0)
    assert rms(cal, 'FDS', 'bogie', 57.0, 120.0) > rms(cal, 'CS', 'bogie', 57.0, 120.0)
    # (the paper's 35 % at 61 Hz is 71 % here: docs/paper.md lists it)
    i61 = int(np.argmin(np.abs(cal.frequency_hz - 61.0)))
    assert cal.spectrum('FDS', 'bogie')[i61] > cal.spectrum('CS', 'bogie')[i61]


def test_wheelset(cal):
    # Sec. IV.3, Fig. 5: (a) the peaks lie in 40-80 Hz (the largest values over 1-200 Hz)
    for m in ('CS', 'FDS'):
        assert 40.0 <= peak(cal, m, 'wheelset', 1.0, 200.0)[0] <= 80.0
    # (c) FDS below CS under 56 Hz
    assert rms(cal, 'FDS', 'wheelset', 1.0, 56.0) < rms(cal, 'CS', 'wheelset', 1.0, 56.0)


def test_rail(cal):
    # Sec. IV.4, Fig. 6: first peak at 7 Hz, the bridge's 6.6 Hz
    for m in ('CS', 'FDS'):
        f1 = peak(cal, m, 'rail', 1.0, 20.0)[0]
        assert f1 == pytest.approx(7.0, abs=0.5)
        assert f1 == pytest.approx(cal.bridge_frequencies_hz[0], abs=0.5)
    # (a) FDS below CS under 56 Hz; (b) above it beyond, over the 56-80 Hz of the peaks
    assert rms(cal, 'FDS', 'rail', 1.0, 56.0) < rms(cal, 'CS', 'rail', 1.0, 56.0)
    assert rms(cal, 'FDS', 'rail', 56.0, 80.0) > rms(cal, 'CS', 'rail', 56.0, 80.0)


def test_rail_above_100_hz_is_not_the_papers(cal):
    # docs/paper.md lists this: the rail on its pads resonates near 190 Hz (CS), which the paper's
    # Fig. 6 does not show; closed form (docs/model.md §8): (1/2pi) sqrt((K0/a)/m_rail) on rigid
    # ground, here the calibrated spacing
    p = cal.parameters
    m_rail = p.rail.density_kg_m3 * p.rail.area_m2
    f_rop = np.sqrt(p.fastener.stiffness_n_per_m / p.fastener.spacing_m / m_rail) / (2 * np.pi)
    assert 160.0 < f_rop < 180.0
    f, a = peak(cal, 'CS', 'rail', 1.0, 200.0)
    assert f > f_rop and a > 5 * peak(cal, 'CS', 'rail', 40.0, 80.0)[1]


def test_bridge(cal):
    # Sec. IV.5, Fig. 7: fundamental 6.6 Hz (and Eq. 26), first peak 7 Hz, like the rail with
    # slightly smaller peaks
    assert cal.bridge_frequencies_hz[0] == pytest.approx(6.6, abs=0.1)
    assert yang_fundamental_hz(cal.parameters.bridge) == pytest.approx(6.6, abs=0.1)
    for m in ('CS', 'FDS'):
        assert peak(cal, m, 'bridge', 1.0, 20.0)[0] == pytest.approx(7.0, abs=0.5)
        fb, ab = peak(cal, m, 'bridge', 40.0, 80.0)
        fr, ar = peak(cal, m, 'rail', 40.0, 80.0)
        assert abs(fb - fr) <= 1.0 and 0.5 * ar < ab < ar


# -- the calibrated file and the calibration ---------------------------------------------------
def test_calibrated_file_is_the_default_case_but_the_fitted_values():
    dflt, cal = read_parameter_file(DEFAULT), read_parameter_file(CALIBRATED)
    assert set(dflt) == set(cal)
    assert {k for k in dflt if dflt[k] != cal[k]} == set(FITTED)
    # the default file is the built-in default case (it stays as it is)
    assert _case(DEFAULT) == TRBParameters()
    head = CALIBRATED.read_text().split('/**:')[0]
    for name in FITTED:               # the comment block names every fitted value
        assert f'{name} = ' in head


@pytest.fixture(scope='module')
def calibration():
    from trb_ros.studies.calibration import calibrate
    return calibrate(_case(DEFAULT))


@pytest.mark.slow
def test_calibration_is_reproducible(calibration):
    # running it again from its documented start (the default case, the coarse grid of
    # UNKNOWNS) gives the committed values, to the optimizer's tolerance (5 % of x_scale)
    from trb_ros.studies.calibration import UNKNOWNS
    committed = read_parameter_file(CALIBRATED)
    for u in UNKNOWNS:
        assert calibration.values[u.name] == pytest.approx(committed[u.name],
                                                           abs=0.05 * u.scale), u.name
        lo, hi = u.bounds(_case(DEFAULT))
        assert lo <= calibration.values[u.name] <= hi
    assert len(calibration.grid) == 4 * 5 * 12


def test_position_range_keeps_every_wheel_on_the_span():
    from trb_ros.studies.calibration import UNKNOWNS
    p = TRBParameters()
    u = next(u for u in UNKNOWNS if u.name == 'vehicle.position_m')
    lo, hi = u.bounds(p)
    # wheels at centre -+ (15.625/2 + 2.5/2) m: at the ends of the range a wheel is on a bearing
    assert min(p.replace(**{'vehicle.position_m': lo}).vehicle.wheel_positions_m()) == \
        pytest.approx(0.0, abs=1e-9)
    assert max(p.replace(**{'vehicle.position_m': hi}).vehicle.wheel_positions_m()) == \
        pytest.approx(30.0, abs=1e-9)


def test_replace_parameter_values_round_trip(tmp_path):
    text = DEFAULT.read_text()
    new = {'fastener.loss_factor': 0.374037, 'rail.loss_factor': 0.02,
           'bridge.loss_factor': 0.07, 'fastener.stiffness_n_per_m': 4.5e7}
    out = tmp_path / 'p.yaml'
    out.write_text(replace_parameter_values(text, new))
    back = read_parameter_file(out)
    for k, v in new.items():
        assert back[k] == v                       # same-named keys in other groups untouched
    assert sum(ln.count('#') for ln in out.read_text().splitlines()) == \
        sum(ln.count('#') for ln in text.splitlines())
    from trb_ros.model import FileFormatError
    with pytest.raises(FileFormatError, match='fastener.no_such'):
        replace_parameter_values(text, {'fastener.no_such': 1.0})


@pytest.mark.parametrize('v, text', [(0.25, '0.25'), (4.0e7, '4.0e+07'), (3.217e-5, '3.217e-05'),
                                     (15.0, '15.0'), (1e16, '1.0e+16')])
def test_yaml_number(v, text):
    import yaml
    assert yaml_number(v) == text
    assert yaml.safe_load(text) == v              # PyYAML reads a float, not a string


# -- the figures command --------------------------------------------------------------------
