"""The public API and the layering rules of the package."""
import subprocess
import sys

import trb_ros.model as model


def test_core_never_imports_rclpy():
    code = ('import sys, trb_ros.model, trb_ros.reference, trb_ros.conversions, '
            'trb_ros.node_params, trb_ros.tools.spectra_cli, trb_ros.interface, '
            'trb_ros.worker, trb_ros.health, trb_ros.recording; '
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
