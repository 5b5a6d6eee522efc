"""
``python -m benchmarks.identify_bench``: the pad fit's time and its intervals' coverage.

On the FE-made passages of test/data/fe_passages (the independent reference, never the
model under test), three speeds, wheelset + rail + deck, with seeded 1 dB noise and a +4 dB
excitation offset:

- time of one fit (K0 alone; K0 and slope), median of ``--repeat`` fits, with the node's
  pad solvers ('sweep', 'eigen'), the geometry already solved (as in a running node);
- coverage of the 90 % intervals over ``--trials`` seeded trials per pad state: K0 when the
  declared slope is the true one (0.1306); K at the identified frequency when the true slope
  (0.2) is not the declared one (K0 fitted alone) and when K0 and slope are fitted together;
  with the median |error| of the estimate.

``--json`` prints the figures as one JSON object on the last line.
"""
from __future__ import annotations

import argparse
import dataclasses
import json
from pathlib import Path
import statistics
import time

import numpy as np

from trb_ros.cli.common import run_measurement
from trb_ros.measurement import identify_pads, MeasuredSpectrum, read_passages_csv
from trb_ros.model import TRBModel, TRBParameters

DATA = Path(__file__).resolve().parents[1] / 'test' / 'data' / 'fe_passages'
K0, SLOPE = 'fastener.stiffness_n_per_m', 'fastener.slope'
MEASURED = ('wheelset', 'rail', 'bridge')


def noisy(passages, rng):
    """Give the passages' wheelset, rail and deck levels +4 dB, with seeded 1 dB noise."""
    out = []
    for p in passages:
        spectra = [MeasuredSpectrum(component=s.component, band_hz=s.band_hz,
                                    level_db=np.array(s.level_db) + 4.0
                                    + rng.standard_normal(len(s.band_hz)))
                   for s in p.spectra if s.component in MEASURED]
        out.append(dataclasses.replace(p, spectra=tuple(spectra)))
    return out


def _noisy(k0, slope, rng):
    return noisy(read_passages_csv(DATA / f'k0_{k0 / 1e6:.0f}_slope_{slope}.csv'), rng)


def _timing(repeat):
    rng = np.random.default_rng(1)
    out = {}
    for solver in ('sweep', 'eigen'):
        m = TRBModel(pad_solver=solver)
        m.compute(TRBParameters())
        for name, fit in (('K0', (K0,)), ('K0+slope', (K0, SLOPE))):
            times, evals = [], []
            for _ in range(repeat):
                t = time.perf_counter()
                e = identify_pads(TRBParameters(), _noisy(4.0e7, 0.1306, rng), fit=fit, model=m)
                times.append(time.perf_counter() - t)
                evals.append(e.evaluations)
            out[f'{solver} {name}'] = {'median_s': statistics.median(times),
                                       'min_s': min(times), 'max_s': max(times),
                                       'evaluations': statistics.median(evals)}
    return out


def _coverage(trials):
    m = TRBModel(pad_solver='eigen')
    m.compute(TRBParameters())
    out = {}
    for k0 in (2.5e7, 4.0e7, 7.0e7):
        for case, slope_true, fit in (('K0, slope declared right', 0.1306, (K0,)),
                                      ('K(f*), slope wrong, K0 fitted', 0.2, (K0,)),
                                      ('K(f*), K0 and slope fitted', 0.2, (K0, SLOPE))):
            rng = np.random.default_rng(int(k0 // 1e6))
            hit, err = 0, []
            for _ in range(trials):
                e = identify_pads(TRBParameters(), _noisy(k0, slope_true, rng), fit=fit, model=m)
                if case.startswith('K0,'):
                    truth, est, (lo, hi) = k0, e.estimate[K0], e.ci90[K0]
                else:
                    truth = k0 * max(e.identified_frequency_hz / 4.0, 1.0) ** slope_true
                    est, (lo, hi) = (e.stiffness_at_identified_n_per_m,
                                     e.stiffness_at_identified_ci90)
                hit += lo <= truth <= hi
                err.append(abs(est / truth - 1))
            out[f'{k0 / 1e6:.0f} kN/mm: {case}'] = {
                'coverage': hit / trials, 'median_abs_error': statistics.median(err),
                'p95_abs_error': float(np.percentile(err, 95))}
    return out


def _main(argv):
    ap = argparse.ArgumentParser(prog='identify_bench', description=__doc__.splitlines()[1])
    ap.add_argument('--repeat', type=int, default=20)
    ap.add_argument('--trials', type=int, default=200)
    ap.add_argument('--json', action='store_true')
    args = ap.parse_args(argv)
    res = {'fit_time': _timing(args.repeat), 'coverage': _coverage(args.trials),
           'trials': args.trials}
    for k, v in res['fit_time'].items():
        print(f'{k:<16} {v["median_s"]:.3f} s (min {v["min_s"]:.3f}, max {v["max_s"]:.3f}), '
              f'{v["evaluations"]:.0f} evaluations')
    for k, v in res['coverage'].items():
        print(f'{k:<45} coverage {100 * v["coverage"]:5.1f} %, |error| median '
              f'{100 * v["median_abs_error"]:.2f} %, p95 {100 * v["p95_abs_error"]:.2f} %')
    if args.json:
        print(json.dumps(res))
    return 0


def main(argv=None) -> int:
    """Run the benchmark."""
    return run_measurement('identify_bench', _main, argv)


if __name__ == '__main__':
    raise SystemExit(main())
