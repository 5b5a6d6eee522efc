"""
Messages to model inputs and model results to messages: every conversion of the node.

Imports message classes only (no rclpy), so it is tested without a ROS graph.

Inputs
    ``geometry_msgs/TwistStamped`` -> speed (m/s);
    ``diagnostic_msgs/DiagnosticArray`` -> fastener parameter changes (with a log-log fit
    of Eq. (28) to a measured dynamic-stiffness curve), and -> a measured roughness
    spectrum (``excitation.measured_*``), and -> a measured passage (``measured_vibration``).
Outputs
    ``~/bands`` (DiagnosticArray), ``~/band_levels``, ``~/third_octave`` and ``~/spectra``
    (Float64MultiArray); ``~/pad_estimate`` and ``~/residual`` (DiagnosticArray).

Every format is written here once, each encoder beside its decoder
(:func:`bands_message` / :func:`bands_from_message`, :func:`band_levels_message` /
:func:`band_levels_from_message`, :func:`third_octave_message` /
:func:`third_octave_from_message`, :func:`spectra_message` / :func:`spectra_from_message`,
:func:`twist_message` / :func:`speed_from_twist`, :func:`fastener_message` /
:func:`fastener_update_from_diagnostics`, :func:`roughness_message` /
:func:`roughness_from_diagnostics`, :func:`measured_vibration_message` /
:func:`passage_from_diagnostics`, :func:`pad_estimate_message` /
:func:`pad_estimate_from_message`, and :func:`parameter_value` for the
``rcl_interfaces/ParameterValue`` of recorded parameter events); review, replay, the demo
and the tests decode through these, never ad hoc.
"""
from __future__ import annotations

from dataclasses import dataclass, field
import math
import re

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
import numpy as np
from std_msgs.msg import Float64MultiArray, MultiArrayDimension, MultiArrayLayout

from .interface import BAND_STATUS_PREFIX
from ..live.alarms import alarm_levels, Level
from ..live.stamps import seconds_text, stamp_ns, stamp_seconds, stamp_text
from ..model import A_REF_M_S2

__all__ = ['InputError', 'speed_from_twist', 'twist_message', 'FastenerUpdate', 'FitResult',
           'fit_fds_law', 'fastener_update_from_diagnostics', 'fastener_message',
           'roughness_message', 'roughness_from_diagnostics', 'ROUGHNESS_KEYS',
           'bands_message', 'bands_from_message', 'BandsMessage', 'band_levels_message',
           'band_levels_from_message', 'spectra_message', 'spectra_from_message',
           'SpectraMessage', 'spectra_rows', 'third_octave_message', 'third_octave_from_message',
           'ThirdOctaveMessage', 'CASE_VALUE_KEYS', 'case_parameters',
           'health_status',
           'status_values', 'parameter_value',
           'check_stamp', 'sample_from_imu', 'BAND_STATUS_PREFIX', 'STAMP_DIM', 'MAX_INPUT_POINTS',
           'passage_from_diagnostics', 'measured_vibration_message', 'pad_estimate_message',
           'pad_estimate_from_message', 'residual_message', 'PAD_ESTIMATE_STATUS',
           'RESIDUAL_STATUS_PREFIX', 'MEASURED_KEYS', 'INPUT_KEYS', 'position_from_odometry',
           'odometry_message', 'passage_message', 'PASSAGE_KEYS', 'MAX_TRAIN_ID_CHARS']
_FASTENER_KEYS = ('stiffness_n_per_m', 'loss_factor', 'reference_frequency_hz', 'slope',
                  'spacing_m')
_CURVE_KEYS = ('measured_frequency_hz', 'measured_stiffness_n_per_m')
#: KeyValues of a ``roughness`` message and the parameters they set.
#: the KeyValue keys each DiagnosticArray input reads (its decoder refuses any other)
INPUT_KEYS: dict = {}
ROUGHNESS_KEYS = {'wavelength_m': 'excitation.measured_wavelength_m',
                  'level_db': 'excitation.measured_level_db'}


class InputError(ValueError):
    """An input message the node rejects; the message says why in one line."""


# -- inputs --------------------------------------------------------------------------------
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


def check_stamp(stamp, topic: str):
    """Raise InputError for a ``header.stamp`` whose nanosec is not in [0, 1e9)."""
    if not 0 <= stamp.nanosec < 1_000_000_000:
        raise InputError(f'{topic}: header.stamp.nanosec = {stamp.nanosec} is not a time; '
                         'allowed: [0, 1000000000)')


