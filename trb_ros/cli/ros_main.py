"""
The two ROS console scripts' first lines: a stop signal during the start-up is a clean stop.

SIGTERM and SIGHUP stop the process as SIGINT does from the first line on (until rclpy's
own handlers take over), so that a stop at any moment of the start-up, while the ROS
libraries are still loading, exits 0 with no traceback.  ``trb_spectra_node`` and
``trb_spectra_fleet`` are :func:`run_ros_main` of :mod:`trb_ros.ros.node` and
:mod:`trb_ros.ros.fleet`.
"""
import importlib
import signal


def _interrupt(signum, frame):
    raise KeyboardInterrupt


def run_ros_main(module: str, args=None) -> int:
    """Load ``trb_ros.ros.<module>`` and run its ``main(args)``; a stop on the way is 0."""
    for s in (signal.SIGTERM, signal.SIGHUP):
        signal.signal(s, _interrupt)
    try:
        return importlib.import_module(f'trb_ros.ros.{module}').main(args)
    except KeyboardInterrupt:           # before the run's own handling of a stop
        return 0
