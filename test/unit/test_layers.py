"""
The layering rules of the package (docs/architecture.md), read from the source with ast.

Every import counts, at module level or inside a function.
"""
import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
PACKAGE = ROOT / 'trb_ros'
#: top-level modules that are ROS: the client library, its middleware layers, message packages
ROS_MODULES = ('rclpy', 'rcl_interfaces', 'rmw', 'rosidl_runtime_py', 'rosidl_parser',
               'builtin_interfaces', 'std_msgs', 'geometry_msgs', 'diagnostic_msgs',
               'sensor_msgs', 'nav_msgs', 'unique_identifier_msgs', 'ament_index_python')
#: the only places that may import them
ROS_SIDE = ('trb_ros/ros/', 'trb_ros/testing.py')


def module_name(path, root):
    parts = list(path.relative_to(root).with_suffix('').parts)
    return '.'.join(parts[:-1] if parts[-1] == '__init__' else parts)


def imports(path, root):
    """Yield (absolute module, imported names) for every import in one file."""
    tree = ast.parse(path.read_text())
    here = module_name(path, root).split('.')
    if path.name != '__init__.py':
        here = here[:-1]
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for a in node.names:
                yield a.name, ()
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = here[:len(here) - node.level + 1]
                mod = '.'.join(base + ([node.module] if node.module else []))
            else:
                mod = node.module
            yield mod, tuple(a.name for a in node.names)


def sources(root, *folders):
    for folder in folders:
        yield from sorted((root / folder).rglob('*.py'))


def is_ros(mod):
    top = mod.split('.')[0]
    return top in ROS_MODULES or top.endswith('_msgs')


def private_modules(mod, names):
    """Return the private parts of trb_ros that one import reaches: 'trb_ros.model._rail', ..."""
    out = []
    parts = mod.split('.')
    for i, p in enumerate(parts):
        if p.startswith('_') and not p.startswith('__'):
            out.append('.'.join(parts[:i + 1]))
            break
    for n in names:
        if n.startswith('_') and not n.startswith('__'):
            out.append(f'{mod}.{n}')
    return out


def owner(private):
    """Return the package a private module belongs to: 'trb_ros.model._rail' -> trb_ros.model."""
    parts = private.split('.')
    i = next(i for i, p in enumerate(parts) if p.startswith('_'))
    return '.'.join(parts[:i])


# -- the rules: each returns its breaches under one tree ('file: import') ---------------------
def ros_outside_the_ros_side(root):
    return [f'{f.relative_to(root).as_posix()}: {mod}' for f in sources(root, 'trb_ros')
            for mod, _ in imports(f, root)
            if is_ros(mod) and not f.relative_to(root).as_posix().startswith(ROS_SIDE)]


def core_reaching_out(root):
    return [f'{f.relative_to(root).as_posix()}: {mod}' for f in sources(root, 'trb_ros/model')
            for mod, _ in imports(f, root)
            if mod.startswith('trb_ros') and not mod.startswith('trb_ros.model')]


def plain_layers_reaching_ros(root):
    return [f'{f.relative_to(root).as_posix()}: {mod}'
            for f in sources(root, 'trb_ros/recording', 'trb_ros/studies', 'trb_ros/reference',
                             'trb_ros/report', 'trb_ros/measurement', 'trb_ros/line')
            for mod, _ in imports(f, root) if mod.startswith(('trb_ros.ros', 'trb_ros.cli'))]


def live_core_reaching_ros(root):
    """Find live-core imports of rclpy, a message package, ``ros/`` or ``cli/``."""
    return [f'{f.relative_to(root).as_posix()}: {mod}' for f in sources(root, 'trb_ros/live')
            for mod, _ in imports(f, root)
            if is_ros(mod) or mod.startswith(('trb_ros.ros', 'trb_ros.cli'))]


def private_imports_across_packages(root):
    bad = []
    for f in sources(root, 'trb_ros', 'benchmarks'):
        here = module_name(f, root)
        for mod, names in imports(f, root):
            if not mod.startswith('trb_ros'):
                continue
            for p in private_modules(mod, names):
                pkg = owner(p)
                if here != pkg and not here.startswith(pkg + '.'):
                    bad.append(f'{f.relative_to(root).as_posix()}: {p}')
    return bad


