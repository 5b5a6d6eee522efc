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


@pytest.mark.parametrize('solver', ['sweep', 'eigen'])
def test_default_case_equals_stored_values(solver):
    model = TRBModel(pad_solver=solver)
    for name in ('default', 'pads_30kN_per_mm', 'speed_15'):
        ref = STORED['cases'][f'{solver}/{name}']
        r = model.compute(TRBParameters().replace(**ref['parameters']))
        for q in ('rms_m_s2', 'peak_m_s2', 'level_db'):
            np.testing.assert_allclose(getattr(r.bands, q), ref[q], rtol=1e-12, atol=0,
                                       err_msg=f'{solver}/{name} {q}')
        np.testing.assert_array_equal(r.bands.peak_hz, ref['peak_hz'])
        np.testing.assert_allclose(r.acceleration_m_s2[:, :, ::50], ref['spectra_every_50th'],
                                   rtol=1e-12, atol=0, err_msg=f'{solver}/{name} spectra')
