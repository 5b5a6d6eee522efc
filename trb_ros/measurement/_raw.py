"""
Third-octave levels of a raw acceleration record (the ``acceleration/<component>`` path).

Method (the exact-edge PSD integral the model's own third octaves use, docs/spectra.md):

1. the samples must be evenly spaced: a step more than 1.5 times the median step is a gap,
   and the record is refused; the sample rate is 1 / the median step;
2. the mean is removed (gravity, and any offset of the sensor);
3. the one-sided PSD S(f) (m²/s⁴/Hz) is the Hann-windowed periodogram of the whole window
   (scipy.signal.periodogram, density scaling, so that Σ S df is the mean square);
4. band RMS a_i = √(Σ_k S_k Δf w_k) over the exact IEC 61260-1 edges f_m 10^(∓1/20), where
   w_k is the fraction of bin k's width [f_k - Δf/2, f_k + Δf/2] inside the band;
   L_i = 20 lg(a_i / 1e-6 m/s²) dB.

This is an ideal (brick-wall) band filter applied in the frequency domain: 0 dB inside,
half the power (-3 dB) of a tone on an exact edge, and the window's leakage (Hann side lobes,
-31 dB and falling 18 dB an octave) outside; test_measurement.py holds it to IEC 61260-1
class 1's corridor at the centre, the edges and an octave away.  A band is usable when the
window resolves it (at least :data:`MIN_BINS_PER_BAND` bins of Δf = 1/T across it) and the
sample rate is at least :data:`MIN_SAMPLES_PER_HZ` times its upper edge (the analysers'
2.56, room for an anti-aliasing filter).
"""
from __future__ import annotations

import numpy as np

from ._passages import MeasurementError, MIN_BANDS
from ..model import A_REF_M_S2

__all__ = ['window_levels', 'MIN_SAMPLES_PER_HZ', 'MIN_BINS_PER_BAND', 'GAP_FACTOR']

#: the sample rate must be at least this times a band's upper edge (Hz per Hz)
MIN_SAMPLES_PER_HZ = 2.56
#: a band needs at least this many frequency bins of the window across it
MIN_BINS_PER_BAND = 4
#: a step longer than this times the median step is a gap
GAP_FACTOR = 1.5
#: the most samples a window may hold (10 minutes at 10 kHz)
MAX_SAMPLES = 6_000_000


def window_levels(time_s, acceleration_m_s2, *, nominal_hz, lower_hz, upper_hz,
                  component: str = 'acceleration'):
    """
    Give the third-octave levels of a record, in the bands it can resolve.

    Parameters
    ----------
    time_s : (n,) array_like
        Sample times (s), increasing, evenly spaced (a gap is refused).
    acceleration_m_s2 : (n,) array_like
        Vertical acceleration (m/s²), gravity included or not (the mean is removed).
    nominal_hz, lower_hz, upper_hz : (n_band,) array_like
        The candidate bands: nominal labels and exact edges (Hz), e.g. those of the
        analysis range (``trb_ros.model`` third octaves).
    component : str
        Named in the error messages.

    Returns
    -------
    band_hz : (m,) ndarray
        The nominal centres of the usable bands (Hz).
    level_db : (m,) ndarray
        Their levels (dB re 1e-6 m/s²).

    Raises
    ------
    MeasurementError
        Unequal or non-finite arrays, times not increasing, a gap, a sample rate too low
        or a window too short for at least MIN_BANDS bands (one line: the value and the
        allowed range).

    """
    t = np.asarray(time_s, float)
    a = np.asarray(acceleration_m_s2, float)
    if t.ndim != 1 or a.shape != t.shape:
        raise MeasurementError(f'{component}: {t.size} times but {a.size} samples; allowed: '
                               'one time per sample')
    if t.size > MAX_SAMPLES:
        raise MeasurementError(f'{component}: {t.size} samples; allowed: at most {MAX_SAMPLES}')
    if t.size < 16:
        raise MeasurementError(f'{component}: {t.size} samples; allowed: at least 16')
    if not (np.all(np.isfinite(t)) and np.all(np.isfinite(a))):
        raise MeasurementError(f'{component}: non-finite time or acceleration; allowed: finite')
    dt = np.diff(t)
    if np.any(dt <= 0):
        i = int(np.flatnonzero(dt <= 0)[0])
        raise MeasurementError(f'{component}: time {t[i + 1]!r} s after {t[i]!r} s; allowed: '
                               'increasing times')
    step = float(np.median(dt))
    if np.any(dt > GAP_FACTOR * step):
        i = int(np.argmax(dt))
        raise MeasurementError(f'{component}: a gap of {dt[i]:.4g} s at t = {t[i]:.6g} s '
                               f'(the step is {step:.4g} s); allowed: steps up to '
                               f'{GAP_FACTOR:g} x the step')
    fs = 1.0 / step
    from scipy import signal            # here: a tool that never cuts windows skips it
    f, psd = signal.periodogram(a - a.mean(), fs=fs, window='hann', detrend=False,
                                scaling='density')
    df = fs / a.size
    lower, upper = np.asarray(lower_hz, float), np.asarray(upper_hz, float)
    usable = (upper * MIN_SAMPLES_PER_HZ <= fs) & (upper - lower >= MIN_BINS_PER_BAND * df)
    if np.count_nonzero(usable) < MIN_BANDS:
        raise MeasurementError(
            f'{component}: a {t[-1] - t[0]:.3g} s window at {fs:.4g} Hz resolves '
            f'{np.count_nonzero(usable)} of the bands; allowed: at least {MIN_BANDS} (a '
            f"sample rate of at least {MIN_SAMPLES_PER_HZ:g} x a band's upper edge, a window "
            f'of at least {MIN_BINS_PER_BAND:g} / its width)')
    lo_bin, hi_bin = f - df / 2, f + df / 2
    power = []
    for lo, hi in zip(lower[usable], upper[usable]):
        w = np.clip((np.minimum(hi_bin, hi) - np.maximum(lo_bin, lo)) / df, 0.0, 1.0)
        power.append(float(np.sum(psd * w) * df))
    with np.errstate(divide='ignore'):
        level = 10 * np.log10(np.asarray(power) / A_REF_M_S2 ** 2)
    return np.asarray(nominal_hz, float)[usable], level
