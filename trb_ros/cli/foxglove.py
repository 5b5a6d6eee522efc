"""
``trb-foxglove``: see the line live in Foxglove, without foxglove_bridge or a ros2 command.

    trb-foxglove [--host 127.0.0.1] [--port 8765] [--namespace /line1] [--figure vlz_max_db]
    trb-foxglove --layout OUT.json [--section /line1/bridge_017/trb_spectra]

Discovers every trb_spectra node and fleet section on the ROS graph (this ROS_DOMAIN_ID, any
process or machine) and serves their outputs as Foxglove channels (JSON numbers with units,
spectra with their frequency axis, the line as a foxglove.SceneUpdate) on a WebSocket
server of the Foxglove SDK: in the Foxglove app, "Open connection", Foxglove WebSocket,
``ws://127.0.0.1:8765`` (docs/foxglove.md, its layout in docs/foxglove/).  By default it
binds to 127.0.0.1 (this machine only); another ``--host`` is the operator's explicit choice
and is said at start-up.  Ctrl-C stops it.
"""
from __future__ import annotations

import sys

from .common import argument_parser, run_cli, UsageError

#: the most messages queued per client before the oldest is dropped (a slow client costs
#: at most this many messages of memory; docs/benchmarks.md measures it)
BACKLOG = 64


def _main(argv):
    ap = argument_parser('trb-foxglove', __doc__)
    ap.add_argument('--host', default='127.0.0.1',
                    help='address to bind (default 127.0.0.1: this machine only)')
    ap.add_argument('--port', type=int, default=8765, help='port (default 8765; 0: any free)')
    ap.add_argument('--namespace', default='/', help='only sections under this namespace')
    ap.add_argument('--figure', default='vlz_max_db',
                    help='the ~/bands figure drawn against chainage (default vlz_max_db)')
    ap.add_argument('--layout', metavar='OUT.json',
                    help='write the Foxglove layout of --section (and the line) and exit')
    ap.add_argument('--section', default='/line1/bridge_017/trb_spectra',
                    help="the section --layout shows (its node's name; default %(default)s)")
    ap.add_argument('--backlog', type=int, default=BACKLOG,
                    help=f'messages queued per client, oldest dropped first (default {BACKLOG})')
    args = ap.parse_args(argv)
    if not 0 <= args.port <= 65535:
        raise UsageError(f'--port = {args.port}; allowed: 0 to 65535')
    if not 1 <= args.backlog <= 100000:
        raise UsageError(f'--backlog = {args.backlog}; allowed: 1 to 100000')
    from ..model import figure_names
    if args.figure not in figure_names():
        raise UsageError(f'--figure = {args.figure!r}; allowed: ' + ', '.join(figure_names()))
    if not args.namespace.startswith('/'):
        raise UsageError(f'--namespace = {args.namespace!r}; allowed: an absolute name, /...')
    if args.layout:
        from ..host import atomic_write, check_output
        from ..view import line_layout
        check_output(args.layout, '--layout')
        atomic_write(args.layout, line_layout(args.section, args.figure).to_json() + '\n')
        print(f'trb-foxglove: wrote the layout of {args.section} to {args.layout}')
        return 0
    from ..ros.foxglove_bridge import serve, ServeError
    try:
        serve(host=args.host, port=args.port, namespace=args.namespace, figure=args.figure,
              backlog=args.backlog, say=lambda line: print(f'trb-foxglove: {line}', flush=True),
              warn=lambda line: print(f'trb-foxglove: warning: {line}', file=sys.stderr))
    except ServeError as e:
        raise UsageError(str(e)) from None
    return 0


def main(argv=None) -> int:
    """Console entry point."""
    return run_cli('trb-foxglove', _main, argv)


if __name__ == '__main__':
    sys.exit(main())
