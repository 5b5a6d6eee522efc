"""
Reviewing recordings offline: what the node saw and computed (``trb-review``; no graph needed).

:func:`load_session` reads one or more MCAP files into a :class:`Session` (decoded bands,
band levels, third octaves, spectra, inputs and parameter changes); :func:`summary_text`,
:func:`band_rows` / :func:`write_csv`, :func:`plot_session` present it, and
:func:`recompute` recomputes every recorded result from the recorded inputs and parameters
with the model core and reports the largest difference.
"""
from __future__ import annotations

import csv
from dataclasses import dataclass, field
import io

import numpy as np

from . import messages as conv
from .interface import message_class, TOPICS
from ..host import atomic_write
from ..live.stamps import stamp_seconds
from ..measurement import PAD_ESTIMATE_FIELDS, PAD_PARAMETER_FIELDS
from ..model import BANDS, COMPONENTS, figure_names, MODELS, TRBModel, TRBParameters
from ..model import WEIGHTED_FIGURES
from ..recording.mcap import read_messages, RecordingError

__all__ = ['CSV_COLUMNS', 'BandsRecord', 'Session', 'load_session', 'recording_paths',
           'summary_text',
           'band_rows', 'write_csv', 'recompute', 'plot_session', 'load_sessions',
           'PAD_COLUMNS', 'write_pads', 'read_recordings', 'sessions_of', 'PASSAGE_COLUMNS',
           'write_passages']

#: the columns of ``trb-review --passages DIR``'s passages.csv: one row per passage, model
#: and component
PASSAGE_COLUMNS = (*conv.PASSAGE_KEYS, 'model', 'component', 'speed_mps',
                   *figure_names(BANDS))

#: the columns of ``trb-review --pads DIR``'s pad_estimates.csv (one row per estimate): the
#: estimate's flat schema (PAD_ESTIMATE_FIELDS); then per fitted parameter its
#: PAD_PARAMETER_FIELDS (:func:`write_pads`)
PAD_COLUMNS = ('time_s', 'stamp', 'level', *(k for k, _ in PAD_ESTIMATE_FIELDS), 'passage_ids',
               'applied', 'message')

#: the columns of ``trb-review --csv``: one row per message x model x component
CSV_COLUMNS = (['time_s', 'stamp', 'model', 'component', 'level', *conv.CASE_VALUE_KEYS,
                *figure_names(BANDS)])


@dataclass
class BandsRecord:
    """One recorded ``~/bands`` message, decoded."""

    log_time_ns: int
    stamp: str
    values: dict        # (model, component) -> {key: float}
    levels: dict        # (model, component) -> int


@dataclass
class Session:
    files: list
    t0_ns: int
    t1_ns: int
    counts: dict
    bands: list
    spectra: list               # (log_time_ns, ndarray rows x n, stamp text)
    third_octave: list          # (log_time_ns, ThirdOctaveMessage, stamp text)
    speeds: list                # speeds seen on the input topic (m/s)
    fastener_inputs: int
    parameter_snapshot: dict
    parameter_changes: list     # (log_time_ns, {name: value})
    truncated: list = field(default_factory=list)
    warnings: list = field(default_factory=list)   # damaged files, chunks and messages
    section: str = ''           # the node whose ~/bands these are (its full name)
    pad_estimates: list = field(default_factory=list)   # (log_time_ns, decoded ~/pad_estimate)
    residuals: list = field(default_factory=list)       # (log_time_ns, {component: values})
    passages: list = field(default_factory=list)        # (log_time_ns, {status name: values})


def _bands_topics(rec) -> list:
    return sorted(t for t, (ty, _) in rec.topics().items()
                  if t.endswith('/bands') and ty == TOPICS['~/bands'].type_name)


def recording_paths(paths) -> list:
    """
    Give the files ``paths`` name: a file as given, a directory's recordings in it and below.

    A directory gives the regular ``.mcap`` files of a recorder's naming
    (``<prefix>_<yyyymmddTHHMMSS>_<n>.mcap``) under it, sorted by path (never a symlink);
    RecordingError when a directory holds none.
    """
    import os
    import re
    from pathlib import Path
    own = re.compile(r'.+_\d{8}T\d{6}_\d+\.mcap')
    out = []
    for p in map(Path, paths):
        if not p.is_dir():
            out.append(p)
            continue
        found = sorted(Path(root) / f for root, _, files in os.walk(p) for f in files
                       if own.fullmatch(f) and not (Path(root) / f).is_symlink())
        if not found:
            raise RecordingError(f'{p}: no recording in it or below (files named '
                                 '<prefix>_<yyyymmddTHHMMSS>_<n>.mcap)')
        out += found
    return out


