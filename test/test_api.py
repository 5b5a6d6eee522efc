"""The public API and the layering rules of the package."""
import subprocess
import sys

import trb_ros.model as model


def test_core_never_imports_rclpy():
    code = ('import sys, trb_ros.model, trb_ros.reference, trb_ros.conversions, '
            'trb_ros.node_params, trb_ros.tools.spectra_cli, trb_ros.interface, '
            'trb_ros.worker, trb_ros.health, trb_ros.recording, trb_ros.sections; '
            'print(sorted(m for m in sys.modules if m.split(".")[0] in ("rclpy", "rosbags")))')
    r = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip() == '[]'


def test_public_catalogue():
    for name in model.__all__:
        assert hasattr(model, name), name
    assert not [n for n in model.__all__ if n.startswith('_')]
    assert issubclass(model.ParameterError, ValueError)
    assert issubclass(model.FileFormatError, ValueError)
    r = model.SpectraResult.__doc__
    assert 'model' in r and 'component' in r and 'frequency' in r   # documented axis order


def test_package_xml_declares_every_runtime_import():
    # issue 12: every third-party module trb_ros imports is an exec_depend of package.xml
    # (by its rosdep key) or listed there as pip-only (no rosdep key exists)
    import ast
    from pathlib import Path
    import re
    import sys
    root = Path(__file__).resolve().parents[1]
    xml = (root / 'package.xml').read_text()
    deps = set(re.findall(r'<exec_depend>([^<]+)</exec_depend>', xml))
    pip_only = set(re.search(r'pip-only: ([a-z0-9_ ]+) -->', xml).group(1).split())
    assert pip_only == {'mcap', 'threadpoolctl', 'dask', 'distributed', 'pyarrow'}
    keys = {'numpy': 'python3-numpy', 'scipy': 'python3-scipy', 'yaml': 'python3-yaml',
            'matplotlib': 'python3-matplotlib', 'pytest': 'python3-pytest'}
    found = set()
    for f in (root / 'trb_ros').rglob('*.py'):
        for node in ast.walk(ast.parse(f.read_text())):
            if isinstance(node, ast.Import):
                found |= {a.name.split('.')[0] for a in node.names}
            elif isinstance(node, ast.ImportFrom) and node.level == 0:
                found.add(node.module.split('.')[0])
    third = {m for m in found if m not in sys.stdlib_module_names and m != 'trb_ros'}
    for m in sorted(third):
        assert m in deps or keys.get(m) in deps or m in pip_only, (
            f'{m} is imported but package.xml neither declares it nor lists it as pip-only')
