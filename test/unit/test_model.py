"""The coupled model: paper checks, reciprocity, static limit, lumping, caching, grid, units."""
import numpy as np
import pytest
from trb_ros.model import (band_summary, BANDS, COMPONENTS, compute_spectra, MODELS, PAD_SOLVERS,
                           TRBModel, TRBParameters)
from trb_ros.model._pads import pad_stiffness


@pytest.fixture(scope='module')
def default():
    return compute_spectra(TRBParameters())


def _peak(res, model, comp, lo=0.0, hi=1e9):
    f = res.frequency_hz
    A = res.spectrum(model, comp)
    sel = (f >= lo) & (f <= hi)
    i = np.argmax(np.where(sel, A, -1))
    return f[i], A[i]


def test_result_axes_and_units(default):
    r = default
    assert r.models == MODELS == ('CS', 'FDS')
    assert r.components == COMPONENTS
    assert r.acceleration_m_s2.shape == (2, 5, r.frequency_hz.size)
    assert r.bands.rms_m_s2.shape == (2, 5, 3)
    # A = ω²|Z| with ω in rad/s (not f in Hz)
    np.testing.assert_allclose(r.acceleration_m_s2,
                               (2 * np.pi * r.frequency_hz) ** 2 * np.abs(r.displacement_m))
    assert r.frequency_hz[0] == 1.0 and r.frequency_hz[-1] == 200.0


def test_paper_checks_on_default_case(default):
    r = default
    # paper Figs. 3-4 and Sec. III: car body 1 Hz, bogie 7 Hz, bridge 6.6 Hz
    assert _peak(r, 'CS', 'car_body')[0] == pytest.approx(1.0, abs=0.3)
    assert _peak(r, 'CS', 'bogie', hi=20)[0] == pytest.approx(7.0, abs=1.0)
    assert r.bridge_frequencies_hz[0] == pytest.approx(6.6, abs=0.1)
    # CS and FDS identical below ~10 Hz (within 1 %)
    low = r.frequency_hz < 10
    np.testing.assert_allclose(r.acceleration_m_s2[1][:, low], r.acceleration_m_s2[0][:, low],
                               rtol=0.01)
    # FDS shifts the dominant wheel-rail peak up and makes it larger (paper 54 -> 61 Hz)
    f_cs, a_cs = _peak(r, 'CS', 'wheelset', 10, 200)
    f_fds, a_fds = _peak(r, 'FDS', 'wheelset', 10, 200)
    assert f_fds > f_cs and a_fds > a_cs
    # docs/model.md §8: the P2-type wheel/rail peak of a 700-1000 kg wheel on this track lies at
    # 48-56 Hz with constant stiffness and 54-64 Hz with the FDS law (per rail: 885 kg)
    assert 48.0 <= f_cs <= 56.0 and 54.0 <= f_fds <= 64.0


def test_p2_frequency_scales_as_pad_stiffness_to_three_eighths():
    # docs/model.md §8: f_P2 ∝ K^(3/8) approximately; fit the exponent over K0 = 20-80 kN/mm
    p = TRBParameters()
    ks = np.array([2.0e7, 4.0e7, 8.0e7])
    f = [_peak(compute_spectra(p.replace(**{'fastener.stiffness_n_per_m': k})), 'CS',
               'wheelset', 20, 150)[0] for k in ks]
    exponent = np.polyfit(np.log(ks), np.log(f), 1)[0]
    assert 0.3 < exponent < 0.45


def test_reciprocity_of_flexibility_matrices():
    m = TRBModel()
    p = TRBParameters()
    m.compute(p)
    f, omega, rb, _ = m._s.geometry
    for model in MODELS:
        tb = rb.solve(1 / pad_stiffness(p.fastener, f, model))
        np.testing.assert_allclose(tb.beta_tb, np.swapaxes(tb.beta_tb, 1, 2), rtol=1e-8,
                                   atol=1e-8 * np.abs(tb.beta_tb).max())
    H = m._s.vehicle[0]                 # β^V (and the diagonal β^c) of the cached stage
    np.testing.assert_allclose(H, np.swapaxes(H, 1, 2), rtol=1e-9, atol=0)


