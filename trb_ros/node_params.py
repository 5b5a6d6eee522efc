"""Parameters of the ROS node beyond the model's, declared once (no rclpy here).

The node declares every parameter of :data:`trb_ros.model.PARAMETER_SPECS` (the model)
and of :data:`NODE_PARAMETER_SPECS` (below).  The offline tools skip the latter when they
read the node's parameter file.
"""
from __future__ import annotations

from .model._bands import BANDS
from .model._coupling import PAD_SOLVERS
from .model._params import ParameterError, ParamSpec
from .model._response import COMPONENTS

__all__ = ['NODE_PARAMETER_SPECS', 'validate_node_values', 'thresholds']


#: The node's topics that it can record (relative names resolve in the node's namespace).
RECORDABLE_TOPICS = ('speed', 'fastener_params', '~/bands', '~/band_levels', '~/spectra',
                     '/diagnostics', '/parameter_events')


def _s(name, kind, default, unit, description, **kw):
    return ParamSpec(name=name, kind=kind, default=default, unit=unit, description=description,
                     stage='node', **kw)


_specs = [
    _s('section_id', 'str', 'nanchang_channel_bridge', '',
       'Bridge/track section this node models; hardware_id of every output'),
    _s('input.speed_tolerance_mps', 'float', 0.05, 'm/s',
       'A speed change smaller than this does not recompute', low=0.0, high=10.0),
    _s('input.min_speed_mps', 'float', 1.0, 'm/s',
       'Below this speed the node keeps its last results (train stopped or absent)',
       low=0.0, high=150.0),
    _s('fastener_fit.min_r_squared', 'float', 0.5, '',
       'A measured-stiffness fit (Eq. 28 in log-log) with a lower R^2 is rejected',
       low=0.0, high=1.0),
    _s('model.pad_solver', 'str', 'eigen', '',
       "How new pad parameters are solved: 'eigen' diagonalises the rail-pad-deck system "
       "once per geometry (slower start and geometry change, fastest pad updates), 'sweep' "
       "re-solves banded systems (fast start, slower pad updates); 'eigen' needs pads "
       "mirror-symmetric about mid-span, else 'sweep' is used", choices=PAD_SOLVERS),
    _s('diagnostics.period_s', 'float', 1.0, 's', 'Period of the /diagnostics health report',
       low=0.05, high=3600.0),
    _s('record.enabled', 'bool', True, '', 'Record inputs, outputs and parameter changes to MCAP'),
    _s('record.directory', 'str', 'trb_recordings', '',
       'Directory of the .mcap files (created if missing)'),
    _s('record.max_file_bytes', 'int', 100 * 1024 * 1024, 'B',
       'Start a new file when one reaches this size; 0 = no limit', low=0, high=2 ** 62),
    _s('record.max_file_duration_s', 'float', 3600.0, 's',
       'Start a new file when one spans this long; 0 = no limit', low=0.0, high=1.0e+7),
    _s('record.flush_period_s', 'float', 1.0, 's',
       'Close the open chunk and fsync this often: the most a crash loses', low=0.05,
       high=60.0),
    _s('record.topics', 'str_list', RECORDABLE_TOPICS, '',
       'Topics to record (the node\'s own, names as given here)', choices=RECORDABLE_TOPICS),
]
for _c in COMPONENTS:
    for _lvl in ('warn', 'error'):
        _specs.append(_s(f'alarm.{_c}.{_lvl}_rms_m_s2', 'float_list', (0.0, 0.0, 0.0), 'm/s^2',
                         f'{_lvl.upper()} when the {_c} band RMS (low, medium, high) reaches '
                         'this; 0 disables', low=0.0))

#: ``{dotted name: ParamSpec}`` of the node-only parameters.
NODE_PARAMETER_SPECS: dict[str, ParamSpec] = {s.name: s for s in _specs}


def validate_node_values(values: dict) -> dict:
    """Check and coerce node-only values (``{name: value}``); raise ParameterError."""
    out = {}
    for name, value in values.items():
        spec = NODE_PARAMETER_SPECS[name]
        v = spec.check(value)
        if spec.kind == 'float_list' and name.startswith('alarm.') and len(v) != len(BANDS):
            raise ParameterError(name, list(v), f'{len(BANDS)} values (low, medium, high)')
        out[name] = v
    for c in COMPONENTS:
        w = out.get(f'alarm.{c}.warn_rms_m_s2')
        e = out.get(f'alarm.{c}.error_rms_m_s2')
        if w is not None and e is not None:
            for b, (wv, ev) in enumerate(zip(w, e)):
                if wv > 0 and ev > 0 and ev < wv:
                    raise ParameterError(
                        f'alarm.{c}.error_rms_m_s2', list(e),
                        f'values >= alarm.{c}.warn_rms_m_s2 ({list(w)}) or 0',
                        f'alarm.{c}.error_rms_m_s2 = {list(e)} is below the warning '
                        f'threshold {list(w)} in the {BANDS[b]} band; allowed: >= warn or 0')
    return out


def thresholds(values: dict):
    """(warn, error) arrays of shape (component, band) from node values; 0 = disabled."""
    import numpy as np
    warn = np.array([values[f'alarm.{c}.warn_rms_m_s2'] for c in COMPONENTS], float)
    err = np.array([values[f'alarm.{c}.error_rms_m_s2'] for c in COMPONENTS], float)
    return warn, err
