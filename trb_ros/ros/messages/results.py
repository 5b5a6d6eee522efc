"""
The results, each encoder beside its decoder.

``~/bands`` and ``~/passage`` (DiagnosticArray), ``~/band_levels``, ``~/third_octave`` and
``~/spectra`` (Float64MultiArray).
"""
from __future__ import annotations

from dataclasses import dataclass

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
import numpy as np
from std_msgs.msg import Float64MultiArray, MultiArrayDimension, MultiArrayLayout

from .common import kv
from ..interface import BAND_STATUS_PREFIX
from ...live.alarms import alarm_levels, Level
from ...live.stamps import seconds_text, stamp_text
from ...model import A_REF_M_S2

__all__ = ['CASE_VALUE_KEYS', 'bands_message', 'BandsMessage', 'case_parameters',
           'bands_from_message', 'STAMP_DIM', 'band_levels_message', 'band_levels_from_message',
           'third_octave_message', 'ThirdOctaveMessage', 'third_octave_from_message',
           'spectra_rows', 'spectra_message', 'SpectraMessage', 'spectra_from_message',
           'PASSAGE_KEYS', 'SPAN_WORST_PREFIX', 'passage_message', 'passage_from_message']


#: The case parameters each ``~/bands`` status carries after its figures: the value's key
#: -> the dotted model parameter it is (in this order).
CASE_VALUE_KEYS = {'speed_mps': 'speed_mps',
                   'pad_stiffness_n_per_m': 'fastener.stiffness_n_per_m',
                   'pad_slope': 'fastener.slope',
                   'pad_loss_factor': 'fastener.loss_factor',
                   'pad_reference_frequency_hz': 'fastener.reference_frequency_hz',
                   'pad_temperature_c': 'fastener.temperature_c',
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
    case = [kv(key, float(flat[name])) for key, name in CASE_VALUE_KEYS.items()]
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
            vals = [kv(k, v) for k, v in result.figures(m, c).items()]
            vals += case + [kv('pad_model', m)]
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
    return _bands_like(msg, _TEXT_VALUES)


def _bands_like(msg, text_keys) -> BandsMessage:
    """Decode the ``<prefix>/<model>/<component>`` statuses; ``text_keys`` stay text."""
    values, levels, texts, hw = {}, {}, {}, ''
    for st in msg.status:
        parts = st.name.split('/')
        if len(parts) != 3:
            continue
        key = (parts[1], parts[2])
        values[key] = {kv.key: (kv.value if kv.key in text_keys else float(kv.value))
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


#: the KeyValues a ``~/passage`` status adds to the ``~/bands`` status it carries
PASSAGE_KEYS = ('train_id', 'direction', 'entry_stamp', 'exit_stamp', 'speed_min_mps',
                'speed_mean_mps', 'speed_max_mps', 'complete', 'results', 'other_trains')
#: the prefix of the span's worst figures in a passage another train shared
SPAN_WORST_PREFIX = 'span_worst.'


def passage_message(passage, statuses, *, stamp, own: bool = True,
                    span_worst=()) -> DiagnosticArray:
    """
    ``~/passage``: the ``~/bands`` ``statuses`` of a :class:`trb_ros.line.TrainPassage`.

    Each status as ``~/bands`` has it, then the KeyValues of :data:`PASSAGE_KEYS`:
    ``results`` is ``own`` when the statuses are the worst of the results computed for this
    train's speed while it was on the span, ``span`` when none was (its compute superseded:
    the worst of every result then); ``other_trains`` names the trains on the span at the
    same time (comma-separated, '' for none), and then each status also carries the span's
    worst of the same figure as ``span_worst.<key>`` (``span_worst``: those statuses);
    ``complete`` is ``true`` when the train left over the far end of the span.
    """
    p = passage
    extra = [kv('train_id', p.train_id), kv('direction', f'{p.direction:+d}'),
             kv('entry_stamp', seconds_text(p.entry_stamp_s)),
             kv('exit_stamp', seconds_text(p.exit_stamp_s)),
             kv('speed_min_mps', float(p.speed_min_mps)),
             kv('speed_mean_mps', float(p.speed_mean_mps)),
             kv('speed_max_mps', float(p.speed_max_mps)),
             kv('complete', 'true' if p.complete else 'false'),
             kv('results', 'own' if own else 'span'),
             kv('other_trains', ','.join(getattr(p, 'others', ())))]
    span = {st.name: st for st in span_worst} if getattr(p, 'others', ()) and own else {}
    arr = DiagnosticArray()
    arr.header.stamp = stamp
    for st in statuses:
        worst = span.get(st.name)
        also = [] if worst is None else [kv(SPAN_WORST_PREFIX + v.key, v.value)
                                         for v in worst.values]
        arr.status.append(DiagnosticStatus(level=st.level, name=st.name,
                                           hardware_id=st.hardware_id, message=st.message,
                                           values=list(st.values) + extra + also))
    return arr


def passage_from_message(msg) -> BandsMessage:
    """
    Decode ``~/passage`` (the inverse of :func:`passage_message`) as a ``~/bands`` message.

    Its figures are numbers; the train's texts (``train_id``, ``results``,
    ``other_trains``, ``complete``, ``direction``, ``entry_stamp``, ``exit_stamp``) and
    ``pad_model`` stay text.
    """
    return _bands_like(msg, {'train_id', 'results', 'other_trains', 'complete', 'direction',
                             'entry_stamp', 'exit_stamp', *_TEXT_VALUES})
