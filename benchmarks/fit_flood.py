"""
``make fit-bench``: a speed's answer while a participant floods the node with measured passages.

Starts ``trb_spectra_node`` on the default case with ``identify.passages`` as large as the
memory bound allows for the fit (the most a participant may set), then measures speed
published -> ``~/bands`` received (by its stamp), first alone, then while a flood of
measured passages at distinct speeds arrives as fast as this process can publish them
(each one starts a fit of the newest passages, back to back).  Both phases in the same run;
``--json`` prints one JSON object on the last line.
"""
from __future__ import annotations

import argparse
import json
from pathlib import Path
import sys

import numpy as np

from benchmarks.latency import SpeedProbe
from trb_ros.cli.common import run_measurement
from trb_ros.measurement import Passage, read_passages_csv
from trb_ros.model import check_speeds_cost, TRBParameters
from trb_ros.ros import messages as conv
from trb_ros.ros.settings import NODE_PARAMETER_SPECS

DATA = Path(__file__).resolve().parents[1] / 'test' / 'data' / 'fe_passages'


def _most_passages() -> int:
    """The largest identify.passages the default memory bound allows (the cost model's)."""
    bound = NODE_PARAMETER_SPECS['model.max_memory_bytes'].default
    n = NODE_PARAMETER_SPECS['identify.passages'].high
    while n > 1:
        try:
            check_speeds_cost(TRBParameters(), int(n), bound)
            return int(n)
        except ValueError:
            n -= 10
    return 1


def measure(n=100, passages=None, flood_per_speed=20):
    passages = passages or _most_passages()
    fits = []

    def on_diag(m):
        for s in m.status:
            v = conv.status_values(s)
            if 'pad_fits' in v:
                fits.append((int(v['pad_fits']), float(v['last_pad_fit_s'])))
    probe = SpeedProbe(['-p', 'diagnostics.period_s:=0.5', '-p',
                        f'identify.passages:={passages}'], record=False,
                       on_diagnostics=on_diag, prefix='trb_fitflood_')
    measured = probe.publisher('measured_vibration')
    base = read_passages_csv(DATA / 'k0_40_slope_0.1306.csv')
    rng = np.random.default_rng(1)

    def flood(k):
        p = base[k % len(base)]
        v = float(rng.uniform(10.0, 25.0))          # a distinct speed: a new fit each time
        m = conv.measured_vibration_message(Passage(passage_id=str(k), speed_mps=v,
                                                    spectra=p.spectra))
        m.header.stamp.sec = 1_000_000 + k
        measured.publish(m)

    def phase(first_sec, flooding):
        lat, k = [], 0
        for i in range(n):
            if flooding:
                for _ in range(flood_per_speed):
                    flood(k)
                    k += 1
            t = probe.time_speed(first_sec + i, 10.0 + 15.0 * ((i * 0.618) % 1.0), 20.0)
            if t is not None:
                lat.append(t)
        return lat, k
    try:
        probe.wait_ready([measured])
        alone, _ = phase(10_000, False)
        fits_before = fits[-1][0] if fits else 0
        flooded, sent = phase(20_000, True)
        probe.spin(2.0)
        fit_times = sorted({t for _, t in fits})
        return {'passages_per_fit': passages, 'n': n, 'flood_messages': sent,
                'alone_p50_s': float(np.percentile(alone, 50)),
                'alone_p99_s': float(np.percentile(alone, 99)),
                'flooded_p50_s': float(np.percentile(flooded, 50)),
                'flooded_p99_s': float(np.percentile(flooded, 99)),
                'flooded_max_s': float(np.max(flooded)), 'unanswered': 2 * n - len(alone)
                - len(flooded), 'fits_during_flood': (fits[-1][0] if fits else 0) - fits_before,
                'fit_s_median': float(np.median(fit_times)) if fit_times else float('nan')}
    finally:
        probe.close()


def _main(argv):
    ap = argparse.ArgumentParser(prog='fit_flood', description=__doc__.split('\n\n')[0])
    ap.add_argument('-n', type=int, default=100, help='speed messages per phase (default 100)')
    ap.add_argument('--passages', type=int, default=None,
                    help='identify.passages (default: the most the memory bound allows)')
    ap.add_argument('--json', action='store_true')
    args = ap.parse_args(argv)
    r = measure(args.n, args.passages)
    print(f'fit_flood: identify.passages = {r["passages_per_fit"]}, {r["n"]} speed messages '
          f'a phase, {r["flood_messages"]} measured passages in the flood, '
          f'{r["fits_during_flood"]} fits during it (median {r["fit_s_median"]:.2f} s)')
    print(f'  speed -> bands alone:   p50 {r["alone_p50_s"] * 1e3:.0f} ms, '
          f'p99 {r["alone_p99_s"] * 1e3:.0f} ms')
    print(f'  speed -> bands flooded: p50 {r["flooded_p50_s"] * 1e3:.0f} ms, '
          f'p99 {r["flooded_p99_s"] * 1e3:.0f} ms, max {r["flooded_max_s"] * 1e3:.0f} ms '
          f'({r["unanswered"]} unanswered)')
    if args.json:
        print(json.dumps(r))
    return 0


def main(argv=None) -> int:
    """Run the benchmark (``python -m benchmarks.fit_flood``)."""
    return run_measurement('fit_flood', _main, argv)


if __name__ == '__main__':
    sys.exit(main())
