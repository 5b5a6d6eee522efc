"""
The inputs: messages to model inputs, each decoder beside its encoder.

``geometry_msgs/TwistStamped`` -> speed (m/s); ``diagnostic_msgs/DiagnosticArray`` ->
fastener parameter changes (with a log-log fit of Eq. (28) to a measured dynamic-stiffness
curve), a measured roughness spectrum, a measured passage; ``nav_msgs/Odometry`` -> a train
position; ``sensor_msgs/Imu`` -> a raw acceleration sample.  A decoder raises InputError (one
line) for what the model could not use.
"""
from __future__ import annotations

from dataclasses import dataclass, field
import math

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
import numpy as np

from .common import InputError, keys_once, number, numbers, short
from ...live.stamps import stamp_ns, stamp_seconds, stamp_text
from ...model import fit_fds_law, FitResult, PARAMETER_SPECS

__all__ = ['speed_from_twist', 'twist_message', 'FastenerUpdate',
           'fastener_update_from_diagnostics', 'fastener_message', 'ROUGHNESS_KEYS',
           'roughness_from_diagnostics', 'roughness_message', 'MEASURED_KEYS',
           'passage_from_diagnostics', 'measured_vibration_message', 'MAX_TRAIN_ID_CHARS',
           'position_from_odometry', 'sample_from_imu', 'odometry_message', 'INPUT_KEYS',
           'temperature_from_message', 'temperature_message', 'PAD_TEMPERATURE_RANGE_C']

#: the KeyValue keys each DiagnosticArray input reads (its decoder refuses any other)
INPUT_KEYS: dict = {}


def speed_from_twist(msg) -> float:
    """Train speed (m/s) = |twist.linear.x| of a TwistStamped; InputError if not finite."""
    v = msg.twist.linear.x
    if not math.isfinite(v):
        raise InputError(f'speed: twist.linear.x = {v} is not a finite speed in m/s')
    return abs(v)


def twist_message(speed_mps: float, stamp=None):
    """
    Build a ``TwistStamped`` carrying ``speed_mps`` (m/s) in ``twist.linear.x``.

    The encoder of :func:`speed_from_twist`.
    """
    from geometry_msgs.msg import TwistStamped
    m = TwistStamped()
    if stamp is not None:
        m.header.stamp = stamp
    m.twist.linear.x = float(speed_mps)
    return m


@dataclass(frozen=True)
class FastenerUpdate:
    """Parameter changes (``{'fastener.x': value}``) asked for by one DiagnosticArray."""

    changes: dict = field(default_factory=dict)
    fit: FitResult | None = None


_FASTENER_KEYS = ('stiffness_n_per_m', 'loss_factor', 'reference_frequency_hz', 'slope',
                  'spacing_m')

_CURVE_KEYS = ('measured_frequency_hz', 'measured_stiffness_n_per_m')


def fastener_update_from_diagnostics(msg, current_reference_frequency_hz: float
                                     ) -> FastenerUpdate:
    """
    Fastener parameter changes from a DiagnosticArray (all statuses, in order).

    Keys are the ``fastener.*`` parameter names without the prefix, or a measured curve as
    ``measured_frequency_hz`` and ``measured_stiffness_n_per_m`` (comma-separated lists),
    fitted by :func:`fit_fds_law` at the message's or the current reference frequency.
    Unknown or non-numeric keys raise InputError (nothing is applied).
    """
    changes: dict = {}
    curve: dict = {}
    for key, value in keys_once(msg, 'fastener_params'):
        if key in _FASTENER_KEYS:
            changes[f'fastener.{key}'] = number(key, value)
        elif key in _CURVE_KEYS:
            curve[key] = numbers(key, value)
        else:
            raise InputError(f"fastener_params: unknown key '{short(key)}'; allowed: "
                             + ', '.join(_FASTENER_KEYS + _CURVE_KEYS))
    fit = None
    if curve:
        missing = [k for k in _CURVE_KEYS if k not in curve]
        if missing:
            raise InputError(f'fastener_params: {missing[0]} missing; a measured curve needs '
                             'both ' + ' and '.join(_CURVE_KEYS))
        if 'fastener.stiffness_n_per_m' in changes or 'fastener.slope' in changes:
            raise InputError('fastener_params: give either stiffness_n_per_m/slope or a '
                             'measured curve, not both')
        f0 = changes.get('fastener.reference_frequency_hz', current_reference_frequency_hz)
        if f0 <= 0:
            raise InputError(f'fastener_params: reference_frequency_hz = {f0:g} must be > 0')
        try:
            fit = fit_fds_law(curve['measured_frequency_hz'],
                              curve['measured_stiffness_n_per_m'], f0)
        except ValueError as e:             # unusable points: the input's refusal
            raise InputError(str(e)) from None
        changes['fastener.stiffness_n_per_m'] = fit.stiffness_n_per_m
        changes['fastener.slope'] = fit.slope
    if not changes:
        raise InputError('fastener_params: no fastener values in the message')
    return FastenerUpdate(changes=changes, fit=fit)


