"""
The line as an operator sees it: Foxglove channels of typed numbers, and the line picture.

No rclpy: :mod:`.channels` turns the decoded outputs of a section (``~/bands``, ``~/spectra``,
``~/third_octave``, ``~/passage``, ``~/pad_estimate``, ``~/residual``, its health status) into
JSON objects of numbers with their JSON schemas (units in each field's description);
:mod:`.line` draws the line (each span along its chainage coloured by its alarm level, each
train at its last reported chainage) as a ``foxglove.SceneUpdate`` and one figure against
chainage.  The ROS side (:mod:`trb_ros.ros.foxglove_bridge`) subscribes and serves them.

Public catalogue: :data:`OUTPUT_KINDS`, :func:`schema_of`, :func:`render`,
:func:`unit_of`, :class:`LineState`, :class:`SectionView`, :func:`line_scene`,
:func:`figure_along_line`; :func:`line_layout` (the Foxglove layout docs/foxglove/ ships) and
:func:`layout_paths`; the line's channel names :data:`LINE_TOPIC`, :data:`ALONG_LINE_TOPIC`.
"""
from .channels import OUTPUT_KINDS, render, schema_of, unit_of
from .layout import ALONG_LINE_TOPIC, layout_paths, line_layout, LINE_TOPIC
from .line import figure_along_line, line_scene, LineState, SectionView

__all__ = ['OUTPUT_KINDS', 'render', 'schema_of', 'unit_of', 'LineState', 'SectionView',
           'line_scene', 'figure_along_line', 'line_layout', 'layout_paths', 'LINE_TOPIC',
           'ALONG_LINE_TOPIC']
