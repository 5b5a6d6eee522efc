"""
Every alarm rule of a section, in one place (no rclpy): band levels, pad drift, residual.

- :func:`alarm_levels`: each model x component of a result against its band RMS limits
  (m/s^2) and its VLz limit (dB), ``alarm.<component>.*``;
- :func:`pad_estimate_level`: a pad estimate against ``alarm.pad_drift.*`` (the relative
  change of the fitted stiffness) and ``alarm.residual.warn_db`` (the fit's residual, dB).

A limit of 0 is disabled.  Levels are :class:`Level`, the ``DiagnosticStatus`` byte values.
"""
from __future__ import annotations

from dataclasses import dataclass
import enum
import math
from typing import Any

import numpy as np

from ..model import COMPONENTS

__all__ = ['Level', 'Thresholds', 'thresholds', 'alarm_levels', 'pad_estimate_level',
           'estimate_warnings', 'CAR_BODY_RIGID_UP_TO_HZ']


class Level(enum.IntEnum):
    """The level of a ``diagnostic_msgs/DiagnosticStatus`` (its byte constants) as an int."""

    OK = 0
    WARN = 1
    ERROR = 2
    STALE = 3

    def byte(self) -> bytes:
        """Return the level as ``DiagnosticStatus.level`` holds it."""
        return bytes([self.value])


@dataclass(frozen=True)
class Thresholds:
    """
    Alarm limits as arrays; 0 = disabled.

    ``warn_rms``, ``error_rms``: (component, band) in m/s^2; ``warn_vlz``, ``error_vlz``:
    (component,) in dB.
    """

    warn_rms: Any
    error_rms: Any
    warn_vlz: Any
    error_vlz: Any


def thresholds(settings) -> Thresholds:
    """Return the alarm limits of a node's settings (``settings.alarm``) as arrays."""
    lim = [getattr(settings.alarm, c) for c in COMPONENTS]
    return Thresholds(warn_rms=np.array([a.warn_rms_m_s2 for a in lim], float),
                      error_rms=np.array([a.error_rms_m_s2 for a in lim], float),
                      warn_vlz=np.array([a.warn_vlz_db for a in lim], float),
                      error_vlz=np.array([a.error_vlz_db for a in lim], float))


def alarm_levels(result, limits: Thresholds):
    """
    Alarm :class:`Level` of every model x component, and one-line messages.

    ``limits``: band RMS limits (component x band, m/s^2) and VLz limits (component, dB, on
    ``vlz_max_db``); 0 disables a limit.
    """
    rms = result.bands.rms_m_s2
    weighted = result.third_octave.weighted
    levels = np.full(rms.shape[:2], Level.OK, int)
    msgs = [['OK'] * rms.shape[1] for _ in range(rms.shape[0])]

    def check(worst, value, warn, error, say):
        """Add (level, text) when ``value`` reaches a limit; ``say(kind, limit)`` words it."""
        if error > 0 and value >= error:
            worst.append((Level.ERROR, say('error', error)))
        elif warn > 0 and value >= warn:
            worst.append((Level.WARN, say('warn', warn)))
    for i, _m in enumerate(result.models):
        for j, _c in enumerate(result.components):
            worst = []
            for k, b in enumerate(result.band_names):
                r = rms[i, j, k]
                check(worst, r, limits.warn_rms[j, k], limits.error_rms[j, k],
                      lambda kind, lim: f'{b} band RMS {r:.3g} m/s2 >= {kind} {lim:.3g}')
            if weighted is not None:
                v = weighted.vlz_max_db[i, j]
                check(worst, v, limits.warn_vlz[j], limits.error_vlz[j],
                      lambda kind, lim: f'VLz {v:.1f} dB >= {kind} {lim:.1f} dB')
            if worst:
                lvl = max(w_[0] for w_ in worst)
                levels[i, j] = lvl
                msgs[i][j] = '; '.join(t for l_, t in worst if l_ == lvl)
    return levels, msgs


#: the datasheet stiffness a pad estimate's line leads with
_K0 = 'fastener.stiffness_n_per_m'


