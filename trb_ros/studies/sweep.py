"""
Design studies: the full product of parameter grids, computed with the core on Dask.

No rclpy.  :func:`parse_grid` reads ``NAME=V1,V2,...`` and ``NAME=START:STOP:STEP``;
:func:`plan` checks every point (one line naming the bad value, before any work) and groups
the points into tasks that share the expensive stages: one task per geometry (split when
there are more workers than geometries), its points ordered so that consecutive points
differ only in speed or pad values, the stages a warm :class:`~trb_ros.model.TRBModel`
reuses.  :func:`run_sweep` runs the tasks serially in this process or on a Dask
``distributed`` cluster (an embedded ``LocalCluster`` or a scheduler address) and returns
the rows; :func:`write_parquet` / :func:`read_parquet` are the one Parquet format.

Rows: one per grid point × model × component, columns ``point`` (index in the product),
every grid parameter under its dotted name, ``model``, ``component``, then the figures of
:meth:`~trb_ros.model.SpectraResult.figures` (the ``~/bands`` keys), then ``error`` (empty,
or why the point failed; its figures are then NaN).
"""
from __future__ import annotations

from dataclasses import dataclass
import itertools
import logging
import math
import os
from pathlib import Path
import threading
import time

import numpy as np

from ..host import available_cores as usable_cores   # the cores this process may run on
from ..model import BANDS, COMPONENTS, MODELS, PARAMETER_SPECS, ParameterError, TRBParameters
from ..model import check_cost, figure_names, third_octave_names
from ..model.declare import did_you_mean

__all__ = ['GridError', 'Grid', 'parse_grid', 'SweepPlan', 'plan', 'run_sweep',
           'FIGURE_COLUMNS', 'write_parquet', 'read_parquet', 'usable_cores', 'SweepResult',
           'default_run', 'expected_serial_s', 'result_cells', 'check_output_room']

#: The per-component figures, under the keys of the ``~/bands`` values.
FIGURE_COLUMNS = figure_names(BANDS)
#: Most grid points one sweep may hold.
MAX_POINTS = 1_000_000
#: What starting an embedded LocalCluster costs (s): benchmarks/sweep_bench.py's 200-point
#: study takes 1.9 s on a one-worker cluster against 0.7 s in this process (2026-12-21)
CLUSTER_START_S = 1.5
#: Without ``--scheduler``, a plan expected to take less than this many cluster start-ups
#: in this process runs here, on threads: the cluster would not pay its start back
IN_PROCESS_FACTOR = 10
#: Most points of one vectorised speed pass (``TRBModel.compute_many``): its temporaries
#: grow with the points (about 1.2 MB a point on the default case), so a pass of this many
#: stays near 60 MB however long the speed grid; the pass gains little beyond ~20 points.
SPEEDS_PER_PASS = 50
#: Bytes one result cell (one column of one row) holds from its compute until the file is
#: written: 52.8 measured (tracemalloc, the rows of 200 default-case points, 64 columns),
#: plus 8 for the columnar copy the Parquet writer makes.
RESULT_CELL_BYTES = 64
#: Bytes one cell takes in the Parquet file at most (a float64 uncompressed; the figures of
#: neighbouring points compress little).
FILE_CELL_BYTES = 8
#: Stages a warm model reuses when only these change (docs/model.md §7).
_FAST_STAGES = ('speed', 'pad')


class GridError(ValueError):
    """A grid the sweep cannot run (one line names the grid and the bad value)."""


@dataclass(frozen=True)
class Grid:
    """One grid axis: a parameter's dotted name and its values (in order)."""

    name: str
    values: tuple


def _value(spec, text, grid):
    t = text.strip()
    if spec.kind in ('float', 'int'):
        try:
            v = float(t)
        except ValueError:
            raise GridError(f'--grid {grid}: {t!r} is not a number') from None
        if spec.kind == 'int':
            if v != int(v):
                raise GridError(f'--grid {grid}: {t!r} is not an integer')
            v = int(v)
        return v
    if spec.kind == 'bool':
        if t.lower() not in ('true', 'false'):
            raise GridError(f'--grid {grid}: {t!r}; allowed: true, false')
        return t.lower() == 'true'
    return t


