"""Test session set-up: ROS isolation variables before anything imports rclpy."""
import os
from pathlib import Path
import sys

os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
os.environ.setdefault('ROS_DOMAIN_ID', str(os.getpid() % 100 + 1))
os.environ.setdefault('MPLBACKEND', 'Agg')
sys.path.insert(0, str(Path(__file__).parent))

import pytest  # noqa: E402


@pytest.fixture
def ros():
    """Give a fresh rclpy Context with an executor, torn down after the test."""
    from ros_harness import RosHarness
    h = RosHarness()
    try:
        yield h
    finally:
        h.close()