@dataclass(frozen=True)
class FitResult:
    """
    Least-squares fit of log K = k (log f - log f₀) + log K₀ (Eq. 28) to measured points.

    Attributes: stiffness_n_per_m (K₀ at f₀), slope (k), reference_frequency_hz (f₀),
    r_squared (of the log-log fit), rms_log10_residual, n_points.
    """

    stiffness_n_per_m: float
    slope: float
    reference_frequency_hz: float
    r_squared: float
    rms_log10_residual: float
    n_points: int


def fit_fds_law(frequency_hz, stiffness_n_per_m, reference_frequency_hz) -> FitResult:
    """Fit Eq. (28) in log-log by least squares; InputError for unusable data."""
    f = np.asarray(frequency_hz, float)
    k = np.asarray(stiffness_n_per_m, float)
    if f.shape != k.shape:
        raise InputError(f'fastener curve: {f.size} frequencies but {k.size} stiffness values')
    if f.size < 2:
        raise InputError(f'fastener curve: {f.size} point(s); a fit needs at least 2')
    if not (np.all(np.isfinite(f)) and np.all(np.isfinite(k))):
        raise InputError('fastener curve: values must be finite numbers')
    if np.any(f <= 0) or np.any(k <= 0):
        raise InputError('fastener curve: frequencies and stiffnesses must be > 0 '
                         f'(min f = {f.min():g} Hz, min K = {k.min():g} N/m)')
    x = np.log10(f) - math.log10(reference_frequency_hz)
    y = np.log10(k)
    if np.ptp(x) == 0:
        raise InputError('fastener curve: all points at one frequency; a slope needs two')
    A = np.stack([x, np.ones_like(x)], axis=1)
    (slope, intercept), *_ = np.linalg.lstsq(A, y, rcond=None)   # Eq. (28) in log-log
    res = y - A @ np.array([slope, intercept])
    ss_tot = float(np.sum((y - y.mean()) ** 2))
    r2 = 1.0 - float(np.sum(res ** 2)) / ss_tot if ss_tot > 0 else 1.0
    return FitResult(stiffness_n_per_m=float(10 ** intercept), slope=float(slope),
                     reference_frequency_hz=float(reference_frequency_hz), r_squared=r2,
                     rms_log10_residual=float(np.sqrt(np.mean(res ** 2))), n_points=int(f.size))


@dataclass(frozen=True)
class FastenerUpdate:
    """Parameter changes (``{'fastener.x': value}``) asked for by one DiagnosticArray."""

    changes: dict = field(default_factory=dict)
    fit: FitResult | None = None


#: A plain ASCII decimal number (no digit separators, no other scripts' digits).
_ASCII_NUMBER = re.compile(r'[+-]?(\d+(\.\d*)?|\.\d+)([eE][+-]?\d+)?', re.ASCII)
#: Longest number text accepted (a double has 17 significant digits).
_MAX_NUMBER_CHARS = 40


def _short(text, limit=60):
    """Echo an input's text in a refusal: one line (control characters escaped), bounded."""
    text = str(text)[:limit + 1]
    text = ''.join(ch if ch.isprintable() else repr(ch)[1:-1] for ch in text)
    return text if len(text) <= limit else text[:limit] + '...'


def _number(key, text, topic='fastener_params'):
    t = str(text).strip()
    if t.lower().lstrip('+-') in ('nan', 'inf', 'infinity'):
        raise InputError(f'{topic}: {_short(key)} = {_short(text)!r} is not a finite number')
    if len(t) > _MAX_NUMBER_CHARS or not _ASCII_NUMBER.fullmatch(t):
        raise InputError(f'{topic}: {_short(key)} = {_short(text)!r} is not a number '
                         '(allowed: a plain decimal number in ASCII digits, e.g. 4.0e+7)')
    v = float(t)
    if not math.isfinite(v):
        raise InputError(f'{topic}: {_short(key)} = {_short(text)!r} is not a finite number')
    return v


#: the most points of a list in an input message (a measured stiffness curve, a roughness
#: spectrum): more is refused in one line before any of it is parsed
MAX_INPUT_POINTS = 1024


