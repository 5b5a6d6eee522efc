"""What loads without rclpy, checked in a fresh interpreter (a child process)."""
import subprocess
import sys


def test_the_core_and_the_nodes_parts_load_without_rclpy():
    # the physics, the file format and the studies never need rclpy; the node's parts
    # (codecs, settings, worker, health, recorder) load it only when a node runs, so their
    # tests and the sweep's worker processes start without the ROS client library
    code = ('import sys, trb_ros.model, trb_ros.reference, trb_ros.recording.mcap, '
            'trb_ros.studies.sweep, trb_ros.studies.calibration, trb_ros.ros.messages, '
            'trb_ros.ros.settings, trb_ros.cli.spectra, trb_ros.ros.interface, '
            'trb_ros.live.worker, trb_ros.live.health, trb_ros.ros.recording, '
            'trb_ros.ros.sections, trb_ros.live, '
            'trb_ros.measurement, trb_ros.live.identify, trb_ros.live.acceleration, trb_ros.line; '
            'print(sorted(m for m in sys.modules if m.split(".")[0] in ("rclpy", "rosbags")))')
    r = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip() == '[]'
