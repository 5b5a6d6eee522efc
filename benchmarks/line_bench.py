"""
``python -m benchmarks.line_bench``: a timetable on a line of sections in a fleet.

    python -m benchmarks.line_bench [--sections 50,100,200] [--geometries 5] [--trains 10]
                    [--line-km 6] [--speed 22.2] [--rate 10] [--duration 30]
                    [--processes 1] [--json]

For each number of sections S: a viaduct of S sections at a 30 m pitch from chainage 0, of
``--geometries`` distinct spans (30, 29, 28, ... m, cycling: joints 0 to 4 m wide; every
other parameter the default case's, recording on into a temporary directory), in one
``trb_spectra_fleet`` (``--processes``), all on ``/bench/train_position``; the line is
``--line-km`` long (at least the viaduct).  Measured:

- start-up: the fleet's start -> the first ``~/bands`` of every section (s); resident
  memory of the fleet's processes once their background eigen builds have ended (every
  section's ``/diagnostics`` says so, and their CPU is below a quarter of a core) (MB,
  VmRSS); their idle CPU (share of a core, over 10 s);
- two sections touched: ``--trains`` trains stopped across the joints of two sections,
  spread over the viaduct, each reporting 10 times a second for 10 s: the fleet's CPU per
  report net of its idle rate (ms).  Every report touches two sections, whatever S is:
  this is the cost the sections a report does not touch must not change;
- the timetable: ``--trains`` trains run at ``--speed`` m/s, alternately up and down the
  line, spread evenly over it, each reporting its position ``--rate`` times a second from
  this process for ``--duration`` s:
  - entry -> result: for every entry of a train onto a span (found with trb_ros.line from
    the reports sent), the time from sending that report to receiving the section's first
    ``~/bands`` stamped with it or later (a section coalesces a second train's entry that
    comes while the first one's compute runs): p50, p99 (ms), the share of entries
    answered, and the share answered with their own stamp;
  - passages: ``~/passage`` records received against the passages that ended in the run;
  - CPU per position message: the fleet's CPU time (user + system, all its processes)
    over the run divided by the reports sent, gross and net of its idle rate (ms), and the
    sections a report touched on average (more of the line is viaduct at larger S, so a
    report concerns more sections: the two-section figure above is the like-for-like one).
"""
from __future__ import annotations

import argparse
import json
import os
from pathlib import Path
import signal
import subprocess
import sys
import tempfile
import time

from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray
import numpy as np
from trb_ros.cli.common import run_measurement
from trb_ros.ros.process import process_memory_mb

TOPIC = '/bench/train_position'
TRAIN_M = 17.5          # the default coach, first to last wheelset
PITCH_M = 30.0          # the sections' pitch along the viaduct


def _cpu_s(pids):
    tick = os.sysconf('SC_CLK_TCK')
    total = 0.0
    for pid in pids:
        try:
            f = open(f'/proc/{pid}/stat').read()
        except OSError:
            continue
        fields = f[f.rindex(')') + 2:].split()
        total += (int(fields[11]) + int(fields[12])) / tick
    return total


def _pids(proc):
    try:
        kids = open(f'/proc/{proc.pid}/task/{proc.pid}/children').read().split()
    except OSError:
        kids = []
    return [proc.pid] + [int(k) for k in kids]


def _report(pub, train_id, chainage_m, speed_mps, now_ns, k) -> int:
    """Publish one train's position stamped ``now_ns + k`` (one stamp a train); return it."""
    from trb_ros.ros import messages as conv
    sec, nsec = divmod(now_ns + k, 10 ** 9)
    pub.publish(conv.odometry_message(train_id, chainage_m, speed_mps,
                                      Time(sec=sec, nanosec=nsec)))
    return now_ns + k


def _train_id(passage_msg) -> str:
    for kv in passage_msg.status[0].values if passage_msg.status else ():
        if kv.key == 'train_id':
            return kv.value
    return ''


def _two_sections(ros, probe, pub, index, spans, n, trains, pids, idle_rate,
                  seconds=10.0, rate=10.0):
    """
    Trains stopped across joints, every report touching two sections: net CPU per report (ms).

    The trains (``P0`` ...) stand still (0 m/s: below ``input.min_speed_mps``, so they hold
    the sections' results and start no compute) with their middle at the middle of a joint,
    spread over the viaduct; they then jump off the line, which closes their passages.
    """
    from trb_ros.line import occupied_interval
    # joint j is between sections j and j + 1 (the last section has none after it)
    joints = [min(n - 2, round((n - 1) * (k + 0.5) / trains)) for k in range(trains)]
    x = [PITCH_M * j + (spans[j] + PITCH_M) / 2 + TRAIN_M / 2 for j in joints]  # leading
    for xk in x:
        lo, hi = occupied_interval(xk, 1, TRAIN_M)
        assert len(index.touching(lo, hi)) == 2, (xk, index.touching(lo, hi))

    def send(k, chainage):
        _report(pub, f'P{k}', chainage, 0.0, probe.get_clock().now().nanoseconds, k)
    for _ in range(10):                                 # on: the entries, held
        for k in range(trains):
            send(k, x[k])
        ros.spin_for(1.0 / rate)
    ros.spin_for(1.0)
    c0, start, sent = _cpu_s(pids), time.monotonic(), 0
    next_t = start
    while time.monotonic() - start < seconds:
        for k in range(trains):
            send(k, x[k])
            sent += 1
        next_t += 1.0 / rate
        ros.spin_for(max(0.0, next_t - time.monotonic()))
    wall = time.monotonic() - start
    cpu = _cpu_s(pids) - c0
    for k in range(trains):                             # off the line: passages closed
        send(k, -1.0e+4)
    ros.spin_for(1.0)
    return 1e3 * (cpu - idle_rate * wall) / max(sent, 1)


