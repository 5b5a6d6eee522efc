"""
The parameter-declaration framework: every parameter declared once, read back typed.

As generate_parameter_library does for C++ nodes, a parameter is declared once, as a field of
a keyword-only dataclass, with :func:`parameter` (type, default, unit, range, description,
the model stage a change invalidates).  A tree of such dataclasses (groups derived from
:class:`ParameterGroup`, validated in ``__post_init__``) is read and written by dotted names
through :class:`FlatNames` (``from_flat``, ``replace``, ``to_flat``, ``flat_specs``).  The
model's parameters (:class:`trb_ros.model.TRBParameters`) and the node's
(:class:`trb_ros.ros.settings.NodeSettings`) are both built this way.

:class:`ParameterError` is the one error of a bad name or value: one line naming the
parameter, the value and what is allowed; :func:`did_you_mean` the one hint for a misspelt
name.  No rclpy here.
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
import difflib
import functools
import math
import re
from typing import Any, Mapping

__all__ = ['ParameterError', 'ParamSpec', 'parameter', 'ParameterGroup', 'spec_of',
           'MAX_LIST_ITEMS', 'MAX_STRING_CHARS',
           'collect_specs', 'FlatNames', 'did_you_mean', 'unknown_parameter', 'parameter_table',
           'format_value']


#: the most items of a list parameter unless its declaration says otherwise
MAX_LIST_ITEMS = 1024
#: the most characters of a string parameter unless its declaration says otherwise
MAX_STRING_CHARS = 4096


def did_you_mean(name: str, known) -> str:
    """Return ``"; did you mean 'x'?"`` for the closest of ``known`` to ``name``, or ''."""
    close = difflib.get_close_matches(str(name), list(known), n=1, cutoff=0.6)
    return f"; did you mean '{close[0]}'?" if close else ''


def unknown_parameter(name: str, value: Any, known) -> ParameterError:
    """Return the error for a name that is not in ``known``, with a did-you-mean."""
    return ParameterError(name, value, 'a known parameter name',
                          f"unknown parameter '{name}'{did_you_mean(name, known)}")


class ParameterError(ValueError):
    """
    A parameter value outside its allowed range, or an unknown name.

    The message is one line naming the parameter, the value and what is
    allowed.  Attributes ``name``, ``value`` and ``allowed`` carry the same.
    """

    def __init__(self, name: str, value: Any, allowed: str, message: str | None = None):
        self.name = name
        self.value = value
        self.allowed = allowed
        super().__init__(message or f'{name} = {echo(value)} is not allowed; allowed: {allowed}')


#: the most characters of a value a message echoes
ECHO_CHARS = 80


def echo(value) -> str:
    """Give ``repr(value)`` for a message: one line (an escaped repr), at most ECHO_CHARS."""
    text = repr(value) if not isinstance(value, (list, tuple)) or len(value) <= 20 else \
        repr(list(value[:20]))[:-1] + f', ... ({len(value)} items)]'
    return text if len(text) <= ECHO_CHARS else text[:ECHO_CHARS - 3] + '...'


@dataclass(frozen=True)
class ParamSpec:
    """
    Specification of one parameter.

    Attributes
    ----------
    name : str
        Dotted name, e.g. ``'fastener.stiffness_n_per_m'``.
    kind : {'float', 'int', 'str', 'bool', 'float_list', 'str_list'}
        Value type.
    default : Any
        Default value (the paper's case, see ``docs/default-case.md``).
    unit : str
        SI unit ('' when dimensionless).
    description : str
        What it is, with its source.
    low, high : float or None
        Range limits; ``low_open``/``high_open`` make them exclusive.
    choices : tuple of str or None
        Allowed values of a string parameter.
    stage : {'geometry', 'vehicle', 'pad', 'speed'}
        Which cached stage of the model a change invalidates.
    max_length : int or None
        Most items of a list, or characters of a string (checked before anything else, so
        that an oversized value is refused in constant time).
    pattern : str or None
        Regular expression a string must match whole; ``pattern_text`` says it in words.
    read_only : bool
        Fixed at start-up: a node refuses any later change (what is kept on disk, where,
        and how much of the machine the node may use).

    """

    name: str
    kind: str
    default: Any
    unit: str
    description: str
    low: float | None = None
    high: float | None = None
    low_open: bool = False
    high_open: bool = False
    choices: tuple[str, ...] | None = None
    stage: str = 'geometry'
    max_length: int | None = None
    pattern: str | None = None
    pattern_text: str = ''
    read_only: bool = False

    def allowed(self) -> str:
        """Human-readable allowed range."""
        if self.pattern is not None:
            return self.pattern_text or f'a string matching {self.pattern}'
        if self.choices is not None:
            return ('any of ' if self.kind == 'str_list' else 'one of ') + ', '.join(
                repr(c) for c in self.choices)
        if self.kind == 'bool':
            return 'true or false'
        if self.low is None and self.high is None:
            return 'any finite number' if self.kind in ('float', 'int') else self.kind
        lo = '-inf' if self.low is None else _fmt(self.low)
        hi = 'inf' if self.high is None else _fmt(self.high)
        lb = '(' if (self.low_open or self.low is None) else '['
        rb = ')' if (self.high_open or self.high is None) else ']'
        unit = f' {self.unit}' if self.unit else ''
        return f'{lb}{lo}, {hi}{rb}{unit}'

    def check(self, value: Any) -> Any:
        """Return ``value`` coerced to this parameter's type, or raise ParameterError."""
        if self.kind == 'float':
            return self._check_number(_as_float(self, value))
        if self.kind == 'int':
            if isinstance(value, bool) or not (
                    isinstance(value, int) or (isinstance(value, float) and value.is_integer())):
                raise ParameterError(self.name, value, 'an integer in ' + self.allowed())
            return int(self._check_number(int(value)))
        if self.kind == 'bool':
            if not isinstance(value, bool):
                raise ParameterError(self.name, value, 'true or false')
            return value
        self._check_length(value)
        if self.kind == 'str':
            if not isinstance(value, str):
                raise ParameterError(self.name, value, self.allowed())
            if self.pattern is not None and re.fullmatch(self.pattern, value) is None:
                raise ParameterError(self.name, _shown(value), self.allowed())
            if self.choices is not None and value not in self.choices:
                hint = did_you_mean(value, self.choices)
                hint = f' ({hint[2:]})' if hint else ''
                raise ParameterError(self.name, value, self.allowed(),
                                     f'{self.name} = {echo(value)} is unknown{hint}; '
                                     f'allowed: {self.allowed()}')
            return value
        if self.kind == 'float_list':
            if isinstance(value, (str, bytes)) or not hasattr(value, '__iter__'):
                raise ParameterError(self.name, value, 'a list of numbers')
            items = list(value)
            return tuple(self._check_number(_as_float(self, v), whole=items) for v in items)
        if self.kind == 'str_list':
            if isinstance(value, (str, bytes)) or not hasattr(value, '__iter__') or not all(
                    isinstance(v, str) for v in value):
                raise ParameterError(self.name, value, 'a list of strings')
            bad = [v for v in value if self.choices is not None and v not in self.choices]
            if bad:
                raise ParameterError(self.name, list(value), self.allowed(),
                                     f'{self.name}: {echo(bad[0])} is unknown; allowed: '
                                     f'{self.allowed()}')
            return tuple(value)
        raise AssertionError(self.kind)

    def _check_length(self, value):
        """Refuse a list or string longer than ``max_length``, without reading it."""
        if self.max_length is None or not hasattr(value, '__len__'):
            return
        n = len(value)
        if n > self.max_length:
            what = 'characters' if isinstance(value, str) else 'items'
            raise ParameterError(self.name, f'{n} {what}', f'at most {self.max_length} {what}',
                                 f'{self.name}: {n} {what}; allowed: at most '
                                 f'{self.max_length} {what}')

    def _check_number(self, x, whole=None):
        finite = math.isfinite(x)
        bad = not finite or (
            (self.low is not None and (x < self.low or (self.low_open and x == self.low)))
            or (self.high is not None and (x > self.high or (self.high_open and x == self.high))))
        if not bad:
            return x
        shown = x if whole is None else _shown(whole)     # the list only when it is wrong
        if not finite:
            raise ParameterError(self.name, shown, 'a finite number in ' + self.allowed())
        raise ParameterError(self.name, shown, self.allowed(),
                             f'{self.name} = {format_value(shown)} is out of range; '
                             f'allowed: {self.allowed()}')


def _fmt(x: float) -> str:
    return f'{x:g}'


def format_value(v):
    """Return a value as an error message shows it (numbers with %g, lists of them)."""
    if isinstance(v, list):
        return '[' + ', '.join(_fmt(float(x)) for x in v) + ']'
    return _fmt(v) if isinstance(v, (int, float)) else repr(v)


def _as_float(spec: ParamSpec, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ParameterError(spec.name, _shown(value), 'a number in ' + spec.allowed())
    try:
        return float(value)
    except OverflowError:                       # an integer beyond double range
        digits = int(abs(value).bit_length() * 0.30103) + 1
        raise ParameterError(spec.name, f'an integer of about {digits} digits',
                             'a number in ' + spec.allowed(),
                             f'{spec.name} = an integer of about {digits} digits is beyond '
                             f'double range; allowed: {spec.allowed()}') from None


def _shown(value: Any) -> Any:
    """Return ``value``, or a short stand-in when its text is long."""
    text = repr(value)
    return value if len(text) <= 80 else f'{text[:60]}... ({len(text)} characters)'


def parameter(default, unit, description, *, kind='float', low=None, high=None,
              low_open=False, high_open=False, choices=None, stage='geometry', why=None,
              max_length=None, pattern=None, pattern_text='', read_only=False):
    """
    Declare a parameter field (its spec lives in the field's metadata).

    ``why`` gives the reason of the bounds; it is appended to the description, and so is
    "read-only after start-up" for a ``read_only`` one.  Lists hold at most
    :data:`MAX_LIST_ITEMS` items and strings :data:`MAX_STRING_CHARS` characters unless
    ``max_length`` says otherwise.
    """
    if why:
        description = f'{description}; bounds: {why}'
    if read_only and 'read-only after start-up' not in description:
        description = f'{description}; read-only after start-up'
    if max_length is None and kind.endswith('_list'):
        max_length = MAX_LIST_ITEMS
    elif max_length is None and kind == 'str':
        max_length = MAX_STRING_CHARS
    spec = {'kind': kind, 'default': default, 'unit': unit, 'description': description,
            'low': low, 'high': high, 'low_open': low_open, 'high_open': high_open,
            'choices': choices, 'stage': stage, 'max_length': max_length,
            'pattern': pattern, 'pattern_text': pattern_text, 'read_only': read_only}
    return field(default=default, metadata={'spec': spec})


class ParameterGroup:
    """Base of the keyword-only parameter groups: validate every field on construction."""

    _prefix = ''

    def __post_init__(self):
        for f in dataclasses.fields(self):
            spec = spec_of(self._prefix, f)
            object.__setattr__(self, f.name, spec.check(getattr(self, f.name)))
        self._check()

    def _check(self):
        pass


def spec_of(prefix: str, f: dataclasses.Field) -> ParamSpec:
    """Return the :class:`ParamSpec` a :func:`parameter` field declares, under ``prefix``."""
    name = f'{prefix}.{f.name}' if prefix else f.name
    return ParamSpec(name=name, **f.metadata['spec'])


def collect_specs(cls, prefix: str = '') -> dict[str, ParamSpec]:
    """
    Return ``{dotted name: ParamSpec}`` of a tree of declaration dataclasses, in order.

    A field declared with :func:`parameter` is a parameter; any other field is a sub-tree
    (its ``default_factory``), named by its class's ``_prefix`` or by the field's name.
    """
    specs = {}
    for f in dataclasses.fields(cls):
        if 'spec' in f.metadata:
            s = spec_of(prefix, f)
            specs[s.name] = s
        elif f.default_factory is not dataclasses.MISSING:
            sub = f.default_factory
            specs.update(collect_specs(sub, getattr(sub, '_prefix', '')
                                       or f'{prefix}.{f.name}'.strip('.')))
    return specs


def _replace_tree(obj, tree: dict):
    # a group's subtree is a dict; a leaf's value is checked by its spec, whatever it is
    changes = {k: (_replace_tree(getattr(obj, k), v)
                   if isinstance(v, dict) and dataclasses.is_dataclass(getattr(obj, k)) else v)
               for k, v in tree.items()}
    return dataclasses.replace(obj, **changes) if changes else obj


class FlatNames:
    """
    Dotted names over a tree of declaration dataclasses (a mixin of the top dataclass).

    ``from_flat({'fastener.slope': 0.2}, base)`` builds a copy of ``base`` (default: the
    defaults) with those values, each group validated again; ``replace(**values)`` is the
    same on ``self``; ``to_flat()`` gives every value back (lists for list parameters).
    """

    @classmethod
    def flat_specs(cls) -> dict[str, ParamSpec]:
        """``{dotted name: ParamSpec}`` of every parameter of the tree, in order."""
        return _flat_specs(cls)

    @classmethod
    def from_flat(cls, values: Mapping[str, Any], base=None):
        """
        Build from ``{dotted name: value}`` over ``base``.

        Raises
        ------
        ParameterError
            For an unknown name (with a did-you-mean) or a value out of range.

        """
        specs = cls.flat_specs()
        tree: dict = {}
        for name in values:
            if name not in specs:
                raise unknown_parameter(name, values[name], specs)
        order = {n: i for i, n in enumerate(specs)}
        for name in sorted(values, key=order.__getitem__):
            node = tree
            *path, leaf = name.split('.')
            for part in path:
                node = node.setdefault(part, {})
            node[leaf] = values[name]
        return _replace_tree(base if base is not None else cls(), tree)

    def replace(self, **values):
        """Return a copy with dotted names changed; use ``**{'fastener.slope': 0.2}``."""
        return self.from_flat(values, base=self)

    def to_flat(self) -> dict[str, Any]:
        """All parameters as ``{dotted name: value}`` (lists for list parameters)."""
        out = {}
        for name in self.flat_specs():
            v = self
            for part in name.split('.'):
                v = getattr(v, part)
            out[name] = list(v) if isinstance(v, tuple) else v
        return out


@functools.lru_cache(maxsize=None)
def _flat_specs(cls):
    return collect_specs(cls)


def parameter_table(specs, markdown=True) -> str:
    """
    Render the declarations of ``specs`` ({name: ParamSpec}) as a table.

    Columns: name, default, unit, allowed range, description (the parameter tables of
    docs/parameters.md are this output).
    """
    def default(s):
        v = s.default
        return str(list(v)) if isinstance(v, tuple) else str(v)
    rows = [(f'`{n}`', default(s), s.unit or '-', s.allowed(), s.description)
            for n, s in specs.items()]
    if not markdown:
        return '\n'.join('  '.join(r) for r in rows)
    head = '| name | default | unit | allowed | description |\n|---|---|---|---|---|'
    body = ['| ' + ' | '.join(c.replace('|', '\\|') for c in r) + ' |' for r in rows]
    return head + '\n' + '\n'.join(body)