def fastener_message(stamp=None, name: str = 'fastener monitor', **values) -> DiagnosticArray:
    """
    Build a ``fastener_params`` message (the encoder of the fastener decoder).

    One status whose KeyValues are ``values`` (numbers written with ``repr``, lists
    comma-separated); :func:`fastener_update_from_diagnostics` reads it back.
    """
    def text(v):
        if isinstance(v, (list, tuple, np.ndarray)):
            return ','.join(repr(float(x)) for x in v)
        return repr(v) if isinstance(v, float) else str(v)
    m = DiagnosticArray()
    if stamp is not None:
        m.header.stamp = stamp
    m.status = [DiagnosticStatus(name=name, values=[KeyValue(key=k, value=text(v))
                                                    for k, v in values.items()])]
    return m


ROUGHNESS_KEYS = {'wavelength_m': 'excitation.measured_wavelength_m',
                  'level_db': 'excitation.measured_level_db'}


def roughness_from_diagnostics(msg) -> dict:
    """
    Read the measured roughness spectrum of a ``roughness`` DiagnosticArray as parameters.

    KeyValues ``wavelength_m`` and ``level_db`` (comma-separated, equal lengths, at least
    2 points) in any status; returns ``{'excitation.measured_wavelength_m': [...],
    'excitation.measured_level_db': [...]}`` for the node to set atomically (the parameter
    check then validates ranges).  Unknown keys, a missing key, non-numbers, unequal lengths
    or fewer than 2 points raise InputError (nothing is applied).
    """
    got: dict = {}
    for key, value in keys_once(msg, 'roughness'):
        if key not in ROUGHNESS_KEYS:
            raise InputError(f"roughness: unknown key '{short(key)}'; allowed: "
                             + ', '.join(ROUGHNESS_KEYS))
        got[key] = numbers(key, value, 'roughness')
    missing = [k for k in ROUGHNESS_KEYS if k not in got]
    if missing:
        raise InputError(f'roughness: {missing[0]} missing; a roughness spectrum needs both '
                         + ' and '.join(ROUGHNESS_KEYS))
    w, lv = got['wavelength_m'], got['level_db']
    if len(w) != len(lv):
        raise InputError(f'roughness: {len(w)} wavelengths but {len(lv)} levels; allowed: one '
                         'level per wavelength')
    if len(w) < 2:
        raise InputError(f'roughness: {len(w)} point(s); a spectrum needs at least 2')
    return {ROUGHNESS_KEYS['wavelength_m']: w, ROUGHNESS_KEYS['level_db']: lv}


def roughness_message(wavelength_m, level_db, stamp=None,
                      name: str = 'roughness monitor') -> DiagnosticArray:
    """
    Build a ``roughness`` message (the encoder of :func:`roughness_from_diagnostics`).

    Wavelengths (m) and third-octave levels (dB re 1 µm) are written with ``repr``,
    comma-separated, in one status.
    """
    m = DiagnosticArray()
    if stamp is not None:
        m.header.stamp = stamp
    m.status = [DiagnosticStatus(name=name, values=[
        KeyValue(key='wavelength_m', value=','.join(repr(float(x)) for x in wavelength_m)),
        KeyValue(key='level_db', value=','.join(repr(float(x)) for x in level_db))])]
    return m


