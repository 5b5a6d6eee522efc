"""Reading ROS 2 parameter files (``<node>: ros__parameters: {...}``) into TRBParameters."""
from __future__ import annotations

from pathlib import Path
from typing import Any, Iterable

import yaml

from ._params import ParameterError, TRBParameters

__all__ = ['flatten_parameters', 'read_parameter_file', 'load_parameter_file',
           'safe_load_bounded', 'FileFormatError']


class FileFormatError(ValueError):
    """A parameter file that cannot be read as a ROS 2 parameter file."""


#: Limits of a parameter file: size (B), aliases (YAML ``*name``), nesting depth.
MAX_FILE_BYTES = 1 << 20
MAX_ALIASES = 64
MAX_DEPTH = 32


class _LimitExceeded(Exception):
    pass


class _BoundedLoader(yaml.SafeLoader):
    """PyYAML's safe loader with a bound on aliases and on nesting (no alias bombs)."""

    def __init__(self, stream):
        super().__init__(stream)
        self._aliases = 0
        self._depth = 0

    def compose_node(self, parent, index):
        if self.check_event(yaml.AliasEvent):
            self._aliases += 1
            if self._aliases > MAX_ALIASES:
                raise _LimitExceeded(f'more than {MAX_ALIASES} YAML aliases')
        self._depth += 1
        try:
            if self._depth > MAX_DEPTH:
                raise _LimitExceeded(f'nested deeper than {MAX_DEPTH} levels')
            return super().compose_node(parent, index)
        finally:
            self._depth -= 1


def safe_load_bounded(text: str, what: str = 'parameter file'):
    """
    Load YAML ``text`` with bounded aliases, depth and size; FileFormatError otherwise.

    Integers too long for Python (over 4300 digits), recursion and memory errors of the
    parser all become one FileFormatError line.
    """
    if len(text) > MAX_FILE_BYTES:
        raise FileFormatError(f'{what}: {len(text)} characters; allowed: at most '
                              f'{MAX_FILE_BYTES}')
    try:
        return yaml.load(text, Loader=_BoundedLoader)     # noqa: S506 - a SafeLoader
    except _LimitExceeded as e:
        raise FileFormatError(f'{what}: {e}; allowed: at most {MAX_ALIASES} aliases, '
                              f'{MAX_DEPTH} levels') from None
    except yaml.YAMLError as e:
        raise FileFormatError(f'{what}: not valid YAML: {str(e).splitlines()[0]}') from None
    except (ValueError, OverflowError, RecursionError, MemoryError) as e:
        raise FileFormatError(f'{what}: cannot be read: {type(e).__name__}: '
                              f'{str(e).splitlines()[0][:120] if str(e) else ""}') from None


def flatten_parameters(tree: dict, prefix: str = '') -> dict[str, Any]:
    """Flatten ``{'a': {'b': 1}}`` to ``{'a.b': 1}`` (ROS 2 nested parameter names)."""
    out = {}
    for k, v in tree.items():
        name = f'{prefix}.{k}' if prefix else str(k)
        if isinstance(v, dict):
            out.update(flatten_parameters(v, name))
        else:
            out[name] = v
    return out


def read_parameter_file(path, node_name: str | None = None) -> dict[str, Any]:
    """
    Flat ``{name: value}`` of one node's ``ros__parameters`` in a ROS 2 parameter file.

    The node is ``node_name`` (also matched by a ``/**`` wildcard entry); without it, the
    file must hold exactly one node.
    """
    p = Path(path)
    try:
        if p.stat().st_size > MAX_FILE_BYTES:
            raise FileFormatError(f'{p}: {p.stat().st_size} bytes; allowed: at most '
                                  f'{MAX_FILE_BYTES} for a parameter file')
        text = p.read_text()
    except FileNotFoundError:
        raise FileFormatError(f'{p}: no such parameter file') from None
    except (OSError, UnicodeDecodeError) as e:
        raise FileFormatError(f'{p}: cannot read: {e}') from None
    doc = safe_load_bounded(text, str(p))
    if not isinstance(doc, dict) or not doc:
        raise FileFormatError(f'{p}: expected "<node>: ros__parameters: {{...}}"')
    nodes = {k: v for k, v in doc.items() if isinstance(v, dict) and 'ros__parameters' in v}
    if not nodes:
        raise FileFormatError(f'{p}: expected "<node>: ros__parameters: {{...}}"')
    merged: dict[str, Any] = {}
    for key, body in nodes.items():
        names = {str(key).lstrip('/'), str(key)}
        if node_name is None or node_name in names or '**' in str(key):
            params = body['ros__parameters']
            if not isinstance(params, dict):
                raise FileFormatError(f'{p}: ros__parameters of {key} is not a mapping')
            merged.update(flatten_parameters(params))
    if node_name is None and len(nodes) > 1:
        raise FileFormatError(f'{p}: holds several nodes ({", ".join(map(str, nodes))}); '
                              'name one')
    for name, value in merged.items():
        if isinstance(value, str) and _looks_numeric(value):
            raise ParameterError(name, value, 'a number',
                                 f'{name} = {value!r} was read as a string; write exponents '
                                 f'with a sign (e.g. 4.0e+7) so ROS and YAML read a number')
    return merged


def _looks_numeric(s: str) -> bool:
    try:
        float(s)
    except ValueError:
        return False
    return True


def load_parameter_file(path, node_name: str | None = None, *,
                        ignore: Iterable[str] = ()) -> TRBParameters:
    """Read TRBParameters from a ROS 2 parameter file; names in ``ignore`` are skipped."""
    flat = read_parameter_file(path, node_name)
    skip = set(ignore)
    return TRBParameters.from_flat({k: v for k, v in flat.items() if k not in skip})