def read_recordings(paths) -> tuple:
    """
    Read the trb_spectra recordings among ``paths``; give (RecordedFiles, warnings).

    A directory stands for its recordings (:func:`recording_paths`).  A file that cannot be
    read, or holds no trb_spectra bands topic (a foreign MCAP), is skipped with a warning
    line, or raises RecordingError when it is the only one; RecordingError when no file is
    usable.
    """
    paths = recording_paths(paths)
    recs, warnings = [], []
    for p in paths:                         # a bad file is reported and the others read
        try:
            r = read_messages(p)
        except RecordingError as e:
            if len(paths) == 1:
                raise
            warnings.append(f'skipped: {e}')
            continue
        if not _bands_topics(r):
            names = sorted(r.topics())
            problem = (f'{r.path}: no trb_spectra bands topic in the recording (topics: '
                       f'{", ".join(names[:8]) or "none"})')
            if len(paths) == 1:
                raise RecordingError(problem)
            warnings.append(f'skipped: {problem}')
            continue
        recs.append(r)
    if not recs:
        raise RecordingError('no readable recording: ' + '; '.join(warnings))
    return recs, warnings


def load_sessions(paths) -> list:
    """
    Decode recordings into one :class:`Session` per section (its ``~/bands`` topic).

    A directory stands for its recordings (:func:`recording_paths`).  Files are read in
    turn: one that cannot be read, or holds no trb_spectra bands topic (a foreign MCAP), is
    skipped and named in the warnings of every session; files of
    several sections give several sessions, each in time order.  RecordingError when no
    file is usable.
    """
    return sessions_of(*read_recordings(paths))


def sessions_of(recs, warnings=()) -> list:
    """Decode recordings already read (:func:`read_recordings`) into one Session a section."""
    groups: dict = {}
    for r in recs:
        for topic in _bands_topics(r):
            groups.setdefault(topic, []).append(r)
    return [_session(group, topic, list(warnings)) for topic, group in sorted(groups.items())]


def load_session(paths) -> Session:
    """Decode the recordings of one section into a Session; RecordingError if unusable."""
    sessions = load_sessions(paths)
    if len(sessions) > 1:
        raise RecordingError(f'{len(sessions)} sections in these files ('
                             + ', '.join(s.section for s in sessions)
                             + '); load_sessions reviews each apart')
    return sessions[0]


def _session(recs, bands_topic, warnings) -> Session:
    from rclpy.serialization import deserialize_message
    for r in recs:
        warnings += [f'{r.path}: damaged {c}; its messages are left out' for c in r.corrupt]
    paths = [str(r.path) for r in recs]
    msgs = sorted((m for r in recs for m in r.messages), key=lambda m: m.log_time_ns)
    node_ns = bands_topic[:-len('/bands')]
    snapshot = next((r.parameter_snapshot() for r in recs if 'trb_parameters' in r.metadata),
                    {})
    counts, bands, spectra, octaves, speeds, changes, fast = {}, [], [], [], [], [], 0
    pads, residuals, passages = [], [], []
    cls_cache, undecodable = {}, {}
    for m in msgs:
        counts[m.topic] = counts.get(m.topic, 0) + 1
        try:
            if m.type_name not in cls_cache:
                cls_cache[m.type_name] = message_class(m.type_name)
            if m.topic == f'{node_ns}/pad_estimate':
                pads.append((m.log_time_ns, conv.pad_estimate_from_message(
                    deserialize_message(m.data, cls_cache[m.type_name]))))
            elif m.topic == f'{node_ns}/passage':
                msg = deserialize_message(m.data, cls_cache[m.type_name])
                passages.append((m.log_time_ns, {st.name: conv.status_values(st)
                                                 for st in msg.status}))
            elif m.topic == f'{node_ns}/residual':
                residuals.append((m.log_time_ns, _residual_values(
                    deserialize_message(m.data, cls_cache[m.type_name]))))
            else:
                _decode_into(m, cls_cache[m.type_name], bands_topic, node_ns, bands, spectra,
                             octaves, speeds, changes, deserialize_message)
        except Exception:                   # noqa: BLE001 - a type or record we cannot decode
            undecodable[m.topic] = undecodable.get(m.topic, 0) + 1
            continue
        if m.topic.endswith('fastener_params'):
            fast += 1
    warnings += [f'{n} message(s) on {t} do not decode; skipped' for t, n in
                 sorted(undecodable.items())]
    if not msgs:
        raise RecordingError(f'{paths[0]}: the recording holds no messages')
    return Session(files=paths, t0_ns=msgs[0].log_time_ns,
                   t1_ns=msgs[-1].log_time_ns, counts=counts, bands=bands, spectra=spectra,
                   third_octave=octaves,
                   speeds=speeds, fastener_inputs=fast, parameter_snapshot=snapshot,
                   parameter_changes=changes,
                   truncated=[(str(r.path), r.problem) for r in recs if r.truncated],
                   warnings=warnings, section=node_ns, pad_estimates=pads,
                   residuals=residuals, passages=passages)


