"""
``trb-sweep-bench``: grid points per second of ``trb-sweep``, against a loop of trb-spectra.

All measured in the same run, on the default case (the sweep's own 0.125 Hz grid):

- ``serial``         the 200-point speed x pad grid (20 speeds x 10 pad stiffnesses) in one
                     process, no Dask;
- ``local_1``, ``local_2``  the same grid on an embedded LocalCluster of 1 and 2 workers,
                     cluster start-up included (what a user waits for);
- ``geometries_4``   a 200-point grid over 4 spans (4 x 10 speeds x 5 pads), LocalCluster
                     with the usable cores;
- ``shell_loop``     ``trb-spectra --json`` run as one process per point, as a shell loop
                     would: 10 points timed, the rate scaled to the grid.

``--json`` prints the figures as one JSON object on the last line.
"""
from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time

from ._common import run_measurement
from ..model import TRBParameters
from ..sweep import parse_grid, plan, run_sweep, usable_cores

SPEED_PAD = ['speed_mps=10.0:29.0:1.0', 'fastener.stiffness_n_per_m=2.0e+7:6.5e+7:5.0e+6']
GEOMETRIES = ['bridge.span_m=28.0,30.0,32.0,34.0', 'speed_mps=10.0:28.0:2.0',
              'fastener.stiffness_n_per_m=2.0e+7:6.0e+7:1.0e+7']


def _rate(grids, **kw):
    t0 = time.perf_counter()
    sweep = plan(TRBParameters(), [parse_grid(g) for g in grids],
                 workers=kw.get('workers') or 1)
    res = run_sweep(sweep, **kw)
    dt = time.perf_counter() - t0
    if not res.complete or res.failed_points:
        raise RuntimeError(f'the sweep did not complete ({len(res.failed_points)} failed)')
    return {'points': sweep.n_points, 'seconds': dt, 'points_per_s': sweep.n_points / dt,
            'tasks': len(sweep.tasks), 'workers': res.workers,
            'threads_per_worker': res.threads_per_worker}


def _shell_loop(n=10):
    sweep = plan(TRBParameters(), [parse_grid(g) for g in SPEED_PAD])
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory() as d:
        for i in range(n):
            k = (i * 37) % sweep.n_points
            sets = [a for name, v in sweep.point(k).items() for a in ('--set', f'{name}={v!r}')]
            r = subprocess.run([sys.executable, '-m', 'trb_ros.tools.spectra_cli', *sets,
                                '--json', f'{d}/p{i}.json'], capture_output=True, text=True)
            if r.returncode != 0:
                raise RuntimeError(f'trb-spectra failed: {r.stderr.strip()}')
    dt = time.perf_counter() - t0
    return {'points': n, 'seconds': dt, 'points_per_s': n / dt}


def measure() -> dict:
    """Return the figures (see the module docstring)."""
    out = {'serial': _rate(SPEED_PAD, scheduler='serial'),
           'local_1': _rate(SPEED_PAD, workers=1),
           'local_2': _rate(SPEED_PAD, workers=2),
           'geometries_4': _rate(GEOMETRIES, workers=usable_cores()),
           'shell_loop': _shell_loop()}
    loop = out['shell_loop']['points_per_s']
    for k in ('serial', 'local_1', 'local_2', 'geometries_4'):
        out[k]['vs_shell_loop'] = out[k]['points_per_s'] / loop
    out['cores'] = usable_cores()
    return out


def _main(argv):
    ap = argparse.ArgumentParser(prog='trb-sweep-bench', description=__doc__.split('\n\n')[0])
    ap.add_argument('--json', action='store_true', help='print a JSON object on the last line')
    args = ap.parse_args(argv)
    r = measure()
    print(f'trb-sweep-bench: default case, {r["cores"]} usable cores')
    labels = {'serial': '200 points, serial (no Dask)',
              'local_1': '200 points, LocalCluster x1',
              'local_2': '200 points, LocalCluster x2',
              'geometries_4': '200 points, 4 geometries, LocalCluster',
              'shell_loop': 'trb-spectra per point (10 timed)'}
    for k, label in labels.items():
        v = r[k]
        ratio = f'{v["vs_shell_loop"]:7.1f}x the loop' if 'vs_shell_loop' in v else ''
        print(f'  {label:<40} {v["points_per_s"]:9.2f} points/s  ({v["seconds"]:7.2f} s)  '
              f'{ratio}')
    if args.json:
        print(json.dumps(r))
    return 0


def main(argv=None) -> int:
    """Console entry point."""
    return run_measurement('trb-sweep-bench', _main, argv)


if __name__ == '__main__':
    sys.exit(main())
