"""
``trb-review``: what a recording saw and computed, offline (no ROS graph needed).

    trb-review FILE.mcap|DIR [FILE.mcap|DIR ...] [--csv OUT.csv] [--plot OUT.png] [--at SECONDS]
               [--recompute] [--pads DIR] [--passages DIR] [--foxglove OUT.mcap]

Prints a summary (time span, message counts, speeds and pad parameters seen), the band
levels and the VLz over time.  ``--csv`` exports the band table with the Wk-weighted
figures (one row per bands message, model and component); ``--plot`` draws band RMS
against time for every component and model, and the
spectra at one instant (``--at`` seconds from the start, default the last); ``--recompute``
recomputes every recorded result from the recorded inputs and parameters with the model
core and reports the largest difference; ``--pads DIR`` writes the pads' trend
(pad_estimates.csv, pad_trend.png: K at the identified frequency and its interval per
passage against the declared value) and the measured against predicted third octaves
(residuals.csv, residual_<passage>.png); ``--passages DIR`` the section's train passages
(passages.csv, passages.png: each passage's figures over time); ``--foxglove OUT.mcap``
writes the recordings as ``trb-foxglove`` serves the live line (the same channels: numbers,
spectra against Hz, the line picture), a new file that Foxglove opens with the same layout
(docs/foxglove.md) and scrubs with its player.  A file that cannot be
read, or is not a trb_spectra recording, is skipped and named; files of several sections
are reviewed section by section (``--csv``/``--plot`` then write one file per section, the
section's name appended).  A directory stands for the recordings in it and below (a
node's ``trb_recordings/`` holds one directory per node).
"""
from __future__ import annotations

from pathlib import Path
import sys

from .common import argument_parser, run_cli, UsageError
from ..host import check_output
from ..recording.mcap import RecordingError
from ..ros.review import (plot_session, read_recordings, recompute, sessions_of,
                          summary_text, write_csv, write_pads, write_passages)


def _main(argv):
    ap = argument_parser('trb-review', __doc__)
    ap.add_argument('files', nargs='+', metavar='FILE.mcap|DIR')
    ap.add_argument('--csv', metavar='OUT.csv', help='export the band table')
    ap.add_argument('--plot', metavar='OUT.png', help='band RMS over time and spectra')
    ap.add_argument('--at', type=float, default=None, metavar='SECONDS',
                    help='instant of the spectra plot (s from the start; default the last)')
    ap.add_argument('--pads', metavar='DIR',
                    help="the pads' trend and measured vs predicted third octaves (CSV, PNG)")
    ap.add_argument('--passages', metavar='DIR',
                    help="the section's train passages over time (CSV, PNG)")
    ap.add_argument('--foxglove', metavar='OUT.mcap',
                    help="the recordings as trb-foxglove's channels, for Foxglove (a new file)")
    ap.add_argument('--recompute', action='store_true',
                    help='recompute the recorded results with the model core')
    args = ap.parse_args(argv)
    for option, path in (('--csv', args.csv), ('--plot', args.plot),
                         ('--foxglove', args.foxglove)):
        if path:
            check_output(path, option)
    if args.foxglove and Path(args.foxglove).exists():
        raise UsageError(f'--foxglove {args.foxglove}: the file exists; allowed: a new file '
                         '(nothing is overwritten)')
    recordings, warnings = read_recordings(args.files)
    sessions = sessions_of(recordings, warnings)
    if args.foxglove:
        from ..ros.foxglove_bridge import write_foxglove_mcap
        counts = write_foxglove_mcap(recordings, args.foxglove)
        print(f'wrote {args.foxglove}: {sum(counts.values())} messages of {len(counts)} '
              "topics as trb-foxglove's channels")
    worst = 0
    for s in sessions:
        if len(sessions) > 1:
            print(f'== section {s.section} ({len(s.files)} file(s)) ==')
        worst = max(worst, _review(s, args, _suffix(s, sessions)))
    return worst


def _suffix(s, sessions):
    """'' for one section; '_<section>' (its name, / as _) when the files hold several."""
    return '' if len(sessions) == 1 else '_' + s.section.strip('/').replace('/', '_')


def _with_suffix(path, suffix):
    p = Path(path)
    return str(p.with_name(p.stem + suffix + p.suffix)) if suffix else path


def _review(s, args, suffix) -> int:
    if not s.bands:
        raise RecordingError(f'{s.files[0]}: no bands messages recorded')
    print(summary_text(s))
    if args.csv:
        write_csv(s, _with_suffix(args.csv, suffix))
        print(f'wrote {_with_suffix(args.csv, suffix)}')
    if args.plot:
        plot_session(s, _with_suffix(args.plot, suffix), args.at)
        print(f'wrote {_with_suffix(args.plot, suffix)}')
    if args.passages:
        for path in write_passages(s, _with_suffix(args.passages, suffix)):
            print(f'wrote {path}')
    if args.pads:
        for path in write_pads(s, _with_suffix(args.pads, suffix)):
            print(f'wrote {path}')
    if args.recompute:
        r = recompute(s)
        ok = all(v < 1e-9 for k, v in r.items() if k.startswith('max_rel_diff'))
        print(f'recompute: {r["bands_messages"]} bands, {r["third_octave_messages"]} third-octave '
              f'and {r["spectra_messages"]} spectra messages; largest relative difference: band '
              f'RMS {r["max_rel_diff_band_rms"]:.3g}, VLz {r["max_rel_diff_vlz"]:.3g}, third '
              f'octaves {r["max_rel_diff_third_octave"]:.3g}, spectra '
              f'{r["max_rel_diff_spectra"]:.3g} -> ' + ('agreement' if ok else 'DISAGREEMENT'))
        return 0 if ok else 1
    return 0


def main(argv=None) -> int:
    """Console entry point."""
    return run_cli('trb-review', _main, argv, extra_errors=(RecordingError,))


if __name__ == '__main__':
    sys.exit(main())