def _residual_values(msg) -> dict:
    """``{component: {'passage': id, 'band_hz': array, 'measured_db': array, ...}}``."""
    return {comp: {**values, 'stamp_s': stamp_seconds(msg.header.stamp)}
            for comp, values in conv.residual_from_message(msg).items()}


def _decode_into(m, cls, bands_topic, node_ns, bands, spectra, octaves, speeds, changes,
                 deserialize):
    """Decode one recorded message into the session lists it belongs to."""
    if m.topic == bands_topic:
        b = conv.bands_from_message(deserialize(m.data, cls))
        bands.append(BandsRecord(m.log_time_ns, b.stamp, b.values, b.levels))
    elif m.topic == f'{node_ns}/spectra':
        sp = conv.spectra_from_message(deserialize(m.data, cls))
        spectra.append((m.log_time_ns, sp.rows(), sp.stamp))
    elif m.topic == f'{node_ns}/third_octave':
        t = conv.third_octave_from_message(deserialize(m.data, cls))
        octaves.append((m.log_time_ns, t, t.stamp))
    elif m.type_name == TOPICS['speed'].type_name:
        try:
            speeds.append(conv.speed_from_twist(deserialize(m.data, cls)))
        except conv.InputError:
            pass                        # a rejected (non-finite) speed input
    elif m.topic.endswith('fastener_params'):
        deserialize(m.data, cls)
    elif m.type_name == TOPICS['/parameter_events'].type_name:
        ev = deserialize(m.data, cls)
        if ev.node == node_ns:
            ch = {p.name: conv.parameter_value(p.value) for p in
                  list(ev.new_parameters) + list(ev.changed_parameters)}
            if ch:
                changes.append((m.log_time_ns, ch))


