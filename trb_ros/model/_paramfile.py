"""Reading ROS 2 parameter files (``<node>: ros__parameters: {...}``) into TRBParameters."""
from __future__ import annotations

from pathlib import Path
from typing import Any, Iterable

import yaml

from ._params import ParameterError, TRBParameters

__all__ = ['flatten_parameters', 'read_parameter_file', 'load_parameter_file']


class FileFormatError(ValueError):
    """A parameter file that cannot be read as a ROS 2 parameter file."""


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
        doc = yaml.safe_load(p.read_text())
    except FileNotFoundError:
        raise FileFormatError(f'{p}: no such parameter file') from None
    except (OSError, UnicodeDecodeError) as e:
        raise FileFormatError(f'{p}: cannot read: {e}') from None
    except yaml.YAMLError as e:
        raise FileFormatError(f'{p}: not valid YAML: {str(e).splitlines()[0]}') from None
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
