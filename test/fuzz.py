"""
Hypothesis strategies generated from the declared interface (issue 32), not written per input.

- :func:`message_strategy` builds any ROS message from its class's field types (read from
  the class: doubles with NaN, inf and huge finite values, integers over their whole type
  range, strings short and over-long, sequences), with the keys an input declares
  (:data:`trb_ros.ros.messages.INPUT_KEYS`) and number-like texts in its KeyValues, so that
  the examples reach past the first check;
- :func:`value_strategy` builds values for a parameter spec: valid, at and beyond its bounds,
  non-finite, huge, of the wrong type, over-long.

An input added to ``TOPICS`` or a parameter added to a spec is fuzzed by these with no new
strategy.
"""
import importlib
import math
import re

from hypothesis import strategies as st

from trb_ros.model import COMPONENTS
from trb_ros.ros import messages as conv
from trb_ros.ros.interface import TOPICS

_INT_RANGES = {'int8': (-2 ** 7, 2 ** 7 - 1), 'uint8': (0, 2 ** 8 - 1),
               'int16': (-2 ** 15, 2 ** 15 - 1), 'uint16': (0, 2 ** 16 - 1),
               'int32': (-2 ** 31, 2 ** 31 - 1), 'uint32': (0, 2 ** 32 - 1),
               'int64': (-2 ** 63, 2 ** 63 - 1), 'uint64': (0, 2 ** 64 - 1),
               'char': (0, 255), 'octet': (0, 255), 'byte': (0, 255)}

#: doubles a decoder must survive: ordinary, zero, negative, tiny, huge, non-finite
DOUBLES = st.one_of(st.floats(-200.0, 200.0), st.sampled_from(
    [0.0, -0.0, 1e-308, 5e-324, 1e308, -1e308, math.inf, -math.inf, math.nan, 150.0,
     150.000001, 1e6]), st.floats(allow_nan=True, allow_infinity=True))

#: texts of numbers as monitoring software writes them, and what it should not write
NUMBER_TEXTS = st.one_of(
    DOUBLES.map(repr), DOUBLES.map(lambda v: f'{v:g}'), st.integers(-10 ** 30, 10 ** 30).map(str),
    st.lists(DOUBLES.map(repr), min_size=0, max_size=40).map(','.join),
    st.sampled_from(['', ' ', 'nan', 'inf', '1e999', '٤٠', '1,,2', '9' * 400, '0x10', '1_000']),
    st.text(max_size=60))


def _field(type_name: str, key: str | None):
    """Strategy of one field of the given rosidl type string."""
    seq = re.fullmatch(r'sequence<(.+?)(?:, ?(\d+))?>', type_name)
    arr = re.fullmatch(r'(.+)\[(\d+)\]', type_name)
    if seq:
        inner, bound = seq.group(1), seq.group(2)
        return st.lists(_field(inner, key), max_size=min(int(bound or 4), 4))
    if arr:
        n = int(arr.group(2))
        return st.lists(_field(arr.group(1), key), min_size=n, max_size=n)
    if type_name in ('double', 'float'):
        return DOUBLES if type_name == 'double' else st.floats(width=32)
    if type_name in _INT_RANGES:
        lo, hi = _INT_RANGES[type_name]
        return st.one_of(st.integers(lo, hi), st.sampled_from([lo, hi, 0, 1_000_000_000,
                                                               999_999_999]).filter(
            lambda v: lo <= v <= hi))
    if type_name == 'boolean':
        return st.booleans()
    if type_name.startswith('string'):
        return st.one_of(st.text(max_size=20), st.text(min_size=1000, max_size=3000),
                         st.sampled_from(['', ' ', 'T1', 'wheelset', 'a/b', '\x00']))
    return message_strategy(_message_class(type_name), key)


def _message_class(type_name: str):
    pkg, _, name = type_name.replace('/msg/', '/').partition('/')
    return getattr(importlib.import_module(f'{pkg}.msg'), name)


def message_strategy(cls, key: str | None = None):
    """
    Strategy of messages of ``cls`` with every field drawn from its declared type.

    ``key`` (an input's key) adds its declared KeyValue keys and DiagnosticStatus names.
    """
    fields = cls.get_fields_and_field_types()
    if cls.__name__ == 'KeyValue':
        keys = conv.INPUT_KEYS.get(key, ())
        return st.builds(cls, key=st.one_of(st.sampled_from(keys), st.text(max_size=30))
                         if keys else st.text(max_size=30), value=NUMBER_TEXTS)
    parts = {f: _field(t, key) for f, t in fields.items()}
    if cls.__name__ == 'DiagnosticStatus':
        parts['name'] = st.one_of(st.sampled_from(COMPONENTS), st.text(max_size=30))
        parts['level'] = st.integers(0, 255).map(lambda v: bytes([v]))
    return st.builds(cls, **parts)


def input_strategy(key: str):
    """Strategy of messages of the declared input ``key`` (``TOPICS[key]``)."""
    return message_strategy(TOPICS[key].message_class(), key)


def value_strategy(spec):
    """
    Give a strategy of values of a parameter ``spec``.

    Valid, boundary, out of range, non-finite, huge, of the wrong type and over-long.
    """
    wrong = st.one_of(st.text(max_size=10), st.booleans(), st.none(), st.just([1, 2]),
                      st.just({'a': 1}))
    if spec.kind == 'float' or spec.kind == 'int':
        edges = [v for v in (spec.low, spec.high) if v is not None]
        near = [e + d for e in edges for d in (0.0, -1e-9, 1e-9, -1.0, 1.0)]
        nums = st.one_of(DOUBLES, st.sampled_from(near or [0.0]), st.just(spec.default))
        if spec.kind == 'int':
            nums = st.one_of(st.integers(-2 ** 70, 2 ** 70),
                             st.sampled_from([int(v) for v in near if math.isfinite(v)] or [0]),
                             st.just(spec.default), DOUBLES)
        return st.one_of(nums, wrong)
    if spec.kind == 'bool':
        return st.one_of(st.booleans(), wrong)
    if spec.kind == 'str':
        choices = list(spec.choices or ()) + [spec.default]
        return st.one_of(st.sampled_from(choices), st.text(max_size=80),
                         st.text(min_size=300, max_size=2000), wrong)
    if spec.kind == 'float_list':
        return st.one_of(st.lists(DOUBLES, max_size=12), st.just(list(spec.default)),
                         st.lists(st.floats(0.1, 1000.0), min_size=2000, max_size=2100), wrong)
    choices = list(spec.choices or ['x'])
    return st.one_of(st.lists(st.sampled_from(choices), max_size=6),
                     st.lists(st.text(max_size=20), max_size=6),
                     st.lists(st.text(max_size=3), min_size=600, max_size=700), wrong)