def summary_text(s: Session) -> str:
    out = io.StringIO()
    span = (s.t1_ns - s.t0_ns) / 1e9
    print(f'recording: {", ".join(s.files)}', file=out)
    for path, problem in s.truncated:
        print(f'  warning: {path} was not finished (cut) or its summary is damaged; read its '
              'complete chunks' + (f' ({problem})' if problem else ''), file=out)
    for w in s.warnings:
        print(f'  warning: {w}', file=out)
    print(f'time span: {span:.3f} s, {sum(s.counts.values())} messages', file=out)
    for t, n in sorted(s.counts.items()):
        print(f'  {t:<32} {n:8d}', file=out)
    if s.speeds:
        print(f'speeds seen on the input: {len(s.speeds)} messages, {min(s.speeds):.3f} - '
              f'{max(s.speeds):.3f} m/s', file=out)
    used = sorted({round(b.values[('CS', 'car_body')]['speed_mps'], 6) for b in s.bands})
    if used:
        print(f'speeds computed: {len(used)} values, {used[0]:.3f} - {used[-1]:.3f} m/s',
              file=out)
    pads = []
    for b in s.bands:
        case = conv.case_parameters(b.values[('CS', 'car_body')])
        p = tuple(case[f'fastener.{n}'] for n in ('stiffness_n_per_m', 'slope', 'loss_factor',
                                                  'reference_frequency_hz'))
        if not pads or pads[-1] != p:
            pads.append(p)
    print(f'pad parameters seen ({s.fastener_inputs} fastener messages, '
          f'{len(s.parameter_changes)} parameter changes):', file=out)
    for k0, k, eta, f0 in pads:
        print(f'  K0 = {k0:.4g} N/m, slope k = {k:.4g}, loss factor = {eta:.3g}, '
              f'f0 = {f0:g} Hz', file=out)
    geometry = []
    for b in s.bands:
        case = conv.case_parameters(b.values[('CS', 'car_body')])
        g = tuple(case.get(n) for n in ('bridge.span_m', 'fastener.spacing_m',
                                        'vehicle.coaches', 'analysis.df_hz'))
        if g[0] is not None and (not geometry or geometry[-1] != g):
            geometry.append(g)
    if geometry:
        print('geometries seen:', file=out)
        for span, spacing, coaches, df in geometry:
            print(f'  span {span:g} m, fastener spacing {spacing:g} m, {coaches:g} coach(es), '
                  f'df = {df:g} Hz', file=out)
    if s.passages:
        print(f'passages: {len(s.passages)} (train, direction, entry -> exit stamp, speeds '
              'min/mean/max m/s, complete; FDS wheelset VLz dB):', file=out)
        for _, p in s.passages:
            v = p.get(f'{conv.BAND_STATUS_PREFIX}/FDS/wheelset') or next(iter(p.values()), {})
            print(f'  {v.get("train_id", "?")} {v.get("direction", "?")} '
                  f'{v.get("entry_stamp", "?")} -> {v.get("exit_stamp", "?")}, '
                  f'{float(v.get("speed_min_mps", "nan")):.2f}/'
                  f'{float(v.get("speed_mean_mps", "nan")):.2f}/'
                  f'{float(v.get("speed_max_mps", "nan")):.2f}, '
                  f'complete {v.get("complete", "?")}; '
                  f'VLz {float(v.get("vlz_max_db", "nan")):.1f}', file=out)
    if s.pad_estimates:
        print(f'pad estimates: {len(s.pad_estimates)} (time from the start; level: K0, the '
              'datasheet stiffness, with its 90 % interval, then the dynamic stiffness at the '
              'identified frequency):', file=out)
        for ts, e in s.pad_estimates:
            print(f'  {(ts - s.t0_ns) / 1e9:8.2f} s: {e["level"]}: {e["message"]}', file=out)
    print('band RMS over time (m/s2, low/medium/high):', file=out)
    comps = ('wheelset', 'rail', 'bridge')
    head = f'{"t (s)":>8} {"V m/s":>7} {"K0 N/m":>9} ' + ' '.join(
        f'{m + " " + c:>26}' for m in MODELS for c in comps)
    print(head, file=out)
    for b in s.bands:
        v0 = b.values[('CS', 'car_body')]
        cells = []
        for m in MODELS:
            for c in comps:
                v = b.values[(m, c)]
                cell = '/'.join(format(v[x + '_rms_m_s2'], '.3g') for x in BANDS)
                cells.append(f'{cell:>26}')
        print(f'{(b.log_time_ns - s.t0_ns) / 1e9:8.2f} {v0["speed_mps"]:7.3f} '
              f'{v0["pad_stiffness_n_per_m"]:9.3g} ' + ' '.join(cells), file=out)
    if any('vlz_max_db' in v for b in s.bands for v in b.values.values()):
        print('VLz over time (vlz_max_db, dB re 1e-6 m/s2, CS/FDS):', file=out)
        print(f'{"t (s)":>8} ' + ' '.join(f'{c:>15}' for c in COMPONENTS), file=out)
        for b in s.bands:
            cells = ['/'.join(format(b.values[(m, c)].get('vlz_max_db', float('nan')), '.1f')
                              for m in MODELS) for c in COMPONENTS]
            print(f'{(b.log_time_ns - s.t0_ns) / 1e9:8.2f} ' + ' '.join(f'{x:>15}' for x in cells),
                  file=out)
    return out.getvalue().rstrip('\n')


def band_rows(s: Session):
    for b in s.bands:
        for m in MODELS:
            for c in COMPONENTS:
                v = b.values[(m, c)]
                row = {'time_s': (b.log_time_ns - s.t0_ns) / 1e9, 'stamp': b.stamp, 'model': m,
                       'component': c, 'level': b.levels[(m, c)]}
                for k in CSV_COLUMNS[5:]:
                    row[k] = v.get(k, '')       # no VLz where no band is in 1-80 Hz
                yield row


