"""The pads' state: ``~/pad_estimate`` and ``~/residual``, each encoder beside its decoder."""
from __future__ import annotations

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
import numpy as np

from .common import csv_text, kv, status_values
from ..interface import BAND_STATUS_PREFIX
from ...live.alarms import Level
from ...live.stamps import stamp_text

__all__ = ['PAD_ESTIMATE_STATUS', 'pad_estimate_message', 'pad_estimate_from_message',
           'RESIDUAL_STATUS_PREFIX', 'residual_message']


#: the name of the ``~/pad_estimate`` status
PAD_ESTIMATE_STATUS = f'{BAND_STATUS_PREFIX}/pad_estimate'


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
        vals += [kv(n, float(e.estimate[n])), kv(f'{n}.ci90_low', float(lo)),
                 kv(f'{n}.ci90_high', float(hi)), kv(f'{n}.declared', float(e.declared[n])),
                 kv(f'{n}.identifiable', 'true' if e.identifiable[n] else 'false')]
    lo, hi = e.stiffness_at_identified_ci90
    vals += [kv('identified_frequency_hz', float(e.identified_frequency_hz)),
             kv('stiffness_at_identified_n_per_m', float(e.stiffness_at_identified_n_per_m)),
             kv('stiffness_at_identified_ci90_low', float(lo)),
             kv('stiffness_at_identified_ci90_high', float(hi)),
             kv('declared_stiffness_at_identified_n_per_m',
                 float(e.declared_stiffness_at_identified_n_per_m)),
             kv('drift_ratio', float(e.drift_ratio))]
    for i, a in enumerate(e.fitted):
        for j, b in enumerate(e.fitted[i + 1:], i + 1):
            vals.append(kv(f'correlation.{a}|{b}', float(e.correlation[i, j])))
    vals += [kv(f'residual_rms_{k.lower()}_db', float(v)) for k, v in e.residual_rms_db.items()]
    vals += [kv('better_model', e.better_model), kv('passages', e.passages),
             kv('passage_ids', ','.join(passage_ids)), kv('bands', e.bands),
             kv('band_hz', csv_text(e.band_hz, lambda v: f'{v:g}')), kv('levels', e.levels),
             kv('evaluations', e.evaluations), kv('compute_s', float(e.compute_s)),
             kv('converged', 'true' if e.converged else 'false'),
             kv('applied', 'true' if applied else 'false')]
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
                kv('passage', passage_id), kv('band_hz', csv_text(c.band_hz, lambda v: f'{v:g}')),
                kv('measured_db', csv_text(c.measured_db)), kv('cs_db', csv_text(c.cs_db)),
                kv('fds_db', csv_text(c.fds_db)), kv('fitted_db', csv_text(c.fitted_db)),
                *(kv(f'residual_rms_{k}_db', v) for k, v in rms.items())]))
    return arr