#: (case, mirror split expected): the default pads mirror about mid-span (30 m = 50 a);
#: 24 m with a = 0.625 m does not (38.4 a); 30.6 m = 51 a mirrors but has an odd pad count
EQ16_CASES = [(TRBParameters(), True),
              (TRBParameters().replace(**{'bridge.span_m': 24.0, 'fastener.spacing_m': 0.625}),
               False),
              (TRBParameters().replace(**{'bridge.span_m': 30.6, 'vehicle.position_m': 15.3,
                                          'analysis.output_position_m': 15.3}), False),
              (TRBParameters().replace(**{'fastener.stiffness_n_per_m': 1.0e7,
                                          'analysis.f_max_hz': 1000.0, 'analysis.df_hz': 2.0,
                                          'analysis.f_min_hz': 10.0,
                                          'analysis.band_edges_hz': [10.0, 60.0, 200.0,
                                                                     1000.0]}), True)]


@pytest.fixture(scope='module')
def dense_eq16():
    """Give {(case index, model): Eq. (16) solved densely}, filled by the first solver's test."""
    return {}


@pytest.mark.slow
@pytest.mark.parametrize('pad_solver', PAD_SOLVERS)
def test_fast_pad_solvers_equal_dense_eq16(pad_solver, dense_eq16):
    # the dense solution is the same for either solver's geometry: solved once per case
    for i, (p, split) in enumerate(EQ16_CASES):
        m = TRBModel(pad_solver=pad_solver)
        m.compute(p)
        f, omega, rb, _ = m._s.geometry
        assert rb.mirror_split is split
        # 'eigen' needs the mirror split and falls back to the banded sweep without it
        assert m.pad_solver_in_use == (pad_solver if split else 'sweep')
        if m.pad_solver_in_use != pad_solver:
            continue                    # the sweep, which its own case compares
        for model in MODELS:
            s = 1 / pad_stiffness(p.fastener, f, model)
            if (i, model) not in dense_eq16:
                dense_eq16[i, model] = rb.solve_dense(s)
            fast, dense = rb.solve(s), dense_eq16[i, model]
            for name in ('beta_tb', 'rail_out', 'deck_out'):
                a, b = getattr(fast, name), getattr(dense, name)
                assert np.max(np.abs(a - b)) < 1e-9 * np.max(np.abs(b)), (name, model)


def _rail_bridge(rb, compiled):
    """Build ``rb`` again with the compiled or the numpy 'sweep' pad update."""
    from trb_ros.model._coupling import RailBridge
    return RailBridge(rb.waves, rb.modes, rb.x_p, rb.deck, rb.x_w, rb.x_o, rb.omega,
                      compiled=compiled)


def test_the_compiled_sweep_kernel_is_built_and_used():
    # setup.py builds trb_ros/model/_csweep.c (make venv, colcon build); the extension is
    # optional for installs without a C compiler, but this install must have it
    from trb_ros.model import _compiled
    assert _compiled.available(), f'not built: {_compiled.library_path()}'
    m = TRBModel()
    m.compute(TRBParameters())
    assert m._s.geometry[2].solver.compiled is True


@pytest.mark.parametrize('case', ['mirror', 'no-mirror',
                                  pytest.param('three-coach', marks=pytest.mark.slow),
                                  'odd-batch'])
def test_compiled_and_numpy_sweep_equal_dense_eq16(case):
    # the two implementations of the 'sweep' pad update against each other and the dense
    # Eq. (16); a batch (blocks x frequencies) that is not a whole number of lanes ('odd-batch':
    # 1 block x 395 frequencies) checks the kernel's last, partial tile
    coarse = {'analysis.df_hz': 0.5, 'analysis.f_min_hz': 3.0,        # 395 frequencies:
              'analysis.band_edges_hz': [3.0, 10.0, 60.0, 200.0]}   # a quick dense check
    p = {'mirror': TRBParameters().replace(**coarse),
         'no-mirror': TRBParameters().replace(**coarse, **{'bridge.span_m': 24.0,
                                                           'fastener.spacing_m': 0.625}),
         'three-coach': TRBParameters().replace(**coarse, **{'vehicle.coaches': 3,
                                                             'bridge.approach_length_m': 19.0}),
         'odd-batch': TRBParameters().replace(**coarse, **{'bridge.span_m': 30.6,
                                                           'vehicle.position_m': 15.3,
                                                           'analysis.output_position_m': 15.3})
         }[case]
    m = TRBModel()
    m.compute(p)
    f, omega, rb, _ = m._s.geometry
    kernel, numpy_ = _rail_bridge(rb, True), _rail_bridge(rb, False)
    assert (kernel.solver.compiled, numpy_.solver.compiled) == (True, False)
    if case == 'odd-batch':
        assert (rb.n_blocks * f.size) % 4 != 0
    s = np.stack([1 / pad_stiffness(p.fastener, f, model) for model in MODELS], axis=1)
    for j, (a, b) in enumerate(zip(kernel.solve_many(s), numpy_.solve_many(s))):
        dense = rb.solve_dense(s[:, j])
        for name in ('beta_tb', 'rail_out', 'deck_out'):
            x, y, d = getattr(a, name), getattr(b, name), getattr(dense, name)
            scale = np.max(np.abs(d))
            assert np.max(np.abs(x - d)) < 1e-9 * scale, (name, MODELS[j])
            assert np.max(np.abs(x - y)) < 1e-11 * scale, (name, MODELS[j])