def write_csv(s: Session, path):
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=CSV_COLUMNS, lineterminator='\n')
    w.writeheader()
    for row in band_rows(s):
        w.writerow({k: (repr(v) if isinstance(v, float) else v) for k, v in row.items()})
    atomic_write(path, buf.getvalue())


def _rel(recorded, new, scale=None) -> float:
    """Return the largest relative difference; inf where either side is not finite."""
    if not (np.all(np.isfinite(recorded)) and np.all(np.isfinite(new))):
        return float('inf')                 # NaN never agrees
    d = np.abs(recorded - new) / (np.abs(new) if scale is None else scale)
    return float(np.max(d)) if np.all(np.isfinite(d)) else float('inf')


def _published_after(queue, log_time_ns, stamp=''):
    """
    Pop and return the message of the recompute whose bands were logged at ``log_time_ns``.

    ``queue`` holds (time, message, stamp text) in time order; entries before the bands are
    dropped.  The first entry at or after it belongs to the same recompute when its stamp
    equals the bands' ``stamp`` (recordings from before the stamps: when it is the next
    one); otherwise that recompute's message was not recorded (``record.spectra_period_s``)
    and None is returned, the entry staying for its own bands.
    """
    while queue and queue[0][0] < log_time_ns:
        queue.pop(0)
    if not queue or (stamp and queue[0][2] and queue[0][2] != stamp):
        return None
    return queue.pop(0)[1]


def recompute(s: Session) -> dict:
    """Recompute every recorded bands (and spectra) message; largest relative differences."""
    core_names = set(TRBParameters().to_flat())
    state = {k: v for k, v in s.parameter_snapshot.items() if k in core_names}
    if not state:
        raise RecordingError('the recording has no trb_parameters record; cannot recompute')
    changes = list(s.parameter_changes)
    model = TRBModel()
    worst_b, worst_s, worst_w, worst_t, n_s, n_t = 0.0, 0.0, 0.0, 0.0, 0, 0
    spectra, octaves = list(s.spectra), list(s.third_octave)
    for b in s.bands:
        while changes and changes[0][0] <= b.log_time_ns:
            state.update({k: v for k, v in changes.pop(0)[1].items() if k in core_names})
        state.update(conv.case_parameters(b.values[('CS', 'car_body')]))
        res = model.compute(TRBParameters.from_flat(state))
        for i, m in enumerate(MODELS):
            for j, c in enumerate(COMPONENTS):
                rec = np.array([b.values[(m, c)][f'{x}_rms_m_s2'] for x in BANDS])
                new = res.bands.rms_m_s2[i, j]
                worst_b = max(worst_b, _rel(rec, new))
                figs = res.weighted_figures(m, c)
                if set(figs) != {k for k in WEIGHTED_FIGURES if k in b.values[(m, c)]}:
                    worst_w = float('inf')      # one side has VLz and the other not
                for k, v in figs.items():
                    worst_w = max(worst_w, _rel(np.array([b.values[(m, c)][k]]), np.array([v])))
        t = _published_after(octaves, b.log_time_ns, b.stamp)
        if t is not None:
            ok = t.rms_m_s2.shape == res.third_octave.rms_m_s2.shape
            worst_t = max(worst_t, _rel(t.rms_m_s2, res.third_octave.rms_m_s2) if ok else np.inf)
            n_t += 1
        data = _published_after(spectra, b.log_time_ns, b.stamp)
        if data is not None:
            ref = conv.spectra_rows(res.frequency_hz, res.acceleration_m_s2)
            if data.shape == ref.shape:
                worst_s = max(worst_s, _rel(data, ref, scale=np.max(np.abs(ref))))
                n_s += 1
    return {'bands_messages': len(s.bands), 'spectra_messages': n_s,
            'third_octave_messages': n_t, 'max_rel_diff_band_rms': worst_b,
            'max_rel_diff_spectra': worst_s, 'max_rel_diff_vlz': worst_w,
            'max_rel_diff_third_octave': worst_t}