def run_case(n, geometries, trains, line_m, speed, rate, duration, processes, workdir):
    """One line of ``n`` sections: the figures of the module docstring."""
    from trb_ros.line import LineIndex, occupied_interval, Span
    from trb_ros.ros import messages as conv
    from trb_ros.ros.interface import LATCHED, TOPICS
    from trb_ros.ros.sections import Section, SectionsFile
    from trb_ros.live.worker import EigenState
    from trb_ros.testing import RosHarness
    pitch = PITCH_M
    line_m = max(line_m, pitch * n)
    spans = [pitch - (i % geometries) for i in range(n)]
    sections = [Section(namespace=f'/bench/s{i:03d}', parameters={
        'section_id': f's{i:03d}', 'section.chainage_m': pitch * i, 'bridge.span_m': spans[i],
        'vehicle.position_m': spans[i] / 2, 'analysis.output_position_m': spans[i] / 2,
        'record.directory': str(Path(workdir) / f's{i:03d}'),
        'record.max_total_bytes': 10 ** 8}, remap={'train_position': TOPIC})
        for i in range(n)]
    path = Path(workdir) / 'line.yaml'
    SectionsFile(directory=Path(workdir), sections=tuple(sections)).write(path)
    index = LineIndex([Span(f's{i:03d}', pitch * i, pitch * i + spans[i]) for i in range(n)])
    bands_t: dict = {}                  # section -> [(stamp ns, receive time)]
    passages = []
    first = set()
    eigen: dict = {}                    # section -> its last eigen_solver_state
    with RosHarness() as ros:
        probe = ros.node('line_bench')

        def on_diagnostics(msg):
            for st in msg.status:
                if st.name.endswith(': health'):
                    eigen[st.name] = conv.status_values(st).get('eigen_solver_state', '')
        diagnostics = probe.create_subscription(DiagnosticArray, '/diagnostics',
                                                on_diagnostics, 1000)
        for i in range(n):
            name = f's{i:03d}'

            def on_bands(msg, name=name):
                first.add(name)
                st = msg.header.stamp
                bands_t.setdefault(name, []).append((st.sec * 10 ** 9 + st.nanosec,
                                                     time.monotonic()))
            probe.create_subscription(DiagnosticArray, f'/bench/{name}/trb_spectra/bands',
                                      on_bands, LATCHED.profile())
            probe.create_subscription(DiagnosticArray, f'/bench/{name}/trb_spectra/passage',
                                      lambda m: passages.append(m), LATCHED.profile())
        pub = probe.create_publisher(TOPICS['train_position'].message_class(), TOPIC,
                                     TOPICS['train_position'].qos.profile())
        t0 = time.monotonic()
        proc = subprocess.Popen([sys.executable, '-m', 'trb_ros.ros.fleet', '--sections',
                                 str(path), '--processes', str(processes)],
                                stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        try:
            ok = ros.spin_until(lambda: len(first) == n, 600)
            startup = time.monotonic() - t0
            if not ok:
                raise RuntimeError(f'{n} sections: {len(first)} answered within 600 s')
            ros.spin_until(lambda: pub.get_subscription_count() >= 1, 30)
            pids = _pids(proc)
            # every section's eigen solution built (its /diagnostics says so), then the CPU
            # below a quarter of a core over 2 s: then measure
            ros.spin_until(lambda: len(eigen) == n and not any(
                v.startswith(EigenState.BUILDING) for v in eigen.values()), 300)
            probe.destroy_subscription(diagnostics)     # as before: measured with no reader
            settle_end = time.monotonic() + 300
            while time.monotonic() < settle_end:
                c, w = _cpu_s(pids), time.monotonic()
                ros.spin_for(2.0)
                if (_cpu_s(pids) - c) / (time.monotonic() - w) < 0.25:
                    break
            memory = sum(process_memory_mb(p) for p in pids)
            c0, w0 = _cpu_s(pids), time.monotonic()
            ros.spin_for(10.0)
            idle_rate = (_cpu_s(pids) - c0) / (time.monotonic() - w0)
            two_ms = _two_sections(ros, probe, pub, index, spans, n, trains, pids, idle_rate)
            # the timetable: trains spread over the line, alternately up and down
            x = [line_m * k / trains if k % 2 == 0 else line_m * (1 - k / trains)
                 for k in range(trains)]
            v = [speed if k % 2 == 0 else -speed for k in range(trains)]
            on = [set() for _ in range(trains)]
            entries, ended, sent, touched = [], 0, 0, 0
            c1, start = _cpu_s(pids), time.monotonic()
            step = 1.0 / rate
            next_t = start
            while time.monotonic() - start < duration:
                now_ns = probe.get_clock().now().nanoseconds
                for k in range(trains):
                    stamp_ns = _report(pub, f'T{k}', x[k], v[k], now_ns, k)
                    sent += 1
                    lo, hi = occupied_interval(x[k], 1 if v[k] > 0 else -1, TRAIN_M)
                    now_on = {s.name for s in index.touching(lo, hi)}
                    touched += len(now_on)
                    for name in now_on - on[k]:
                        entries.append((name, stamp_ns, time.monotonic()))
                    ended += len(on[k] - now_on)
                    on[k] = now_on
                    x[k] = (x[k] + v[k] * step) % line_m
                next_t += step
                ros.spin_for(max(0.0, next_t - time.monotonic()))
            wall = time.monotonic() - start
            cpu = _cpu_s(pids) - c1
            ros.spin_for(3.0)                           # the last answers
        finally:
            proc.send_signal(signal.SIGTERM)
            try:
                proc.wait(timeout=60)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()
    lat, own = [], 0
    for name, stamp, t in entries:
        # the first result of that section reflecting the entry: stamped with it, or with a
        # later report the section coalesced it with (a second train entering while the
        # first one's compute ran)
        got = [(r, st) for st, r in bands_t.get(name, ()) if st >= stamp and r >= t]
        if got:
            r, st = min(got)
            lat.append((r - t) * 1e3)
            own += st == stamp
    return {'sections': n, 'geometries': geometries, 'trains': trains, 'processes': processes,
            'startup_s': startup, 'memory_mb': memory, 'entries': len(entries),
            'answered': len(lat) / max(len(entries), 1),
            'answered_own_stamp': own / max(len(entries), 1),
            'latency_p50_ms': float(np.percentile(lat, 50)) if lat else float('nan'),
            'latency_p99_ms': float(np.percentile(lat, 99)) if lat else float('nan'),
            'passages_ended': ended,
            'passages_received': sum(_train_id(m).startswith('T') for m in passages),
            'touched_per_message': touched / max(sent, 1), 'two_sections_cpu_ms': two_ms,
            'messages': sent, 'cpu_per_message_ms': 1e3 * cpu / max(sent, 1),
            'cpu_per_message_net_ms': 1e3 * (cpu - idle_rate * wall) / max(sent, 1),
            'idle_cpu_share': idle_rate}


def _main(argv):
    ap = argparse.ArgumentParser(prog='line_bench', description=__doc__.splitlines()[1])
    ap.add_argument('--sections', default='50,100,200')
    ap.add_argument('--geometries', type=int, default=5)
    ap.add_argument('--trains', type=int, default=10)
    ap.add_argument('--line-km', type=float, default=6.0)
    ap.add_argument('--speed', type=float, default=22.2)
    ap.add_argument('--rate', type=float, default=10.0)
    ap.add_argument('--duration', type=float, default=30.0)
    ap.add_argument('--processes', type=int, default=1)
    ap.add_argument('--json', action='store_true')
    args = ap.parse_args(argv)
    rows = []
    for n in (int(s) for s in args.sections.split(',')):
        with tempfile.TemporaryDirectory(prefix='trb_line_') as d:
            r = run_case(n, args.geometries, args.trains, args.line_km * 1000.0, args.speed,
                         args.rate, args.duration, args.processes, d)
        rows.append(r)
        print(f'S={n:4d} ({r["processes"]} proc): start {r["startup_s"]:.1f} s, '
              f'{r["memory_mb"]:.0f} MB; entry->result p50 {r["latency_p50_ms"]:.0f} ms, p99 '
              f'{r["latency_p99_ms"]:.0f} ms, {100 * r["answered"]:.0f} % of {r["entries"]} '
              f'entries ({100 * r["answered_own_stamp"]:.0f} % with their own stamp); '
              f'passages {r["passages_received"]}/{r["passages_ended"]}; CPU per '
              f'position message {r["cpu_per_message_ms"]:.2f} ms (net of idle '
              f'{r["cpu_per_message_net_ms"]:.2f} ms; idle {100 * r["idle_cpu_share"]:.0f} % '
              f'of a core; {r["touched_per_message"]:.2f} sections touched per message); '
              f'a report touching two sections {r["two_sections_cpu_ms"]:.2f} ms net',
              flush=True)
    if args.json:
        print(json.dumps(rows))
    return 0


def main(argv=None) -> int:
    """Run the benchmark."""
    return run_measurement('line_bench', _main, argv)


if __name__ == '__main__':
    raise SystemExit(main())
