"""
The pads through the seasons (issue 34, items 3-4): a temperature-compensated pad estimate.

The measured data are made by the independent finite-element reference, never by the model
under test: test/data/fe_passages/make_fe_seasons.py wrote the FDS third octaves of
``trb_ros.reference.fe_spectra`` (whose pad springs follow the same WLF law) for pads at
-10 to 40 degC in 5 degC steps, at 60 and 80 km/h, for healthy pads (K0 = the declared
40 kN/mm at 20 degC) and pads worn to 0.7 of it.  The tests add seeded 1 dB noise and an
unknown +4 dB excitation offset per passage, as the tests of issue 22 do, and fit with the
model at each passage's own temperature.

A year, as a deck's pads see it: the month's pad temperature of a continental line on a deck
in the sun (:data:`YEAR_C`), each passage a day of that month (the month's temperature -5,
0 or +5 degC, a seeded draw; a speed of 60 or 80 km/h), and the node's fit of the last
``identify.passages`` (5) passages in each of four months (January, April, July, October).
"""
import dataclasses

from fe_data import DATA, measured
import numpy as np
import pytest
from trb_ros.live.alarms import Level, pad_estimate_level
from trb_ros.measurement import identify_pads, read_passages_csv
from trb_ros.model import TRBModel, TRBParameters
from trb_ros.ros.settings import NodeSettings

K0, C1 = 'fastener.stiffness_n_per_m', 'fastener.wlf_c1'
DECLARED_K0 = TRBParameters().fastener.stiffness_n_per_m
#: the month's pad temperature (degC), January first; January, April, July and October
#: are fitted (-10 to 40 degC)
YEAR_C = (-10, -5, 5, 15, 25, 35, 40, 35, 25, 15, 5, -5)
FITTED_MONTHS = (0, 3, 6, 9)
#: seeded years a pad state: 4 fits each, 60 intervals a state, 120 pooled as in
#: test_measurement.py's coverage test
TRIALS = 15
PER_FIT = 5                                     # identify.passages' default
ALARM = NodeSettings().alarm


@pytest.fixture(scope='module')
def eigen_model():
    """Give the eigen model (slow tier): slower to build, faster a fit."""
    m = TRBModel(pad_solver='eigen')
    m.compute(TRBParameters())
    return m


def fe_year(name):
    """Give the FE passages of one pad state, ``{(temperature degC, speed m/s): Passage}``."""
    return {(p.temperature_c, p.speed_mps): p for p in read_passages_csv(DATA / name)}


def month_passages(table, month, rng):
    """Give ``PER_FIT`` passages of ``month``, noisy, each at a day's temperature and speed."""
    speeds = sorted({v for _, v in table})
    chosen = []
    for day in range(PER_FIT):
        t = float(np.clip(YEAR_C[month] + rng.choice((-5, 0, 5)), -10, 40))
        p = table[(t, speeds[rng.integers(len(speeds))])]
        chosen.append(dataclasses.replace(p, passage_id=f'm{month + 1}d{day}'))
    return measured(chosen, rng=rng)


def uncompensated(passages):
    """Give the same data without their temperatures (fitted at the case's, T_ref)."""
    return [dataclasses.replace(p, temperature_c=None) for p in passages]


def year_trials(eigen_model, name, seed, uncompensated_too=False):
    """Fit each trial's months; give [(month, compensated, uncompensated or None)] per trial."""
    table, rng, out = fe_year(name), np.random.default_rng(seed), []
    for _ in range(TRIALS):
        trial = []
        for m in FITTED_MONTHS:
            data = month_passages(table, m, rng)
            e = identify_pads(TRBParameters(), data, model=eigen_model)
            u = identify_pads(TRBParameters(), uncompensated(data), model=eigen_model) \
                if uncompensated_too and m in (0, 6) else None
            trial.append((m, e, u))
        out.append(trial)
    return out


def covered(trials, truth):
    return sum(e.ci90[K0][0] <= truth <= e.ci90[K0][1] for t in trials for _, e, _ in t)


@pytest.fixture(scope='module')
def healthy(eigen_model):
    return year_trials(eigen_model, 'seasons_k0_40.csv', seed=34, uncompensated_too=True)


@pytest.fixture(scope='module')
def worn(eigen_model):
    return year_trials(eigen_model, 'seasons_k0_28.csv', seed=3407)


@pytest.mark.slow
def test_healthy_pads_through_a_year_are_ok_only_when_compensated(healthy):
    good = 0
    for trial in healthy:
        errs = [abs(e.estimate[K0] / DECLARED_K0 - 1) for _, e, _ in trial]
        levels = [pad_estimate_level(e, ALARM)[0] for _, e, _ in trial]
        good += max(errs) < 0.05 and all(lv == Level.OK for lv in levels)
        # the estimate is the pads at 20 degC; at each passage's temperature it is a_T^k x it
        _, jan, _ = trial[0]
        assert jan.reference_temperature_c == 20.0
        assert min(jan.passage_temperature_c.values()) >= -15
        k_cold = jan.stiffness_at_passage_n_per_m
        assert all(k > 1.5 * jan.stiffness_at_identified_n_per_m for k in k_cold.values())
    assert good >= 0.9 * TRIALS, good
    # the same data fitted without their temperatures: a cold January reads as pads about
    # twice as stiff (ERROR), a hot July as pads worn by a quarter (WARN): each more than
    # the drift alarm's ratio off, in every trial
    warn = ALARM.pad_drift.warn_ratio
    for trial in healthy:
        jan, jul = trial[0][2], trial[2][2]
        assert jan.estimate[K0] / DECLARED_K0 - 1 > warn, jan.estimate
        assert 1 - jul.estimate[K0] / DECLARED_K0 > warn, jul.estimate
        assert pad_estimate_level(jan, ALARM)[0] == Level.ERROR
        assert pad_estimate_level(jul, ALARM)[0] != Level.OK