def plot_session(s: Session, path, at_s=None):
    """Draw band RMS over time per component and the spectra at one instant (a PNG)."""
    from ..report.plots import pyplot, save_figure
    from ..report.review_plots import clock, time_axis
    plt = pyplot()
    t = clock(b.log_time_ns / 1e9 for b in s.bands)          # UTC clock time
    fig, axes = plt.subplots(len(COMPONENTS) + 1, 1, figsize=(10, 16), dpi=90)
    for ax, c in zip(axes, COMPONENTS):
        for m, style in zip(MODELS, ('-', '--')):
            for band, col in zip(BANDS, ('C0', 'C1', 'C2')):
                y = [b.values[(m, c)][f'{band}_rms_m_s2'] for b in s.bands]
                ax.step(t, y, style, where='post', color=col, label=f'{m} {band}')
        ax.set_yscale('log')
        ax.set_ylabel(f'{c.replace("_", " ")}\nRMS (m/s²)')
        ax.grid(True, which='both', alpha=0.3)
    axes[0].legend(ncol=6, fontsize=7, loc='upper center', bbox_to_anchor=(0.5, 1.35))
    for ax in axes[:len(COMPONENTS)]:
        time_axis(ax)
    ax = axes[-1]
    if s.spectra:
        times = np.array([(ts - s.t0_ns) / 1e9 for ts, *_ in s.spectra])
        k = len(times) - 1 if at_s is None else int(np.argmin(np.abs(times - at_s)))
        data = s.spectra[k][1]
        for r, label in enumerate([f'{m}/{c}' for m in MODELS for c in COMPONENTS], start=1):
            ax.plot(data[0], data[r], '-' if label.startswith('CS') else '--', lw=1,
                    label=label)
        ax.set_xscale('log')
        ax.set_yscale('log')
        top = float(np.max(data[1:]))
        ax.set_ylim(top * 1e-6, top * 3)          # geometric-filter zeros go far below
        ax.set_xlabel('frequency (Hz)')
        ax.set_ylabel('A(f) (m/s²)')
        near = min(s.bands, key=lambda b: abs(b.log_time_ns - s.spectra[k][0]))
        v = near.values.get((MODELS[0], COMPONENTS[0]), {}).get('speed_mps', float('nan'))
        (utc,) = clock([s.spectra[k][0] / 1e9])
        ax.set_title(f'spectra at t = {times[k]:.2f} s ({utc:%Y-%m-%d %H:%M:%S} UTC, '
                     f'{v:.4g} m/s)', fontsize=10)
        ax.legend(ncol=5, fontsize=7, loc='lower left', framealpha=0.6)
        ax.grid(True, which='both', alpha=0.3)
    else:
        ax.text(0.5, 0.5, 'no spectra recorded', ha='center', transform=ax.transAxes)
    speeds = [float(v) for v in s.speeds if v == v]
    seen = f'; speeds {min(speeds):.4g}-{max(speeds):.4g} m/s' if speeds else ''
    save_figure(fig, path, f'{_case(s)}{seen}')


