"""trb-sweep: grids, grouping, Dask (in-process and local processes), Parquet, failures."""
from pathlib import Path

import numpy as np
import pytest
from trb_ros.model import COMPONENTS, compute_spectra, MODELS, TRBModel, TRBParameters
from trb_ros.studies.sweep import (FIGURE_COLUMNS, GridError, parse_grid, plan, read_parquet,
                                   run_sweep, write_parquet)

ROOT = Path(__file__).resolve().parents[2]
CONFIG = ROOT / 'config' / 'nanchang_metro.yaml'
#: speed x pads x two spans: 8 points, 2 geometries
GRIDS = ['speed_mps=15,25', 'fastener.stiffness_n_per_m=3.0e7:5.0e7:2.0e7',
         'bridge.span_m=30.0,32.0']


def _sweep(tmp_path=None, **kw):
    sweep = plan(TRBParameters(), [parse_grid(g) for g in GRIDS], workers=kw.pop('workers', 1))
    return sweep, run_sweep(sweep, **kw)


def _check_against_core(sweep, rows):
    """Every row equals a cold one-shot compute of its point (trb-spectra's core call)."""
    assert len(rows) == sweep.n_points * len(MODELS) * len(COMPONENTS)
    for i in range(sweep.n_points):
        ref = compute_spectra(sweep.params(i))
        mine = [r for r in rows if r['point'] == i]
        assert [(r['model'], r['component']) for r in mine] == [
            (m, c) for m in MODELS for c in COMPONENTS]
        for r in mine:
            assert r['error'] == ''
            for k, v in sweep.point(i).items():
                assert r[k] == v
            want = ref.figures(r['model'], r['component'])
            assert set(want) == set(FIGURE_COLUMNS)
            for k in FIGURE_COLUMNS:
                assert r[k] == pytest.approx(want[k], rel=1e-12, abs=0), (i, k)
            # the third-octave levels of this model and component, and FDS - CS (issue 23)
            from trb_ros.model import third_octave_names
            t = ref.third_octave
            levels, deltas = third_octave_names(t.nominal_hz)
            mi, cj = MODELS.index(r['model']), COMPONENTS.index(r['component'])
            for k, name in enumerate(levels):
                assert r[name] == pytest.approx(t.level_db[mi, cj, k], rel=1e-12, abs=1e-12)
            for k, name in enumerate(deltas):
                assert r[name] == pytest.approx(t.delta_db[cj, k], rel=1e-9, abs=1e-9)


def test_grids_and_grouping():
    g = parse_grid('speed_mps=10:20:2.5')
    assert g.values == (10.0, 12.5, 15.0, 17.5, 20.0)
    assert parse_grid('bridge.rails=1,2').values == (1, 2)
    assert parse_grid('excitation.roughness=paper_eq27,iso3095_limit').values == (
        'paper_eq27', 'iso3095_limit')
    sweep = plan(TRBParameters(), [parse_grid(x) for x in GRIDS])
    assert sweep.n_points == 8 and sweep.n_geometries == 2
    # one task per geometry; inside it, points with the same pads are neighbours
    assert len(sweep.tasks) == 2
    for task in sweep.tasks:
        spans = {sweep.point(i)['bridge.span_m'] for i in task}
        assert len(spans) == 1
        pads = [sweep.point(i)['fastener.stiffness_n_per_m'] for i in task]
        assert pads == sorted(pads, key=pads.index) and len(set(pads)) == 2
        assert pads[0] == pads[1] and pads[2] == pads[3]
    # more workers than geometries: a geometry is split so that no worker idles
    assert len(plan(TRBParameters(), [parse_grid('speed_mps=10,12,14,16')],
                    workers=2).tasks) == 2


@pytest.mark.parametrize('item, message', [
    ('fastener.stifness_n_per_m=3e7', "unknown parameter 'fastener.stifness_n_per_m'; did you "
                                      "mean 'fastener.stiffness_n_per_m'?"),
    ('speed_mps=', 'no values'),
    ('speed_mps=20:10:1', 'no values (STOP 10.0 is below START 20.0)'),
    ('speed_mps=10:20:0', 'STEP = 0'),
    ('speed_mps=fast', "'fast' is not a number"),
    ('analysis.band_edges_hz=1,10,60,200', 'is a list parameter'),
    ('speed_mps', 'expected NAME=V1,V2'),
    ('speed_mps=10,10', 'given twice'),
])
def test_bad_grids_are_one_line(item, message):
    with pytest.raises(GridError) as e:
        parse_grid(item)
    text = str(e.value)
    assert text.startswith(f'--grid {item}') and message in text, text
    assert '\n' not in text


def test_bad_points_and_empty_sweeps_before_any_work():
    with pytest.raises(GridError, match='no --grid given'):
        plan(TRBParameters(), [])
    with pytest.raises(GridError) as e:
        plan(TRBParameters(), [parse_grid('speed_mps=20,-5')])
    assert str(e.value).startswith('grid point speed_mps=-5.0: speed_mps = -5')


@pytest.mark.slow
def test_serial_sweep_equals_the_core_point_by_point():
    sweep, res = _sweep(scheduler='serial')
    assert res.complete and not res.failed_points
    _check_against_core(sweep, res.rows)


