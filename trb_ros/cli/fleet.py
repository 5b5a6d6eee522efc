"""``trb_spectra_fleet``: the console script of :func:`trb_ros.ros.fleet.main`."""
import sys

from .ros_main import run_ros_main


def main(args=None) -> int:
    """Console entry point ``trb_spectra_fleet`` (``ros2 run trb_ros trb_spectra_fleet``)."""
    return run_ros_main('fleet', args)


if __name__ == '__main__':
    sys.exit(main())