def parse_grid(item: str) -> Grid:
    """
    Parse ``NAME=V1,V2,...`` or ``NAME=START:STOP:STEP`` (stop included when on the grid).

    Raises GridError for an unknown or list-valued parameter, a bad value, or no values.
    """
    if '=' not in item:
        raise GridError(f'--grid {item}: expected NAME=V1,V2,... or NAME=START:STOP:STEP')
    name, text = (x.strip() for x in item.split('=', 1))
    spec = PARAMETER_SPECS.get(name)
    if spec is None:
        raise GridError(f"--grid {item}: unknown parameter '{name}'"
                        f'{did_you_mean(name, PARAMETER_SPECS)}')
    if spec.kind.endswith('_list'):
        raise GridError(f'--grid {item}: {name} is a list parameter; a grid takes scalar '
                        'parameters (use --set for it)')
    if text.count(':') == 2 and spec.kind in ('float', 'int'):
        start, stop, step = (_value(spec, x, item) for x in text.split(':'))
        if not (math.isfinite(start) and math.isfinite(stop) and math.isfinite(step)) \
                or step <= 0:
            raise GridError(f'--grid {item}: STEP = {step} must be a finite number > 0')
        n = math.floor((stop - start) / step + 1e-9) + 1
        if n < 1:
            raise GridError(f'--grid {item}: no values (STOP {stop} is below START {start})')
        if n > MAX_POINTS:
            raise GridError(f'--grid {item}: {n} values; allowed: at most {MAX_POINTS}')
        values = tuple(start + step * np.arange(n))
        values = tuple(int(round(v)) if spec.kind == 'int' else float(v) for v in values)
    else:
        values = tuple(_value(spec, x, item) for x in text.split(',') if x.strip())
    if not values:
        raise GridError(f'--grid {item}: no values')
    if len(set(values)) != len(values):
        raise GridError(f'--grid {item}: a value is given twice')
    return Grid(name=name, values=values)


@dataclass(frozen=True)
class SweepPlan:
    """
    What a sweep will compute.

    Attributes
    ----------
    grids : tuple of Grid
        The axes, in the order given (the product is in C order: the last varies fastest).
    base : TRBParameters
        The case every point starts from.
    tasks : tuple of tuple of int
        Point indices per task; each task runs on one model, in this order.
    n_points : int
    n_geometries : int
        Distinct geometries (each costs one cold start).

    """

    grids: tuple
    base: TRBParameters
    tasks: tuple
    n_points: int
    n_geometries: int

    def point(self, index: int) -> dict:
        """Return ``{dotted name: value}`` of grid point ``index``."""
        sizes = [len(g.values) for g in self.grids]
        out = {}
        for g, k in zip(self.grids, np.unravel_index(index, sizes)):
            out[g.name] = g.values[int(k)]
        return out

    def params(self, index: int) -> TRBParameters:
        """Return the TRBParameters of point ``index``."""
        return self.base.replace(**self.point(index))


