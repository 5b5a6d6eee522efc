"""
``trb-latency``: end-to-end latency of the node, measured from another process.

Starts ``trb_spectra_node`` on the default case, publishes speed messages with distinct
speeds (one at a time, each waits for its answer), and measures the time from publishing
a message to receiving the ``~/bands`` message that carries its stamp.  Also reports the
node's own recompute time (``last_compute_s`` of ``/diagnostics``).  ``--json`` prints one
JSON object on the last line.
"""
from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time

import numpy as np
import rclpy
from rclpy.executors import SingleThreadedExecutor

from trb_ros.cli.common import run_measurement
from trb_ros.ros import messages as conv
from trb_ros.ros.interface import node_topic, TOPICS
from trb_ros.ros.process import start_node, stop_node


class SpeedProbe:
    """
    A ``trb_spectra_node`` process and a probe node that times speed -> ``~/bands``.

    ``extra``: more ``--ros-args`` of the node; ``on_diagnostics(msg)`` sees its
    ``/diagnostics``.  :meth:`time_speed` publishes a speed stamped ``sec`` and gives the
    seconds until the ``~/bands`` carrying that stamp arrives (None after ``timeout``).
    """

    def __init__(self, extra=(), record=True, on_diagnostics=None, prefix='trb_latency_'):
        import tempfile
        self.rec_dir = tempfile.mkdtemp(prefix=prefix)
        self.proc = start_node(extra=['-p', f'record.directory:={self.rec_dir}',
                                      '-p', f'record.enabled:={"true" if record else "false"}',
                                      *extra],
                               stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
        rclpy.init()
        self.node = rclpy.create_node(f'{prefix}probe')
        self.ex = SingleThreadedExecutor()
        self.ex.add_node(self.node)
        self.arrivals = {}
        self.node.create_subscription(
            TOPICS['~/bands'].message_class(), node_topic('~/bands'),
            lambda m: self.arrivals.setdefault(m.header.stamp.sec, time.perf_counter()),
            TOPICS['~/bands'].qos.profile())
        if on_diagnostics is not None:
            self.node.create_subscription(TOPICS['/diagnostics'].message_class(),
                                          '/diagnostics', on_diagnostics,
                                          TOPICS['/diagnostics'].qos.profile())
        self.speed = self.publisher('speed')

    def publisher(self, key):
        """Give a publisher of the node's input ``key`` with its declared QoS."""
        return self.node.create_publisher(TOPICS[key].message_class(), key,
                                          TOPICS[key].qos.profile())

    def wait_ready(self, publishers=(), timeout=60.0):
        """Wait for the node's first result and its subscriptions; raise if it never came."""
        pubs = [self.speed, *publishers]
        end = time.monotonic() + timeout
        while (not self.arrivals or not all(p.get_subscription_count() for p in pubs)) \
                and time.monotonic() < end:
            self.ex.spin_once(timeout_sec=0.05)
        if self.proc.poll() is not None or not self.arrivals:
            raise RuntimeError('the node did not start: ' + self.proc.stderr.read()[-500:])

    def spin(self, seconds):
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.ex.spin_once(timeout_sec=min(0.05, seconds))

    def time_speed(self, sec, speed_mps, timeout=10.0):
        """Publish a speed stamped ``sec``; give the seconds to its ``~/bands``, or None."""
        m = conv.twist_message(speed_mps)
        m.header.stamp.sec = sec
        t0 = time.perf_counter()
        self.speed.publish(m)
        end = time.monotonic() + timeout
        while sec not in self.arrivals and time.monotonic() < end:
            self.ex.spin_once(timeout_sec=0.001)
        took = self.arrivals[sec] - t0 if sec in self.arrivals else None
        self.ex.spin_once(timeout_sec=0.01)
        return took

    def close(self):
        """Stop the node process and the probe."""
        import shutil
        stop_node(self.proc)
        shutil.rmtree(self.rec_dir, ignore_errors=True)
        self.ex.shutdown()
        self.node.destroy_node()
        rclpy.try_shutdown()


def measure(n=200, extra=(), record=True):
    compute = []

    def on_diag(m):
        for s in m.status:
            for kv in s.values:
                if kv.key == 'last_compute_s' and kv.value != 'nan':
                    compute.append(float(kv.value))
    probe = SpeedProbe(['-p', 'diagnostics.period_s:=0.1', *extra], record=record,
                       on_diagnostics=on_diag)
    try:
        probe.wait_ready()
        lat = [t for t in (probe.time_speed(10_000 + i, 10.0 + 15.0 * ((i * 0.618) % 1.0))
                           for i in range(n)) if t is not None]
        return {'n': len(lat), 'lost': n - len(lat),
                'end_to_end_p50_s': float(np.percentile(lat, 50)),
                'end_to_end_p99_s': float(np.percentile(lat, 99)),
                'recompute_p50_s': float(np.median(compute)) if compute else float('nan'),
                'recompute_p99_s': float(np.percentile(compute, 99)) if compute else float('nan')}
    finally:
        probe.close()


def _main(argv):
    ap = argparse.ArgumentParser(prog='trb-latency', description=__doc__.split('\n\n')[0])
    ap.add_argument('-n', type=int, default=200, help='speed messages (default 200)')
    ap.add_argument('--json', action='store_true')
    ap.add_argument('--no-record', action='store_true', help='run the node with recording off')
    args = ap.parse_args(argv)
    r = measure(args.n, record=not args.no_record)
    print(f'trb-latency: {r["n"]} speed messages ({r["lost"]} unanswered), default case, '
          f'recording {"off" if args.no_record else "on"}')
    print(f'  speed published -> bands received: p50 {r["end_to_end_p50_s"] * 1e3:.2f} ms, '
          f'p99 {r["end_to_end_p99_s"] * 1e3:.2f} ms')
    print(f'  recompute in the node (speed update, both models, bands, messages): '
          f'p50 {r["recompute_p50_s"] * 1e3:.2f} ms, p99 {r["recompute_p99_s"] * 1e3:.2f} ms')
    if args.json:
        print(json.dumps(r))
    return 0


def main(argv=None) -> int:
    """Console entry point."""
    return run_measurement('trb-latency', _main, argv)


if __name__ == '__main__':
    sys.exit(main())
