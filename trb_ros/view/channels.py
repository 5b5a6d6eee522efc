"""
Each output of a section as one JSON object of numbers, and its JSON schema (no rclpy).

Foxglove plots numbers, not text: every figure a ``~/bands`` KeyValue carries as a string is
here a JSON number, nested per model and component (``CS.rail.vlz_max_db``); a spectrum
carries its axis beside its levels (``frequency_hz`` and ``CS.rail``, equal lengths), so
Foxglove's Plot panel draws level against Hz.  Units are in each field's ``description``
(:func:`unit_of`, from the key's SI suffix).  Inputs are the decoded messages of
:mod:`trb_ros.ros.messages` (the bridge decodes with them, never ad hoc).
"""
from __future__ import annotations

import math

import numpy as np

from ..measurement import PAD_LIST_FIELDS
from ..model import figure_names

__all__ = ['OUTPUT_KINDS', 'render', 'schema_of', 'unit_of']

#: the outputs served, ``{kind: what it is}``; a channel is ``<section's node>/<kind>``
OUTPUT_KINDS = {
    'bands': 'band figures per model and component, and the case (numbers)',
    'spectra': 'A(f) per model and component (m/s^2) with frequency_hz, for an XY plot',
    'third_octave': 'third-octave RMS levels (dB re 1e-6 m/s^2) per model and component, '
                    'with band_hz',
    'passage': "a train passage's figures per model and component, and the train",
    'pad_estimate': "the pads' state: K0 and K(f*) with their intervals (numbers)",
    'residual': 'measured, CS, FDS and fitted third octaves of the newest passage (dB)',
    'health': "the section's health counters and rates (numbers)",
    'along_line': 'one ~/bands figure (the worst of its models and components) against the '
                  "sections' mid-span chainage (m), for an XY plot",
}

#: the band figures of a ~/bands status (the rest of its keys are the case's)
_FIGURES = frozenset(figure_names())
#: key suffix -> unit, longest first
_UNITS = (('_n_per_m', 'N/m'), ('_m_s2', 'm/s^2'), ('_mps', 'm/s'), ('_db', 'dB re 1e-6 m/s^2'),
          ('_hz', 'Hz'), ('_s', 's'), ('_c', 'degC'), ('_m', 'm'), ('_bytes', 'bytes'),
          ('_ratio', '1'))


def unit_of(key: str) -> str:
    """Give the unit of a figure from its SI suffix ('' when it has none: a count, a ratio)."""
    for suffix, unit in _UNITS:
        if key.endswith(suffix):
            return unit
    return ''


def _num(value):
    """Give a JSON number (None for NaN/inf: JSON has none), a bool, or the text as it is."""
    if isinstance(value, bool):
        return value
    if isinstance(value, (int, float, np.floating, np.integer)):
        v = float(value)
        return v if math.isfinite(v) else None
    text = str(value).strip()
    if text in ('true', 'false'):
        return text == 'true'
    try:
        v = float(text)
    except ValueError:
        return text
    return v if math.isfinite(v) else None


def _array(values) -> list:
    return [_num(v) for v in np.asarray(values, float).ravel()]


