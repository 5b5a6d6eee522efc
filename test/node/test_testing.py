"""trb_ros.testing, the installed helper for integrators' launch-free node tests (issue 12)."""
from diagnostic_msgs.msg import DiagnosticArray
from trb_ros.ros.interface import LATCHED
from trb_ros.testing import RosHarness, start_node
from trb_ros.testing import trb_ros_harness, trb_spectra_node  # noqa: F401 - the fixtures


def test_the_readme_example(tmp_path):
    # the example of docs/testing.md, as written there
    with RosHarness() as ros:
        node = start_node(ros, tmp_path, **{'speed_mps': 20.0})
        probe = ros.node('my_probe')
        got = []
        probe.create_subscription(DiagnosticArray, '/trb_spectra/bands', got.append,
                                  LATCHED.profile())
        assert ros.spin_until(lambda: got, 30)
        assert node.last_result.parameters.speed_mps == 20.0
        # it records into tmp_path, not into the working directory
        assert node.get_parameter('record.directory').value == str(tmp_path)
    assert not ros.context.ok()                          # the Context is shut down
    assert list(tmp_path.glob('*.mcap'))                 # and the recording is there


def test_the_fixtures(trb_ros_harness, trb_spectra_node, tmp_path):  # noqa: F811
    assert trb_ros_harness.spin_until(lambda: trb_spectra_node.last_result is not None, 30)
    assert trb_spectra_node.get_fully_qualified_name() == '/trb_spectra'
    assert str(tmp_path / 'recordings') == trb_spectra_node.get_parameter(
        'record.directory').value
