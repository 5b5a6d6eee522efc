"""
Band-level summaries of acceleration spectra (model-notes §5).

The acceleration PSD is S_a(f) = A(f)²/(0.2308 f) (m²/s⁴/Hz), A(f) the spectral
acceleration amplitude (m/s²) read as the RMS in a base-10 third-octave band of
relative width 0.2308.  A band's RMS is √(∫ S_a df) by the trapezoidal rule over the
grid points in [lower edge, upper edge] (edges inclusive); its peak is the largest
A(f) at those points; its level is 20 lg(rms / 1 µm/s²) dB.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ['BANDS', 'THIRD_OCTAVE_WIDTH', 'A_REF_M_S2', 'BandTable', 'band_summary']

BANDS = ('low', 'medium', 'high')
#: Relative bandwidth of a base-10 third-octave band, 10^(1/20) - 10^(-1/20).
THIRD_OCTAVE_WIDTH = 0.2308
#: Reference acceleration of the dB levels (m/s²).
A_REF_M_S2 = 1e-6


@dataclass(frozen=True)
class BandTable:
    """
    Band figures, each an array of shape ``lead + (3,)`` with the band axis last.

    Attributes
    ----------
    rms_m_s2 : RMS acceleration in the band (m/s²).
    peak_m_s2 : largest spectral amplitude A(f) in the band (m/s²).
    peak_hz : frequency of that peak (Hz).
    level_db : 20 lg(rms / 1e-6 m/s²) (dB).
    edges_hz : the 4 band edges (Hz).

    """

    rms_m_s2: np.ndarray
    peak_m_s2: np.ndarray
    peak_hz: np.ndarray
    level_db: np.ndarray
    edges_hz: tuple


def band_summary(frequency_hz, acceleration_m_s2, edges_hz, psd=None) -> BandTable:
    """
    Band RMS, peak and level of spectra ``acceleration_m_s2`` (..., n_freq) on ``frequency_hz``.

    ``psd`` is S_a = A²/(0.2308 f) when the caller has it already.  Raises ValueError when
    a band holds fewer than two grid points.
    """
    f = np.asarray(frequency_hz, float)
    A = np.asarray(acceleration_m_s2, float)
    if psd is None:
        psd = A ** 2 / (THIRD_OCTAVE_WIDTH * f)
    lead = A.shape[:-1]
    nb = len(edges_hz) - 1
    rms = np.empty(lead + (nb,))
    peak = np.empty_like(rms)
    peak_f = np.empty_like(rms)
    tol = 1e-9 * max(1.0, float(f[-1]))
    for b in range(nb):
        lo, hi = edges_hz[b], edges_hz[b + 1]
        i0 = int(np.searchsorted(f, lo - tol, side='left'))      # first f >= lo - tol
        i1 = int(np.searchsorted(f, hi + tol, side='right'))     # past the last f <= hi + tol
        if i1 - i0 < 2:
            raise ValueError(f'band [{lo:g}, {hi:g}] Hz holds {max(i1 - i0, 0)} grid points; '
                             'allowed: at least 2 (make analysis.df_hz smaller)')
        sl = slice(i0, i1)
        d = np.diff(f[sl])
        w = np.zeros(i1 - i0)                   # the trapezoidal rule as weights
        w[:-1] += d / 2
        w[1:] += d / 2
        rms[..., b] = np.sqrt(psd[..., sl] @ w)
        seg = A[..., sl]
        j = np.argmax(seg, axis=-1)
        peak[..., b] = np.take_along_axis(seg, j[..., None], axis=-1)[..., 0]
        peak_f[..., b] = f[sl][j]
    with np.errstate(divide='ignore'):
        level = 20 * np.log10(rms / A_REF_M_S2)
    return BandTable(rms_m_s2=rms, peak_m_s2=peak, peak_hz=peak_f, level_db=level,
                     edges_hz=tuple(float(e) for e in edges_hz))
