"""
The paper's Figs. 3-7 of a result, and the table of docs/paper.md.

The figures mark the values the paper prints; the table holds each anchor in the paper
and in one or more cases.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from .plots import pyplot, save_figure
from ..studies.calibration import ANCHORS, read_anchors

__all__ = ['FIGURES', 'plot_paper_figures', 'comparison_table']

#: Per figure: number, component, frequency range [Hz], the frequencies the paper names [Hz],
#: the ranges of its statements [(lo, hi, words)].
FIGURES = (
    (3, 'car_body', (1.0, 20.0), (1.0, 7.0), ()),
    (4, 'bogie', (1.0, 200.0), (7.0, 54.0, 61.0),
     ((24.0, 56.0, 'paper: FDS < CS'), (57.0, 120.0, 'paper: FDS > CS'))),
    (5, 'wheelset', (1.0, 200.0), (54.0, 61.0),
     ((40.0, 80.0, 'paper: peaks'), (1.0, 56.0, 'paper: FDS < CS'))),
    (6, 'rail', (1.0, 200.0), (6.6, 7.0, 54.0, 61.0),
     ((1.0, 56.0, 'paper: FDS < CS'), (56.0, 200.0, 'paper: FDS > CS'))),
    (7, 'bridge', (1.0, 200.0), (6.6, 54.0, 61.0), ()),
)


def plot_paper_figures(result, out_dir, title='') -> list:
    """Write the paper's Figs. 3-7 of ``result`` to ``out_dir``; return the paths."""
    plt = pyplot()
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    f = result.frequency_hz
    written = []
    for num, comp, (lo, hi), named, ranges in FIGURES:
        sel = (f >= lo) & (f <= hi)
        fig, ax = plt.subplots(figsize=(8, 4.2), dpi=100)
        for k, (a, b, words) in enumerate(ranges):      # a bar per statement, staggered
            y = 0.95 - 0.07 * k
            a, b = max(a, lo), min(b, hi)
            ax.annotate('', (a, y), (b, y), xycoords=ax.get_xaxis_transform(),
                        arrowprops={'arrowstyle': '|-|', 'color': '0.45', 'lw': 0.8,
                                    'shrinkA': 0, 'shrinkB': 0, 'mutation_scale': 3})
            ax.text(0.5 * (a + b), y + 0.01, words, fontsize=8, color='0.35',
                    transform=ax.get_xaxis_transform(), ha='center', va='bottom')
        for fr in named:
            ax.axvline(fr, color='0.5', ls=':', lw=0.9)
        for m, style in zip(result.models, ('-', '--')):
            ax.plot(f[sel], result.spectrum(m, comp)[sel], style, lw=1.0, label=m)
        for a in ANCHORS:
            if a.component == comp:
                ax.plot(a.frequency_hz, a.amplitude_m_s2, 'kx', ms=9, mew=2)
                dy = 4 if a.model == 'CS' else -12
                ax.annotate(f'paper {a.model}: {a.amplitude_m_s2:g} m/s² at '
                            f'{a.frequency_hz:g} Hz', (a.frequency_hz, a.amplitude_m_s2),
                            textcoords='offset points', xytext=(8, dy), fontsize=8)
        ax.set_xlim(lo, hi)
        ax.set_ylim(0, 1.3 * max(result.spectrum(m, comp)[sel].max() for m in result.models))
        ax.set_xlabel('frequency (Hz)')
        ax.set_ylabel('spectral acceleration (m/s²)')
        ax.set_title(f'Fig. {num}: {comp.replace("_", " ")}{title}')
        ax.grid(True, alpha=0.3)
        ax.legend(loc='center right')
        written.append(save_figure(fig, out / f'fig{num}_{comp}.png'))
    return written


def comparison_table(cases) -> str:
    """
    Markdown table: each anchor in the paper and in ``cases`` ({heading: SpectraResult}).

    Rows: the four printed peaks, car body and bogie first peaks, the bridge fundamental.
    """
    heads = list(cases)
    lines = ['| anchor | paper | ' + ' | '.join(heads) + ' |',
             '|---|---|' + '---|' * len(heads)]
    readings = {h: read_anchors(r) for h, r in cases.items()}
    for i, a in enumerate(ANCHORS):
        cells = [f'{rd[i].peak_m_s2:.3f} m/s² at {rd[i].peak_hz:.2f} Hz'
                 for rd in readings.values()]
        lines.append(f'| {a.model} {a.component.replace("_", " ")} peak (40-80 Hz) | '
                     f'{a.amplitude_m_s2:g} m/s² at {a.frequency_hz:g} Hz | '
                     + ' | '.join(cells) + ' |')

    def first_peak(r, comp, lo, hi):
        f = r.frequency_hz
        sel = (f >= lo) & (f <= hi)
        return f[sel][int(np.argmax(r.spectrum('CS', comp)[sel]))]
    rows = (('car body peak (1-20 Hz)', '1 Hz', lambda r: first_peak(r, 'car_body', 1, 20)),
            ('car body second peak (5-10 Hz)', '7 Hz',
             lambda r: first_peak(r, 'car_body', 5, 10)),
            ('bogie first peak (1-20 Hz)', '7 Hz', lambda r: first_peak(r, 'bogie', 1, 20)),
            ('bridge fundamental', '6.6 Hz', lambda r: r.bridge_frequencies_hz[0]))
    for name, paper, fn in rows:
        lines.append(f'| {name} | {paper} | '
                     + ' | '.join(f'{fn(r):.2f} Hz' for r in cases.values()) + ' |')
    return '\n'.join(lines)