#: the KeyValues of a ``measured_vibration`` status
MEASURED_KEYS = ('band_hz', 'level_db', 'speed_mps')
#: its optional KeyValue: the pads' temperature at the passage (degC)
MEASURED_OPTIONAL_KEYS = ('temperature_c',)


def passage_from_diagnostics(msg):
    """
    Build a measured passage (:class:`trb_ros.measurement.Passage`) from ``measured_vibration``.

    One status per measured component: ``name`` the component, ``hardware_id`` the sensor,
    KeyValues ``band_hz`` and ``level_db`` (comma-separated, equal length) and ``speed_mps``
    (the same in every status), optionally ``temperature_c`` (the pads' temperature, degC; the
    same in every status that gives it; absent: the node takes its ``fastener.temperature_c``
    at the passage's arrival).  The passage's id is its stamp.  Raises InputError (one line).
    """
    from ...measurement import MeasuredSpectrum, MeasurementError, Passage
    topic = 'measured_vibration'
    if not msg.status:
        raise InputError(f'{topic}: no status; allowed: one per measured component')
    spectra, speeds, temps = [], [], []
    for st in msg.status:
        values = {}
        for kv in st.values:
            key = kv.key.strip()
            if key not in MEASURED_KEYS + MEASURED_OPTIONAL_KEYS:
                raise InputError(f"{topic}: unknown key '{short(key)}'; allowed: "
                                 + ', '.join(MEASURED_KEYS + MEASURED_OPTIONAL_KEYS))
            if key in values:
                raise InputError(f"{topic}: key '{key}' given twice in {short(st.name)}")
            values[key] = kv.value
        missing = [k for k in MEASURED_KEYS if k not in values]
        if missing:
            raise InputError(f'{topic}: {short(st.name)} has no {missing[0]}; allowed: '
                             'KeyValues ' + ', '.join(MEASURED_KEYS))
        speeds.append(number('speed_mps', values['speed_mps'], topic))
        if 'temperature_c' in values:
            temps.append(number('temperature_c', values['temperature_c'], topic))
        try:
            spectra.append(MeasuredSpectrum(
                component=st.name.strip(), sensor_id=st.hardware_id,
                band_hz=numbers('band_hz', values['band_hz'], topic),
                level_db=numbers('level_db', values['level_db'], topic)))
        except MeasurementError as e:
            raise InputError(f'{topic}: {e}') from None
    if max(speeds) != min(speeds):
        raise InputError(f'{topic}: speed_mps {min(speeds):g} and {max(speeds):g} m/s in one '
                         'passage; allowed: the same in every status')
    if temps and max(temps) != min(temps):
        raise InputError(f'{topic}: temperature_c {min(temps):g} and {max(temps):g} degC in '
                         'one passage; allowed: the same in every status')
    try:
        return Passage(passage_id=stamp_text(msg.header.stamp), speed_mps=speeds[0],
                       spectra=spectra, stamp_ns=stamp_ns(msg.header.stamp),
                       temperature_c=temps[0] if temps else None)
    except MeasurementError as e:
        raise InputError(f'{topic}: {e}') from None


def measured_vibration_message(passage, stamp=None) -> DiagnosticArray:
    """``measured_vibration`` of a :class:`trb_ros.measurement.Passage` (tools, tests)."""
    m = DiagnosticArray()
    if stamp is not None:
        m.header.stamp = stamp
    for s in passage.spectra:
        m.status.append(DiagnosticStatus(name=s.component, hardware_id=s.sensor_id, values=[
            KeyValue(key='band_hz', value=','.join(f'{b:g}' for b in s.band_hz)),
            KeyValue(key='level_db', value=','.join(repr(float(v)) for v in s.level_db)),
            KeyValue(key='speed_mps', value=repr(float(passage.speed_mps)))]
            + ([] if passage.temperature_c is None else
               [KeyValue(key='temperature_c', value=repr(float(passage.temperature_c)))])))
    return m


#: the longest train id accepted (``child_frame_id``)
MAX_TRAIN_ID_CHARS = 64