def _numbers(key, text, topic='fastener_params'):
    text = str(text)
    n = text.count(',') + text.count(';') + 1
    if n > MAX_INPUT_POINTS:
        raise InputError(f'{topic}: {key} holds {n} values; allowed: at most '
                         f'{MAX_INPUT_POINTS}')
    parts = [p for p in text.replace(';', ',').split(',') if p.strip()]
    return [_number(key, p, topic) for p in parts]


def _keys_once(msg, topic):
    """Yield (key, value) of every KeyValue of every status; InputError for a repeated key."""
    seen = set()
    for st in msg.status:
        for kv in st.values:
            key = kv.key.strip()
            if key in seen:
                raise InputError(f"{topic}: key '{_short(key)}' given twice; each key once "
                                 'per message')
            seen.add(key)
            yield key, kv.value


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
    for key, value in _keys_once(msg, 'fastener_params'):
        if key in _FASTENER_KEYS:
            changes[f'fastener.{key}'] = _number(key, value)
        elif key in _CURVE_KEYS:
            curve[key] = _numbers(key, value)
        else:
            raise InputError(f"fastener_params: unknown key '{_short(key)}'; allowed: "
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
        fit = fit_fds_law(curve['measured_frequency_hz'], curve['measured_stiffness_n_per_m'],
                          f0)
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
    for key, value in _keys_once(msg, 'roughness'):
        if key not in ROUGHNESS_KEYS:
            raise InputError(f"roughness: unknown key '{_short(key)}'; allowed: "
                             + ', '.join(ROUGHNESS_KEYS))
        got[key] = _numbers(key, value, 'roughness')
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


# -- outputs -------------------------------------------------------------------------------
def _kv(key, value):
    if isinstance(value, float):
        return KeyValue(key=key, value=repr(value))
    return KeyValue(key=key, value=str(value))


#: The case parameters each ``~/bands`` status carries after its figures: the value's key
#: -> the dotted model parameter it is (in this order).
CASE_VALUE_KEYS = {'speed_mps': 'speed_mps',
                   'pad_stiffness_n_per_m': 'fastener.stiffness_n_per_m',
                   'pad_slope': 'fastener.slope',
                   'pad_loss_factor': 'fastener.loss_factor',
                   'pad_reference_frequency_hz': 'fastener.reference_frequency_hz',
                   # the geometry a result belongs to, so that a consumer can tell it apart
                   'span_m': 'bridge.span_m',
                   'fastener_spacing_m': 'fastener.spacing_m',
                   'coaches': 'vehicle.coaches',
                   'f_min_hz': 'analysis.f_min_hz',
                   'f_max_hz': 'analysis.f_max_hz',
                   'df_hz': 'analysis.df_hz'}


def bands_message(result, *, stamp, section_id: str, limits) -> DiagnosticArray:
    """
    ``~/bands``: one status per model × component, named ``trb_spectra/<model>/<comp>``.

    Values: the figures (:func:`trb_ros.model.figure_names`), the speed and the pad
    parameters (:data:`CASE_VALUE_KEYS`) and ``pad_model``.  ``limits``:
    :class:`trb_ros.live.alarms.Thresholds`.
    """
    flat = result.parameters.to_flat()
    case = [_kv(key, float(flat[name])) for key, name in CASE_VALUE_KEYS.items()]
    levels, msgs = alarm_levels(result, limits)
    arr = DiagnosticArray()
    arr.header.stamp = stamp
    for i, m in enumerate(result.models):
        for j, c in enumerate(result.components):
            st = DiagnosticStatus()
            st.level = Level(int(levels[i, j])).byte()
            st.name = f'{BAND_STATUS_PREFIX}/{m}/{c}'
            st.hardware_id = section_id
            st.message = msgs[i][j]
            vals = [_kv(k, v) for k, v in result.figures(m, c).items()]
            vals += case + [_kv('pad_model', m)]
            st.values = vals
            arr.status.append(st)
    return arr


#: Values of a ``~/bands`` status that are text, not numbers.
_TEXT_VALUES = ('pad_model',)


@dataclass(frozen=True)
class BandsMessage:
    """
    A decoded ``~/bands`` message.

    Attributes
    ----------
    stamp : str
        ``header.stamp`` as ``sec.nanosec``.
    values : dict
        ``{(model, component): {key: float}}`` (``pad_model`` stays text).
    levels, messages : dict
        ``{(model, component): int}`` (0 OK, 1 WARN, 2 ERROR) and the one-line messages.
    hardware_id : str
        The section id.

    """

    stamp: str
    values: dict
    levels: dict
    messages: dict
    hardware_id: str

    def band(self, model: str, component: str, band: str, quantity: str = 'rms_m_s2'):
        """Return one band figure (m/s^2 for the RMS), e.g. of CS, wheelset, high."""
        return self.values[(model, component)][f'{band}_{quantity}']


def case_parameters(values) -> dict:
    """
    Return ``{dotted parameter: value}`` of the case one decoded ``~/bands`` status names.

    Keys a status does not carry are left out (recordings made before the geometry keys
    were added carry the speed and the pads only).
    """
    return {name: values[key] for key, name in CASE_VALUE_KEYS.items() if key in values}


def bands_from_message(msg) -> BandsMessage:
    """
    Decode a ``~/bands`` DiagnosticArray (the inverse of :func:`bands_message`).

    Statuses not named ``<prefix>/<model>/<component>`` are skipped.
    """
    values, levels, texts, hw = {}, {}, {}, ''
    for st in msg.status:
        parts = st.name.split('/')
        if len(parts) != 3:
            continue
        key = (parts[1], parts[2])
        values[key] = {kv.key: (kv.value if kv.key in _TEXT_VALUES else float(kv.value))
                       for kv in st.values}
        levels[key] = st.level[0] if isinstance(st.level, (bytes, bytearray)) else int(st.level)
        texts[key] = st.message
        hw = st.hardware_id
    return BandsMessage(stamp=stamp_text(msg.header.stamp), values=values, levels=levels,
                        messages=texts, hardware_id=hw)


#: Name of the trailing size-1 dimension whose label carries the recompute's stamp.
STAMP_DIM = 'stamp'


def _layout(dims, stamp=None):
    """
    Build the layout of C-order dims [(label, size)], strides per std_msgs convention.

    With ``stamp`` (a ``builtin_interfaces/Time``) a trailing dimension of size 1 labelled
    ``stamp:<sec>.<nanosec>`` carries it: Float64MultiArray has no header, and this is the
    stamp of the ``~/bands`` message of the same recompute.
    """
    if stamp is not None:
        dims = [*dims, (f'{STAMP_DIM}:{stamp_text(stamp)}', 1)]
    layout = MultiArrayLayout()
    sizes = [s for _, s in dims]
    for k, (label, size) in enumerate(dims):
        layout.dim.append(MultiArrayDimension(label=label, size=size,
                                              stride=int(np.prod(sizes[k:]))))
    layout.data_offset = 0
    return layout


def band_levels_message(result, stamp=None) -> Float64MultiArray:
    """
    ``~/band_levels``: band RMS (m/s²), 3-D model × component × band, labelled dims.

    Dimension labels: ``model:CS,FDS``, ``component:car_body,...``, ``band:low,medium,high``
    (and ``stamp:<sec>.<nanosec>``, size 1, with ``stamp``); element [i, j, k] is at
    ``i*15 + j*3 + k``.
    """
    msg = Float64MultiArray()
    msg.layout = _layout([('model:' + ','.join(result.models), len(result.models)),
                          ('component:' + ','.join(result.components), len(result.components)),
                          ('band:' + ','.join(result.band_names), len(result.band_names))],
                         stamp)
    msg.data = result.bands.rms_m_s2.astype(float).ravel().tolist()
    return msg


def _labelled_dims(msg):
    """
    [(label name, [entries]), ...], sizes and stamp text of a labelled Float64MultiArray.

    A trailing ``stamp:`` dimension of size 1 is taken off the dims and sizes; its text
    (``sec.nanosec``) is returned, '' when there is none.
    """
    out = []
    for d in msg.layout.dim:
        name, _, entries = d.label.partition(':')
        out.append((name, entries.split(',') if entries else []))
    sizes = [int(d.size) for d in msg.layout.dim]
    stamp = ''
    if out and out[-1][0] == STAMP_DIM and sizes[-1] == 1:
        stamp = ','.join(out.pop()[1])
        sizes.pop()
    return out, sizes, stamp


def band_levels_from_message(msg):
    """
    Decode ``~/band_levels`` into ``(labels, rms)``.

    ``labels`` is ``{'model': [...], 'component': [...], 'band': [...]}`` (and
    ``'stamp': 'sec.nanosec'`` when the message carries one), ``rms`` the array
    (model, component, band) in m/s^2.
    """
    dims, sizes, stamp = _labelled_dims(msg)
    labels = dict(dims)
    if stamp:
        labels[STAMP_DIM] = stamp
    return (labels, np.asarray(msg.data, float)[msg.layout.data_offset:].reshape(sizes))


def third_octave_message(result, stamp=None) -> Float64MultiArray:
    """
    ``~/third_octave``: third-octave band RMS (m/s²), 3-D model × component × band.

    Dimension labels: ``model:CS,FDS``, ``component:car_body,...`` and
    ``band_hz:1.25,1.6,...,160`` (the nominal IEC 61260-1 labels of the bands in the
    analysis range); element [i, j, k] is at ``i*5*n + j*n + k``.  The level of a band is
    20 lg(RMS / 1e-6 m/s²) dB.
    """
    t = result.third_octave
    msg = Float64MultiArray()
    msg.layout = _layout([('model:' + ','.join(result.models), len(result.models)),
                          ('component:' + ','.join(result.components), len(result.components)),
                          ('band_hz:' + ','.join(f'{v:g}' for v in t.nominal_hz),
                           len(t.nominal_hz))], stamp)
    msg.data = t.rms_m_s2.astype(float).ravel().tolist()
    return msg


@dataclass(frozen=True)
class ThirdOctaveMessage:
    """
    A decoded ``~/third_octave`` message.

    ``nominal_hz`` (n_band,), ``rms_m_s2`` (model, component, band) in m/s^2,
    ``level_db`` (dB re 1e-6 m/s^2), and the axis names ``models``, ``components``.
    """

    nominal_hz: np.ndarray
    rms_m_s2: np.ndarray
    models: tuple
    components: tuple
    stamp: str = ''

    @property
    def level_db(self) -> np.ndarray:
        """Return 20 lg(rms / 1e-6 m/s^2) (dB)."""
        with np.errstate(divide='ignore'):
            return 20 * np.log10(self.rms_m_s2 / A_REF_M_S2)


def third_octave_from_message(msg) -> ThirdOctaveMessage:
    """Decode ``~/third_octave`` (the inverse of :func:`third_octave_message`)."""
    dims, sizes, stamp = _labelled_dims(msg)
    d = dict(dims)
    data = np.asarray(msg.data, float)[msg.layout.data_offset:].reshape(sizes)
    return ThirdOctaveMessage(nominal_hz=np.array([float(x) for x in d['band_hz']]),
                              rms_m_s2=data, models=tuple(d['model']),
                              components=tuple(d['component']), stamp=stamp)


def spectra_rows(frequency_hz, acceleration_m_s2) -> np.ndarray:
    """Return the 2-D data of ``~/spectra``: the frequency row, then one per model x component."""
    f = np.asarray(frequency_hz)
    return np.concatenate([f[None, :], np.asarray(acceleration_m_s2).reshape(-1, f.size)])


def spectra_message(result, stamp=None) -> Float64MultiArray:
    """
    Build ``~/spectra``: 2-D, row 0 the frequency axis (Hz), then A(f) per row.

    One row per model × component (A(f) in m/s²), ordered CS/car_body, CS/bogie, ...,
    FDS/bridge.

    Dimension labels: ``row:frequency_hz,CS/car_body_m_s2,...`` and ``frequency`` (and
    ``stamp:<sec>.<nanosec>``, size 1, with ``stamp``).
    """
    rows = ['frequency_hz'] + [f'{m}/{c}_m_s2' for m in result.models
                               for c in result.components]
    data = spectra_rows(result.frequency_hz, result.acceleration_m_s2)
    msg = Float64MultiArray()
    msg.layout = _layout([('row:' + ','.join(rows), data.shape[0]),
                          ('frequency', data.shape[1])], stamp)
    msg.data = data.ravel().tolist()
    return msg


@dataclass(frozen=True)
class SpectraMessage:
    """
    A decoded ``~/spectra`` message.

    ``frequency_hz`` (n,), ``acceleration_m_s2`` (model, component, n) in m/s^2, and the
    axis names ``models`` and ``components``.
    """

    frequency_hz: np.ndarray
    acceleration_m_s2: np.ndarray
    models: tuple
    components: tuple
    stamp: str = ''

    def rows(self) -> np.ndarray:
        """Return the message's 2-D data: the frequency row, then one per model x component."""
        return spectra_rows(self.frequency_hz, self.acceleration_m_s2)


def spectra_from_message(msg) -> SpectraMessage:
    """Decode ``~/spectra`` (the inverse of :func:`spectra_message`)."""
    dims, (rows, cols), stamp = _labelled_dims(msg)
    labels = dims[0][1][1:]
    models = tuple(dict.fromkeys(lb.split('/')[0] for lb in labels))
    comps = tuple(dict.fromkeys(lb.split('/')[1][:-len('_m_s2')] for lb in labels))
    data = np.asarray(msg.data, float).reshape(rows, cols)
    return SpectraMessage(frequency_hz=data[0], acceleration_m_s2=data[1:].reshape(
        len(models), len(comps), cols), models=models, components=comps, stamp=stamp)


def health_status(*, name: str, section_id: str, level: Level, message: str,
                  values: dict) -> DiagnosticStatus:
    """Build one status of the node's own health, for ``/diagnostics``."""
    st = DiagnosticStatus()
    st.level = Level(level).byte()
    st.name = name
    st.hardware_id = section_id
    st.message = message
    st.values = [_kv(k, v) for k, v in values.items()]
    return st


def status_values(status) -> dict:
    """``{key: value}`` (text) of a DiagnosticStatus."""
    return {kv.key: kv.value for kv in status.values}


def parameter_value(value):
    """Plain Python value of an ``rcl_interfaces/ParameterValue`` (None when not set)."""
    from rcl_interfaces.msg import ParameterType as T
    fields = {T.PARAMETER_BOOL: 'bool_value', T.PARAMETER_INTEGER: 'integer_value',
              T.PARAMETER_DOUBLE: 'double_value', T.PARAMETER_STRING: 'string_value',
              T.PARAMETER_BYTE_ARRAY: 'byte_array_value',
              T.PARAMETER_BOOL_ARRAY: 'bool_array_value',
              T.PARAMETER_INTEGER_ARRAY: 'integer_array_value',
              T.PARAMETER_DOUBLE_ARRAY: 'double_array_value',
              T.PARAMETER_STRING_ARRAY: 'string_array_value'}
    name = fields.get(value.type)
    if name is None:
        return None
    v = getattr(value, name)
    return v if value.type <= T.PARAMETER_STRING else list(v)


# -- measured vibration and the pads' state (issue 22) ----------------------------------------
#: the KeyValues of a ``measured_vibration`` status
MEASURED_KEYS = ('band_hz', 'level_db', 'speed_mps')
INPUT_KEYS.update({'fastener_params': _FASTENER_KEYS + _CURVE_KEYS,
                   'roughness': tuple(ROUGHNESS_KEYS), 'measured_vibration': MEASURED_KEYS})


def passage_from_diagnostics(msg):
    """
    Build a measured passage (:class:`trb_ros.measurement.Passage`) from ``measured_vibration``.

    One status per measured component: ``name`` the component, ``hardware_id`` the sensor,
    KeyValues ``band_hz`` and ``level_db`` (comma-separated, equal length) and ``speed_mps``
    (the same in every status).  The passage's id is its stamp.  Raises InputError (one line).
    """
    from ..measurement import MeasuredSpectrum, MeasurementError, Passage
    topic = 'measured_vibration'
    if not msg.status:
        raise InputError(f'{topic}: no status; allowed: one per measured component')
    spectra, speeds = [], []
    for st in msg.status:
        values = {}
        for kv in st.values:
            key = kv.key.strip()
            if key not in MEASURED_KEYS:
                raise InputError(f"{topic}: unknown key '{_short(key)}'; allowed: "
                                 + ', '.join(MEASURED_KEYS))
            if key in values:
                raise InputError(f"{topic}: key '{key}' given twice in {_short(st.name)}")
            values[key] = kv.value
        missing = [k for k in MEASURED_KEYS if k not in values]
        if missing:
            raise InputError(f'{topic}: {_short(st.name)} has no {missing[0]}; allowed: '
                             'KeyValues ' + ', '.join(MEASURED_KEYS))
        speeds.append(_number('speed_mps', values['speed_mps'], topic))
        try:
            spectra.append(MeasuredSpectrum(
                component=st.name.strip(), sensor_id=st.hardware_id,
                band_hz=_numbers('band_hz', values['band_hz'], topic),
                level_db=_numbers('level_db', values['level_db'], topic)))
        except MeasurementError as e:
            raise InputError(f'{topic}: {e}') from None
    if max(speeds) != min(speeds):
        raise InputError(f'{topic}: speed_mps {min(speeds):g} and {max(speeds):g} m/s in one '
                         'passage; allowed: the same in every status')
    try:
        return Passage(passage_id=stamp_text(msg.header.stamp), speed_mps=speeds[0],
                       spectra=spectra, stamp_ns=stamp_ns(msg.header.stamp))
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
            KeyValue(key='speed_mps', value=repr(float(passage.speed_mps)))]))
    return m