def test_kernel_tiles_lay_entries_out_in_lanes():
    from trb_ros.model import _compiled
    L = _compiled.lanes()
    a = np.arange(3 * (L + 1) * 2).reshape(L + 1, 3, 2) * (1 + 2j)       # (nb, 3, 2) complex
    t = _compiled.tile(a)
    assert t.shape == (2, 3, 2, 2, L) and t.dtype == float
    assert t[0, 1, 0, 0, 2] == a[2, 1, 0].real and t[0, 1, 0, 1, 2] == a[2, 1, 0].imag
    assert t[1, 2, 1, 1, 0] == a[L, 2, 1].imag
    assert np.all(t[1, ..., 1:] == t[1, ..., :1])          # padding repeats the last entry
    r = _compiled.tile(np.arange(L + 1.0)[:, None])                      # real: no re/im axis
    assert r.shape == (2, 1, L) and r[1, 0, 0] == L


def test_kernel_on_hand_made_systems():
    # P = I (P0 the identity, P1 = 0): y = W~, so S_gg = U~_g^T W~_g; with one mode of unit
    # stiffness and U~_m = 0, X = S_mg = 0 and CF = S_gg, the deck output 0.  With D_q = 0
    # as well the Woodbury matrix is singular: LinAlgError, as numpy.linalg.solve says
    from trb_ros.model import _compiled
    rng = np.random.default_rng(1)
    nb, M, ng, nw, k = 6, 5, 3, 2, 1                     # 6 entries: a partial second tile
    p0 = np.zeros((nb, M, 5), complex)
    p0[:, :, 2] = 1.0
    wg = rng.standard_normal((nb, M, ng)) + 1j * rng.standard_normal((nb, M, ng))
    ug = rng.standard_normal((nb, M, ng)) + 1j * rng.standard_normal((nb, M, ng))
    zeros_m = np.zeros((nb, M, k), complex)
    t = _compiled.tile
    args = {'p0': t(p0, 'p0'), 'p1': t(np.zeros_like(p0), 'p1'), 'wg': t(wg, 'wg'),
            'ug': t(ug, 'ug'), 'wm': t(zeros_m, 'wm'), 'um': t(zeros_m, 'um'),
            'phio': t(np.ones((nb, k)), 'phio'), 'lo': 0}
    sb = np.full((2, nb), 3.0 + 1.0j)                    # P1 = 0: s does not matter
    inputs = _compiled.KernelInputs(dq=t(np.ones((nb, k, k), complex), 'dq'), **args)
    cf, deck = _compiled.sweep_transfer(sb, inputs, n_w=nw)
    expected = np.einsum('bni,bnj->bij', ug, wg[:, :, :nw])                 # U~_g^T W~_g
    np.testing.assert_allclose(cf, np.broadcast_to(expected, cf.shape), rtol=1e-14)
    assert cf.shape == (2, nb, ng, nw) and np.all(deck == 0)
    singular = _compiled.KernelInputs(dq=t(np.zeros((nb, k, k), complex), 'dq'), **args)
    with pytest.raises(np.linalg.LinAlgError):
        _compiled.sweep_transfer(sb, singular, n_w=nw)
    # the same inputs swapped: U~ and W~ have one shape, and the swap gives another answer
    # (U~_g^T W~_g is not W~_g^T U~_g), so the inputs must refuse it, not the shapes
    swapped = dict(args, wg=args['ug'], ug=args['wg'])
    with pytest.raises(ValueError, match="wg: got the tiles of 'ug'.*swapped"):
        _compiled.KernelInputs(dq=t(np.ones((nb, k, k), complex), 'dq'), **swapped)
    with pytest.raises(ValueError, match=r'wm has shape'):
        _compiled.KernelInputs(dq=t(np.ones((nb, k, k), complex), 'dq'),
                               **dict(args, wm=t(np.zeros((nb, M - 1, k), complex), 'wm')))
    with pytest.raises(ValueError, match='expected the tiles of'):
        _compiled.KernelInputs(dq=t(np.ones((nb, k, k), complex)), **args)    # no role
    with pytest.raises(TypeError):
        _compiled.KernelInputs(t(p0, 'p0'))                                   # keywords only


