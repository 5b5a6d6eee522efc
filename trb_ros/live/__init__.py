"""
The live core: what a section does between its inputs and its outputs, with no ROS.

- :mod:`~trb_ros.live.section`: :class:`Section`, the one owner of a section's state, and
  :class:`SectionOutputs`, what it emits;
- :mod:`~trb_ros.live.latest`: :class:`LatestJobThread`, the "latest job wins" thread;
- :mod:`~trb_ros.live.worker`: the recompute worker, the model pool, the process's share;
- :mod:`~trb_ros.live.identify`: the pad fits off the input thread;
- :mod:`~trb_ros.live.acceleration`: raw samples cut into passage windows;
- :mod:`~trb_ros.live.alarms`: every alarm rule (bands, pad drift, residual);
- :mod:`~trb_ros.live.health`: the section's counters and its health report;
- :mod:`~trb_ros.live.stamps`: stamps as text, nanoseconds, seconds.

Nothing here imports rclpy, a message package or :mod:`trb_ros.ros` (``test_layers``).
"""
from .section import check_speed, NODE_PASSAGES_KEPT, Section, SectionError, SectionOutputs

__all__ = ['Section', 'SectionOutputs', 'SectionError', 'NODE_PASSAGES_KEPT', 'check_speed']
