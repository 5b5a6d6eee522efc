"""The cost model: estimates against measured peaks, and the bound that names its driver."""
import time
import tracemalloc

import pytest
from trb_ros.model import check_cost, estimate_cost, ParameterError, TRBModel, TRBParameters

GIB = 1 << 30
#: A 0.5 Hz grid from 2 Hz (every third-octave band keeps a grid point).
COARSE = {'analysis.df_hz': 0.5, 'analysis.f_min_hz': 2.0,
          'analysis.band_edges_hz': [2.0, 10.0, 60.0, 200.0]}


@pytest.mark.slow
@pytest.mark.parametrize('changes', [
    {},                                              # the default case (1593 frequencies)
    {**COARSE, 'fastener.spacing_m': 0.3},
    {**COARSE, 'bridge.span_m': 60.0, 'bridge.approach_length_m': 15.0},
])
@pytest.mark.parametrize('solver', ['sweep', 'eigen'])
def test_estimate_within_a_factor_of_the_measured_peak(changes, solver):
    if solver == 'eigen' and not changes:
        changes = {'analysis.df_hz': 0.25}          # the eigen set-up of 1593 takes 30 s
    p = TRBParameters().replace(**changes)
    est = estimate_cost(p)
    tracemalloc.start()                              # numpy reports its allocations to it
    try:
        TRBModel(pad_solver=solver).compute(p)
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    want = est.sweep_bytes if solver == 'sweep' else est.eigen_bytes
    assert 0.7 * peak <= want <= 1.5 * peak, (want, peak)


@pytest.mark.parametrize('changes, driver', [
    ({'analysis.df_hz': 0.001}, 'analysis.df_hz'),
    ({'analysis.f_max_hz': 2000.0, 'analysis.band_edges_hz': [1.0, 10.0, 60.0, 2000.0]},
     'analysis.f_max_hz'),
    ({'fastener.spacing_m': 0.1, 'bridge.span_m': 100.0}, 'fastener.spacing_m'),
    ({'bridge.approach_length_m': 400.0}, 'bridge.approach_length_m'),
    ({'bridge.span_m': 500.0}, 'bridge.span_m'),
])
def test_too_large_cases_are_rejected_at_once_naming_the_driver(changes, driver):
    p = TRBParameters().replace(**changes)
    t0 = time.monotonic()
    with pytest.raises(ParameterError) as e:
        check_cost(p, GIB)
    assert time.monotonic() - t0 < 1.0                # nothing is computed
    assert e.value.name == driver
    msg = str(e.value)
    assert msg.startswith(f'{driver} = ') and 'too large' in msg and '\n' not in msg
    assert 'model.max_memory_bytes = 1074 MB' in msg


def test_the_default_case_fits_with_both_solvers():
    est = check_cost(TRBParameters(), GIB, 'eigen')
    assert (est.n_pads, est.n_frequencies) == (84, 1593)
    assert est.bytes_for('eigen') < GIB


@pytest.mark.parametrize('changes', [
    {**COARSE},                                      # one coach, 4 wheelsets
    {**COARSE, 'vehicle.coaches': 3, 'bridge.approach_length_m': 25.0},   # 12 wheelsets
])
def test_the_cost_of_one_more_speed_is_within_a_factor_of_the_measured(changes):
    # a pad fit evaluates all its passages' speeds in one run: what each adds is bounded
    # before the fit (identify.passages, trb-identify --max-memory-bytes)
    p = TRBParameters().replace(**changes)
    model = TRBModel(pad_solver='sweep')
    model.compute(p)
    peaks = {}
    for n in (10, 40):
        tracemalloc.start()
        try:
            model.compute_many([p.replace(speed_mps=10.0 + 0.1 * i) for i in range(n)])
            _, peaks[n] = tracemalloc.get_traced_memory()
        finally:
            tracemalloc.stop()
    per_speed = (peaks[40] - peaks[10]) / 30
    want = estimate_cost(p).speed_bytes
    assert 0.7 * per_speed <= want <= 1.5 * per_speed, (want, per_speed)


def test_a_fit_of_more_passages_than_fit_is_refused_saying_how_many_fit():
    from trb_ros.model import check_speeds_cost
    p = TRBParameters()
    est = check_speeds_cost(p, 10, GIB)
    fit = (GIB - est.sweep_bytes) // est.speed_bytes
    check_speeds_cost(p, fit, GIB)
    with pytest.raises(ParameterError, match=rf'identify.passages = {fit + 1}: passages need '
                       rf'about .* allowed: at '
                       rf'most {fit} passages within model.max_memory_bytes'):
        check_speeds_cost(p, fit + 1, GIB)