def plan(base: TRBParameters, grids, *, workers: int = 1,
         max_memory_bytes: int | None = None) -> SweepPlan:
    """
    Check every point of the product of ``grids`` over ``base`` and group them into tasks.

    Raises GridError (one line naming the grid point and the bad value) before any work.
    """
    grids = tuple(grids)
    if not grids:
        raise GridError('no --grid given: a sweep needs at least one NAME=V1,V2,...')
    names = [g.name for g in grids]
    dup = {n for n in names if names.count(n) > 1}
    if dup:
        raise GridError(f'--grid {sorted(dup)[0]} given twice; give each parameter once')
    n = math.prod(len(g.values) for g in grids)
    if n > MAX_POINTS:
        raise GridError(f'{n} grid points; allowed: at most {MAX_POINTS}')
    if max_memory_bytes is not None:        # the rows are held until the file is written
        per_point = result_cells(base, grids) * RESULT_CELL_BYTES
        if n * per_point > max_memory_bytes:
            raise GridError(
                f'{n} grid points hold about {n * per_point / 1e9:.3g} GB of results until '
                f'the file is written, more than --max-memory-bytes = {max_memory_bytes}; '
                f'allowed: at most {max_memory_bytes // per_point} points (split the study, '
                'or raise the bound)')
    # Linear in the points, and cheap per point: the speed only needs its own range
    # (checked once per value); everything else is checked (and its stage keys made) once
    # per combination of the other grids' values, not once per point.
    speed_at = [j for j, g in enumerate(grids) if g.name == 'speed_mps']
    other_at = [j for j, g in enumerate(grids) if g.name != 'speed_mps']
    speed_spec = PARAMETER_SPECS['speed_mps']
    speed_ok: set = set()                   # indices of the speed values checked
    others: dict = {}
    groups: dict = {}
    costed = set()

    def fail(combo, e):
        values = {names[j]: grids[j].values[c] for j, c in enumerate(combo)}
        raise GridError(f'grid point {_describe(values)}: {e}') from None
    for i, combo in enumerate(itertools.product(*(range(len(g.values)) for g in grids))):
        for j in speed_at:
            c = combo[j]
            if c not in speed_ok:
                try:
                    speed_spec.check(grids[j].values[c])
                except ParameterError as e:
                    fail(combo, e)
                speed_ok.add(c)
        key = tuple(combo[j] for j in other_at)
        info = others.get(key)
        if info is None:
            values = {names[j]: grids[j].values[combo[j]] for j in other_at}
            try:
                p = base.replace(**values)
            except ParameterError as e:
                fail(combo, e)
            keys = p.stage_keys()
            geo = keys['geometry']
            if max_memory_bytes is not None and geo not in costed:
                try:
                    check_cost(p, max_memory_bytes, bound_name='--max-memory-bytes')
                except ParameterError as e:
                    fail(combo, e)
                costed.add(geo)
            info = others[key] = (geo, (keys['vehicle'], keys['pad']))
        groups.setdefault(info[0], []).append((key, i))
    tasks = []
    split = max(1, math.ceil(workers / len(groups)))     # keep every worker busy
    rank = {k: n for n, k in enumerate(sorted(others, key=lambda k: repr(others[k][1])))}
    for members in groups.values():
        members.sort(key=lambda m: (rank[m[0]], m[1]))  # same vehicle, same pads together
        order = [m[-1] for m in members]
        size = math.ceil(len(order) / split)
        tasks += [tuple(order[k:k + size]) for k in range(0, len(order), size)]
    return SweepPlan(grids=grids, base=base, tasks=tuple(tasks), n_points=n,
                     n_geometries=len(groups))


def result_cells(base: TRBParameters, grids) -> int:
    """
    Return the cells (rows x columns) one grid point adds to the results, at most.

    A row per model and component; columns ``point``, the grids, ``model``, ``component``,
    ``error``, the figures and two per third-octave band (their number from the widest
    analysis range of ``base`` and ``grids``: at most 10 lg(f_max / f_min) + 1 bands).
    """
    grids = tuple(grids)

    def values(name, base_value):
        return [base_value] + [v for g in grids if g.name == name for v in g.values]
    f_min = values('analysis.f_min_hz', base.analysis.f_min_hz)
    f_max = values('analysis.f_max_hz', base.analysis.f_max_hz)
    bands = max(0, math.floor(10 * math.log10(max(f_max) / min(f_min))) + 1)
    columns = 5 + len(grids) + len(FIGURE_COLUMNS) + 2 * bands
    return len(MODELS) * len(COMPONENTS) * columns


def check_output_room(path, sweep: SweepPlan):
    """
    Refuse (GridError, one line) a sweep whose file cannot fit the free space at ``path``.

    The file's size is bounded by :data:`FILE_CELL_BYTES` a cell.  Call before any work.
    """
    import shutil
    need = sweep.n_points * result_cells(sweep.base, sweep.grids) * FILE_CELL_BYTES
    try:
        free = shutil.disk_usage(Path(path).resolve().parent).free
    except OSError:
        return                              # check_output already said what is wrong
    if need > free:
        raise GridError(f'--out {path}: the results of {sweep.n_points} points may take '
                        f'{need / 1e9:.3g} GB, more than the {free / 1e9:.3g} GB free there')


def expected_serial_s(sweep: SweepPlan) -> float:
    """
    Return a rough serial time of ``sweep`` (s): a cold start per geometry, a few ms a point.

    Scaled from the default case (0.5 s a geometry, 4 ms a point on the CI machine); it only
    chooses where a sweep runs, so a factor of two either way does not matter.
    """
    return 0.5 * sweep.n_geometries + 0.004 * sweep.n_points


