"""
YAML for the texts we write and read back ourselves, through libyaml when PyYAML has it.

The recorder writes rosbag2's metadata and a QoS profile list per channel for every file, and
the node encodes its QoS profiles at start-up: PyYAML's pure-Python emitter took 21 ms a file
(a fleet of 200 sections spent over 4 s of its stop in it), libyaml 2.8 ms, with the same
text (a test).  A user's files are not read here: their error messages stay PyYAML's.
"""
from __future__ import annotations

import yaml

#: libyaml's safe dumper and loader, or PyYAML's own where it was built without libyaml
_DUMPER = getattr(yaml, 'CSafeDumper', yaml.SafeDumper)
_LOADER = getattr(yaml, 'CSafeLoader', yaml.SafeLoader)


def safe_dump(data, **kwargs) -> str:
    """Return ``data`` as YAML text, as ``yaml.safe_dump`` does."""
    return yaml.dump(data, Dumper=_DUMPER, **kwargs)


def safe_load(text):
    """Return the data of a YAML text, as ``yaml.safe_load`` does."""
    return yaml.load(text, Loader=_LOADER)