#: the name of the ``~/pad_estimate`` status
PAD_ESTIMATE_STATUS = f'{BAND_STATUS_PREFIX}/pad_estimate'


def _csv(values, fmt=repr):
    return ','.join(fmt(float(v)) for v in values)


def pad_estimate_message(estimate, *, stamp, section_id: str, level, message: str,
                         passage_ids=(), applied: bool = False) -> DiagnosticArray:
    """
    ``~/pad_estimate``: one status, the :class:`trb_ros.measurement.PadEstimate`.

    Values: per fitted parameter ``<name>`` (the estimate), ``<name>.ci90_low``,
    ``<name>.ci90_high``, ``<name>.declared``, ``<name>.identifiable``; then
    ``identified_frequency_hz``, ``stiffness_at_identified_n_per_m`` with
    ``stiffness_at_identified_ci90_low``/``_high``, ``declared_stiffness_at_identified_n_per_m``,
    ``drift_ratio``, ``correlation.<a>|<b>``, ``residual_rms_<declared|fitted|cs|fds>_db``,
    ``better_model``, ``passages``, ``passage_ids``, ``bands``, ``band_hz``, ``levels``,
    ``evaluations``, ``compute_s``, ``converged``, ``applied``.
    """
    e = estimate
    vals = []
    for n in e.fitted:
        lo, hi = e.ci90[n]
        vals += [_kv(n, float(e.estimate[n])), _kv(f'{n}.ci90_low', float(lo)),
                 _kv(f'{n}.ci90_high', float(hi)), _kv(f'{n}.declared', float(e.declared[n])),
                 _kv(f'{n}.identifiable', 'true' if e.identifiable[n] else 'false')]
    lo, hi = e.stiffness_at_identified_ci90
    vals += [_kv('identified_frequency_hz', float(e.identified_frequency_hz)),
             _kv('stiffness_at_identified_n_per_m', float(e.stiffness_at_identified_n_per_m)),
             _kv('stiffness_at_identified_ci90_low', float(lo)),
             _kv('stiffness_at_identified_ci90_high', float(hi)),
             _kv('declared_stiffness_at_identified_n_per_m',
                 float(e.declared_stiffness_at_identified_n_per_m)),
             _kv('drift_ratio', float(e.drift_ratio))]
    for i, a in enumerate(e.fitted):
        for j, b in enumerate(e.fitted[i + 1:], i + 1):
            vals.append(_kv(f'correlation.{a}|{b}', float(e.correlation[i, j])))
    vals += [_kv(f'residual_rms_{k.lower()}_db', float(v)) for k, v in e.residual_rms_db.items()]
    vals += [_kv('better_model', e.better_model), _kv('passages', e.passages),
             _kv('passage_ids', ','.join(passage_ids)), _kv('bands', e.bands),
             _kv('band_hz', _csv(e.band_hz, lambda v: f'{v:g}')), _kv('levels', e.levels),
             _kv('evaluations', e.evaluations), _kv('compute_s', float(e.compute_s)),
             _kv('converged', 'true' if e.converged else 'false'),
             _kv('applied', 'true' if applied else 'false')]
    arr = DiagnosticArray()
    arr.header.stamp = stamp
    arr.status = [DiagnosticStatus(level=Level(level).byte(), name=PAD_ESTIMATE_STATUS,
                                   hardware_id=section_id, message=message, values=vals)]
    return arr


