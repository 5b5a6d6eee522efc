"""The public API and the layering rules of the package."""

import trb_ros.model as model


def test_public_catalogue():
    import trb_ros.measurement as measurement
    for pkg in (model, measurement):
        for name in pkg.__all__:
            assert hasattr(pkg, name), name
        assert not [n for n in pkg.__all__ if n.startswith('_')]
    assert issubclass(measurement.MeasurementError, ValueError)
    assert "order of ``correlation``'s axes" in measurement.PadEstimate.__doc__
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
    root = Path(__file__).resolve().parents[2]
    xml = (root / 'package.xml').read_text()
    deps = set(re.findall(r'<exec_depend>([^<]+)</exec_depend>', xml))
    pip_only = set(re.search(r'pip-only: ([a-z0-9_ ]+) -->', xml).group(1).split())
    assert pip_only == {'mcap', 'threadpoolctl', 'dask', 'distributed', 'pyarrow', 'foxglove'}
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


def _pinned(name):
    from pathlib import Path
    import re
    text = (Path(__file__).resolve().parents[2] / name).read_text()
    return {m.group(1).lower(): m.group(2)
            for m in re.finditer(r'^([A-Za-z0-9_.-]+)==(\S+)', text, re.M)}


def test_requirements_split_runtime_from_development_and_agree_with_package_xml():
    from pathlib import Path
    import re
    runtime, dev = _pinned('requirements.txt'), _pinned('requirements-dev.txt')
    assert not set(runtime) & set(dev), 'a package pinned in both files'
    xml = (Path(__file__).resolve().parents[2] / 'package.xml').read_text()
    exec_deps = set(re.findall(r'<exec_depend>([^<]+)</exec_depend>', xml))
    pip_only = set(re.search(r'pip-only: ([a-z0-9_ ]+) -->', xml).group(1).split())
    # package.xml's runtime keys and the PyPI distribution that provides each
    provides = {'rclpy': 'ros-jazzy-rclpy', 'rcl_interfaces': 'ros-jazzy-rclpy',
                'std_msgs': 'ros-jazzy-common-interfaces',
                'geometry_msgs': 'ros-jazzy-common-interfaces',
                'diagnostic_msgs': 'ros-jazzy-common-interfaces',
                'sensor_msgs': 'ros-jazzy-common-interfaces',
                'nav_msgs': 'ros-jazzy-common-interfaces',
                'python3-numpy': 'numpy', 'python3-scipy': 'scipy', 'python3-yaml': 'pyyaml',
                'python3-matplotlib': 'matplotlib', 'python3-pytest': 'pytest',
                'foxglove': 'foxglove-sdk'}
    for key in exec_deps | pip_only:
        assert provides.get(key, key) in runtime, f'{key} (package.xml) is not in requirements.txt'
    # the middleware: rclpy alone has none
    assert 'ros-jazzy-rmw-fastrtps-cpp' in runtime
    # what only development needs stays out of the runtime file
    for tool in ('colcon-common-extensions', 'flake8', 'ros-jazzy-ament-flake8', 'rosbags',
                 'mcap-ros2-support', 'setuptools'):
        assert tool in dev and tool not in runtime, tool


def _documented_parameters(doc):
    """Give the names of a numpydoc docstring's Parameters sections (None: it has none)."""
    import inspect
    import re
    lines = inspect.cleandoc(doc).splitlines()
    names, found = [], False
    for i, line in enumerate(lines[:-1]):
        if line.strip() not in ('Parameters', 'Other Parameters'):
            continue
        if not lines[i + 1].strip() or set(lines[i + 1].strip()) != {'-'}:
            continue
        found, indent = True, len(line) - len(line.lstrip())
        for j in range(i + 2, len(lines)):
            s = lines[j]
            if not s.strip():
                continue
            at = len(s) - len(s.lstrip())
            if at < indent or (j + 1 < len(lines) and lines[j + 1].strip()
                               and set(lines[j + 1].strip()) == {'-'}):
                break                                    # the next section
            m = re.match(r'\s*(\*{0,2}\w+(?:\s*,\s*\*{0,2}\w+)*)\s*(?::|$)', s)
            if at == indent and m:
                names += [n.strip().lstrip('*') for n in m.group(1).split(',')]
    return names if found else None


def test_every_documented_parameter_list_is_its_signature():
    # as python-control's docstring test: a numpydoc Parameters section names exactly the
    # parameters of the signature (no stale name, none left out), for every function, class
    # and method of every module of the package
    import importlib
    import importlib.util
    import inspect
    import pkgutil
    import trb_ros
    checked, wrong = 0, []
    for info in pkgutil.walk_packages(trb_ros.__path__, 'trb_ros.'):
        if not (importlib.util.find_spec(info.name).origin or '').endswith('.py'):
            continue                                     # the compiled kernel
        module = importlib.import_module(info.name)
        objects = []
        for name, obj in vars(module).items():
            if getattr(obj, '__module__', None) != module.__name__:
                continue
            if inspect.isfunction(obj) or inspect.isclass(obj):
                objects.append((name, obj))
            if inspect.isclass(obj):
                objects += [(f'{name}.{m}', f) for m, f in vars(obj).items()
                            if inspect.isfunction(f)]
        for name, obj in objects:
            documented = _documented_parameters(obj.__doc__ or '')
            if documented is None:
                continue
            signature = [p for p in inspect.signature(obj).parameters if p not in ('self', 'cls')]
            checked += 1
            if sorted(documented) != sorted(signature):
                wrong.append(f'{info.name}.{name}: documents {documented}, takes {signature}')
    assert checked >= 25, checked                        # the walk found the docstrings
    assert not wrong, '\n'.join(wrong)


def test_the_docstring_check_sees_a_stale_and_a_missing_name():
    doc = """
    Do it.

    Parameters
    ----------
    a, b : float
        Two numbers (m).
    old : int
        Gone from the signature.

    Returns
    -------
    x : float
    """
    assert _documented_parameters(doc) == ['a', 'b', 'old']
    assert _documented_parameters('Do it.') is None
