"""
``python -m benchmarks.publish_bench``: trb-publish's time, with its Fast DDS profile and without.

Starts ``trb_spectra_node`` on the default case (recording off), then runs ``trb-publish
fastener slope=...`` (a reliable input: it waits for the acknowledgement) ``--runs`` times
with trb-publish's Fast DDS profile (writers' heartbeat 50 ms, trb_ros/ros/fast_acks.xml)
and as many times with Fast DDS's defaults (heartbeat 3 s: a profiles file of ours with no
profile in it, which trb-publish leaves alone as a user's own), the two interleaved so that
both see the same machine.  Prints the median and the range of each, and their ratio, the
same run; ``--json`` prints them as one JSON object on the last line.
"""
from __future__ import annotations

import argparse
import json
import os
from pathlib import Path
import subprocess
import sys
import tempfile
import time

import numpy as np

from trb_ros.cli.common import run_measurement

BIN = Path(sys.executable).parent
CONFIG = Path(__file__).resolve().parents[1] / 'config' / 'nanchang_metro.yaml'


def _publish(env, slope) -> float:
    """Run one trb-publish of a fastener slope; give its wall time (s)."""
    t0 = time.monotonic()
    r = subprocess.run([str(BIN / 'trb-publish'), 'fastener', f'slope={slope}'], env=env,
                       capture_output=True, text=True, timeout=120)
    took = time.monotonic() - t0
    if r.returncode != 0 or 'XMLPARSER' in r.stderr:
        raise RuntimeError(f'trb-publish failed: {r.stderr.strip()[-300:]}')
    return took


def measure(runs: int = 10) -> dict:
    """Time ``runs`` trb-publish calls each way against one node; give the figures (s)."""
    with tempfile.TemporaryDirectory(prefix='trb_publish_bench_') as tmp:
        empty = Path(tmp) / 'no_profile.xml'
        empty.write_text('<?xml version="1.0" encoding="UTF-8" ?>\n<profiles xmlns="http://'
                         'www.eprosima.com/XMLSchemas/fastRTPS_Profiles"/>\n')
        env = dict(os.environ)
        for v in ('FASTRTPS_DEFAULT_PROFILES_FILE', 'FASTDDS_DEFAULT_PROFILES_FILE'):
            env.pop(v, None)
        defaults = dict(env, FASTRTPS_DEFAULT_PROFILES_FILE=str(empty))
        node = subprocess.Popen([str(BIN / 'trb_spectra_node'), '--ros-args', '--params-file',
                                 str(CONFIG), '-p', 'record.enabled:=false'], env=env,
                                stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        try:
            _publish(env, 0.15)                 # the node up, its first result made
            ours, theirs = [], []
            for i in range(runs):
                ours.append(_publish(env, 0.1 + 0.01 * (i % 5)))
                theirs.append(_publish(defaults, 0.1 + 0.01 * (i % 5)))
        finally:
            node.send_signal(2)
            node.wait(timeout=60)
    return {'runs': runs,
            'with_profile_s': {'median': float(np.median(ours)), 'min': min(ours),
                               'max': max(ours)},
            'fast_dds_defaults_s': {'median': float(np.median(theirs)), 'min': min(theirs),
                                    'max': max(theirs)},
            'ratio_of_medians': float(np.median(theirs) / np.median(ours))}


def _main(argv):
    ap = argparse.ArgumentParser(prog='publish_bench', description=__doc__.split('\n')[1])
    ap.add_argument('--runs', type=int, default=10)
    ap.add_argument('--json', action='store_true')
    args = ap.parse_args(argv)
    m = measure(args.runs)
    for key, what in (('with_profile_s', "trb-publish's profile (heartbeat 50 ms)"),
                      ('fast_dds_defaults_s', "Fast DDS's defaults (heartbeat 3 s)")):
        f = m[key]
        print(f'{what}: median {f["median"]:.2f} s, {f["min"]:.2f}-{f["max"]:.2f} s '
              f'over {m["runs"]} runs')
    print(f'defaults / profile, medians: {m["ratio_of_medians"]:.2f}')
    if args.json:
        print(json.dumps(m))
    return 0


def main(argv=None) -> int:
    """Run the measurement; 0, or 1 with one line when it cannot be made."""
    return run_measurement('publish_bench', _main, argv)


if __name__ == '__main__':
    sys.exit(main())
