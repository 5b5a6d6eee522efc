"""
``python -m benchmarks.seasons_bench``: the temperature-compensated pad fit through a year.

On the FE-made passages of test/data/fe_passages/seasons_*.csv (the independent reference's
pads at -10 to 40 degC, never the model under test), wheelset + rail + deck, seeded 1 dB
noise and a +4 dB excitation offset, as test/unit/test_seasons.py draws them:

- per pad state (healthy K0 40 kN/mm at 20 degC; worn to 0.7 of it), ``--trials`` fits of
  one month's five passages (a month of test_seasons.YEAR_C drawn at random, each passage a
  day at the month's temperature -5, 0 or +5 degC): the coverage of the 90 % interval of the
  compensated K0, its median and 95th-percentile |error|, and the uncompensated fit's
  (temperatures unknown) median error in January and July;
- what the passages must span to see WLF's C1: K0 and ``fastener.wlf_c1`` fitted to every
  grid passage within a temperature window (2 speeds a temperature; 15-15 to -10-40), over
  ``--seeds`` noise draws: the share identifiable and the median ratio hi/lo of C1's 90 %
  interval.

``--json`` prints the figures as one JSON object on the last line.
"""
from __future__ import annotations

import argparse
import dataclasses
import json
import statistics

import numpy as np

from benchmarks.identify_bench import DATA, noisy
from trb_ros.cli.common import run_measurement
from trb_ros.measurement import identify_pads, read_passages_csv
from trb_ros.model import TRBModel, TRBParameters

K0, C1 = 'fastener.stiffness_n_per_m', 'fastener.wlf_c1'
YEAR_C = (-10, -5, 5, 15, 25, 35, 40, 35, 25, 15, 5, -5)
STATES = {'healthy': ('seasons_k0_40.csv', 1.0), 'worn': ('seasons_k0_28.csv', 0.7)}
WINDOWS_C = ((15, 15), (15, 20), (10, 20), (5, 25), (0, 30), (-10, 40))


def _noisy(passages, rng, *, keep_temperature=True):
    return [p if keep_temperature else dataclasses.replace(p, temperature_c=None)
            for p in noisy(passages, rng)]


def _year(name):
    """Give one pad state's FE passages, ``{(temperature degC, speed m/s): Passage}``."""
    return {(p.temperature_c, p.speed_mps): p for p in read_passages_csv(DATA / name)}


def _month(table, month, rng, day0):
    speeds = sorted({v for _, v in table})
    chosen = []
    for d in range(5):
        t = float(np.clip(YEAR_C[month] + rng.choice((-5, 0, 5)), -10, 40))
        chosen.append(dataclasses.replace(table[(t, speeds[rng.integers(len(speeds))])],
                                          passage_id=f'{day0 + d}'))
    return chosen


def _main(argv):
    ap = argparse.ArgumentParser(prog='seasons_bench', description=__doc__.splitlines()[1])
    ap.add_argument('--trials', type=int, default=200)
    ap.add_argument('--seeds', type=int, default=10)
    ap.add_argument('--json', action='store_true')
    args = ap.parse_args(argv)
    model = TRBModel(pad_solver='eigen')
    base = TRBParameters()
    model.compute(base)
    declared = base.fastener.stiffness_n_per_m
    res = {'coverage': {}, 'c1': {}}
    for state, (name, share) in STATES.items() if args.trials > 0 else ():
        table = _year(name)
        truth, rng = share * declared, np.random.default_rng(2034)
        covered, err, unc = 0, [], {0: [], 6: []}
        for i in range(args.trials):
            month = int(rng.integers(12))
            days = _month(table, month, rng, 5 * i)
            e = identify_pads(base, _noisy(days, rng), model=model)
            lo, hi = e.ci90[K0]
            covered += lo <= truth <= hi
            err.append(abs(e.estimate[K0] / truth - 1))
            if month in unc:
                u = identify_pads(base, _noisy(days, rng, keep_temperature=False), model=model)
                unc[month].append(u.estimate[K0] / truth - 1)
        row = {'coverage': covered / args.trials, 'median_error': statistics.median(err),
               'p95_error': float(np.percentile(err, 95)),
               'uncompensated_jan': statistics.median(unc[0]) if unc[0] else None,
               'uncompensated_jul': statistics.median(unc[6]) if unc[6] else None}
        res['coverage'][state] = row
        jan, jul = (f'{v:+.1%}' if v is not None else 'none drawn'
                    for v in (row['uncompensated_jan'], row['uncompensated_jul']))
        print(f'{state}: coverage {row["coverage"]:.1%} of {args.trials}, |error| median '
              f'{row["median_error"]:.2%}, 95th percentile {row["p95_error"]:.2%}; '
              f'uncompensated January {jan}, July {jul}', flush=True)
    table = _year('seasons_k0_40.csv')
    for lo_t, hi_t in WINDOWS_C:
        span = hi_t - lo_t
        chosen = [p for (t, _), p in table.items() if lo_t <= t <= hi_t]
        rng, seen, ratios = np.random.default_rng(1955 + span), 0, []
        for _ in range(args.seeds):
            e = identify_pads(base, _noisy(chosen, rng), fit=(K0, C1), model=model)
            seen += e.identifiable[C1]
            lo, hi = e.ci90[C1]
            ratios.append(hi / lo if lo > 0 else float('inf'))
        row = {'passages': len(chosen), 'identifiable': seen / args.seeds,
               'median_ci_ratio': statistics.median(ratios)}
        res['c1'][f'{lo_t}..{hi_t}'] = row
        print(f'span {span} degC ({lo_t:g} to {hi_t:g}, {len(chosen)} passages): C1 '
              f'identifiable in {row["identifiable"]:.0%}, 90 % interval hi/lo median '
              f'{row["median_ci_ratio"]:.3g}', flush=True)
    if args.json:
        print(json.dumps(res))


def main(argv=None) -> int:
    """Run the measurement; 0, or 1 with one line when it cannot be made."""
    return run_measurement('seasons_bench', _main, argv)


if __name__ == '__main__':
    raise SystemExit(main())
