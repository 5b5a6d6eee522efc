"""The cost model: estimates against measured peaks, and the bound that names its driver."""
import time
import tracemalloc

import pytest
from trb_ros.model import check_cost, estimate_cost, ParameterError, TRBModel, TRBParameters

GIB = 1 << 30
#: A 0.5 Hz grid from 2 Hz (every third-octave band keeps a grid point).
COARSE = {'analysis.df_hz': 0.5, 'analysis.f_min_hz': 2.0,
          'analysis.band_edges_hz': [2.0, 10.0, 60.0, 200.0]}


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
