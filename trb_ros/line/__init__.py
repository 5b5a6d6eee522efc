"""
The line as it runs: sections at their chainages, the trains on them, passages (no rclpy).

Public catalogue (the modules named ``_x`` are private):

    :class:`Span`, :class:`LineIndex` (sections by chainage; routing a position to the
    spans it touches), :class:`PositionReport`, :class:`SectionOccupancy` (the trains on one
    span, entry, speed changes, exit, the silent-train timeout), :class:`TrainPassage` (one
    record per passage), :func:`occupied_interval`, :class:`LineError`.

Conventions: :mod:`trb_ros.line._occupancy`'s docstring (docs/line.md).
"""
from ._occupancy import (LineError, LineIndex, occupied_interval, PositionReport,
                         SectionOccupancy, Span, TrainPassage)

__all__ = ['LineError', 'LineIndex', 'occupied_interval', 'PositionReport',
           'SectionOccupancy', 'Span', 'TrainPassage']
