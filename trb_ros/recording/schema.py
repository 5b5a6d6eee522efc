"""
Message definitions as rosbag2 (Jazzy) stores them.

``ros2msg`` schemas with their dependencies, and each type's hash, read from the installed
message packages.
"""
from __future__ import annotations

import json
import os
from pathlib import Path
import re
import sys


__all__ = ['message_definition', 'type_hash', 'split_type_name', 'ROS_DISTRO']

ROS_DISTRO = 'jazzy'
_PRIMITIVES = {'bool', 'byte', 'char', 'float32', 'float64', 'int8', 'uint8', 'int16', 'uint16',
               'int32', 'uint32', 'int64', 'uint64', 'string', 'wstring'}


def _share_dirs():
    dirs = []
    for p in os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep):
        if p:
            dirs.append(Path(p) / 'share')
    dirs.append(Path(sys.prefix) / 'share')
    return dirs


def _msg_file(pkg, name, ext):
    for d in _share_dirs():
        f = d / pkg / 'msg' / f'{name}.{ext}'
        if f.exists():
            return f
    raise FileNotFoundError(f'no {pkg}/msg/{name}.{ext} under ' +
                            ', '.join(str(d) for d in _share_dirs()))


def _dependencies(pkg, text):
    deps = set()
    for line in text.splitlines():
        line = line.split('#', 1)[0].strip()
        if not line:
            continue
        t = line.split()[0]               # field or constant type (constants are primitive)
        t = re.sub(r'\[.*\]$', '', t)
        t = re.sub(r'<=\d+$', '', t)
        if t in _PRIMITIVES:
            continue
        if t == 'Header':
            t = 'std_msgs/Header'
        deps.add(t if '/' in t else f'{pkg}/{t}')
    return sorted(deps)


def split_type_name(type_name: str):
    """Return (package, type) of ``pkg/msg/Type`` (or ``pkg/Type``); ValueError otherwise."""
    parts = type_name.split('/')
    if len(parts) == 3:
        return parts[0], parts[2]
    if len(parts) == 2:
        return parts[0], parts[1]
    raise ValueError(f'type name {type_name!r}: expected pkg/msg/Type')


def message_definition(type_name: str) -> str:
    """
    Return the complete ``ros2msg`` definition of a type, as rosbag2 writes it.

    The .msg text, then each dependency once (depth first, sorted) after a line of 80
    ``=`` and ``MSG: pkg/Type``.
    """
    seen = set()

    def text_of(t):
        pkg, name = split_type_name(t)
        return pkg, _msg_file(pkg, name, 'msg').read_text()

    def rec(t):
        pkg, txt = text_of(t)
        out = txt
        for dep in _dependencies(pkg, txt):
            if dep not in seen:
                seen.add(dep)
                out += '\n' + '=' * 80 + '\nMSG: ' + dep + '\n' + rec(dep)
        return out
    return rec(type_name)


def type_hash(type_name: str) -> str:
    """``RIHS01_...`` type description hash from ``share/<pkg>/msg/<Type>.json``."""
    pkg, name = split_type_name(type_name)
    data = json.loads(_msg_file(pkg, name, 'json').read_text())
    full = f'{pkg}/msg/{name}'
    for h in data.get('type_hashes', []):
        if h.get('type_name') == full:
            return h['hash_string']
    raise KeyError(f'no type hash for {full}')
