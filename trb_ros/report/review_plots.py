"""
The figures of a recording's review (``trb-review --pads``, ``--passages``), Agg PNGs.

Each shows its section and case in the title, clock time (UTC) on its time axis, and the
alarm limits as bands (WARN amber, ERROR red) where the node had them; passages are labelled
by train.  The data come decoded (dicts of the recorded KeyValues); nothing here reads a file.
"""
from __future__ import annotations

import math

from .plots import clock, pyplot, save_figure

__all__ = ['clock', 'time_axis', 'plot_pad_trend', 'plot_passages']

#: the pads' datasheet stiffness (the estimate's K0)
_K0 = 'fastener.stiffness_n_per_m'
_WARN, _ERROR = '#f5c04a', '#e8685a'


def time_axis(ax):
    """Label ``ax``'s x axis as UTC clock time (concise dates)."""
    import matplotlib.dates as mdates
    loc = mdates.AutoDateLocator()
    ax.xaxis.set_major_locator(loc)
    ax.xaxis.set_major_formatter(mdates.ConciseDateFormatter(loc))
    ax.set_xlabel('UTC')


def _ratio_bands(ax, t, declared, warn, error):
    """Shade where |value / declared - 1| reaches ``warn`` (amber) and ``error`` (red)."""
    import numpy as np
    d = np.asarray(declared, float)
    for ratio, colour, name in ((warn, _WARN, 'WARN'), (error, _ERROR, 'ERROR')):
        if ratio > 0:
            ax.fill_between(t, d * (1 + ratio), d * (1 + 3 * max(warn, error, ratio)),
                            step='post', color=colour, alpha=0.25, lw=0,
                            label=f'{name} (|drift| >= {ratio:g})')
            ax.fill_between(t, d * max(1 - 3 * max(warn, error, ratio), 0), d * (1 - ratio),
                            step='post', color=colour, alpha=0.25, lw=0)


def plot_pad_trend(estimates, path, *, title: str, warn_ratio: float, error_ratio: float):
    """
    Draw the pads' estimates against time into ``path`` (PNG); give the path.

    ``estimates``: decoded ``~/pad_estimate`` dicts (their ``stamp`` in epoch s).  Panels:
    K0 (the datasheet stiffness) with its 90 % interval against the declared value, when
    fitted; the stiffness at the identified frequency with its interval against the
    declared, over the drift alarm's WARN and ERROR bands (``warn_ratio``,
    ``error_ratio``), both at T_ref (temperature-compensated, what the alarm compares), with
    the stiffness at the newest passage's temperature beside them; the pads' temperature of
    the newest passage and the range of the passages fitted (°C), when recorded; the
    identified frequency (Hz).
    """
    import numpy as np
    plt = pyplot()
    t = clock(e['stamp'] for e in estimates)
    fitted = all(_K0 in e for e in estimates)
    warm = all(isinstance(e.get('temperature_c'), float) for e in estimates)
    rows = 2 + fitted + warm
    fig, axes = plt.subplots(rows, 1, figsize=(9, 2.6 * rows), sharex=True,
                             gridspec_kw={'height_ratios': [3] * (rows - 1 - warm) +
                                          [2] * warm + [1]})
    ref = (f" at {estimates[-1]['reference_temperature_c']:g} °C"
           if isinstance(estimates[-1].get('reference_temperature_c'), float) else '')

    def series(key, scale=1e6):
        return np.array([float(e[key]) for e in estimates]) / scale
    if fitted:
        k0 = series(_K0)
        ax = axes[0]
        ax.errorbar(t, k0, yerr=[k0 - series(f'{_K0}.ci90_low'), series(f'{_K0}.ci90_high') - k0],
                    fmt='o', color='C3', capsize=3, label='K0 identified, 90 % interval')
        ax.step(t, series(f'{_K0}.declared'), 'k--', where='post', label='K0 declared')
        ax.set_ylabel(f'K0, datasheet{ref} (kN/mm)')
        ax.legend(fontsize=7, loc='best', framealpha=0.6)
        ax.grid(True, alpha=0.3)
    ax = axes[-2 - warm]
    k = series('stiffness_at_identified_n_per_m')
    kd = series('declared_stiffness_at_identified_n_per_m')
    _ratio_bands(ax, t, kd, warn_ratio, error_ratio)
    ax.errorbar(t, k, yerr=[k - series('stiffness_at_identified_ci90_low'),
                            series('stiffness_at_identified_ci90_high') - k],
                fmt='o', color='C0', capsize=3, label='identified, 90 % interval')
    ax.step(t, kd, 'k--', where='post', label='declared')
    finite = np.concatenate([k[np.isfinite(k)], kd])
    if warm:
        kt = series('stiffness_at_temperature_n_per_m')
        ax.plot(t, kt, 'x', color='0.45', label="at the newest passage's temperature")
        finite = np.concatenate([finite, kt[np.isfinite(kt)]])
    ax.set_ylim(0.5 * finite.min(), 1.5 * finite.max())
    ax.set_ylabel(f'K at the identified f{ref}\n(kN/mm)')
    ax.legend(fontsize=7, loc='best', framealpha=0.6)
    ax.grid(True, alpha=0.3)
    if warm:
        axt = axes[-2]
        temp = series('temperature_c', 1.0)
        axt.fill_between(t, series('temperature_min_c', 1.0), series('temperature_max_c', 1.0),
                         step='mid', color='C1', alpha=0.25, label='passages fitted')
        axt.plot(t, temp, 'o-', color='C1', label='newest passage')
        axt.set_ylabel("pads' temperature (°C)")
        axt.legend(fontsize=7, loc='best', framealpha=0.6)
        axt.grid(True, alpha=0.3)
    axf = axes[-1]
    axf.plot(t, series('identified_frequency_hz', 1.0), 'o-', color='C2')
    axf.set_ylabel('identified f (Hz)')
    axf.grid(True, alpha=0.3)
    time_axis(axf)
    return save_figure(fig, path, title)


