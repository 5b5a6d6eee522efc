"""
``trb-identify``: the pads' state from measured passages, offline (the node's fit).

    trb-identify --params FILE.yaml --measured PASSAGES.csv [--node NAME]
                 [--fit NAME,NAME...] [--no-offset] [--max-evaluations N]
                 [--max-memory-bytes B]
                 [--json OUT.json] [--plot DIR]

PASSAGES.csv: a header row and the columns ``passage,speed_mps,component,band_hz,level_db``
(one row per passage, component and band, in any order; ``band_hz`` nominal third-octave
centres in Hz, ``level_db`` dB re 1e-6 m/s^2).  Every passage of the file is used.
``--fit``: dotted names of fastener.stiffness_n_per_m (default), fastener.slope,
fastener.loss_factor.  Prints a table, or with ``--json`` writes the estimate
(docs/measurement.md); ``--plot`` writes measured against predicted third octaves, a PNG
per passage.  Bad input: one line, exit 2.
"""
from __future__ import annotations

import json
import sys

from .common import argument_parser, run_cli
from ..host import atomic_write
from ..measurement import (check_fit_names, DEFAULT_FIT, identify_pads, MeasurementError,
                           read_passages_csv)
from ..model import check_cost, check_speeds_cost, load_parameter_file
from ..ros.settings import memory_bound, NODE_ONLY_PARAMETERS


def _parser():
    ap = argument_parser('trb-identify', __doc__)
    ap.add_argument('--params', metavar='FILE.yaml', required=True,
                    help="parameter file of the declared case (the node's file does)")
    ap.add_argument('--node', default=None, help='node name in FILE (default: its only node)')
    ap.add_argument('--measured', metavar='PASSAGES.csv', required=True,
                    help='measured third-octave levels, one row per passage, component, band '
                         "(an optional column temperature_c: the pads' degC per passage)")
    ap.add_argument('--fit', default=','.join(DEFAULT_FIT),
                    help='comma-separated parameters to fit (default: %(default)s)')
    ap.add_argument('--no-offset', action='store_true',
                    help='no excitation offset per passage: the levels are taken as absolute')
    ap.add_argument('--max-evaluations', type=int, default=100, metavar='N',
                    help='the most model evaluations of the fit (default: %(default)s)')
    ap.add_argument('--max-memory-bytes', type=int, default=None, metavar='B',
                    help='refuse before any work a fit whose estimated memory exceeds this '
                    "(default: the file's model.max_memory_bytes, else the node's default)")
    ap.add_argument('--json', metavar='OUT.json', help='write the estimate as JSON')
    ap.add_argument('--plot', metavar='DIR', help='write measured vs predicted PNGs here')
    return ap


def _main(argv):
    args = _parser().parse_args(argv)
    fit = check_fit_names(n.strip() for n in args.fit.split(',') if n.strip())
    params = load_parameter_file(args.params, args.node, ignore=NODE_ONLY_PARAMETERS)
    bound, bound_name = memory_bound(args.params, args.node, args.max_memory_bytes)
    check_cost(params, bound, bound_name=bound_name)
    passages = read_passages_csv(args.measured)
    check_speeds_cost(params, len(passages), bound, bound_name=bound_name,
                      count_name=f'{args.measured}: passages')
    estimate = identify_pads(params, passages, fit=fit, excitation_offset=not args.no_offset,
                             max_evaluations=args.max_evaluations)
    if args.json:
        atomic_write(args.json, json.dumps(estimate.to_json(), indent=1))
        print(f'wrote {args.json}', file=sys.stderr)
    else:
        print('\n'.join(estimate.report_lines()))
    if args.plot:
        from ..report.plots import plot_measured
        for path in plot_measured(estimate.per_component, args.plot, f'{args.measured}'):
            print(f'wrote {path}', file=sys.stderr)
    return 0


def main(argv=None) -> int:
    """Console entry point of ``trb-identify``."""
    return run_cli('trb-identify', _main, argv, extra_errors=(MeasurementError,))


__all__ = ['main']

if __name__ == '__main__':
    sys.exit(main())
