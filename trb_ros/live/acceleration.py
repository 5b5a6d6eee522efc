"""
Raw accelerations to measured passages: the ``acceleration/<component>`` inputs (no rclpy).

:class:`AccelerationWindows` buffers the vertical acceleration (``linear_acceleration.z``,
m/s², timed by ``header.stamp``) of each component in ``measure.acceleration`` over a
passage window, and when the window closes computes each component's third-octave levels
(:func:`trb_ros.measurement.window_levels`: mean and gravity removed, exact-edge PSD
integral, IEC 61260-1 bands of the analysis range) into one
:class:`~trb_ros.measurement.Passage`.  The window is

- ``measure.window_s`` = 0 (default): while the train speed is at or above
  ``input.min_speed_mps`` (opened by the first sample at speed, closed by the first one
  below; its speed is the mean speed over it), or
- ``measure.window_s`` > 0: consecutive windows of that length (the speed the node had at
  the window's end);

and a window that reaches ``measure.max_samples`` samples in a component is closed there.
A window whose record is unusable (a gap, a sample rate too low, too short) raises
MeasurementError when it closes: the node counts it as a rejected input.
"""
from __future__ import annotations

from dataclasses import dataclass
import math

import numpy as np

from ..measurement import MeasuredSpectrum, MeasurementError, Passage, window_levels
from ..model import ThirdOctaveBands

__all__ = ['AccelerationWindows', 'AccelerationSample']


@dataclass(frozen=True)
class AccelerationSample:
    """
    One decoded raw sample.

    Its stamp, its time ``t_s`` (s), the vertical acceleration ``z_m_s2`` (m/s^2, gravity
    included) and the sensor (``header.frame_id``).
    """

    stamp: object
    t_s: float
    z_m_s2: float
    sensor: str


class AccelerationWindows:
    """The open passage window of every measured component's raw acceleration."""

    def __init__(self, settings):
        self.components = tuple(settings.measure.acceleration)
        self.window_s = settings.measure.window_s
        self.min_speed = settings.input.min_speed_mps
        self.max_samples = settings.measure.max_samples
        self._reset()

    def _reset(self):
        self._t = {c: [] for c in self.components}
        self._a = {c: [] for c in self.components}
        self._sensor = dict.fromkeys(self.components, '')
        self._start = None          # (seconds, stamp) of the window's first sample
        self._speeds = []

    def add(self, component: str, sample: AccelerationSample, speed_mps: float,
            params) -> list:
        """
        Take one :class:`AccelerationSample`; return the passages its arrival closed.

        Each closed passage is ``(Passage, stamp)``.

        ``speed_mps`` is the node's current train speed, ``params`` its current case (the
        analysis range gives the bands).  Raises MeasurementError for a non-finite sample,
        or for a closed window that gives no usable levels.
        """
        t, a = float(sample.t_s), float(sample.z_m_s2)
        if not (math.isfinite(a) and math.isfinite(t)):
            raise MeasurementError(f'acceleration/{component}: linear_acceleration.z = {a!r}; '
                                   'allowed: a finite number (m/s^2)')
        done = []
        if self.window_s > 0:
            if self._start is not None and t >= self._start[0] + self.window_s:
                done += self._close(speed_mps, params)
        elif speed_mps < self.min_speed:
            if self._start is not None:
                done += self._close(None, params)
            return done
        if self._start is None:
            self._start = (t, sample.stamp)
        self._t[component].append(t)
        self._a[component].append(a)
        self._sensor[component] = sample.sensor
        self._speeds.append(speed_mps)
        if len(self._t[component]) >= self.max_samples:
            done += self._close(speed_mps if self.window_s > 0 else None, params)
        return done

    def _close(self, speed_mps, params) -> list:
        t_start, stamp = self._start
        speeds, series = self._speeds, [(c, self._t[c], self._a[c], self._sensor[c])
                                        for c in self.components if self._t[c]]
        self._reset()
        speed = float(np.mean(speeds)) if speed_mps is None else float(speed_mps)
        if speed < self.min_speed or not series:
            return []                   # no train over the window: nothing to compare
        bands = ThirdOctaveBands.within(params.analysis.f_min_hz, params.analysis.f_max_hz)
        spectra = []
        for c, t, a, sensor in series:
            band, level = window_levels(t, a, nominal_hz=bands.nominal_hz,
                                        lower_hz=bands.lower_hz, upper_hz=bands.upper_hz,
                                        component=f'acceleration/{c}')
            spectra.append(MeasuredSpectrum(component=c, band_hz=band, level_db=level,
                                            sensor_id=sensor))
        passage = Passage(passage_id=f'{t_start:.3f}', speed_mps=speed, spectra=spectra,
                          stamp_ns=int(round(t_start * 1e9)))
        return [(passage, stamp)]
