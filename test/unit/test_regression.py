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

STORED = json.loads((Path(__file__).parents[1] / 'data' /
                     'regression_default_case.json').read_text())


# 'sweep' runs the compiled kernel where it is built (_csweep.c) and numpy otherwise; both are
# held to the file, and so is 'eigen'.
#
# The tolerance: the file was written on one CPU, and OpenBLAS picks its kernels by CPU at run
# time, so a stored value is only as reproducible as the spread across kernels.  Measured by
# hand (docs/verification.md, "Stored values"): the worst relative difference from the file
# over every compared value, with OPENBLAS_CORETYPE set for that one command to each kernel
# this OpenBLAS (0.3.31) could run on an AMD EPYC with AVX2, and with 1 and 2 BLAS threads:
#
#     kernel           sweep (C kernel)  sweep (numpy)  eigen
#     Haswell/Zen      2.4e-12           8.5e-13        1.6e-11   (1.5e-11 with 1 thread)
#     Sandybridge      2.4e-12           1.2e-12        6.5e-12
#     Nehalem          2.4e-12           1.2e-12        5.3e-12
#     Katmai/Prescott  2.4e-12           1.1e-12        7.9e-12
#
# and the C kernel's baseline (non-AVX2) clone built on its own: 2.4e-12.  The AVX-512 kernels
# (SkylakeX, Cooperlake, SapphireRapids) cannot run on that CPU.  RTOL = 1e-9 is 60 x the worst
# measured spread, a margin for the kernels not measured, and still far below what a change of
# the physics moves (test_a_physics_change_is_far_above_the_tolerance).
# peak_hz is compared exactly: the two largest values of every band differ by at least
# 2.4e-5 relative in these cases (measured), so no kernel can swap them.
RTOL = 1e-9


@pytest.mark.slow
@pytest.mark.parametrize('solver, kernel', [('sweep', True), ('sweep', False), ('eigen', None)])
def test_default_case_equals_stored_values(solver, kernel, monkeypatch):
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
            np.testing.assert_allclose(getattr(r.bands, q), ref[q], rtol=RTOL, atol=0,
                                       err_msg=f'{solver}/{name} {q}')
        np.testing.assert_array_equal(r.bands.peak_hz, ref['peak_hz'])
        np.testing.assert_allclose(r.acceleration_m_s2[:, :, ::50], ref['spectra_every_50th'],
                                   rtol=RTOL, atol=0, err_msg=f'{solver}/{name} spectra')


def test_a_physics_change_is_far_above_the_tolerance():
    # the tolerance must not hide a real change: a pad stiffness 1 ppm off moves the stored
    # wheelset and rail bands by much more than RTOL
    ref = STORED['cases']['sweep/default']
    p = TRBParameters().replace(**ref['parameters'])
    k = p.fastener.stiffness_n_per_m
    r = TRBModel().compute(p.replace(**{'fastener.stiffness_n_per_m': k * (1 + 1e-6)}))
    moved = np.abs(np.asarray(r.bands.rms_m_s2) / np.asarray(ref['rms_m_s2']) - 1)
    assert moved.max() > 100 * RTOL
