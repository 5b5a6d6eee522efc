"""
Trains (issue 11): several identical coaches, not coupled to each other, on the rail.

Checks: one coach is ``coaches: 1``; two coaches far apart tend to two one-coach results on
the same track (superposed with the second coach's delay), and the interaction shrinks as
they separate; the wheel layout; parameter errors. The finite-element comparison of trains
is in test_fe_reference.py (three coaches; two coaches off-centre).
"""
import numpy as np
import pytest
from trb_ros.model import compute_spectra, ParameterError, TRBParameters

GRID = {'analysis.f_min_hz': 2.0, 'analysis.f_max_hz': 50.0, 'analysis.df_hz': 0.5,
        'analysis.band_edges_hz': [2.0, 10.0, 30.0, 50.0]}
COACH = ('car_body', 'bogie', 'wheelset')


def test_one_coach_is_coaches_1():
    a = compute_spectra(TRBParameters().replace(**GRID))
    b = compute_spectra(TRBParameters().replace(
        **GRID, **{'vehicle.coaches': 1, 'analysis.coach': 1}))
    np.testing.assert_array_equal(a.acceleration_m_s2, b.acceleration_m_s2)


def test_wheel_layout_of_a_train():
    v = TRBParameters().replace(**{'vehicle.coaches': 3, 'vehicle.coach_spacing_m': 22.8,
                                   'vehicle.position_m': 15.0,
                                   'bridge.approach_length_m': 20.0}).vehicle
    x = np.array(v.wheel_positions_m())
    assert x.size == 12
    assert np.all(np.diff(x) < 0)                      # the leading wheel (largest x) first
    # coach centres 15 + 22.8, 15, 15 - 22.8; wheels at centre +- 7.8125 +- 1.25 m
    centres = [15.0 + 22.8, 15.0, 15.0 - 22.8]
    want = [c + d for c in centres for d in (9.0625, 6.5625, -6.5625, -9.0625)]
    np.testing.assert_allclose(x, want, rtol=0, atol=1e-12)


def _pair_errors(spacing):
    """Coach-1 and coach-2 outputs and the rail of a 2-coach train vs single coaches."""
    x1 = 15.0                                           # coach 1 centred at mid-span
    track = {**GRID, 'bridge.approach_length_m': spacing}   # the same pads for all cases
    train = TRBParameters().replace(**track, **{'vehicle.coaches': 2,
                                                'vehicle.coach_spacing_m': spacing,
                                                'vehicle.position_m': x1 - spacing / 2})
    t1 = compute_spectra(train)
    t2 = compute_spectra(train.replace(**{'analysis.coach': 2}))
    s1 = compute_spectra(TRBParameters().replace(**track, **{'vehicle.position_m': x1}))
    s2 = compute_spectra(TRBParameters().replace(**track,
                                                 **{'vehicle.position_m': x1 - spacing}))
    err = {}
    # coach 2's inputs arrive spacing/V after coach 1's (the train's phase reference)
    w = 2 * np.pi * t1.frequency_hz
    delay = np.exp(-1j * w * spacing / train.speed_mps)
    for k, c in enumerate(('car_body', 'bogie', 'wheelset', 'rail', 'bridge')):
        if c in COACH:
            for name, t, s, d in (('coach 1', t1, s1, 1.0), ('coach 2', t2, s2, delay)):
                a, b = t.displacement_m[:, k], s.displacement_m[:, k] * d
                err[(name, c)] = np.max(np.abs(a - b)) / np.max(np.abs(b))
        else:
            # rail and deck respond to both coaches
            a = t1.displacement_m[:, k]
            b = s1.displacement_m[:, k] + s2.displacement_m[:, k] * delay
            err[('train', c)] = np.max(np.abs(a - b)) / np.max(np.abs(b))
    return err


def test_two_coaches_far_apart_are_two_single_coaches():
    near, mid, far = _pair_errors(20.0), _pair_errors(30.0), _pair_errors(80.0)
    for key in far:
        # the interaction shrinks as they separate (it travels through rail and deck)
        assert near[key] > mid[key] > far[key], (key, near[key], mid[key], far[key])
        # far apart (coach 2 on the approach, 80 m behind): the one-coach results
        assert far[key] < 1e-6, (key, far[key])
    # neighbours 20 m apart (1.9 m between their nearest wheels) do see each other: the
    # comparison can fail
    assert min(near.values()) > 1e-3


def test_train_parameter_errors():
    with pytest.raises(ParameterError) as e:
        TRBParameters().replace(**{'vehicle.coaches': 2, 'vehicle.coach_spacing_m': 15.0,
                                   'bridge.approach_length_m': 30.0})
    assert str(e.value).startswith('vehicle.coach_spacing_m = 15.0 is not allowed; allowed: '
                                   '(18.125, 100] m')
    with pytest.raises(ParameterError) as e:
        TRBParameters().replace(**{'analysis.coach': 2})
    assert str(e.value) == ('analysis.coach = 2 is not in the train; allowed: [1, 1] '
                            '(vehicle.coaches = 1)')
    with pytest.raises(ParameterError) as e:
        TRBParameters().replace(**{'vehicle.coaches': 3})
    # wheels at -16.8625..46.8625 m; 3 pad spacings (1.8 m) inside: 16.8625 + 1.8 = 18.6625
    assert str(e.value) == (
        'bridge.approach_length_m = 10 m is too short for the train (wheels at '
        '-16.8625..46.8625 m): every wheelset must lie 3 pad spacings (1.8 m) inside the '
        'padded rail; allowed: >= 18.6625 m (or move vehicle.position_m)')
    for bad in (0, 13):
        with pytest.raises(ParameterError, match='vehicle.coaches'):
            TRBParameters().replace(**{'vehicle.coaches': bad})


@pytest.mark.slow
def test_six_car_config_and_its_readme_table():
    # config/nanchang_metro_6car.yaml: six coaches, German low track, ISO 3095 roughness,
    # approaches long enough; docs/spectra.md shows its bands (the output of trb-spectra on it)
    from pathlib import Path
    import re
    from trb_ros.model import check_cost, load_parameter_file, read_parameter_file
    from trb_ros.ros.settings import NODE_ONLY_PARAMETERS
    root = Path(__file__).resolve().parents[2]
    path = root / 'config' / 'nanchang_metro_6car.yaml'
    p = load_parameter_file(path, ignore=NODE_ONLY_PARAMETERS)
    assert p.vehicle.coaches == 6 and p.excitation.track_irregularity == 'german_low'
    assert p.excitation.roughness == 'iso3095_limit'
    flat = read_parameter_file(path)
    check_cost(p, flat['model.max_memory_bytes'])            # within its own memory bound
    r = compute_spectra(p)
    readme = (root / 'docs' / 'spectra.md').read_text()
    for m in ('CS', 'FDS'):
        for c in ('car_body', 'wheelset', 'rail'):
            cells = [f"{r.band(m, c, b)['rms_m_s2']:.3g} ({r.band(m, c, b)['level_db']:.1f})"
                     for b in ('low', 'medium', 'high')]
            row = f"| {m} | {c.replace('_', ' ')} | " + ' | '.join(cells) + ' |'
            assert row in readme, row
    assert re.search(r'nanchang_metro_6car\.yaml', readme)
