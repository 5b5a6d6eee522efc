"""What every codec shares: the refusal, stamps, numbers in text, KeyValues, statuses."""
from __future__ import annotations

import math
import re

from diagnostic_msgs.msg import DiagnosticStatus, KeyValue

from ...live.alarms import Level

__all__ = ['InputError', 'check_stamp', 'MAX_INPUT_POINTS', 'health_status', 'status_values',
           'parameter_value']


class InputError(ValueError):
    """An input message the node rejects; the message says why in one line."""


def check_stamp(stamp, topic: str):
    """Raise InputError for a ``header.stamp`` whose nanosec is not in [0, 1e9)."""
    if not 0 <= stamp.nanosec < 1_000_000_000:
        raise InputError(f'{topic}: header.stamp.nanosec = {stamp.nanosec} is not a time; '
                         'allowed: [0, 1000000000)')


def short(text, limit=60):
    """Echo an input's text in a refusal: one line (control characters escaped), bounded."""
    text = str(text)[:limit + 1]
    text = ''.join(ch if ch.isprintable() else repr(ch)[1:-1] for ch in text)
    return text if len(text) <= limit else text[:limit] + '...'


#: A plain ASCII decimal number (no digit separators, no other scripts' digits).
_ASCII_NUMBER = re.compile(r'[+-]?(\d+(\.\d*)?|\.\d+)([eE][+-]?\d+)?', re.ASCII)

#: Longest number text accepted (a double has 17 significant digits).
_MAX_NUMBER_CHARS = 40


def number(key, text, topic='fastener_params'):
    t = str(text).strip()
    if t.lower().lstrip('+-') in ('nan', 'inf', 'infinity'):
        raise InputError(f'{topic}: {short(key)} = {short(text)!r} is not a finite number')
    if len(t) > _MAX_NUMBER_CHARS or not _ASCII_NUMBER.fullmatch(t):
        raise InputError(f'{topic}: {short(key)} = {short(text)!r} is not a number '
                         '(allowed: a plain decimal number in ASCII digits, e.g. 4.0e+7)')
    v = float(t)
    if not math.isfinite(v):
        raise InputError(f'{topic}: {short(key)} = {short(text)!r} is not a finite number')
    return v


#: the most points of a list in an input message (a measured stiffness curve, a roughness
#: spectrum): more is refused in one line before any of it is parsed
MAX_INPUT_POINTS = 1024


def numbers(key, text, topic='fastener_params'):
    text = str(text)
    n = text.count(',') + text.count(';') + 1
    if n > MAX_INPUT_POINTS:
        raise InputError(f'{topic}: {key} holds {n} values; allowed: at most '
                         f'{MAX_INPUT_POINTS}')
    parts = [p for p in text.replace(';', ',').split(',') if p.strip()]
    return [number(key, p, topic) for p in parts]


def keys_once(msg, topic):
    """Yield (key, value) of every KeyValue of every status; InputError for a repeated key."""
    seen = set()
    for st in msg.status:
        for kv in st.values:
            key = kv.key.strip()
            if key in seen:
                raise InputError(f"{topic}: key '{short(key)}' given twice; each key once "
                                 'per message')
            seen.add(key)
            yield key, kv.value


def kv(key, value):
    if isinstance(value, float):
        return KeyValue(key=key, value=repr(value))
    return KeyValue(key=key, value=str(value))


def health_status(*, name: str, section_id: str, level: Level, message: str,
                  values: dict) -> DiagnosticStatus:
    """Build one status of the node's own health, for ``/diagnostics``."""
    st = DiagnosticStatus()
    st.level = Level(level).byte()
    st.name = name
    st.hardware_id = section_id
    st.message = message
    st.values = [kv(k, v) for k, v in values.items()]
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


def csv_text(values, fmt=repr):
    return ','.join(fmt(float(v)) for v in values)
