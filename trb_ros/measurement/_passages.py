"""
Measured third-octave spectra of train passages: the data the pads are identified from.

A :class:`Passage` is what a vibration monitor reports for one train: its speed and, per
measured response (a component of :data:`trb_ros.model.COMPONENTS`), third-octave RMS levels
(dB re 1e-6 m/s², IEC 61260-1 base-10 bands, labelled by their nominal centres).  Rail and
deck sensors are taken to be at ``analysis.output_position_m``, the car body, bogie and
wheelset sensors on the reported coach (``analysis.coach``).
"""
from __future__ import annotations

import csv
import dataclasses
from dataclasses import dataclass
import io
import math

import numpy as np

from ..model import COMPONENTS, PARAMETER_SPECS, ParameterError, read_text_bounded
from ..model import ThirdOctaveBands

__all__ = ['MeasurementError', 'MeasuredSpectrum', 'Passage', 'read_passages_csv',
           'passages_from_rows', 'PASSAGE_COLUMNS', 'TEMPERATURE_COLUMN', 'MIN_BANDS',
           'match_bands', 'check_bands', 'at_temperature']

#: the columns of a passages CSV file, in any order
PASSAGE_COLUMNS = ('passage', 'speed_mps', 'component', 'band_hz', 'level_db')
#: the optional column of a passages CSV file: the pads' temperature at the passage (degC)
TEMPERATURE_COLUMN = 'temperature_c'
#: the fewest usable bands a measured spectrum may have
MIN_BANDS = 3
#: a nominal label names an exact centre within this relative distance (31.5 -> 31.62 Hz)
_LABEL_TOL = 0.03


class MeasurementError(ValueError):
    """A measurement the identification cannot use (one line names what and why)."""


#: the band levels a measured spectrum may hold (dB re 1e-6 m/s^2): 300 dB is 1e9 m/s^2, far
#: over any shock; -300 dB is 1e-21 m/s^2, the floor of a band a raw record computes as
#: numerically empty (a pure tone gives about -180 dB an octave away).  Within it a fit's
#: squared residuals stay finite; a huge finite level (1e308) would make them inf.
LEVEL_DB_RANGE = (-300.0, 300.0)


def _finite(name, values):
    a = np.asarray(values, float)
    bad = np.flatnonzero(~np.isfinite(a))
    if bad.size:
        raise MeasurementError(f'{name}[{bad[0]}] = {float(a[bad[0]])!r}; allowed: finite '
                               'numbers')
    return a


@dataclass(frozen=True, kw_only=True)
class MeasuredSpectrum:
    """
    Third-octave levels of one measured response of one passage.

    Attributes
    ----------
    component : str
        One of ``COMPONENTS`` (car_body, bogie, wheelset, rail, bridge).
    band_hz : tuple of float
        Nominal IEC 61260-1 third-octave centres (Hz), distinct.
    level_db : tuple of float
        Band RMS levels, dB re 1e-6 m/s², one per band.
    sensor_id : str
        The sensor's id (``hardware_id``), for the record only.

    """

    component: str
    band_hz: tuple
    level_db: tuple
    sensor_id: str = ''

    def __post_init__(self):
        if self.component not in COMPONENTS:
            raise MeasurementError(f'component = {self.component!r}; allowed: '
                                   + ', '.join(COMPONENTS))
        bands = tuple(float(b) for b in _finite(f'{self.component} band_hz', self.band_hz))
        levels = tuple(float(v) for v in _finite(f'{self.component} level_db', self.level_db))
        lo, hi = LEVEL_DB_RANGE
        out = [i for i, v in enumerate(levels) if not lo <= v <= hi]
        if out:
            raise MeasurementError(f'{self.component} level_db[{out[0]}] = {levels[out[0]]!r}; '
                                   f'allowed: [{lo:g}, {hi:g}] dB re 1e-6 m/s^2')
        if len(bands) != len(levels):
            raise MeasurementError(
                f'{self.component}: {len(bands)} band_hz but {len(levels)} level_db; allowed: '
                'one level per band')
        if len(bands) < MIN_BANDS:
            raise MeasurementError(f'{self.component}: {len(bands)} bands; allowed: at least '
                                   f'{MIN_BANDS}')
        if any(b <= 0 for b in bands) or len(set(bands)) != len(bands):
            raise MeasurementError(f'{self.component} band_hz = {bands}; allowed: distinct '
                                   'positive nominal centres (Hz)')
        object.__setattr__(self, 'band_hz', bands)
        object.__setattr__(self, 'level_db', levels)


