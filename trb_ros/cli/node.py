"""``trb_spectra_node``: the console script of :func:`trb_ros.ros.node.main`."""
import sys

from .ros_main import run_ros_main


def main(args=None) -> int:
    """Console entry point ``trb_spectra_node`` (``ros2 run trb_ros trb_spectra_node``)."""
    return run_ros_main('node', args)


if __name__ == '__main__':
    sys.exit(main())
