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
__all__ = ['Section', 'SectionOutputs', 'SectionError', 'NODE_PASSAGES_KEPT', 'check_speed']


def __getattr__(name):
    """
    Give the names of :mod:`.section` on first use (PEP 562).

    Its imports (the pad fits' scipy.optimize and scipy.stats) take about a second, which a
    tool that only reads messages or answers ``--help`` (:mod:`trb_ros.live.alarms` through
    :mod:`trb_ros.ros.messages`) does not need to pay.
    """
    if name in __all__:
        from . import section
        return getattr(section, name)
    raise AttributeError(f'module {__name__!r} has no attribute {name!r}')