@dataclass(frozen=True, kw_only=True)
class Passage:
    """
    One train passage as measured: its speed and its measured spectra.

    Attributes
    ----------
    passage_id : str
        The passage's id (a train run, a timestamp).
    speed_mps : float
        The train's speed over the section (m/s), within the model's ``speed_mps`` range.
    spectra : tuple of MeasuredSpectrum
        At most one per component.
    stamp_ns : int
        The passage's time (ns since the epoch; 0 = unknown).
    temperature_c : float or None
        The pads' temperature at the passage (°C), within ``fastener.temperature_c``'s
        range; None: not measured (the fit takes the case's ``fastener.temperature_c``).

    """

    passage_id: str
    speed_mps: float
    spectra: tuple
    stamp_ns: int = 0
    temperature_c: float | None = None

    def __post_init__(self):
        try:
            PARAMETER_SPECS['speed_mps'].check(self.speed_mps)
            if self.temperature_c is not None:
                PARAMETER_SPECS['fastener.temperature_c'].check(self.temperature_c)
        except ParameterError as e:
            raise MeasurementError(f'passage {self.passage_id}: {e}') from None
        if self.temperature_c is not None:
            object.__setattr__(self, 'temperature_c', float(self.temperature_c))
        spectra = tuple(self.spectra)
        if not spectra:
            raise MeasurementError(f'passage {self.passage_id}: no measured spectrum')
        names = [s.component for s in spectra]
        if len(set(names)) != len(names):
            raise MeasurementError(f'passage {self.passage_id}: component measured twice '
                                   f'({", ".join(names)}); allowed: one spectrum each')
        object.__setattr__(self, 'speed_mps', float(self.speed_mps))
        object.__setattr__(self, 'spectra', spectra)

    @property
    def components(self) -> tuple:
        """Give the measured components, in the order given."""
        return tuple(s.component for s in self.spectra)


def match_bands(band_hz, nominal_hz, centre_hz) -> np.ndarray:
    """
    Give the index into the model's bands of each nominal label in ``band_hz``.

    A label names the band whose nominal value (or exact centre) it equals within 3 %.
    Raises MeasurementError naming the first label outside the model's bands (the analysis
    range, ``analysis.f_min_hz``-``analysis.f_max_hz``).
    """
    nominal_hz, centre_hz = np.asarray(nominal_hz, float), np.asarray(centre_hz, float)
    out = []
    for b in band_hz:
        i = int(np.argmin(np.abs(np.log(nominal_hz / b))))
        if abs(nominal_hz[i] / b - 1) > _LABEL_TOL and abs(centre_hz[i] / b - 1) > _LABEL_TOL:
            raise MeasurementError(
                f'band_hz {b:g} Hz is not a third-octave band of the analysis range; allowed: '
                f'{nominal_hz[0]:g} to {nominal_hz[-1]:g} Hz nominal centres')
        out.append(i)
    return np.array(out, int)


def check_bands(passage: Passage, params) -> Passage:
    """
    Return ``passage`` if every band of it is a third octave of ``params``' analysis range.

    Raises MeasurementError naming the passage, the component and the first band outside
    ``analysis.f_min_hz``-``analysis.f_max_hz``.
    """
    a = params.analysis
    bands = ThirdOctaveBands.within(a.f_min_hz, a.f_max_hz)
    for s in passage.spectra:
        try:
            match_bands(s.band_hz, bands.nominal_hz, bands.centre_hz)
        except MeasurementError as e:
            raise MeasurementError(f'passage {passage.passage_id} {s.component}: {e}') from None
    return passage


def at_temperature(passage: Passage, params) -> Passage:
    """
    Return ``passage`` at its pads' temperature: its own, else ``params``' temperature now.

    The case's is its ``fastener.temperature_c``, taken when the passage has none; either is
    checked against the case's WLF law (above ``reference_temperature_c - wlf_c2``); raises
    MeasurementError naming the passage.
    """
    t = params.fastener.temperature_c if passage.temperature_c is None else passage.temperature_c
    try:
        params.replace(**{'fastener.temperature_c': t})
    except ParameterError as e:
        raise MeasurementError(f'passage {passage.passage_id}: {e}') from None
    if passage.temperature_c is None:
        passage = dataclasses.replace(passage, temperature_c=t)
    return passage


