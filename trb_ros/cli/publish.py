"""
``trb-publish``: send one input to a running node, without a ``ros2`` command.

    trb-publish speed SPEED_MPS
    trb-publish fastener NAME=VALUE [NAME=VALUE ...]      (stiffness_n_per_m=3.0e+7 slope=0.2)
    trb-publish roughness --wavelength-m 0.1,1,10 --level-db 0,5,8
    trb-publish position TRAIN_ID CHAINAGE_M SPEED_MPS
    trb-publish passage PASSAGES.csv [--passage ID]
    options: [--topic NAME] [--wait SECONDS]

Each message is the node's own input (docs/node.md), built with its encoders, stamped now,
published with the input's QoS on its topic (``speed``, ``fastener_params``, ``roughness``,
``train_position``, ``measured_vibration``; ``--topic`` another name, e.g. a namespaced
``/line1/bridge_017/speed``) once a subscriber has matched (up to ``--wait`` s, default
10): a message sent before discovery would be lost.  ``passage`` sends every passage of a
``trb-identify`` CSV, or the one ``--passage`` names.  Says one line of what it sent.
"""
from __future__ import annotations

import sys

from .common import argument_parser, run_cli, UsageError
from ..measurement import MeasurementError, read_passages_csv
from ..ros.publish import input_message, publish_once, PublishError, use_fast_acks


def _numbers(text: str, what: str) -> list:
    try:
        return [float(x) for x in text.split(',') if x.strip()]
    except ValueError:
        raise UsageError(f'{what} {text!r}: expected comma-separated numbers') from None


def _values(args) -> tuple:
    """Give (kind, values list, what) from the parsed arguments."""
    if args.kind == 'speed':
        return [{'speed_mps': args.speed_mps}], f'speed {args.speed_mps:g} m/s'
    if args.kind == 'fastener':
        values = {}
        for item in args.values:
            name, sep, text = item.partition('=')
            if not sep:
                raise UsageError(f'fastener {item!r}: expected NAME=VALUE')
            values[name.strip().removeprefix('fastener.')] = _numbers(text, name)[0] \
                if ',' not in text else _numbers(text, name)
        return [values], 'fastener ' + ', '.join(f'{k} = {v}' for k, v in values.items())
    if args.kind == 'roughness':
        w = _numbers(args.wavelength_m, '--wavelength-m')
        lv = _numbers(args.level_db, '--level-db')
        return [{'wavelength_m': w, 'level_db': lv}], f'roughness of {len(w)} wavelengths'
    if args.kind == 'position':
        what = f'train {args.train_id} at {args.chainage_m:g} m, {args.speed_mps:g} m/s'
        return [{'train_id': args.train_id, 'chainage_m': args.chainage_m,
                 'speed_mps': args.speed_mps}], what
    passages = read_passages_csv(args.file)
    if args.passage is not None:
        passages = [p for p in passages if p.passage_id == args.passage]
        if not passages:
            raise UsageError(f'{args.file}: no passage {args.passage!r}')
    return [{'passage': p} for p in passages], f'{len(passages)} measured passage(s)'


def _main(argv):
    ap = argument_parser('trb-publish', __doc__)
    ap.add_argument('--topic', help="the topic's name (default the input's own)")
    ap.add_argument('--wait', type=float, default=10.0,
                    help='seconds to wait for a subscriber (default 10)')
    sub = ap.add_subparsers(dest='kind', required=True, metavar='INPUT')
    p = sub.add_parser('speed', help='train speed (m/s)')
    p.add_argument('speed_mps', type=float)
    p = sub.add_parser('fastener', help='fastener parameters NAME=VALUE')
    p.add_argument('values', nargs='+', metavar='NAME=VALUE')
    p = sub.add_parser('roughness', help='a measured roughness spectrum')
    p.add_argument('--wavelength-m', required=True)
    p.add_argument('--level-db', required=True)
    p = sub.add_parser('position', help="a train's position on the line")
    p.add_argument('train_id')
    p.add_argument('chainage_m', type=float)
    p.add_argument('speed_mps', type=float)
    p = sub.add_parser('passage', help='measured passages from a trb-identify CSV')
    p.add_argument('file', metavar='PASSAGES.csv')
    p.add_argument('--passage', metavar='ID')
    args = ap.parse_args(argv)
    if not args.wait >= 0:
        raise UsageError(f'--wait = {args.wait:g}; allowed: >= 0 s')
    values, what = _values(args)
    use_fast_acks()             # before rclpy starts: a reliable input acknowledged at once
    messages = [input_message(args.kind, v) for v in values]      # stamped now
    topic, n = publish_once(args.kind, messages, topic=args.topic, wait_s=args.wait)
    print(f'trb-publish: sent {what} on {topic} ({n} subscriber{"s" if n != 1 else ""})')
    return 0


def main(argv=None) -> int:
    """Console entry point."""
    return run_cli('trb-publish', _main, argv, extra_errors=(PublishError, MeasurementError))


if __name__ == '__main__':
    sys.exit(main())