@pytest.mark.slow
def test_a_failing_point_is_reported_not_a_hang(monkeypatch):
    # a group's points are computed in one pass (compute_many); when that fails, point by
    # point, so that only the failing point is reported
    real, real_many = TRBModel.compute, TRBModel.compute_many

    def is_bad(p):
        return p.speed_mps == 25.0 and p.fastener.stiffness_n_per_m == 5.0e7

    def flaky(self, p):
        if is_bad(p):
            raise RuntimeError('injected failure')
        return real(self, p)

    def flaky_many(self, ps):
        if any(is_bad(p) for p in ps):
            raise RuntimeError('injected failure')
        return real_many(self, ps)
    monkeypatch.setattr(TRBModel, 'compute', flaky)
    monkeypatch.setattr(TRBModel, 'compute_many', flaky_many)
    sweep, res = _sweep(processes=False, workers=1)
    bad = [i for i in range(sweep.n_points) if sweep.point(i)['speed_mps'] == 25.0 and
           sweep.point(i)['fastener.stiffness_n_per_m'] == 5.0e7]
    assert res.failed_points == bad and len(bad) == 2
    for r in res.rows:
        if r['point'] in bad:
            assert r['error'] == 'RuntimeError: injected failure'
            assert np.isnan(r['low_rms_m_s2'])
        else:
            assert r['error'] == '' and r['low_rms_m_s2'] > 0


def test_stopped_sweep_keeps_what_finished(monkeypatch, tmp_path):
    import trb_ros.studies.sweep as sw
    real, calls = sw.run_task, []

    def stop_second(*a, **k):
        calls.append(1)
        if len(calls) == 2:
            raise KeyboardInterrupt
        return real(*a, **k)
    monkeypatch.setattr(sw, 'run_task', stop_second)
    sweep, res = _sweep(scheduler='serial')
    assert not res.complete
    assert len({r['point'] for r in res.rows}) == len(sweep.tasks[0]) == 4
    out = tmp_path / 'partial.parquet'
    write_parquet(out, res, sweep)
    table, meta = read_parquet(out)
    assert meta['complete'] is False and meta['points_done'] == 4 and meta['points'] == 8
    assert table.num_rows == 4 * 10


def test_figure_table_is_figures_for_every_model_and_component():
    # the sweep's rows come from figure_table: it must say exactly what figures() says
    from trb_ros.model import COMPONENTS, compute_spectra, MODELS, TRBParameters
    r = compute_spectra(TRBParameters().replace(speed_mps=17.5))
    names, table = r.figure_table()
    assert table.shape == (len(MODELS), len(COMPONENTS), len(names))
    for i, m in enumerate(MODELS):
        for j, c in enumerate(COMPONENTS):
            assert dict(zip(names, table[i, j].tolist())) == r.figures(m, c)


def test_a_task_in_two_threads_gives_the_rows_of_one():
    # groups of equal pads run in threads on models that share the geometry: the same rows,
    # in the same order, bit for bit, as one model computing every point in turn
    import math
    from trb_ros.model import TRBParameters
    from trb_ros.studies.sweep import run_task
    pts = [(i, {'fastener.stiffness_n_per_m': k, 'speed_mps': v})
           for i, (k, v) in enumerate([(3.0e+7, 15.0), (3.0e+7, 20.0), (5.0e+7, 15.0),
                                       (5.0e+7, 20.0), (4.0e+7, 18.0)])]
    base = TRBParameters().to_flat()
    one, two = run_task(base, pts, threads=1), run_task(base, pts, threads=2)
    assert [r['point'] for r in two] == [r['point'] for r in one] == [
        i for i in range(5) for _ in range(10)]
    assert all(not math.isnan(r['medium_rms_m_s2']) for r in one)
    assert two == one


@pytest.mark.parametrize('threads', [1, 2])
def test_a_task_solves_its_geometry_once(monkeypatch, threads):
    # a model moves from one group of equal pads to the next with its geometry: one
    # geometry solve per task, and one pad solve per group (3 pad values here)
    from trb_ros.studies.sweep import run_task
    calls = {'geometry': 0, 'pads': 0}
    for stage in calls:
        real = getattr(TRBModel, f'_build_{stage}')

        def counted(self, p, real=real, stage=stage):
            calls[stage] += 1
            return real(self, p)
        monkeypatch.setattr(TRBModel, f'_build_{stage}', counted)
    pts = [(i, {'fastener.stiffness_n_per_m': k, 'speed_mps': v}) for i, (k, v) in
           enumerate((k, v) for k in (3.0e+7, 4.0e+7, 5.0e+7) for v in (15.0, 20.0))]
    run_task(TRBParameters().to_flat(), pts, threads=threads)
    assert calls == {'geometry': 1, 'pads': 3}


def test_without_a_scheduler_a_small_plan_stays_in_this_process_and_says_why():
    # issue 23: the default LocalCluster was 4-9x slower than in-process for a small study
    # (48 points: 5.8-10.3 s against 1.3-1.8 s); a plan too small to pay back a cluster's
    # start now runs here, and the tool says which and why in one line
    from trb_ros.studies.sweep import CLUSTER_START_S, default_run, IN_PROCESS_FACTOR
    small = plan(TRBParameters(), [parse_grid('speed_mps=10:29:1'),
                                   parse_grid('fastener.stiffness_n_per_m=2e+7,4e+7')])
    where, why = default_run(small)
    assert where == 'serial' and why.startswith('in this process on ')
    assert 'too little to pay back' in why and '\n' not in why
    big = plan(TRBParameters(), [parse_grid('bridge.span_m=20:39:1'),
                                 parse_grid('speed_mps=10:29.9:0.2')])
    assert 0.5 * big.n_geometries + 0.004 * big.n_points > IN_PROCESS_FACTOR * CLUSTER_START_S
    where, why = default_run(big)
    assert where is None and why.startswith('a LocalCluster of ') and '20 geometries' in why
    assert default_run(small, workers=2) == (None, 'a LocalCluster of 2 worker(s) (--workers)')
