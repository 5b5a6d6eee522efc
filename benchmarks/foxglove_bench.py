"""
``python -m benchmarks.foxglove_bench``: a slow Foxglove viewer never slows a section.

Starts ``trb_spectra_node`` on the default case (recording off) and measures speed ->
``~/bands`` latency from another ROS process (:class:`benchmarks.latency.SpeedProbe`):

1. without a bridge;
2. with ``trb-foxglove`` running and two Foxglove clients subscribed to every channel,
   reading as fast as they can; then with a third, **stalled** (subscribed, never reading);
3. then, the stalled client still connected, the node answering a new speed every
   ``--period`` s for ``--minutes``, the bridge's resident memory sampled every 10 s.

The bridge keeps at most ``--backlog`` messages per client (the oldest dropped first), so a
stalled client costs it about ``backlog`` x the largest message.  ``--json`` prints the
figures as one JSON object on the last line.
"""
from __future__ import annotations

import argparse
import json
import subprocess
import sys
import threading
import time

import numpy as np

from benchmarks.latency import SpeedProbe
from trb_ros.cli.common import run_measurement


def _rss_mb(pid: int) -> float:
    import psutil
    return psutil.Process(pid).memory_info().rss / 2 ** 20


def _latencies(probe, n, base):
    out = [probe.time_speed(base + i, 10.0 + 15.0 * ((i * 0.618) % 1.0)) for i in range(n)]
    return [t for t in out if t is not None]


def _clients(port, topics_wanted=4, timeout=30.0):
    sys.path.insert(0, 'test')
    from foxglove_client import FoxgloveClient
    readers = [FoxgloveClient(port) for _ in range(2)]
    end = time.monotonic() + timeout
    while len(readers[0].channels) < topics_wanted and time.monotonic() < end:
        readers[0].pump(0.2)
    for r in readers[1:]:
        r.pump(0.5)
    for r in readers:
        r.subscribe(*sorted(readers[0].channels))
    stop = threading.Event()

    def read(c):
        from websockets.exceptions import ConnectionClosed
        try:
            while not stop.is_set():
                c.pump(0.2)
                c.received.clear()          # a reader keeps nothing: it only reads
        except ConnectionClosed:
            pass
    threads = [threading.Thread(target=read, args=(r,), daemon=True) for r in readers]
    for t in threads:
        t.start()
    stop.threads = threads
    return readers, stop


def _stalled(port, n_channels, timeout=30.0):
    from websockets.sync.client import connect
    # the stalled client: subscribes to everything, then never reads (its library reads one
    # frame ahead at most: max_queue=1), so the bridge's queue for it fills
    stalled = connect(f'ws://127.0.0.1:{port}', subprotocols=['foxglove.sdk.v1'],
                      max_queue=1, max_size=2 ** 26, close_timeout=1, ping_interval=None)
    chans = {}
    end = time.monotonic() + timeout
    while len(chans) < n_channels and time.monotonic() < end:
        try:
            d = json.loads(stalled.recv(timeout=0.5))
        except (TimeoutError, ValueError, TypeError):
            continue
        if d.get('op') == 'advertise':
            chans.update({c['topic']: c['id'] for c in d['channels']})
    stalled.send(json.dumps({'op': 'subscribe', 'subscriptions': [
        {'id': i + 1, 'channelId': cid} for i, cid in enumerate(chans.values())]}))
    return stalled


