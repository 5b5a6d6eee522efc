"""
``trb-fleet-bench``: N sections in one ``trb_spectra_fleet`` vs N ``trb_spectra_node`` processes.

    python -m benchmarks.fleet_bench [--sizes 1,10,50] [--distinct 10] [--modes fleet,separate]
                    [--pad-solver eigen] [--speeds 20] [--period 1.0] [--json]

For each size N (identical geometry) and for ``--distinct`` sections of as many distinct
geometries (the deck mass differs by 100 kg/m from one to the next), both ways of running
them are measured in the same run, one after the other, from this process over DDS:

- start-up: process start(s) -> the first ``~/bands`` of every section received (s);
- resident memory once every section has settled (its eigen solution built, when
  ``--pad-solver eigen``): the total over the processes (``VmRSS``) and per section (MB);
- speed -> bands latency: ``--speeds`` speed messages on one topic every section
  subscribes to (``remap: {speed: /bench/speed}``), ``--period`` s apart; for each
  message and section, the time from publishing to receiving that section's ``~/bands``
  of that stamp: p50 and p99 (ms), and the share of (message, section) pairs answered
  (a section still computing coalesces a newer speed into its next compute).

Separate processes are started only where their expected memory (N x the peak of one,
measured first) fits in 70 % of ``MemAvailable``; otherwise the row says so.  Recording is
on (each section into its own temporary directory), as users run it.
"""
from __future__ import annotations

import argparse
import json
import os
from pathlib import Path
import shutil
import signal
import subprocess
import sys
import tempfile
import time

import numpy as np

from trb_ros.cli.common import run_measurement
from trb_ros.ros.process import process_memory_mb

ROOT_NS = '/bench'
SPEED_TOPIC = '/bench/speed'


def _mem_available_mb():
    with open('/proc/meminfo') as fh:
        for line in fh:
            if line.startswith('MemAvailable:'):
                return int(line.split()[1]) / 1024.0
    return float('inf')


def _sections(n, distinct, pad_solver):
    from trb_ros.ros.sections import Section
    out = []
    for i in range(n):
        params = {'section_id': f's{i:03d}', 'model.pad_solver': pad_solver}
        if distinct and i:
            params['bridge.mass_per_length_kg_m'] = 14000.0 + 100.0 * i
        out.append(Section(namespace=f'{ROOT_NS}/s{i:03d}', parameters=params,
                           remap={'speed': SPEED_TOPIC}))
    return out


def _launch(mode, sections, workdir):
    """Start the processes; return the Popen list."""
    from trb_ros.ros.sections import SectionsFile
    from trb_ros import DEFAULT_CASE_FILE as CONFIG
    bindir = Path(sys.executable).parent
    env = dict(os.environ)
    quiet = {'stdout': subprocess.DEVNULL, 'stderr': subprocess.DEVNULL}
    if mode == 'fleet':
        path = Path(workdir) / 'sections.yaml'
        SectionsFile(base=str(CONFIG), sections=tuple(sections)).write(path)
        return [subprocess.Popen([str(bindir / 'trb_spectra_fleet'), '--sections', str(path),
                                  '--processes', '1'],                 # one process, as before
                                 cwd=workdir, env=env, **quiet)]
    procs = []
    for s in sections:
        r = dict(s.parameters, **{'record.directory': str(Path(workdir) / s.parameters[
            'section_id'])})
        args = [str(bindir / 'trb_spectra_node'), '--ros-args', '--params-file', str(CONFIG),
                '-r', f'__ns:={s.namespace}', '-r', f'speed:={SPEED_TOPIC}']
        for k, v in r.items():
            args += ['-p', f'{k}:={v}']
        procs.append(subprocess.Popen(args, cwd=workdir, env=env, **quiet))
    return procs


