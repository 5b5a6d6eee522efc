"""
``trb-record-rate``: how fast the node's recording grows, for a 10 Hz speed feed.

    trb-record-rate [--duration S] [--speed-hz HZ] [--fastener-period S] [--set name=value ...]

Starts the node in-process (``trb_ros.testing``) with its default parameters (or ``--set``
node parameters, e.g. ``record.spectra_period_s=0``), recording into a temporary directory;
feeds speeds at ``--speed-hz`` (a random walk between 10 and 25 m/s, so that every message
recomputes) and a fastener update every ``--fastener-period`` seconds, for ``--duration``
seconds of wall time; then finishes the file and prints MB per minute and per day, the
messages per topic, and how long ``record.max_total_bytes`` holds at that rate.
"""
from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time

from ._common import parse_set, run_measurement


def measure(duration_s=60.0, speed_hz=10.0, fastener_period_s=10.0, overrides=None) -> dict:
    """Return the recording's growth (bytes, MB/min, MB/day) and message counts."""
    import numpy as np
    from pathlib import Path

    from ..conversions import fastener_message, twist_message
    from ..interface import TOPICS
    from ..mcap_io import read_messages
    from ..testing import RosHarness, start_node
    overrides = dict(overrides or {})
    with tempfile.TemporaryDirectory(prefix='trb_rate_') as d, RosHarness() as ros:
        node = start_node(ros, d, **overrides)
        probe = ros.node('trb_record_rate_feeder')
        sp = probe.create_publisher(TOPICS['speed'].message_class(), 'speed',
                                    TOPICS['speed'].qos.profile())
        fp = probe.create_publisher(TOPICS['fastener_params'].message_class(),
                                    'fastener_params', TOPICS['fastener_params'].qos.profile())
        if not ros.spin_until(lambda: node.last_result is not None and
                              sp.get_subscription_count() and fp.get_subscription_count(), 60):
            raise RuntimeError('the node did not start')
        rng = np.random.default_rng(3)
        v, k, sent = 17.0, 0, 0
        t0 = time.monotonic()
        next_speed, next_fast = t0, t0 + fastener_period_s
        while time.monotonic() - t0 < duration_s:
            now = time.monotonic()
            if now >= next_speed:
                v = float(np.clip(v + rng.normal(0.0, 0.3), 10.0, 25.0))
                sp.publish(twist_message(v, probe.get_clock().now().to_msg()))
                sent += 1
                next_speed += 1.0 / speed_hz
            if now >= next_fast:
                k += 1
                fp.publish(fastener_message(probe.get_clock().now().to_msg(),
                                            stiffness_n_per_m=3.5e7 + 1.0e6 * (k % 5)))
                next_fast += fastener_period_s
            ros.executor.spin_once(timeout_sec=0.005)
        elapsed = time.monotonic() - t0
        budget = node.get_parameter('record.max_total_bytes').value
        ros.executor.remove_node(node)
        ros.nodes.remove(node)
        node.destroy_node()                              # finishes the file
        files = sorted(Path(d).glob('*.mcap'))
        size = sum(p.stat().st_size for p in files)
        counts: dict = {}
        for f in files:
            for m in read_messages(f).messages:
                counts[m.topic] = counts.get(m.topic, 0) + 1
    per_min = size / elapsed * 60.0
    return {'duration_s': elapsed, 'speed_messages_sent': sent, 'bytes': size,
            'mb_per_min': per_min / 1e6, 'mb_per_day': per_min * 1440 / 1e6,
            'messages': counts, 'max_total_bytes': budget,
            'budget_days': (budget / (per_min * 1440)) if budget and per_min else None}


def _main(argv):
    ap = argparse.ArgumentParser(prog='trb-record-rate', description=__doc__.split('\n\n')[0])
    ap.add_argument('--duration', type=float, default=60.0, help='seconds of feed (60)')
    ap.add_argument('--speed-hz', type=float, default=10.0, help='speed messages per second')
    ap.add_argument('--fastener-period', type=float, default=10.0,
                    help='seconds between fastener updates (10)')
    ap.add_argument('--set', action='append', default=[], metavar='name=value',
                    help='a node parameter, e.g. record.spectra_period_s=0 (repeatable)')
    ap.add_argument('--json', action='store_true', help='print a JSON object on the last line')
    args = ap.parse_args(argv)
    r = measure(args.duration, args.speed_hz, args.fastener_period, parse_set(args.set))
    print(f'trb-record-rate: {r["duration_s"]:.1f} s, {r["speed_messages_sent"]} speed '
          f'messages at {args.speed_hz:g} Hz: {r["bytes"] / 1e6:.2f} MB, '
          f'{r["mb_per_min"]:.3f} MB/min, {r["mb_per_day"]:.0f} MB/day')
    for t, n in sorted(r['messages'].items()):
        print(f'  {t:<32} {n:7d} messages')
    if r['budget_days'] is not None:
        print(f'  record.max_total_bytes = {r["max_total_bytes"] / 1e9:g} GB holds '
              f'{r["budget_days"]:.0f} days at this rate')
    if args.json:
        print(json.dumps(r))
    return 0


def main(argv=None) -> int:
    """Console entry point of ``trb-record-rate``."""
    import os
    os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    return run_measurement('trb-record-rate', _main, argv)


if __name__ == '__main__':
    sys.exit(main())
