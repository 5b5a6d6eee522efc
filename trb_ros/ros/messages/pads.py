"""The pads' state: ``~/pad_estimate`` and ``~/residual``, each encoder beside its decoder."""
from __future__ import annotations

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
import numpy as np

from .common import csv_text, kv, status_values
from ..interface import BAND_STATUS_PREFIX
from ...live.alarms import Level
from ...live.stamps import stamp_text

__all__ = ['PAD_ESTIMATE_STATUS', 'pad_estimate_message', 'pad_estimate_from_message',
           'RESIDUAL_STATUS_PREFIX', 'residual_message', 'residual_from_message']


#: the name of the ``~/pad_estimate`` status
PAD_ESTIMATE_STATUS = f'{BAND_STATUS_PREFIX}/pad_estimate'


def pad_estimate_message(estimate, *, stamp, section_id: str, level, message: str,
                         passage_ids=(), applied: bool = False) -> DiagnosticArray:
    """
    ``~/pad_estimate``: one status, the :class:`trb_ros.measurement.PadEstimate`.

    Values: the estimate's flat schema (:meth:`~trb_ros.measurement.PadEstimate.flat`: per
    fitted parameter ``<name>``, ``<name>.ci90_low``, ``<name>.ci90_high``,
    ``<name>.declared``, ``<name>.identifiable``; then
    :data:`~trb_ros.measurement.PAD_ESTIMATE_FIELDS` and ``correlation.<a>|<b>``), then
    ``passage_ids`` and ``applied``; booleans as ``true``/``false``.
    """
    vals = [kv(k, _text(v)) for k, v in estimate.flat().items()]
    vals += [kv('passage_ids', ','.join(passage_ids)), kv('applied', _text(bool(applied)))]
    arr = DiagnosticArray()
    arr.header.stamp = stamp
    arr.status = [DiagnosticStatus(level=Level(level).byte(), name=PAD_ESTIMATE_STATUS,
                                   hardware_id=section_id, message=message, values=vals)]
    return arr


def _text(value):
    """Give a flat value as a KeyValue takes it: booleans as true/false."""
    return ('true' if value else 'false') if isinstance(value, bool) else value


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
                kv('passage', passage_id), kv('band_hz', csv_text(c.band_hz, lambda v: f'{v:g}')),
                kv('measured_db', csv_text(c.measured_db)), kv('cs_db', csv_text(c.cs_db)),
                kv('fds_db', csv_text(c.fds_db)), kv('fitted_db', csv_text(c.fitted_db)),
                *(kv(f'residual_rms_{k}_db', v) for k, v in rms.items())]))
    return arr


#: the per-band values of a ``~/residual`` status (comma-separated numbers)
_RESIDUAL_ARRAYS = ('band_hz', 'measured_db', 'cs_db', 'fds_db', 'fitted_db')


def residual_from_message(msg) -> dict:
    """
    Decode ``~/residual`` (the inverse of :func:`residual_message`).

    ``{component: {'passage': id, 'band_hz': array, 'measured_db': array, 'cs_db', 'fds_db',
    'fitted_db', 'residual_rms_<cs|fds|fitted>_db': float}}`` (Hz, dB).
    """
    out = {}
    for st in msg.status:
        v = status_values(st)
        comp = {k: (np.array([float(x) for x in text.split(',')]) if k in _RESIDUAL_ARRAYS
                    else text if k == 'passage' else float(text)) for k, text in v.items()}
        out[st.name.rsplit('/', 1)[-1]] = comp
    return out
