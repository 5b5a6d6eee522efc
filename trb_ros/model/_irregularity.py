"""
Vertical rail irregularity as third-octave amplitudes (paper Eq. 27, model-notes §5).

Each spectrum gives, at wavelength λ = V/f, a third-octave band level
L = 20 lg(r/r₀) with r₀ = 1 µm; the spectral amplitude used as the input at
frequency f is r(f) = r₀ 10^{L/20} (m), as in the paper.  Band levels need a density:
S_r(f) = r(f)²/(0.2308 f) (m²/Hz), see :mod:`trb_ros.model._bands`.
"""
from __future__ import annotations

import numpy as np

__all__ = ['R0_M', 'roughness_level_db', 'roughness_amplitude_m']

#: Reference amplitude r₀ of Eq. (27) (m).
R0_M = 1e-6

# ISO 3095:2013 / EN 15610 limit spectrum: wavelength (cm) -> level (dB re 1 µm)
# (shared/reference/parameters.md).
_ISO3095_CM = np.array([40, 31.5, 25, 20, 16, 12.5, 10, 8, 6.3, 5, 4, 3.15, 2.5, 2, 1.6, 1.25,
                        1, 0.8, 0.63, 0.5, 0.4, 0.315])
_ISO3095_DB = np.array([17.1, 15.0, 13.0, 11.0, 9.0, 7.0, 4.9, 2.9, 0.9, -1.1, -3.2, -5.0, -5.6,
                        -6.2, -6.8, -7.4, -8.0, -8.6, -9.2, -9.8, -10.4, -11.0])


def roughness_level_db(wavelength_m, spectrum: str = 'paper_eq27'):
    """
    Third-octave irregularity level L(λ) in dB re 1 µm; λ in m.

    ``paper_eq27``: 18.45 lg λ + 27.20 for λ ≥ 0.01 m, -9.70 below (Eq. 27; extrapolated
    beyond the fit's wavelengths, as the paper does).
    ``iso3095_limit``: the ISO 3095 limit curve, linear in lg λ between its points, held
    at its end values outside 3.15 mm - 40 cm.
    """
    lam = np.asarray(wavelength_m, float)
    if spectrum == 'paper_eq27':
        lam_c = np.maximum(lam, 0.01)
        return np.where(lam >= 0.01, 18.45 * np.log10(lam_c) + 27.20, -9.70)   # Eq. (27)
    if spectrum == 'iso3095_limit':
        x = np.log10(_ISO3095_CM[::-1] / 100.0)
        return np.interp(np.log10(lam), x, _ISO3095_DB[::-1])
    raise ValueError(f"roughness = {spectrum!r} is unknown; allowed: 'paper_eq27', "
                     "'iso3095_limit'")


def roughness_amplitude_m(frequency_hz, speed_mps: float, spectrum: str = 'paper_eq27'):
    """r(f) = r₀ 10^{L(V/f)/20} (m) at frequencies f (Hz) for speed V (m/s)."""
    lam = speed_mps / np.asarray(frequency_hz, float)       # λ = V/f (the paper's 2πV/ω)
    return R0_M * 10.0 ** (roughness_level_db(lam, spectrum) / 20.0)