def _k0_text(estimate) -> str:
    """Give the estimate's K0 (the datasheet stiffness at f0) in words, with its interval."""
    if _K0 not in estimate.fitted:
        return f'pad K0 {estimate.declared.get(_K0, math.nan) / 1e6:.4g} kN/mm as declared ' \
               '(not fitted)' if _K0 in estimate.declared else 'pad K0 not fitted'
    k0, k0d = estimate.estimate[_K0], estimate.declared[_K0]
    lo, hi = estimate.ci90[_K0]
    if not estimate.identifiable[_K0]:
        return f'pad K0 not identifiable (declared {k0d / 1e6:.4g} kN/mm)'
    return (f'pad K0 at {estimate.reference_temperature_c:g} degC {k0 / 1e6:.4g} kN/mm (90 %: '
            f'{lo / 1e6:.4g} - {hi / 1e6:.4g}), declared {k0d / 1e6:.4g} '
            f'({100 * (k0 / k0d - 1):+.1f} %)')


#: above this (Hz) a car body's measured levels do not tell the pads: the model's car body
#: is a rigid body (bounce and pitch, docs/model.md §1) and a real one has its first bending
#: and torsion modes, equipment and seats there, none of which the model has
CAR_BODY_RIGID_UP_TO_HZ = 20.0


def estimate_warnings(estimate) -> list:
    """
    Give what makes an estimate less than its interval says, one phrase each ([] if none).

    Car-body bands above :data:`CAR_BODY_RIGID_UP_TO_HZ` used; the levels used barely see
    the pads (``sensitivity_db`` below
    :data:`~trb_ros.measurement.LOW_SENSITIVITY_DB`).
    """
    from ..measurement import LOW_SENSITIVITY_DB
    out = []
    high = sorted({b for c in estimate.per_component if c.component == 'car_body'
                   for b in c.band_hz if b > CAR_BODY_RIGID_UP_TO_HZ})
    if high:
        out.append(f'car_body bands above {CAR_BODY_RIGID_UP_TO_HZ:g} Hz used ({high[0]:g}-'
                   f"{high[-1]:g} Hz): the model's car body is rigid there, so they do not "
                   'tell the pads; leave them out')
    sens = estimate.sensitivity_db
    if math.isfinite(sens) and sens < LOW_SENSITIVITY_DB:
        out.append(f'the bands used barely see the pads (a 10 % stiffness change moves them '
                   f'{sens:.3f} dB RMS, under {LOW_SENSITIVITY_DB:g} dB)')
    return out


def pad_estimate_level(estimate, alarm):
    """
    Give the (level, one line) of a pad estimate against ``alarm.pad_drift`` and ``.residual``.

    The line leads with K0, the datasheet stiffness at the reference frequency, and its 90 %
    interval, then the dynamic stiffness at the identified frequency f* (what the drift
    alarm compares: K0 and the slope trade off in the band the data see, K(f*) does not),
    both at T_ref (temperature-compensated: a cold morning's stiff pads are healthy pads), and
    K(f*) at the newest passage's temperature when it is not T_ref.  ERROR when
    |K(f*)/K_declared(f*) - 1| reaches ``error_ratio``, WARN when it reaches ``warn_ratio``
    or the fitted residual RMS reaches ``alarm.residual.warn_db``; data that cannot see the
    pads are OK and say so (they tell nothing of the pads).
    """
    d, r = estimate.drift_ratio, estimate.residual_rms_db['fitted']
    f, k = estimate.identified_frequency_hz, estimate.stiffness_at_identified_n_per_m
    kd = estimate.declared_stiffness_at_identified_n_per_m
    text = f'{_k0_text(estimate)}; '
    if math.isnan(d):
        text += 'stiffness at the identified frequency not identifiable from these passages'
    else:
        text += (f'stiffness at the identified frequency {f:.0f} Hz {k / 1e6:.4g} kN/mm, '
                 f'declared {kd / 1e6:.4g} ({100 * (k / kd - 1):+.1f} %)')
        t, tr = estimate.temperature_c, estimate.reference_temperature_c
        if math.isfinite(t) and t != tr:
            text += (f', {estimate.stiffness_at_temperature_n_per_m / 1e6:.4g} kN/mm at the '
                     f"newest passage's {t:g} degC")
    text += f'; residual {r:.2f} dB RMS, {estimate.better_model} explains the data better'
    text += ''.join(f'; warning: {w}' for w in estimate_warnings(estimate))
    level = Level.OK
    pd, rl = alarm.pad_drift, alarm.residual
    if not math.isnan(d) and pd.error_ratio > 0 and d >= pd.error_ratio:
        level = Level.ERROR
    elif not math.isnan(d) and pd.warn_ratio > 0 and d >= pd.warn_ratio:
        level = Level.WARN
    elif rl.warn_db > 0 and r >= rl.warn_db:
        level = Level.WARN
    return level, text
