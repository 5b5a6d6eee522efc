"""
``trb_spectra_fleet``: the console script; a stop signal during the start-up is a clean stop.

SIGTERM and SIGHUP stop the process as SIGINT does from the first line on (until rclpy's
own handlers take over), so that a stop at any moment of the start-up, while the ROS
libraries are still loading, exits 0 with no traceback.  The fleet itself is
:func:`trb_ros.ros.fleet.main`.
"""
import signal
import sys


def _interrupt(signum, frame):
    raise KeyboardInterrupt


def main(args=None) -> int:
    """Console entry point ``trb_spectra_fleet`` (``ros2 run trb_ros trb_spectra_fleet``)."""
    for s in (signal.SIGTERM, signal.SIGHUP):
        signal.signal(s, _interrupt)
    try:
        from ..ros.fleet import main as run
        return run(args)
    except KeyboardInterrupt:           # before the run's own handling of a stop
        return 0


if __name__ == '__main__':
    sys.exit(main())
