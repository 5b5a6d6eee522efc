"""
``trb-sweep``: a design study over any parameter grid, on Dask (locally or on a cluster).

    trb-sweep [--params FILE] [--set name=value ...] --grid NAME=V1,V2,...
              [--grid NAME=START:STOP:STEP ...] [--scheduler ADDRESS | --serial]
              [--workers N] [--pad-solver sweep|eigen] --out RESULTS.parquet

The full product of the grids (any scalar model parameter) is checked first (one line and
exit 2 for a bad name or value, before any work), grouped into tasks that reuse the cached
stages (one cold start per geometry; speed and pad values are fast updates), and computed
in this process on threads (the default for a plan too small to pay back a cluster's
start, or ``--serial``), on an embedded Dask ``LocalCluster`` (the default otherwise, or
``--workers N``), or on an existing scheduler at ADDRESS (``tcp://host:8786``); the tool
says which, and why, in one line.  One Parquet row per
grid point x model x component (:mod:`trb_ros.studies.sweep`).  Ctrl-C stops the work and writes
the finished points, the file marked partial (``complete: false`` in its metadata).
"""
from __future__ import annotations

import sys

from .common import argument_parser, parse_set, run_cli, UsageError
from ..host import check_output
from ..ros.settings import load_case, NODE_PARAMETER_SPECS
from ..studies.sweep import check_output_room, default_run, GridError, parse_grid, plan
from ..studies.sweep import run_sweep, usable_cores
from ..studies.sweep import write_parquet


def _parser():
    ap = argument_parser('trb-sweep', __doc__)
    ap.add_argument('--params', metavar='FILE.yaml', help='ROS 2 parameter file of the base '
                    'case (default: the built-in default case)')
    ap.add_argument('--node', default=None, help='node name in FILE (default: its only node)')
    ap.add_argument('--set', action='append', metavar='name=value', default=[],
                    help='override one parameter of the base case (repeatable)')
    ap.add_argument('--grid', action='append', metavar='NAME=VALUES', default=[],
                    help='a grid axis: NAME=V1,V2,... or NAME=START:STOP:STEP (repeatable; '
                         'the sweep is the full product)')
    ap.add_argument('--scheduler', metavar='ADDRESS', help='Dask scheduler to use, e.g. '
                    'tcp://host:8786 (default: this process for a small plan, else an '
                    'embedded LocalCluster)')
    ap.add_argument('--serial', action='store_true', help='no Dask: run in this process')
    ap.add_argument('--workers', type=int, metavar='N', help='workers of the embedded cluster '
                    f'(default: the usable cores, {usable_cores()} here)')
    ap.add_argument('--pad-solver', choices=('sweep', 'eigen'), default='sweep',
                    help="'sweep' (default: trb-spectra's numbers exactly) or 'eigen' (faster "
                         'for many pad values on one geometry)')
    ap.add_argument('--max-memory-bytes', type=int, metavar='B',
                    default=NODE_PARAMETER_SPECS['model.max_memory_bytes'].default,
                    help='refuse a geometry whose estimated peak memory exceeds this')
    ap.add_argument('--out', required=True, metavar='RESULTS.parquet', help='output file')
    return ap


def _main(argv):
    args = _parser().parse_args(argv)
    if args.workers is not None and args.workers < 1:
        raise UsageError(f'--workers = {args.workers}; allowed: an integer >= 1')
    if args.serial and args.scheduler:
        raise UsageError('give --serial or --scheduler, not both')
    check_output(args.out, '--out')            # before any work, not after it
    base = load_case(args.params, args.node, parse_set(args.set))
    grids = [parse_grid(g) for g in args.grid]
    workers = 1 if args.serial else (args.workers or usable_cores())
    sweep = plan(base, grids, workers=workers, max_memory_bytes=args.max_memory_bytes)
    check_output_room(args.out, sweep)
    print(f'trb-sweep: {sweep.n_points} points, {sweep.n_geometries} geometries, '
          f'{len(sweep.tasks)} tasks', file=sys.stderr)
    scheduler = 'serial' if args.serial else args.scheduler
    if scheduler is None:
        scheduler, why = default_run(sweep, args.workers)
        print(f'trb-sweep: running {why}', file=sys.stderr)
    res = run_sweep(sweep, scheduler=scheduler,
                    workers=args.workers, pad_solver=args.pad_solver,
                    progress=sys.stderr if sys.stderr.isatty() else None)
    done = len({r['point'] for r in res.rows})
    write_parquet(args.out, res, sweep)         # a stopped sweep: the partial file it names
    rate = done / res.elapsed_s if res.elapsed_s > 0 else float('inf')
    print(f'trb-sweep: {done}/{sweep.n_points} points in {res.elapsed_s:.2f} s '
          f'({rate:.1f} points/s, {res.workers} worker(s) x {res.threads_per_worker} '
          f'thread(s)) -> {args.out}' + ('' if res.complete else
                                         ' (PARTIAL: stopped early; complete=false in the '
                                         "file's metadata)"), file=sys.stderr)
    if res.failed_points:
        first = next(r for r in res.rows if r['error'])
        print(f'trb-sweep: {len(res.failed_points)} point(s) failed (rows with an error); '
              f'first, point {first["point"]}: {first["error"]}', file=sys.stderr)
        return 1
    return 0 if res.complete else 130


def main(argv=None) -> int:
    """Console entry point."""
    return run_cli('trb-sweep', _main, argv, extra_errors=(GridError,))


if __name__ == '__main__':
    sys.exit(main())
