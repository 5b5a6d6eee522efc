"""
The ROS linters, as ``ros2 pkg create`` generates them, with the ament configuration.

``ament_flake8`` (flake8 with ament's ament_flake8.ini: line length 99, google import order,
single quotes, builtins, comprehensions, docstrings) and ``ament_pep257`` (the ROS
docstring conventions) run on the package, its tests and setup.py.
"""
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
PATHS = [str(ROOT / 'trb_ros'), str(ROOT / 'test'), str(ROOT / 'setup.py')]


@pytest.mark.slow
@pytest.mark.linter
def test_flake8():
    from ament_flake8.main import main_with_errors
    rc, errors = main_with_errors(argv=PATHS)
    assert rc == 0, f'Found {len(errors)} code style errors / warnings:\n' + '\n'.join(errors)


@pytest.mark.linter
def test_pep257():
    from ament_pep257.main import main
    rc = main(argv=PATHS)
    assert rc == 0, 'Found code style errors / warnings (see the output above)'