def test_the_kernel_interface_is_declared_once_and_matches_the_c_signature():
    # the argument order of trb_sweep_transfer in _csweep.c is the order of KERNEL_SIZES,
    # then s, then the fields of KernelInputs, then the two outputs
    import re
    from pathlib import Path
    from trb_ros.model import _compiled
    c = (Path(_compiled.__file__).with_name('_csweep.c')).read_text()
    sig = re.search(r'int trb_sweep_transfer\(([^)]*)\)', c).group(1)
    names = [re.split(r'[\s*]+', a.strip())[-1] for a in sig.split(',')]
    c_names = {'ng': 'n_g', 'nw': 'n_w'}
    declared = [*_compiled.KERNEL_SIZES, 's', *_compiled.KernelInputs.pointer_fields(),
                'cf', 'deck']
    assert [c_names.get(n, n) for n in names] == declared


@pytest.mark.slow
def test_compute_many_gives_what_compute_gives_point_by_point():
    # runs of points that differ in speed-stage parameters only (speed, roughness) share one
    # pass; a pad change in between starts a new run; every result is that of compute()
    base = TRBParameters()
    ps = [base.replace(speed_mps=v) for v in (12.0, 17.5, 26.0)]
    ps += [base.replace(**{'speed_mps': 21.0, 'excitation.roughness': 'iso3095_limit'}),
           base.replace(**{'speed_mps': 21.0, 'fastener.stiffness_n_per_m': 3.0e+7}),
           base.replace(**{'speed_mps': 14.0, 'fastener.stiffness_n_per_m': 3.0e+7})]
    many = TRBModel().compute_many(ps)
    assert [r.parameters for r in many] == ps
    for p, r in zip(ps, many):
        one = TRBModel().compute(p)
        # spectra to 1e-13 of each model's largest value: the products run over several
        # entries at once, which rounds differently where a spectrum cancels to ~1e-16 of it
        for a, b in ((r.acceleration_m_s2, one.acceleration_m_s2),
                     (r.contact_force_n, one.contact_force_n)):
            assert a.shape == b.shape
            scale = np.abs(b).max(axis=tuple(range(1, b.ndim)), keepdims=True)
            assert np.all(np.abs(a - b) <= 1e-13 * scale)
        for a, b in ((r.bands.rms_m_s2, one.bands.rms_m_s2),
                     (r.third_octave.level_db, one.third_octave.level_db),
                     (r.third_octave.delta_db, one.third_octave.delta_db),
                     (r.third_octave.weighted.vlz_db, one.third_octave.weighted.vlz_db)):
            assert a.shape == b.shape
            np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-12)
        np.testing.assert_array_equal(r.bands.peak_hz, one.bands.peak_hz)
    # the speeds really differ (a result is not repeated)
    assert len({float(r.bands.rms_m_s2[0, 2, 2]) for r in many}) == len(ps)


def test_eigen_solver_guards_its_conditioning(monkeypatch):
    from trb_ros.model import _coupling
    p = TRBParameters().replace(**{'analysis.df_hz': 1.0, 'analysis.f_min_hz': 3.0,
                                   'analysis.band_edges_hz': [3.0, 10.0, 60.0, 200.0]})
    m = TRBModel(pad_solver='eigen')
    ref = m.compute(p)
    cond = m._s.geometry[2].eigen_condition
    assert 1.0 <= cond < 1e3             # well-conditioned eigenvectors on the default case
    # where the eigenvectors are too ill-conditioned, 'eigen' sets up the sweep instead
    monkeypatch.setattr(_coupling, 'EIGEN_MAX_CONDITION', 0.5 * cond)
    m2 = TRBModel(pad_solver='eigen')
    r = m2.compute(p)
    assert m2.pad_solver_in_use == 'sweep'
    scale = ref.acceleration_m_s2.max(axis=-1, keepdims=True)      # per model and component
    assert np.all(np.abs(r.acceleration_m_s2 - ref.acceleration_m_s2) <= 1e-9 * scale)