def pad_estimate_from_message(msg) -> dict:
    """Decode ``~/pad_estimate``: ``{key: float or text}``, ``level``, ``message``, ``stamp``."""
    st = msg.status[0]
    out = {'level': Level(st.level[0] if isinstance(st.level, bytes) else st.level).name,
           'message': st.message, 'stamp': stamp_text(msg.header.stamp)}
    for k, v in status_values(st).items():
        try:
            out[k] = float(v)
        except ValueError:
            out[k] = v
    return out


#: the prefix of the ``~/residual`` status names (``trb_spectra/residual/<component>``)
RESIDUAL_STATUS_PREFIX = f'{BAND_STATUS_PREFIX}/residual'


def residual_message(estimate, passage_id: str, *, stamp, section_id: str) -> DiagnosticArray:
    """
    ``~/residual``: per component of passage ``passage_id``, the levels per band (dB).

    One status ``trb_spectra/residual/<component>``; values ``passage``, ``band_hz``,
    ``measured_db``, ``cs_db``, ``fds_db``, ``fitted_db`` (comma-separated) and
    ``residual_rms_<cs|fds|fitted>_db`` of the component.
    """
    arr = DiagnosticArray()
    arr.header.stamp = stamp
    for c in estimate.per_component:
        if c.passage_id != passage_id:
            continue
        rms = {k: float(np.sqrt(np.mean((c.measured_db - lv) ** 2))) for k, lv in
               (('cs', c.cs_db), ('fds', c.fds_db), ('fitted', c.fitted_db))}
        arr.status.append(DiagnosticStatus(
            name=f'{RESIDUAL_STATUS_PREFIX}/{c.component}', hardware_id=section_id,
            message=f'fitted residual {rms["fitted"]:.2f} dB RMS', values=[
                _kv('passage', passage_id), _kv('band_hz', _csv(c.band_hz, lambda v: f'{v:g}')),
                _kv('measured_db', _csv(c.measured_db)), _kv('cs_db', _csv(c.cs_db)),
                _kv('fds_db', _csv(c.fds_db)), _kv('fitted_db', _csv(c.fitted_db)),
                *(_kv(f'residual_rms_{k}_db', v) for k, v in rms.items())]))
    return arr