def plot_passages(rows, path, *, title: str, warn_vlz_db: float, error_vlz_db: float):
    """
    Draw each passage's figures against its exit time into ``path`` (PNG); give the path.

    ``rows``: ``(exit epoch s, {component: the FDS status's KeyValues})`` per passage.  The
    FDS wheelset and bridge VLz (an incomplete passage an open marker), each point labelled
    with its train, over the bridge VLz alarm's WARN and ERROR bands; the bridge's high-band
    RMS.
    """
    plt = pyplot()
    t = clock(x for x, _ in rows)
    fig, (ax, axr) = plt.subplots(2, 1, figsize=(9, 6), sharex=True)
    top = max((float(p[c].get('vlz_max_db', 'nan')) for _, p in rows
               for c in ('wheelset', 'bridge')), default=math.nan)
    for level, upper, colour, name in ((warn_vlz_db, error_vlz_db, _WARN, 'WARN'),
                                       (error_vlz_db, math.inf, _ERROR, 'ERROR')):
        if level > 0:
            hi = upper if upper > 0 and math.isfinite(upper) else max(top, level) + 10
            ax.axhspan(level, hi, color=colour, alpha=0.25, lw=0,
                       label=f'bridge VLz {name} (>= {level:g} dB)')
    for comp, colour in (('wheelset', 'C1'), ('bridge', 'C0')):
        for done in ('true', 'false'):
            pts = [(ti, float(p[comp].get('vlz_max_db', 'nan')))
                   for ti, (_, p) in zip(t, rows) if p[comp]['complete'] == done]
            if pts:
                ax.plot(*zip(*pts), 'o', color=colour, mfc=colour if done == 'true' else 'none',
                        label=f'{comp} ({"complete" if done == "true" else "incomplete"})')
    for ti, (_, p) in zip(t, rows):
        b = p['bridge']
        ax.annotate(b.get('train_id', ''), (ti, float(b.get('vlz_max_db', 'nan'))),
                    textcoords='offset points', xytext=(3, 4), fontsize=6, color='0.3')
    ax.set_ylabel('FDS VLz (dB re 1e-6 m/s^2)')
    ax.legend(fontsize=7, loc='best', framealpha=0.6)
    ax.grid(True, alpha=0.3)
    axr.plot(t, [float(p['bridge']['high_rms_m_s2']) for _, p in rows], 'o', color='C0')
    axr.set_ylabel('bridge high-band RMS (m/s^2)')
    axr.grid(True, alpha=0.3)
    time_axis(axr)
    return save_figure(fig, path, title)
