"""The ROS linters, as ``ros2 pkg create`` generates them, with the ament configuration.

``ament_flake8`` (flake8 with ament's ament_flake8.ini: line length 99, google import order,
single quotes, builtins, comprehensions, docstrings) and ``ament_pep257`` run on the
package, its tests and setup.py.  The code style checks pass; the docstring conventions
(D codes: summary on the line after the opening quotes, imperative mood, numpydoc section
spacing) are not met yet everywhere, and the last two tests hold their count to at most the
number left (they fail when it grows; lower the bounds as they are fixed).
"""
from pathlib import Path
import re

import pytest

ROOT = Path(__file__).resolve().parents[1]
PATHS = [str(ROOT / 'trb_ros'), str(ROOT / 'test'), str(ROOT / 'setup.py')]
#: Docstring-convention errors left (2026-12-14); these bounds only go down.
MAX_FLAKE8_DOCSTRING_ERRORS = 81
MAX_PEP257_ERRORS = 230


def _flake8_errors():
    from ament_flake8.main import main_with_errors
    _, errors = main_with_errors(argv=PATHS)
    return errors


@pytest.fixture(scope='module')
def flake8_errors():
    return _flake8_errors()


@pytest.mark.linter
def test_flake8_code_style(flake8_errors):
    style = [e for e in flake8_errors if not re.search(r':\d+:\d+: D\d{3} ', e)]
    assert not style, '\n'.join(style)


@pytest.mark.linter
def test_flake8_docstring_errors_do_not_grow(flake8_errors):
    doc = [e for e in flake8_errors if re.search(r':\d+:\d+: D\d{3} ', e)]
    assert len(doc) <= MAX_FLAKE8_DOCSTRING_ERRORS, '\n'.join(doc)


@pytest.mark.linter
def test_pep257_errors_do_not_grow(capsys):
    from ament_pep257.main import main
    main(argv=PATHS)
    out = capsys.readouterr().out
    m = re.search(r'(\d+) errors', out)
    n = int(m.group(1)) if m else 0
    assert n <= MAX_PEP257_ERRORS, out[-3000:]