@pytest.mark.slow
def test_pads_worn_to_0_7_warn_all_year_with_the_estimate_within_5_percent(healthy, worn):
    truth, good = 0.7 * DECLARED_K0, 0
    for trial in worn:
        errs = [abs(e.estimate[K0] / truth - 1) for _, e, _ in trial]
        levels = [pad_estimate_level(e, ALARM)[0] for _, e, _ in trial]
        good += max(errs) < 0.05 and all(lv == Level.WARN for lv in levels)
    assert good >= 0.9 * TRIALS, good
    # the 90 % intervals cover the truth as often as the fit at one temperature does (the
    # rule of test_measurement.py: 85 % pooled, 75 % each state, on as many intervals)
    counts = [covered(healthy, DECLARED_K0), covered(worn, truth)]
    n = TRIALS * len(FITTED_MONTHS)
    assert sum(counts) >= 0.85 * 2 * n and min(counts) >= 0.75 * n, counts


@pytest.mark.slow
def test_wlf_c1_is_identified_from_a_year_and_not_from_one_temperature(eigen_model):
    # what the passages must span to see C1 (benchmarks/seasons_bench.py, 20 seeds a window:
    # one temperature never, 15-20 degC in 90 % (hi/lo 2.7), 10-20 in all (1.56), a year 1.05)
    table = fe_year('seasons_k0_40.csv')
    rng = np.random.default_rng(1955)

    def fit(lo_c, hi_c):
        data = measured([p for (t, _), p in table.items() if lo_c <= t <= hi_c], rng=rng)
        return identify_pads(TRBParameters(), data, fit=(K0, C1), model=eigen_model)
    e = fit(-10, 40)                                                # a year
    assert e.identifiable[C1] and e.identifiable[K0]
    assert abs(e.estimate[C1] / 7.40 - 1) < 0.1 and abs(e.estimate[K0] / DECLARED_K0 - 1) < 0.05
    lo, hi = e.ci90[C1]
    assert hi / lo < 1.2                                            # measured 1.05
    e = fit(10, 20)                                                 # ten degrees
    assert e.identifiable[C1] and e.ci90[C1][1] / e.ci90[C1][0] < 2.5
    # one temperature off T_ref: K0 and C1 are one scale there, neither is identifiable
    e = fit(15, 15)
    assert not e.identifiable[C1] and not e.identifiable[K0]
    # at T_ref alone the data do not move C1 at all: it is not identifiable, K0 still is
    e = fit(20, 20)
    assert not e.identifiable[C1] and e.identifiable[K0]
    assert e.ci90[C1] == (0.0, float('inf'))
    assert abs(e.estimate[K0] / DECLARED_K0 - 1) < 0.05


def test_passages_without_a_temperature_are_at_the_cases_and_with_one_at_their_own():
    table = fe_year('seasons_k0_40.csv')
    speed = min(v for _, v in table)
    cold = table[(-10.0, speed)]
    model = TRBModel(pad_solver='sweep')
    # noise-free FE levels at -10 degC: the fit at their temperature finds the declared pads
    e = identify_pads(TRBParameters(), measured([cold]), model=model)
    assert abs(e.estimate[K0] / DECLARED_K0 - 1) < 0.03, e.estimate
    assert e.passage_temperature_c == {cold.passage_id: -10.0}
    lines = e.report_lines()                     # what trb-identify prints
    assert any(line.startswith('identified frequency') and line.endswith(' at 20 degC')
               for line in lines)
    assert "pads at -10 to -10 degC; K at the newest passage's -10 degC: " in '\n'.join(lines)
    # without it, at the case's temperature: as declared at 20 degC they look twice as stiff,
    # declared at -10 degC the same as with it
    p = uncompensated([cold])
    assert identify_pads(TRBParameters(), measured(p), model=model).estimate[K0] > \
        1.8 * DECLARED_K0
    e = identify_pads(TRBParameters().replace(**{'fastener.temperature_c': -10.0}),
                      measured(p), model=model)
    assert abs(e.estimate[K0] / DECLARED_K0 - 1) < 0.03


def test_a_passages_file_gives_each_passage_its_temperature_or_none(tmp_path):
    from trb_ros.measurement import MeasurementError, passages_from_rows
    rows = [{'passage': p, 'speed_mps': '20', 'temperature_c': t, 'component': 'rail',
             'band_hz': b, 'level_db': '1'} for p, t in (('a', '-5'), ('b', ''))
            for b in ('50', '63', '80')]
    a, b = passages_from_rows(enumerate(rows, start=2))
    assert (a.temperature_c, b.temperature_c) == (-5.0, None)
    rows[1]['temperature_c'] = '-4'
    with pytest.raises(MeasurementError, match=r'^line 3: passage a temperature_c = -4.0, but '
                       r'-5.0 on line 2; allowed: one temperature per passage$'):
        passages_from_rows(enumerate(rows, start=2))
    rows[1]['temperature_c'] = 'cold'
    with pytest.raises(MeasurementError, match=r"^line 3: temperature_c = 'cold'; allowed: a "
                       'number$'):
        passages_from_rows(enumerate(rows, start=2))
    # the seasons files: every passage at its FE temperature
    assert sorted({p.temperature_c for p in read_passages_csv(DATA / 'seasons_k0_28.csv')}) \
        == [float(t) for t in range(-10, 41, 5)]