def cli_logic_taken(root):
    bad = []
    for f in sources(root, 'trb_ros', 'benchmarks', 'test'):
        if f.relative_to(root).as_posix().startswith('trb_ros/cli/'):
            continue
        for mod, names in imports(f, root):
            if mod.startswith('trb_ros.cli') and mod != 'trb_ros.cli.common':
                taken = [n for n in names if n != 'main'] if names else [mod]
                if mod == 'trb_ros.cli':
                    taken = []                  # 'from trb_ros.cli import spectra': a module
                bad += [f'{f.relative_to(root).as_posix()}: {mod}.{n}' for n in taken]
    return bad


def test_only_the_ros_side_imports_rclpy_or_message_packages():
    bad = ros_outside_the_ros_side(ROOT)
    assert not bad, bad


def test_the_physics_core_imports_nothing_of_ours_outside_it():
    bad = core_reaching_out(ROOT)
    assert not bad, bad


def test_the_file_format_and_the_studies_need_no_ros_side():
    bad = plain_layers_reaching_ros(ROOT)
    assert not bad, bad


def test_the_live_core_imports_no_ros():
    bad = live_core_reaching_ros(ROOT)
    assert not bad, bad


def test_nothing_outside_a_package_imports_its_private_modules():
    # the package code and the benchmarks; the tests of a component may reach into it
    bad = private_imports_across_packages(ROOT)
    assert not bad, bad


def test_clis_hold_no_logic_a_test_would_want_to_call():
    # a CLI module is an argparse main: the tests and the rest of the package take nothing
    # from it but `main` (trb_ros.cli.common is the harness the CLIs and benchmarks share:
    # one-line errors, exit codes, --set parsing)
    bad = cli_logic_taken(ROOT)
    assert not bad, bad


def test_every_console_script_is_a_main_of_trb_ros_cli_or_a_ros_node():
    import re
    text = (ROOT / 'setup.py').read_text()
    targets = re.findall(r"'[\w-]+ = ([\w.]+):main'", text)
    assert targets, 'no console scripts found in setup.py'
    for t in targets:
        assert t.startswith('trb_ros.cli.') or t in ('trb_ros.ros.node', 'trb_ros.ros.fleet'), t
    assert not any('bench' in t for t in targets), 'benchmarks are scripts, not entry points'


@pytest.mark.parametrize('where, snippet, rule', [
    ('trb_ros/studies/x.py', 'import rclpy\n', ros_outside_the_ros_side),
    ('trb_ros/report/x.py', 'from diagnostic_msgs.msg import KeyValue\n',
     ros_outside_the_ros_side),
    ('trb_ros/model/x.py', 'from ..ros.interface import TOPICS\n', core_reaching_out),
    ('trb_ros/recording/x.py', 'from ..ros import node\n', plain_layers_reaching_ros),
    ('trb_ros/live/x.py', 'from ..ros.messages import InputError\n', live_core_reaching_ros),
    ('trb_ros/live/x.py', 'import rclpy.node\n', live_core_reaching_ros),
    ('trb_ros/live/x.py', 'from std_msgs.msg import Header\n', live_core_reaching_ros),
    ('trb_ros/studies/x.py', 'from ..model._rail import rail_waves\n',
     private_imports_across_packages),
    ('benchmarks/x.py', 'from trb_ros.model import _params\n', private_imports_across_packages),
    ('test/test_x.py', 'from trb_ros.cli.review import summary_text\n', cli_logic_taken),
])
def test_the_rules_can_fail(tmp_path, where, snippet, rule):
    # each rule finds its breach in a file planted where it would be wrong, and only there
    (tmp_path / 'trb_ros').mkdir()
    assert rule(tmp_path) == []
    f = tmp_path / where
    f.parent.mkdir(parents=True, exist_ok=True)
    f.write_text(snippet)
    assert len(rule(tmp_path)) == 1


def test_a_private_import_inside_its_own_package_is_allowed(tmp_path):
    f = tmp_path / 'trb_ros/model/x.py'
    f.parent.mkdir(parents=True)
    f.write_text('from ._rail import rail_waves\nfrom . import _params\n')
    assert private_imports_across_packages(tmp_path) == []