def _row_value(row, column, line, kind=float):
    text = (row.get(column) or '').strip()
    try:
        v = kind(text)
    except ValueError:
        raise MeasurementError(f'line {line}: {column} = {text!r}; allowed: a number') from None
    if kind is float and not math.isfinite(v):
        raise MeasurementError(f'line {line}: {column} = {text!r}; allowed: a finite number')
    return v


def passages_from_rows(rows) -> list:
    """
    Build passages from rows ``{passage, speed_mps, component, band_hz, level_db}``.

    An optional ``temperature_c`` (°C, :data:`TEMPERATURE_COLUMN`; empty: not measured) is
    the pads' temperature.  The rows may come in any order; a passage's speed and temperature
    must be the same on all its rows.  Passages are returned in their first appearance's
    order.  Raises MeasurementError.
    """
    table: dict = {}
    for line, row in rows:
        pid = (row.get('passage') or '').strip()
        if not pid:
            raise MeasurementError(f'line {line}: passage is empty; allowed: an id')
        speed = _row_value(row, 'speed_mps', line)
        temp = (_row_value(row, TEMPERATURE_COLUMN, line)
                if (row.get(TEMPERATURE_COLUMN) or '').strip() else None)
        comp = (row.get('component') or '').strip()
        band, level = _row_value(row, 'band_hz', line), _row_value(row, 'level_db', line)
        entry = table.setdefault(pid, {'speed': speed, 'temp': temp, 'line': line,
                                       'spectra': {}})
        if entry['speed'] != speed:
            raise MeasurementError(f'line {line}: passage {pid} speed_mps = {speed:g}, but '
                                   f'{entry["speed"]:g} on line {entry["line"]}; allowed: one '
                                   'speed per passage')
        if entry['temp'] != temp:
            raise MeasurementError(f'line {line}: passage {pid} {TEMPERATURE_COLUMN} = {temp}, '
                                   f'but {entry["temp"]} on line {entry["line"]}; allowed: one '
                                   'temperature per passage')
        bands = entry['spectra'].setdefault(comp, {})
        if band in bands:
            raise MeasurementError(f'line {line}: passage {pid} {comp} band {band:g} Hz given '
                                   'twice')
        bands[band] = level
    out = []
    for pid, e in table.items():
        spectra = []
        for comp, bands in e['spectra'].items():
            order = sorted(bands)
            try:
                spectra.append(MeasuredSpectrum(component=comp, band_hz=order,
                                                level_db=[bands[b] for b in order]))
            except MeasurementError as err:
                raise MeasurementError(f'passage {pid}: {err}') from None
        out.append(Passage(passage_id=pid, speed_mps=e['speed'], spectra=spectra,
                           temperature_c=e['temp']))
    return out


def read_passages_csv(path) -> list:
    """
    Read a passages CSV file (header ``passage,speed_mps,component,band_hz,level_db``).

    One row per passage, component and band, in any order; an optional column
    ``temperature_c`` gives the pads' temperature per passage (°C).  Raises MeasurementError (one
    line: the file, the line, what is wrong) for a file that is not such a table.
    """
    from ..model import FileFormatError
    try:
        text = read_text_bounded(path, 'passages file')
    except FileFormatError as e:
        raise MeasurementError(str(e)) from None
    reader = csv.DictReader(io.StringIO(text))
    missing = [c for c in PASSAGE_COLUMNS if c not in (reader.fieldnames or ())]
    if missing:
        raise MeasurementError(f'{path}: no column {missing[0]}; allowed: a header row with '
                               + ','.join(PASSAGE_COLUMNS))

    try:        # the file is bounded (read_text_bounded), so are its rows
        passages = passages_from_rows(enumerate(reader, start=2))
    except MeasurementError as e:
        raise MeasurementError(f'{path}: {e}') from None
    except csv.Error as e:              # a field over csv.field_size_limit(), a bad quote
        raise MeasurementError(f'{path}: line {reader.line_num}: {e}; allowed: a CSV table '
                               f'with fields of at most {csv.field_size_limit()} '
                               'characters') from None
    if not passages:
        raise MeasurementError(f'{path}: no passage; allowed: at least one row')
    return passages
