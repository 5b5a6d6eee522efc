"""PNG plots of spectra (the paper's Figs. 3-7) and band levels (matplotlib, Agg)."""
from __future__ import annotations

from pathlib import Path

import numpy as np


def _plt():
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    return plt


def plot_result(result, out_dir) -> list[Path]:
    """One PNG per component (CS and FDS overlaid, bands shaded) and a band bar chart."""
    plt = _plt()
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    f = result.frequency_hz
    edges = result.bands.edges_hz
    shades = ('#e8f0fe', '#fef7e0', '#fce8e6')
    written = []
    for c in result.components:
        fig, ax = plt.subplots(figsize=(8, 4.5), dpi=100)
        for (lo, hi), col, name in zip(zip(edges[:-1], edges[1:]), shades, result.band_names):
            ax.axvspan(lo, hi, color=col, zorder=0)
            ax.text(np.sqrt(lo * hi), 1.0, name, transform=ax.get_xaxis_transform(),
                    ha='center', va='top', fontsize=9, color='0.35')
        for m, style in zip(result.models, ('-', '--')):
            ax.plot(f, result.spectrum(m, c), style, lw=1.2, label=m)
        ax.set_xscale('log')
        ax.set_xlim(f[0], f[-1])
        ax.set_xlabel('frequency (Hz)')
        ax.set_ylabel('spectral acceleration A(f) (m/s²)')
        ax.set_title(f'{c.replace("_", " ")}: vertical acceleration spectrum')
        ax.grid(True, which='both', alpha=0.3)
        ax.legend()
        fig.tight_layout()
        path = out / f'spectrum_{c}.png'
        fig.savefig(path)
        plt.close(fig)
        written.append(path)
    fig, ax = plt.subplots(figsize=(9, 4.5), dpi=100)
    nc, nb = len(result.components), len(result.band_names)
    width = 0.8 / (2 * nb)
    x = np.arange(nc)
    for i, m in enumerate(result.models):
        for j, b in enumerate(result.band_names):
            lv = result.bands.level_db[i, :, j]
            ax.bar(x + (i * nb + j - nb + 0.5) * width, lv, width,
                   label=f'{m} {b}', color=shades[j], edgecolor=('C0', 'C1')[i],
                   hatch='' if i == 0 else '//')
    ax.set_xticks(x, [c.replace('_', ' ') for c in result.components])
    ax.set_ylabel('band level (dB re 1e-6 m/s²)')
    ax.set_title('band RMS levels, CS (plain) and FDS (hatched)')
    ax.legend(ncol=2, fontsize=8)
    ax.grid(True, axis='y', alpha=0.3)
    fig.tight_layout()
    path = out / 'band_levels.png'
    fig.savefig(path)
    plt.close(fig)
    written.append(path)
    return written