def render(kind: str, decoded, *, section: str) -> dict:
    """
    Give one output as a JSON object of numbers.

    Parameters
    ----------
    kind : str
        One of :data:`OUTPUT_KINDS`.
    decoded
        The output decoded by :mod:`trb_ros.ros.messages`: a ``BandsMessage`` (bands,
        passage: its ``values`` with the passage keys), a ``SpectraMessage``, a
        ``ThirdOctaveMessage``, a dict of KeyValues (pad_estimate, health) or
        ``{component: values}`` (residual: ``residual_from_message``'s, arrays and numbers).
    section : str
        The section's node name (``/line1/bridge_001/trb_spectra``).

    """
    out = {'section': section}
    if kind in ('bands', 'passage'):
        out['stamp_s'] = _num(decoded.stamp)
        per, case = {}, {}
        for (model, comp), values in decoded.values.items():
            figures = {k: _num(v) for k, v in values.items()}
            per.setdefault(model, {})[comp] = figures
            case = figures
        out['level'] = max(decoded.levels.values(), default=0)
        out.update(per)
        # the case (speed, pads, temperature, geometry) and, for a passage, the train: the
        # same in every status, so once at the top too
        out.update((k, v) for k, v in case.items()
                   if k not in _FIGURES and not k.startswith('span_worst.') and k not in out)
    elif kind == 'spectra':
        out['stamp_s'] = _num(decoded.stamp)
        out['frequency_hz'] = _array(decoded.frequency_hz)
        for i, m in enumerate(decoded.models):
            out[m] = {c: _array(decoded.acceleration_m_s2[i, j])
                      for j, c in enumerate(decoded.components)}
    elif kind == 'third_octave':
        out['stamp_s'] = _num(decoded.stamp)
        out['band_hz'] = _array(decoded.nominal_hz)
        with np.errstate(divide='ignore'):
            db = decoded.level_db
        for i, m in enumerate(decoded.models):
            out[m] = {c: _array(db[i, j]) for j, c in enumerate(decoded.components)}
    elif kind in ('pad_estimate', 'health'):
        for k, v in decoded.items():
            if k in PAD_LIST_FIELDS:
                out[k] = [_num(x) for x in str(v).split(',') if x.strip()]
            elif k == 'stamp':
                out['stamp_s'] = _num(v)
            else:
                out[k] = _num(v)
        k0 = 'fastener.stiffness_n_per_m'
        if kind == 'pad_estimate' and f'{k0}.ci90_low' in out:
            # K0 under names a message path can reach (no dots), its interval as two numbers
            out['k0_n_per_m'] = out[k0]
            out['k0_ci90_low_n_per_m'] = out[f'{k0}.ci90_low']
            out['k0_ci90_high_n_per_m'] = out[f'{k0}.ci90_high']
            out['k0_declared_n_per_m'] = out[f'{k0}.declared']
            out['k0_ci90'] = [out[f'{k0}.ci90_low'], out[f'{k0}.ci90_high']]
    elif kind == 'residual':
        for comp, values in decoded.items():
            out[comp] = {k: (_array(v) if isinstance(v, np.ndarray) else _num(v))
                         for k, v in values.items()}
    else:
        raise ValueError(f'output kind {kind!r}; allowed: ' + ', '.join(OUTPUT_KINDS))
    return out


def schema_of(kind: str, example: dict | None = None) -> dict:
    """
    Give the JSON schema of ``kind``'s objects, units in the descriptions.

    Built from the kind's fixed fields and, when given, an ``example`` object (the first
    rendered), so that every figure a section publishes is declared with its unit.
    """
    if kind not in OUTPUT_KINDS:
        raise ValueError(f'output kind {kind!r}; allowed: ' + ', '.join(OUTPUT_KINDS))

    def field(key, value):
        unit = unit_of(key)
        desc = f'{key} ({unit})' if unit else key
        if isinstance(value, dict):
            return {'type': 'object', 'description': desc,
                    'properties': {k: field(k, v) for k, v in value.items()}}
        if isinstance(value, list):
            return {'type': 'array', 'description': desc,
                    'items': {'type': ['number', 'null']}}
        if isinstance(value, bool):
            return {'type': 'boolean', 'description': desc}
        if isinstance(value, str):
            return {'type': 'string', 'description': desc}
        return {'type': ['number', 'null'], 'description': desc}
    props = {'section': {'type': 'string', 'description': "the section's node"}}
    for k, v in (example or {}).items():
        if k != 'section':
            props[k] = field(k, v)
    return {'type': 'object', 'title': f'trb_ros.{kind}', 'description': OUTPUT_KINDS[kind],
            'properties': props}