def run_case(mode, n, distinct=False, pad_solver='eigen', speeds=20, period_s=1.0,
             timeout_s=900.0) -> dict:
    """Measure one case (``mode`` 'fleet' or 'separate'); return its figures."""
    from diagnostic_msgs.msg import DiagnosticArray

    from trb_ros.ros.messages import twist_message
    from trb_ros.ros.interface import LATCHED, TOPICS
    from trb_ros.testing import RosHarness
    sections = _sections(n, distinct, pad_solver)
    workdir = tempfile.mkdtemp(prefix='trb_fleet_bench_')
    with RosHarness() as ros:
        probe = ros.node('trb_fleet_bench_probe')
        first, by_stamp, states = {}, {}, {}

        def on_bands(i):
            def cb(msg):
                now = time.monotonic()
                first.setdefault(i, now)
                key = (msg.header.stamp.sec, msg.header.stamp.nanosec)
                by_stamp.setdefault(key, {}).setdefault(i, now)
            return cb

        def on_diag(msg):
            for st in msg.status:
                if st.name.startswith(ROOT_NS) and st.name.endswith(': health'):
                    states[st.name] = {kv.key: kv.value for kv in st.values}.get(
                        'eigen_solver_state', '')
        for i, s in enumerate(sections):
            probe.create_subscription(DiagnosticArray, f'{s.namespace}/trb_spectra/bands',
                                      on_bands(i), LATCHED.profile())
        probe.create_subscription(DiagnosticArray, '/diagnostics', on_diag, 100)
        sp = probe.create_publisher(TOPICS['speed'].message_class(), SPEED_TOPIC,
                                    TOPICS['speed'].qos.profile())
        t0 = time.monotonic()
        procs = _launch(mode, sections, workdir)
        try:
            if not ros.spin_until(lambda: len(first) == n, timeout_s):
                raise RuntimeError(f'{mode} {n}: only {len(first)} sections answered')
            startup = max(first.values()) - t0

            def settled():
                done = [v for v in states.values() if v and v != 'building']
                return len(done) >= n and sp.get_subscription_count() >= n
            if not ros.spin_until(settled, timeout_s):
                raise RuntimeError(f'{mode} {n}: not settled in {timeout_s:g} s: '
                                   f'{len(states)} health reports, '
                                   f'{sp.get_subscription_count()} speed subscribers, states '
                                   f'{sorted(set(states.values()))}')
            ros.spin_for(2.0)
            rss = sum(process_memory_mb(p.pid) for p in procs)
            sent = {}
            for k in range(speeds):
                stamp = probe.get_clock().now().to_msg()
                sent[(stamp.sec, stamp.nanosec)] = time.monotonic()
                sp.publish(twist_message(15.0 + 0.25 * (k % 40), stamp))
                ros.spin_for(period_s)
            ros.spin_for(2.0)
            lat = [by_stamp.get(key, {}).get(i, np.nan) - t for key, t in sent.items()
                   for i in range(n)]
            lat = np.asarray(lat) * 1e3
            ok = lat[np.isfinite(lat)]
        finally:
            for p in procs:
                p.send_signal(signal.SIGINT)
            for p in procs:
                try:
                    p.wait(60)
                except subprocess.TimeoutExpired:
                    p.kill()
                    p.wait()
            shutil.rmtree(workdir, ignore_errors=True)
    return {'mode': mode, 'sections': n, 'geometries': n if distinct else 1,
            'processes': len(procs), 'startup_s': startup, 'rss_total_mb': rss,
            'rss_per_section_mb': rss / n,
            'latency_p50_ms': float(np.percentile(ok, 50)) if ok.size else float('nan'),
            'latency_p99_ms': float(np.percentile(ok, 99)) if ok.size else float('nan'),
            'answered': ok.size / max(lat.size, 1)}


def _row(r):
    if r.get('skipped'):
        return (f"| {r['sections']} | {r['geometries']} | {r['mode']} | not run: "
                f"{r['skipped']} | | | | |")
    return (f"| {r['sections']} | {r['geometries']} | {r['mode']} ({r['processes']} "
            f"process{'es' if r['processes'] > 1 else ''}) | {r['startup_s']:.2f} s | "
            f"{r['rss_total_mb']:.0f} MB | {r['rss_per_section_mb']:.0f} MB | "
            f"{r['latency_p50_ms']:.1f} / {r['latency_p99_ms']:.1f} ms | "
            f"{100 * r['answered']:.0f} % |")


def _main(argv):
    ap = argparse.ArgumentParser(prog='trb-fleet-bench', description=__doc__.split('\n\n')[0])
    ap.add_argument('--sizes', default='1,10,50', help='section counts, identical geometry')
    ap.add_argument('--distinct', type=int, default=10,
                    help='sections of as many distinct geometries (0: none)')
    ap.add_argument('--modes', default='fleet,separate')
    ap.add_argument('--pad-solver', default='eigen', choices=('eigen', 'sweep'))
    ap.add_argument('--speeds', type=int, default=20, help='speed messages per case')
    ap.add_argument('--period', type=float, default=1.0, help='s between speed messages')
    ap.add_argument('--timeout', type=float, default=900.0,
                    help='s to wait for start-up and for settling, per case')
    ap.add_argument('--json', action='store_true', help='print a JSON list on the last line')
    args = ap.parse_args(argv)
    cases = [(int(n), False) for n in args.sizes.split(',') if n.strip()]
    if args.distinct:
        cases.append((args.distinct, True))
    modes = [m.strip() for m in args.modes.split(',') if m.strip()]
    print('| sections | geometries | run as | start-up to every first `~/bands` | '
          'resident memory | per section | speed -> bands p50 / p99 | answered |')
    print('|---|---|---|---|---|---|---|---|')
    # warm the file cache first: the first process of a run would pay for it alone
    subprocess.run([sys.executable, '-c', 'import trb_ros.ros.fleet'], check=True)
    results, one_peak = [], None
    for n, distinct in cases:
        for mode in modes:
            if mode == 'separate' and n > 1 and one_peak is not None:
                need = n * one_peak
                if need > 0.7 * _mem_available_mb():
                    r = {'mode': mode, 'sections': n, 'geometries': n if distinct else 1,
                         'skipped': f'{n} processes would need about {need / 1e3:.1f} GB '
                                    f'({n} x {one_peak:.0f} MB), over 70 % of the '
                                    f'{_mem_available_mb() / 1e3:.1f} GB available'}
                    results.append(r)
                    print(_row(r), flush=True)
                    continue
            r = run_case(mode, n, distinct, args.pad_solver, args.speeds, args.period,
                         args.timeout)
            if mode == 'separate' and n == 1:
                one_peak = r['rss_total_mb'] * 1.15     # margin over the settled figure
            results.append(r)
            print(_row(r), flush=True)
    if args.json:
        print(json.dumps(results))
    return 0


def main(argv=None) -> int:
    """Console entry point of ``trb-fleet-bench``."""
    os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    return run_measurement('trb-fleet-bench', _main, argv)


if __name__ == '__main__':
    sys.exit(main())