def default_run(sweep: SweepPlan, workers: int | None = None):
    """
    Choose where a sweep runs when no scheduler is named: ``('serial' or None, why)``.

    'serial' is this process with one thread per usable core; None an embedded
    LocalCluster.  ``workers`` given asks for the cluster.  ``why`` is one line for the user.
    """
    est = expected_serial_s(sweep)
    if workers is not None:
        return None, f'a LocalCluster of {workers} worker(s) (--workers)'
    if est < IN_PROCESS_FACTOR * CLUSTER_START_S:
        return 'serial', (f'in this process on {usable_cores()} thread(s): about {est:.1f} s '
                          f"of work, too little to pay back a LocalCluster's start "
                          f'(~{CLUSTER_START_S:g} s); --workers N asks for one')
    return None, (f'a LocalCluster of {usable_cores()} worker(s): about {est:.0f} s of work '
                  f'over {sweep.n_geometries} geometries; --serial keeps it in this process')


def _describe(values: dict) -> str:
    return ', '.join(f'{k}={v}' for k, v in values.items())


def run_task(base_flat: dict, points: list, *, pad_solver: str = 'sweep', threads: int = 1):
    """
    Compute ``points`` ([(index, {name: value})]) of one geometry on warm models; give rows.

    The points are split into groups of equal pads and coach (their speeds differ); with
    ``threads`` > 1 that many threads compute groups at once, each on a model of its own
    that shares the geometry's solution (:class:`~trb_ros.model.GeometryCache`), so one
    thread's pad solve (the compiled kernel or numpy, without the GIL) runs beside another's
    speed updates.  The maths library gets one thread each, so threads never exceed
    ``threads``.  Every model's arithmetic is the same as on one model: the rows do not
    depend on ``threads``.
    Rows come in the order of ``points``.  A point that fails gives rows with NaN figures
    and the reason in ``error``.
    """
    from concurrent.futures import ThreadPoolExecutor

    from ..model import GeometryCache, TRBModel
    from ..host import keep_freed_memory, limit_math_threads
    threads = max(1, int(threads))
    limit_math_threads(1)
    keep_freed_memory()
    base = TRBParameters.from_flat(base_flat)
    cache = GeometryCache()
    groups: dict = {}
    for index, values in points:            # equal pads and coach: one pad solve
        key = tuple((k, repr(v)) for k, v in values.items()
                    if PARAMETER_SPECS[k].stage != 'speed')
        groups.setdefault(key, []).append((index, values))
    # the speed stage runs in passes of at most SPEEDS_PER_PASS points: its arrays grow
    # with the points of a pass, so a grid of any length holds the memory of one pass
    groups = {(key, k): members[k:k + SPEEDS_PER_PASS] for key, members in groups.items()
              for k in range(0, len(members), SPEEDS_PER_PASS)}
    out: dict = {}
    # One model per thread, kept for the whole task: it moves from group to group with its
    # geometry (shared through ``cache``, which holds entries only while a model uses them),
    # so the geometry is solved once per task, not once per group.
    local = threading.local()

    def new_model():
        local.model = TRBModel(pad_solver=pad_solver, geometry_cache=cache)
        return local.model

    def run_group(members):
        model = getattr(local, 'model', None) or new_model()
        params = [base.replace(**values) for _, values in members]
        try:                                # the speed stage of the whole group in one pass
            results = model.compute_many(params)
        except Exception:       # noqa: BLE001 - then point by point, to say which failed
            model = new_model()
            results = [None] * len(members)
        for (index, values), p, r in zip(members, params, results):
            try:
                r = (model.compute(p) if r is None else r).check_finite()
                names, table = r.figure_table()
                figs = {(m, c): dict(zip(names, table[i, j].tolist()))
                        for i, m in enumerate(MODELS) for j, c in enumerate(COMPONENTS)}
                t = r.third_octave                      # per band: level, FDS - CS
                levels, deltas = third_octave_names(t.nominal_hz)
                for i, m in enumerate(MODELS):
                    for j, c in enumerate(COMPONENTS):
                        figs[(m, c)].update(zip(levels, t.level_db[i, j].tolist()))
                        figs[(m, c)].update(zip(deltas, t.delta_db[j].tolist()))
                error = ''
            except Exception as e:      # noqa: BLE001 - reported per point, never a hang
                figs, error = {}, f'{type(e).__name__}: {e}'.splitlines()[0][:300]
                model = new_model()                     # nothing of the failed one reused
            out[index] = [{'point': index, **values, 'model': m, 'component': c,
                           **{k: float(figs.get((m, c), {}).get(k, math.nan))
                              for k in FIGURE_COLUMNS},
                           **{k: float(v) for k, v in figs.get((m, c), {}).items()
                              if k.startswith('to_')},
                           'error': error} for m in MODELS for c in COMPONENTS]
    if threads == 1 or len(groups) == 1:
        for members in groups.values():
            run_group(members)
    else:
        ex = ThreadPoolExecutor(min(threads, len(groups)), thread_name_prefix='trb-sweep')
        try:
            for f in [ex.submit(run_group, m) for m in groups.values()]:
                f.result()
        finally:                            # Ctrl-C: the groups not started are dropped
            ex.shutdown(wait=True, cancel_futures=True)
    return [row for index, _ in points for row in out[index]]


