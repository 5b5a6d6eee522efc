"""
The default case gives the numbers of main before the reshaping of issue 8 (stored file).

``data/regression_default_case.json`` was written once by main at commit c7d29ff (before
the change), for both pad solvers: the default case, a pad update (30 kN/mm) and then a
speed update (15 m/s) on the same model.  Nothing here recomputes the expected values.
"""
import json
from pathlib import Path

import numpy as np
import pytest
from trb_ros.model import TRBModel, TRBParameters

STORED = json.loads((Path(__file__).parent / 'data' / 'regression_default_case.json').read_text())


# 'sweep' runs the compiled kernel where it is built (_csweep.c) and numpy otherwise: both are
# held to the file.  The kernel does the numpy code's arithmetic in another order (its own
# sums and 7 x 7 solves instead of BLAS and LAPACK), so its rounding differs by up to about
# 1e-12 of a value here (measured: 1.01e-12 at worst); it is held to 1e-11, the others to 1e-12.
@pytest.mark.parametrize('solver, kernel, rtol', [('sweep', True, 1e-11),
                                                  ('sweep', False, 1e-12),
                                                  ('eigen', None, 1e-12)])
def test_default_case_equals_stored_values(solver, kernel, rtol, monkeypatch):
    from trb_ros.model import _compiled
    if kernel is False:
        monkeypatch.setattr(_compiled, 'available', lambda: False)
    model = TRBModel(pad_solver=solver)
    for name in ('default', 'pads_30kN_per_mm', 'speed_15'):
        ref = STORED['cases'][f'{solver}/{name}']
        r = model.compute(TRBParameters().replace(**ref['parameters']))
        if kernel is not None:
            assert model._s.geometry[2].solver.compiled is kernel
        for q in ('rms_m_s2', 'peak_m_s2', 'level_db'):
            np.testing.assert_allclose(getattr(r.bands, q), ref[q], rtol=rtol, atol=0,
                                       err_msg=f'{solver}/{name} {q}')
        np.testing.assert_array_equal(r.bands.peak_hz, ref['peak_hz'])
        np.testing.assert_allclose(r.acceleration_m_s2[:, :, ::50], ref['spectra_every_50th'],
                                   rtol=rtol, atol=0, err_msg=f'{solver}/{name} spectra')