def write_pads(s: Session, directory) -> list:
    """
    Write the pads' trend and the measured against predicted third octaves; return the paths.

    ``pad_estimates.csv`` (:data:`PAD_COLUMNS`, then per fitted parameter its estimate,
    ``.ci90_low``, ``.ci90_high``, ``.declared``, ``.identifiable``), ``pad_trend.png`` (K at
    the identified frequency and its 90 % interval per estimate against the declared value),
    ``residuals.csv`` (one row per passage, component and band: measured, CS, FDS, fitted,
    dB) and ``residual_<passage>.png`` per passage.  RecordingError if none was recorded.
    """
    from pathlib import Path
    if not s.pad_estimates:
        raise RecordingError(f'{s.files[0]}: no ~/pad_estimate recorded (no measured passage '
                             'reached the node)')
    out = Path(directory)
    out.mkdir(parents=True, exist_ok=True)
    fitted = sorted({k[:-len('.declared')] for _, e in s.pad_estimates for k in e
                     if k.endswith('.declared')})
    cols = list(PAD_COLUMNS) + [f'{n}{x}' for n in fitted for x, _ in PAD_PARAMETER_FIELDS]
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=cols, extrasaction='ignore', lineterminator='\n')
    w.writeheader()
    for ts, e in s.pad_estimates:
        w.writerow({'time_s': (ts - s.t0_ns) / 1e9, **e})
    written = [out / 'pad_estimates.csv']
    atomic_write(written[0], buf.getvalue())
    rows = io.StringIO()
    rw = csv.writer(rows, lineterminator='\n')
    rw.writerow(['time_s', 'passage', 'component', 'band_hz', 'measured_db', 'cs_db', 'fds_db',
                 'fitted_db'])
    last, when = {}, {}
    for ts, comps in s.residuals:
        for c, v in comps.items():
            for i, b in enumerate(v['band_hz']):
                levels = [repr(float(v[k][i]))
                          for k in ('measured_db', 'cs_db', 'fds_db', 'fitted_db')]
                rw.writerow([(ts - s.t0_ns) / 1e9, v['passage'], c, f'{b:g}', *levels])
            last[v['passage']] = comps          # the latest fit's view of each passage
            when[v['passage']] = v['stamp_s']   # the passage's own time (its stamp)
    written.append(out / 'residuals.csv')
    atomic_write(written[-1], rows.getvalue())
    from ..report.review_plots import plot_pad_trend
    written.append(plot_pad_trend(
        [e for _, e in s.pad_estimates], out / 'pad_trend.png',
        title=f'{_case(s)}: pad estimates per passage',
        warn_ratio=_setting(s, 'alarm.pad_drift.warn_ratio'),
        error_ratio=_setting(s, 'alarm.pad_drift.error_ratio')))
    from ..measurement import ComponentLevels
    from ..report.plots import plot_measured
    levels = [ComponentLevels(passage_id=pid, component=c, band_hz=tuple(v['band_hz']),
                              measured_db=v['measured_db'], cs_db=v['cs_db'],
                              fds_db=v['fds_db'], fitted_db=v['fitted_db'])
              for pid, comps in last.items() for c, v in comps.items()]
    written += plot_measured(levels, out, _case(s), prefix='residual', when=when)
    return written


def _setting(s: Session, name: str):
    """Give a node setting as the recording's parameter snapshot had it, else its default."""
    from .settings import NODE_PARAMETER_SPECS
    return s.parameter_snapshot.get(name, NODE_PARAMETER_SPECS[name].default)


def _case(s: Session) -> str:
    """Give the section and its case at the recording's start, in one line (a title)."""
    p = s.parameter_snapshot
    try:
        return (f"{s.section}: pads K0 {float(p['fastener.stiffness_n_per_m']) / 1e6:.4g} "
                f"kN/mm, slope {float(p['fastener.slope']):g}, span "
                f"{float(p['bridge.span_m']):g} m (declared at the start)")
    except (KeyError, TypeError, ValueError):
        return s.section


def write_passages(s: Session, directory) -> list:
    """
    Write the section's passages: ``passages.csv`` and ``passages.png``; return the paths.

    One CSV row per passage, model and component (:data:`PASSAGE_COLUMNS`); the figure
    shows, per passage against its exit time, the FDS wheelset and bridge VLz and the
    bridge's high-band RMS (an incomplete passage as an open marker).  RecordingError when
    no ``~/passage`` was recorded.
    """
    from pathlib import Path
    if not s.passages:
        raise RecordingError(f'{s.files[0]}: no ~/passage recorded (is section.chainage_m '
                             'set, and did a train pass?)')
    out = Path(directory)
    out.mkdir(parents=True, exist_ok=True)
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=PASSAGE_COLUMNS, extrasaction='ignore',
                       lineterminator='\n')
    w.writeheader()
    for _, p in s.passages:
        for name, v in p.items():
            model, comp = name.split('/')[-2:]
            w.writerow({**v, 'model': model, 'component': comp})
    written = [out / 'passages.csv']
    atomic_write(written[0], buf.getvalue())
    from ..report.review_plots import plot_passages
    prefix = conv.BAND_STATUS_PREFIX
    rows = [(float(p[f'{prefix}/FDS/wheelset']['exit_stamp']),
             {c: p[f'{prefix}/FDS/{c}'] for c in ('wheelset', 'bridge')})
            for _, p in s.passages
            if f'{prefix}/FDS/wheelset' in p and f'{prefix}/FDS/bridge' in p]
    written.append(plot_passages(rows, out / 'passages.png',
                                 title=f'{_case(s)}: {len(s.passages)} passages',
                                 warn_vlz_db=_setting(s, 'alarm.bridge.warn_vlz_db'),
                                 error_vlz_db=_setting(s, 'alarm.bridge.error_vlz_db')))
    return written
