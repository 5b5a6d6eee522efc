"""What loads without rclpy, checked in a fresh interpreter (a child process)."""
import subprocess
import sys


def _printed(code: str) -> str:
    """Run ``code`` in a fresh interpreter; give what it printed (it must exit 0)."""
    r = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    return r.stdout.strip()


def test_the_core_and_the_nodes_parts_load_without_rclpy():
    # the physics, the file format and the studies never need rclpy; the node's parts
    # (codecs, settings, worker, health, recorder, the live section) load it only when a node
    # runs, so their tests and the sweep's worker processes start without the ROS client library
    assert _printed(
        'import sys, trb_ros.model, trb_ros.reference, trb_ros.recording.mcap, '
        'trb_ros.studies.sweep, trb_ros.studies.calibration, trb_ros.ros.messages, '
        'trb_ros.ros.settings, trb_ros.cli.spectra, trb_ros.ros.interface, '
        'trb_ros.live.worker, trb_ros.live.health, trb_ros.ros.recording, '
        'trb_ros.ros.sections, trb_ros.live, trb_ros.live.section, '
        'trb_ros.measurement, trb_ros.live.identify, trb_ros.live.acceleration, trb_ros.line; '
        'print(sorted(m for m in sys.modules if m.split(".")[0] in ("rclpy", "rosbags")))'
    ) == '[]'


def test_a_tool_that_reads_messages_does_not_load_the_fits():
    # before: trb-review, trb-replay and every --help loaded the pad fits' scipy.optimize and
    # scipy.stats through trb_ros.live's package (1.6-1.9 s a start; 0.3-0.6 s now): the
    # codecs, the settings and the review load neither, nor the live core's section
    assert _printed(
        'import sys, trb_ros.ros.messages, trb_ros.ros.settings, trb_ros.ros.review, '
        'trb_ros.cli.review, trb_ros.cli.replay, trb_ros.measurement; '
        'print(sorted(m for m in ("scipy.optimize", "scipy.stats", "scipy.signal", '
        '"trb_ros.live.section", "trb_ros.live.identify") if m in sys.modules))') == '[]'
    # and the names load on first use, from the package as before
    assert _printed('from trb_ros.live import Section, check_speed; '
                    'import trb_ros.live as m; print(m.SectionError.__module__)'
                    ) == 'trb_ros.live.section'
