"""
``trb-replay``: republish a recording with its recorded timing and QoS.

    trb-replay FILE.mcap [--rate R] [--topics T [T ...]] [--remap FROM:=TO ...]
               [--wait SECONDS] [--linger SECONDS]

Messages go out as recorded (raw CDR), at their recorded log-time spacing divided by
``--rate``, on publishers with the recorded QoS (a latched topic is published
transient-local, so late joiners still get its last message).  By default every topic but
``/parameter_events`` is replayed; to feed a fresh node from a recording, replay its inputs:
``--topics /speed /fastener_params``.  Before the first message it waits (up to ``--wait``
s) for a subscriber on every volatile topic, since a volatile message sent before discovery
is lost.
"""
from __future__ import annotations

import argparse
import sys
import time

from ._common import run_cli, UsageError
from ..interface import QoS
from ..mcap_io import message_class, read_messages, RecordingError


def qos_from_metadata(text: str):
    """Return the QoSProfile of an ``offered_qos_profiles`` YAML list (first profile)."""
    return QoS.from_metadata(text).profile()


def _parse_remaps(items):
    out = {}
    for it in items or ():
        if ':=' not in it:
            raise UsageError(f'--remap {it!r}: expected FROM:=TO')
        a, b = it.split(':=', 1)
        out[a] = b
    return out


def _main(argv):
    ap = argparse.ArgumentParser(prog='trb-replay', description=__doc__.split('\n\n')[0])
    ap.add_argument('file', metavar='FILE.mcap')
    ap.add_argument('--rate', type=float, default=1.0, help='speed-up factor (default 1)')
    ap.add_argument('--topics', nargs='+', metavar='TOPIC', help='topics to replay')
    ap.add_argument('--remap', action='append', metavar='FROM:=TO', default=[])
    ap.add_argument('--wait', type=float, default=10.0,
                    help='seconds to wait for subscribers of volatile topics (default 10)')
    ap.add_argument('--linger', type=float, default=1.0,
                    help='seconds to keep latched topics up after the last message')
    args = ap.parse_args(argv)
    if not args.rate > 0:
        raise UsageError(f'--rate = {args.rate:g} is not allowed; allowed: > 0')
    remap = _parse_remaps(args.remap)
    rec = read_messages(args.file)
    if rec.truncated:
        print(f'trb-replay: warning: {args.file} was not finished (cut); replaying the '
              f'{len(rec.messages)} messages of its complete chunks', file=sys.stderr)
    topics = rec.topics()
    if args.topics:
        missing = [t for t in args.topics if t not in topics]
        if missing:
            raise RecordingError(f'{args.file}: topic {missing[0]} is not in the recording '
                                 f'(topics: {", ".join(sorted(topics))})')
        chosen = list(args.topics)
    else:
        chosen = [t for t in topics if t != '/parameter_events']
    for c in rec.corrupt:
        print(f'trb-replay: warning: {args.file}: damaged {c}; its messages are left out',
              file=sys.stderr)
    from rclpy.serialization import deserialize_message
    msgs, skipped = [], {}
    for m in rec.messages:                  # never send what a subscriber could not decode
        if m.topic not in chosen:
            continue
        try:
            deserialize_message(m.data, message_class(topics[m.topic][0]))
        except Exception:                   # noqa: BLE001 - malformed CDR in the file
            skipped[m.topic] = skipped.get(m.topic, 0) + 1
            continue
        msgs.append(m)
    for t, n in sorted(skipped.items()):
        print(f'trb-replay: warning: {n} message(s) on {t} do not decode; skipped',
              file=sys.stderr)
    if not msgs:
        raise RecordingError(f'{args.file}: no messages to replay')
    import rclpy
    from rclpy.qos import DurabilityPolicy
    rclpy.init()
    node = rclpy.create_node('trb_replay')
    try:
        pubs, volatile = {}, []
        for t in chosen:
            type_name, qos_text = topics[t]
            qos = qos_from_metadata(qos_text)
            pubs[t] = node.create_publisher(message_class(type_name), remap.get(t, t), qos)
            if qos.durability != DurabilityPolicy.TRANSIENT_LOCAL:
                volatile.append(t)
        end = time.monotonic() + args.wait
        while time.monotonic() < end and not all(pubs[t].get_subscription_count() > 0
                                                 for t in volatile):
            rclpy.spin_once(node, timeout_sec=0.05)
        waiting = [remap.get(t, t) for t in volatile if pubs[t].get_subscription_count() == 0]
        if waiting:
            print(f'trb-replay: no subscriber on {", ".join(waiting)} after {args.wait:g} s; '
                  'replaying anyway', file=sys.stderr)
        t_rec0 = msgs[0].log_time_ns
        t0 = time.monotonic()
        for m in msgs:
            due = t0 + (m.log_time_ns - t_rec0) / 1e9 / args.rate
            while True:
                left = due - time.monotonic()
                if left <= 0:
                    break
                rclpy.spin_once(node, timeout_sec=min(left, 0.05))
            pubs[m.topic].publish(m.data)
        end = time.monotonic() + args.linger
        while time.monotonic() < end:
            rclpy.spin_once(node, timeout_sec=0.05)
        print(f'trb-replay: {len(msgs)} messages on {len(chosen)} topics in '
              f'{time.monotonic() - t0:.2f} s')
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


def main(argv=None) -> int:
    """Console entry point."""
    return run_cli('trb-replay', _main, argv, extra_errors=(RecordingError,))


if __name__ == '__main__':
    sys.exit(main())