#: the pads' temperatures a pad_temperature message may carry (degC): fastener.temperature_c's
#: declared range, the value it sets
PAD_TEMPERATURE_RANGE_C = (PARAMETER_SPECS['fastener.temperature_c'].low,
                           PARAMETER_SPECS['fastener.temperature_c'].high)


def temperature_from_message(msg) -> float:
    """
    Read the pads' temperature (degC) from a ``pad_temperature`` sensor_msgs/Temperature.

    Raises InputError (one line) for a non-finite value or one outside
    :data:`PAD_TEMPERATURE_RANGE_C`.
    """
    t = float(msg.temperature)
    lo, hi = PAD_TEMPERATURE_RANGE_C
    if not math.isfinite(t) or not lo <= t <= hi:
        raise InputError(f'temperature = {t!r} degC; allowed: a finite number in '
                         f'[{lo:g}, {hi:g}] degC')
    return t


def temperature_message(temperature_c: float, stamp=None):
    """Build a ``pad_temperature`` message (the encoder of :func:`temperature_from_message`)."""
    from sensor_msgs.msg import Temperature
    m = Temperature()
    if stamp is not None:
        m.header.stamp = stamp
    m.header.frame_id = 'pads'
    m.temperature = float(temperature_c)
    return m


def position_from_odometry(msg, received_s: float):
    """
    Read a :class:`trb_ros.line.PositionReport` from ``train_position`` (nav_msgs/Odometry).

    ``pose.pose.position.x`` the leading wheelset's chainage (m), ``twist.twist.linear.x``
    the speed (m/s, the sign the direction), ``child_frame_id`` the train id.  Raises
    InputError (one line) for a non-finite number, an empty or overlong id.
    """
    from ...line import PositionReport
    x, v = msg.pose.pose.position.x, msg.twist.twist.linear.x
    for name, value in (('pose.pose.position.x', x), ('twist.twist.linear.x', v)):
        if not math.isfinite(value):
            raise InputError(f'train_position: {name} = {value!r}; allowed: a finite number')
    train = msg.child_frame_id.strip()
    if not train or len(train) > MAX_TRAIN_ID_CHARS:
        raise InputError(f'train_position: child_frame_id = {short(train)!r}; allowed: the '
                         f'train id, 1 to {MAX_TRAIN_ID_CHARS} characters')
    stamp = msg.header.stamp
    return PositionReport(train_id=train, chainage_m=float(x), speed_mps=float(v),
                          stamp_s=stamp_seconds(stamp), received_s=received_s)


def sample_from_imu(msg, component: str):
    """
    Read an :class:`trb_ros.live.acceleration.AccelerationSample` from ``acceleration/<c>``.

    ``linear_acceleration.z`` (m/s^2) timed by ``header.stamp``, the sensor its ``frame_id``.
    Raises InputError (one line) for a non-finite acceleration.
    """
    from ...live.acceleration import AccelerationSample
    a = float(msg.linear_acceleration.z)
    if not math.isfinite(a):
        raise InputError(f'linear_acceleration.z = {a!r}; allowed: a finite number (m/s^2)')
    return AccelerationSample(stamp=msg.header.stamp, t_s=stamp_seconds(msg.header.stamp),
                              z_m_s2=a, sensor=msg.header.frame_id[:MAX_TRAIN_ID_CHARS])


def odometry_message(train_id: str, chainage_m: float, speed_mps: float, stamp=None):
    """``train_position`` of one train (tools, tests, the line benchmark)."""
    from nav_msgs.msg import Odometry
    m = Odometry()
    if stamp is not None:
        m.header.stamp = stamp
    m.header.frame_id = 'line'
    m.child_frame_id = train_id
    m.pose.pose.position.x = float(chainage_m)
    m.twist.twist.linear.x = float(speed_mps)
    return m


INPUT_KEYS.update({'fastener_params': _FASTENER_KEYS + _CURVE_KEYS,
                   'roughness': tuple(ROUGHNESS_KEYS),
                   'measured_vibration': MEASURED_KEYS + MEASURED_OPTIONAL_KEYS})