@dataclass
class SweepResult:
    """
    Rows of a sweep and how it went.

    ``rows`` (list of dicts, column order as in the module docstring), ``complete`` (False
    when stopped early: the rows are those of the finished points), ``failed_points``
    (indices), ``elapsed_s``, ``workers``, ``threads_per_worker``.
    """

    rows: list
    complete: bool
    failed_points: list
    elapsed_s: float
    workers: int
    threads_per_worker: int
    n_points: int


def _progress(done_pts, total, t0, stream):
    if stream is None:
        return
    width = 30
    k = int(width * done_pts / max(total, 1))
    rate = done_pts / max(time.monotonic() - t0, 1e-9)
    stream.write(f'\r[{"#" * k}{"." * (width - k)}] {done_pts}/{total} points, '
                 f'{rate:.1f} points/s')
    stream.flush()


def run_sweep(sweep: SweepPlan, *, scheduler: str | None = None, workers: int | None = None,
              pad_solver: str = 'sweep', progress=None, processes: bool = True,
              on_cluster=None) -> SweepResult:
    """
    Run every task of ``sweep``; return the rows.

    Parameters
    ----------
    sweep : SweepPlan
        What to compute (:func:`plan`).
    scheduler : str, optional
        ``'serial'`` runs the tasks in this process, one after another (no Dask); a
        ``tcp://host:port`` address uses that Dask scheduler's workers; None (default) starts
        an embedded ``LocalCluster`` of ``workers`` processes.
    workers : int, optional
        Workers of the embedded cluster (default: the usable cores).  Each sizes its maths
        library to ``cores // workers`` threads, so workers x threads never exceed the cores.
    pad_solver : {'sweep', 'eigen'}
        As :class:`~trb_ros.model.TRBModel`; 'sweep' gives trb-spectra's numbers exactly.
    progress : text stream, optional
        Where a progress bar is drawn (e.g. ``sys.stderr``).
    processes : bool
        Embedded cluster of processes (default) or of threads in this process.
    on_cluster : callable, optional
        Called with the Dask client once the tasks are done, before it closes (tests use it
        to ask the workers how they are set up).

    Notes
    -----
    A KeyboardInterrupt stops the work: the result holds the finished points and says
    ``complete=False``.

    """
    cores = usable_cores()
    base_flat = sweep.base.to_flat()
    t0 = time.monotonic()
    rows, failed, done_pts = [], [], 0
    complete = True

    def collect(task_rows):
        nonlocal done_pts
        rows.extend(task_rows)
        pts = {r['point'] for r in task_rows}
        done_pts += len(pts)
        failed.extend(sorted({r['point'] for r in task_rows if r['error']}))
        _progress(done_pts, sweep.n_points, t0, progress)

    def payload(task):
        return [(i, sweep.point(i)) for i in task]

    if scheduler == 'serial':
        n_workers, threads = 1, cores
        try:
            for task in sweep.tasks:
                collect(run_task(base_flat, payload(task), pad_solver=pad_solver,
                                 threads=threads))
        except KeyboardInterrupt:
            complete = False
    else:
        from distributed import as_completed, Client, LocalCluster
        cluster = None
        if scheduler is None:
            n_workers = max(1, min(workers or cores, cores))
            threads = max(1, cores // n_workers)
            cluster = LocalCluster(n_workers=n_workers, threads_per_worker=1,
                                   processes=processes, dashboard_address=None,
                                   silence_logs=logging.ERROR)
            client = Client(cluster)
        else:
            try:
                client = Client(scheduler, timeout='10s')
            except (OSError, TimeoutError, ValueError) as e:
                raise GridError(f'--scheduler {scheduler}: cannot connect: '
                                f'{str(e).splitlines()[0] if str(e) else type(e).__name__}'
                                ) from None
            info = client.scheduler_info()['workers']
            if not info:
                client.close()
                raise GridError(f'--scheduler {scheduler}: the scheduler has no workers; '
                                'start some (dask worker ' + scheduler + ') or leave out '
                                '--scheduler')
            n_workers = len(info)
            threads = max(1, min(w.get('nthreads', 1) for w in info.values())) if info else 1
        try:
            futures = [client.submit(run_task, base_flat, payload(task), pad_solver=pad_solver,
                                     threads=threads, pure=False) for task in sweep.tasks]
            try:
                for fut in as_completed(futures):
                    collect(fut.result())
            except KeyboardInterrupt:
                complete = False
                client.cancel(futures)
            if on_cluster is not None:
                on_cluster(client)
        finally:
            client.close()
            if cluster is not None:
                cluster.close()
    if progress is not None:
        progress.write('\n')
    rows.sort(key=lambda r: (r['point'], MODELS.index(r['model']),
                             COMPONENTS.index(r['component'])))
    return SweepResult(rows=rows, complete=complete and done_pts == sweep.n_points,
                       failed_points=sorted(set(failed)), elapsed_s=time.monotonic() - t0,
                       workers=n_workers, threads_per_worker=threads, n_points=sweep.n_points)


# -- the Parquet format (encoder and decoder side by side) ---------------------------------
#: Key of the file's schema metadata: JSON with ``complete``, ``points``, ``grids``, ``base``.
PARQUET_META_KEY = b'trb_sweep'


def third_octave_columns(rows) -> list:
    """
    Return the third-octave columns the rows hold, levels then deltas, by band centre.

    A band outside some points' analysis range is a column all the same, NaN there.
    """
    def centre(name):
        return float(name[len('to_'):name.index('hz_')])
    names = {k for r in rows for k in r if k.startswith('to_')}
    return sorted((n for n in names if n.endswith('_level_db')), key=centre) + sorted(
        (n for n in names if n.endswith('_delta_db')), key=centre)


def write_parquet(path, result: SweepResult, sweep: SweepPlan):
    """
    Write the rows as Parquet, atomically; the schema metadata says whether it is complete.

    Columns as in the module docstring; grid columns keep their parameter's type.
    """
    import json

    import pyarrow as pa
    import pyarrow.parquet as pq
    names = [g.name for g in sweep.grids]
    octaves = third_octave_columns(result.rows)
    cols = ['point', *names, 'model', 'component', *FIGURE_COLUMNS, *octaves, 'error']
    data = {c: [r.get(c, math.nan) for r in result.rows] for c in cols}
    types = {'point': pa.int64(), 'model': pa.string(), 'component': pa.string(),
             'error': pa.string(), **{c: pa.float64() for c in (*FIGURE_COLUMNS, *octaves)}}
    kinds = {'float': pa.float64(), 'int': pa.int64(), 'str': pa.string(), 'bool': pa.bool_()}
    for n in names:
        types[n] = kinds[PARAMETER_SPECS[n].kind]
    table = pa.table({c: pa.array(data[c], type=types[c]) for c in cols})
    meta = {'complete': result.complete, 'points': sweep.n_points,
            'points_done': len({r['point'] for r in result.rows}),
            'failed_points': result.failed_points,
            'grids': {g.name: list(g.values) for g in sweep.grids},
            'base': sweep.base.to_flat()}
    table = table.replace_schema_metadata({PARQUET_META_KEY: json.dumps(meta).encode()})
    import tempfile
    target = Path(path)
    target.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=target.parent, prefix=f'.{target.name}.', suffix='.tmp')
    os.close(fd)                                # a name of our own: nobody else's file
    try:
        pq.write_table(table, tmp)
        os.replace(tmp, target)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def read_parquet(path):
    """Return ``(table, meta)`` of a sweep file: the pyarrow Table and the metadata dict."""
    import json

    import pyarrow.parquet as pq
    table = pq.read_table(path)
    meta = json.loads((table.schema.metadata or {}).get(PARQUET_META_KEY, b'{}'))
    return table, meta