# -- the line: train positions and passages (issue 24) -----------------------------------------
#: the longest train id accepted (``child_frame_id``)
MAX_TRAIN_ID_CHARS = 64


def position_from_odometry(msg, received_s: float):
    """
    Read a :class:`trb_ros.line.PositionReport` from ``train_position`` (nav_msgs/Odometry).

    ``pose.pose.position.x`` the leading wheelset's chainage (m), ``twist.twist.linear.x``
    the speed (m/s, the sign the direction), ``child_frame_id`` the train id.  Raises
    InputError (one line) for a non-finite number, an empty or overlong id.
    """
    from ..line import PositionReport
    x, v = msg.pose.pose.position.x, msg.twist.twist.linear.x
    for name, value in (('pose.pose.position.x', x), ('twist.twist.linear.x', v)):
        if not math.isfinite(value):
            raise InputError(f'train_position: {name} = {value!r}; allowed: a finite number')
    train = msg.child_frame_id.strip()
    if not train or len(train) > MAX_TRAIN_ID_CHARS:
        raise InputError(f'train_position: child_frame_id = {_short(train)!r}; allowed: the '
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
    from ..live.acceleration import AccelerationSample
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


#: the KeyValues a ``~/passage`` status adds to the ``~/bands`` status it carries
PASSAGE_KEYS = ('train_id', 'direction', 'entry_stamp', 'exit_stamp', 'speed_min_mps',
                'speed_mean_mps', 'speed_max_mps', 'complete')


def passage_message(passage, statuses, *, stamp) -> DiagnosticArray:
    """
    ``~/passage``: the ``~/bands`` ``statuses`` of a :class:`trb_ros.line.TrainPassage`.

    Each status as ``~/bands`` has it (the worst of the passage's results), then the
    KeyValues of :data:`PASSAGE_KEYS`; ``complete`` is ``true`` when the train left over the
    far end of the span.
    """
    p = passage
    extra = [_kv('train_id', p.train_id), _kv('direction', f'{p.direction:+d}'),
             _kv('entry_stamp', seconds_text(p.entry_stamp_s)),
             _kv('exit_stamp', seconds_text(p.exit_stamp_s)),
             _kv('speed_min_mps', float(p.speed_min_mps)),
             _kv('speed_mean_mps', float(p.speed_mean_mps)),
             _kv('speed_max_mps', float(p.speed_max_mps)),
             _kv('complete', 'true' if p.complete else 'false')]
    arr = DiagnosticArray()
    arr.header.stamp = stamp
    for st in statuses:
        arr.status.append(DiagnosticStatus(level=st.level, name=st.name,
                                           hardware_id=st.hardware_id, message=st.message,
                                           values=list(st.values) + extra))
    return arr
