"""
The two ROS console scripts' first lines: a stop signal during the start-up is a clean stop.

SIGINT, SIGTERM and SIGHUP set a flag from the first line on (until rclpy's own handlers
take over, :func:`trb_ros.host.stop_early_on_signals`), which the start-up looks at between
its steps, so that a stop at any moment of the start-up, while the ROS libraries are still
loading, exits 0 with no traceback.  ``trb_spectra_node`` and ``trb_spectra_fleet`` are
:func:`run_ros_main` of :mod:`trb_ros.ros.node` and :mod:`trb_ros.ros.fleet`.
"""
import importlib

from ..host import EARLY_STOP, ignore_stop_signals, stop_early_on_signals


def run_ros_main(module: str, args=None) -> int:
    """Load ``trb_ros.ros.<module>`` and run its ``main(args)``; a stop on the way is 0."""
    stop_early_on_signals()
    try:
        main = importlib.import_module(f'trb_ros.ros.{module}').main
        return 0 if EARLY_STOP.is_set() else main(args)
    except KeyboardInterrupt:           # a library's own handling of a signal
        return 0
    finally:
        ignore_stop_signals()           # on the way out a stop has nothing left to stop