def test_pad_solver_is_checked():
    with pytest.raises(ValueError, match="pad_solver = 'lu'"):
        TRBModel(pad_solver='lu')


def test_static_limit_coach_follows_the_irregularity():
    # f -> 0 with negligible delays between the wheels: the coach rides the irregularity
    p = TRBParameters().replace(**{'speed_mps': 150.0, 'analysis.f_min_hz': 0.01,
                                   'analysis.f_max_hz': 0.05, 'analysis.df_hz': 0.002,
                                   'analysis.band_edges_hz': [0.01, 0.02, 0.03, 0.05]})
    r = compute_spectra(p)
    from trb_ros.model._irregularity import roughness_amplitude_m
    rough = roughness_amplitude_m(r.frequency_hz, p.speed_mps)
    for c in ('car_body', 'bogie', 'wheelset'):
        ratio = np.abs(r.displacement_m[0, COMPONENTS.index(c)]) / rough
        # quasi-static transmissibility 1/(1 - (f/f_n)²) -> 1, f_n ≈ 1 Hz (car-body bounce)
        np.testing.assert_allclose(ratio, 1.0, rtol=3e-3)
        assert ratio[0] == pytest.approx(1.0, abs=2e-4)
    # ... and the wheel-rail force vanishes like ω² (inertia of the coach)
    P = np.abs(r.contact_force_n[0, :, 0])
    assert P[-1] / P[0] == pytest.approx((0.05 / 0.01) ** 2 * rough[-1] / rough[0], rel=0.05)


def test_half_coach_on_one_rail_equals_whole_coach_on_two_rails(default):
    lumped = compute_spectra(TRBParameters(), lumped=True)
    for a, b in zip(lumped.acceleration_m_s2.reshape(10, -1),
                    default.acceleration_m_s2.reshape(10, -1)):
        np.testing.assert_allclose(a, b, rtol=1e-7, atol=1e-9 * b.max())


@pytest.mark.slow
def test_cached_stages_equal_fresh_computation():
    p = TRBParameters()
    m = TRBModel()
    m.compute(p)
    for change in ({'speed_mps': 15.0}, {'fastener.stiffness_n_per_m': 2.5e7},
                   {'fastener.slope': 0.2, 'fastener.loss_factor': 0.1},
                   {'vehicle.car_body_mass_kg': 40e3}, {'excitation.roughness': 'iso3095_limit'},
                   {'bridge.span_m': 25.0}):
        q = p.replace(**change)
        np.testing.assert_allclose(m.compute(q).acceleration_m_s2,
                                   compute_spectra(q).acceleration_m_s2, rtol=1e-10)


@pytest.mark.slow
def test_grid_independence():
    # halving df_hz changes no band RMS by more than 1 % (default 0.125 Hz; see docs/paper.md for
    # why not 0.25 Hz: the car-body bounce peak is narrower than that step)
    p = TRBParameters()
    a = compute_spectra(p).bands.rms_m_s2
    b = compute_spectra(p.replace(**{'analysis.df_hz': p.analysis.df_hz / 2})).bands.rms_m_s2
    np.testing.assert_allclose(b, a, rtol=0.01)


def test_band_summary_closed_forms():
    f = np.arange(1.0, 200.0001, 0.25)
    c = 0.3
    A = c * np.sqrt(0.2308 * f)                # flat PSD c² (m²/s⁴/Hz)
    t = band_summary(f, A, (1.0, 10.0, 60.0, 200.0))
    np.testing.assert_allclose(t.rms_m_s2, c * np.sqrt([9.0, 50.0, 140.0]))
    np.testing.assert_allclose(t.level_db, 20 * np.log10(c * np.sqrt([9.0, 50.0, 140.0]) / 1e-6))
    np.testing.assert_allclose(t.peak_hz, [10.0, 60.0, 200.0])   # edges inclusive
    np.testing.assert_allclose(t.peak_m_s2, A[[36, 236, 796]])
    with pytest.raises(ValueError, match='holds 1 grid points'):
        band_summary(f, A, (1.0, 1.1, 60.0, 200.0))
    assert BANDS == ('low', 'medium', 'high')