def _main(argv):
    ap = argparse.ArgumentParser(prog='foxglove_bench', description=__doc__.splitlines()[1])
    ap.add_argument('-n', type=int, default=100, help='speed messages per phase')
    ap.add_argument('--minutes', type=float, default=10.0)
    ap.add_argument('--period', type=float, default=0.5, help='s between speeds in phase 3')
    ap.add_argument('--backlog', type=int, default=64)
    ap.add_argument('--json', action='store_true')
    args = ap.parse_args(argv)
    probe = SpeedProbe(['-p', 'model.pad_solver:=sweep'], record=False, prefix='trb_fox_')
    res = {}
    bridge = None
    try:
        probe.wait_ready()
        lat = _latencies(probe, args.n, 10_000)
        res['without'] = {'p50_s': float(np.median(lat)), 'p99_s': float(np.percentile(lat, 99)),
                          'n': len(lat)}
        print(f'without a bridge: speed -> ~/bands p50 {res["without"]["p50_s"] * 1e3:.1f} ms, '
              f'p99 {res["without"]["p99_s"] * 1e3:.1f} ms', flush=True)
        bridge = subprocess.Popen([sys.executable, '-m', 'trb_ros.cli.foxglove', '--port', '0',
                                   '--backlog', str(args.backlog)], stdout=subprocess.PIPE,
                                  stderr=subprocess.DEVNULL, text=True)
        line = bridge.stdout.readline()
        if 'serving ws://' not in line:
            raise RuntimeError(f'trb-foxglove did not start: {line!r}')
        port = int(line.split('ws://')[1].split()[0].rsplit(':', 1)[1])
        probe.spin(3.0)
        readers, stop = _clients(port)
        probe.spin(2.0)
        lat = _latencies(probe, args.n, 15_000)
        res['with_2_readers'] = {'p50_s': float(np.median(lat)),
                                 'p99_s': float(np.percentile(lat, 99)), 'n': len(lat)}
        r = res['with_2_readers']
        print(f'with trb-foxglove, 2 clients reading: p50 {r["p50_s"] * 1e3:.1f} ms, p99 '
              f'{r["p99_s"] * 1e3:.1f} ms', flush=True)
        stalled = _stalled(port, len(readers[0].channels))
        probe.spin(2.0)
        lat = _latencies(probe, args.n, 20_000)
        res['with_3_clients_1_stalled'] = {'p50_s': float(np.median(lat)),
                                           'p99_s': float(np.percentile(lat, 99)),
                                           'n': len(lat)}
        r = res['with_3_clients_1_stalled']
        print(f'with trb-foxglove, 3 clients (1 stalled): p50 {r["p50_s"] * 1e3:.1f} ms, p99 '
              f'{r["p99_s"] * 1e3:.1f} ms; p50 ratio to 2 readers '
              f'{r["p50_s"] / res["with_2_readers"]["p50_s"]:.2f}, to no bridge '
              f'{r["p50_s"] / res["without"]["p50_s"]:.2f}', flush=True)
        samples, t0, i = [], time.monotonic(), 0
        next_sample = t0
        while time.monotonic() - t0 < args.minutes * 60:
            probe.time_speed(30_000 + i, 10.0 + 15.0 * ((i * 0.618) % 1.0))
            i += 1
            if time.monotonic() >= next_sample:
                samples.append((time.monotonic() - t0, _rss_mb(bridge.pid)))
                next_sample += 10.0
            probe.spin(args.period)
        samples.append((time.monotonic() - t0, _rss_mb(bridge.pid)))
        mem = [m for _, m in samples]
        res['stalled'] = {'minutes': args.minutes, 'answers': i, 'rss_first_mb': mem[0],
                          'rss_max_mb': max(mem), 'rss_last_mb': mem[-1],
                          'rss_growth_last_half_mb': mem[-1] - mem[len(mem) // 2]}
        s = res['stalled']
        print(f'a stalled client for {args.minutes:g} min ({i} results): bridge RSS '
              f'{s["rss_first_mb"]:.1f} MB at first, max {s["rss_max_mb"]:.1f} MB, last '
              f'{s["rss_last_mb"]:.1f} MB (growth over the last half '
              f'{s["rss_growth_last_half_mb"]:+.1f} MB)', flush=True)
        stop.set()
        for t in stop.threads:
            t.join(5)
        for c in (*readers, stalled):
            try:
                c.close()
            except Exception:               # noqa: BLE001 - the stalled one times out closing
                pass
    finally:
        if bridge is not None:
            bridge.send_signal(2)
            bridge.wait(20)
        probe.close()
    if args.json:
        print(json.dumps(res))


def main(argv=None) -> int:
    """Run the measurement; 0, or 1 with one line when it cannot be made."""
    return run_measurement('foxglove_bench', _main, argv)


if __name__ == '__main__':
    raise SystemExit(main())
