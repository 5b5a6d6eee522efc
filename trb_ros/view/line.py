"""
The line as a picture: each span along its chainage, coloured by its alarm level (no rclpy).

:class:`LineState` is what the bridge knows of the line (each section's chainage, span, alarm
levels and one chosen figure; each train's last reported chainage); :func:`line_scene` draws
it as a ``foxglove.SceneUpdate`` (the Foxglove SDK's scene schema; frame ``line``, x the
chainage in m): per section a box from its left bearing over its span, coloured by its band
alarm level, a thinner box above it coloured by its pad-drift level, and its name; per train
a marker at its chainage.  :func:`figure_along_line` gives the chosen figure against chainage,
for an XY plot.
"""
from __future__ import annotations

from dataclasses import dataclass, field
import math

__all__ = ['SectionView', 'LineState', 'line_scene', 'figure_along_line', 'LEVEL_COLOURS',
           'FRAME']

#: the scene's frame: x is the chainage (m), y across the line, z up
FRAME = 'line'
#: RGBA per alarm level (DiagnosticStatus: 0 OK, 1 WARN, 2 ERROR, 3 STALE / not known)
LEVEL_COLOURS = {0: (0.20, 0.70, 0.30, 1.0), 1: (1.00, 0.70, 0.10, 1.0),
                 2: (0.85, 0.15, 0.15, 1.0), 3: (0.55, 0.55, 0.55, 1.0)}


@dataclass
class SectionView:
    """One section as the line shows it (chainage and span in m; levels 0-3)."""

    chainage_m: float = math.nan
    span_m: float = math.nan
    level: int = 3
    pad_level: int = 3
    figure: float = math.nan


@dataclass
class LineState:
    """The sections and trains of the line, ``{node name: SectionView}``, ``{train: m}``."""

    sections: dict = field(default_factory=dict)
    trains: dict = field(default_factory=dict)

    def placed(self) -> list:
        """Give ``(name, SectionView)`` of the sections whose chainage and span are known."""
        return sorted(((n, s) for n, s in self.sections.items()
                       if math.isfinite(s.chainage_m) and math.isfinite(s.span_m)),
                      key=lambda x: x[1].chainage_m)


def line_scene(state: LineState):
    """Give the line picture as a ``foxglove.messages.SceneUpdate``."""
    from foxglove.messages import (Color, CubePrimitive, Pose, Quaternion, SceneEntity,
                                   SceneUpdate, SpherePrimitive, TextPrimitive, Vector3)

    def colour(level):
        r, g, b, a = LEVEL_COLOURS.get(int(level), LEVEL_COLOURS[3])
        return Color(r=r, g=g, b=b, a=a)

    def pose(x, z=0.0):
        return Pose(position=Vector3(x=float(x), y=0.0, z=float(z)),
                    orientation=Quaternion(x=0.0, y=0.0, z=0.0, w=1.0))
    entities = []
    for name, s in state.placed():
        mid = s.chainage_m + s.span_m / 2
        entities.append(SceneEntity(
            frame_id=FRAME, id=f'section:{name}',
            cubes=[CubePrimitive(pose=pose(mid), size=Vector3(x=s.span_m, y=3.0, z=1.0),
                                 color=colour(s.level)),
                   CubePrimitive(pose=pose(mid, 1.0), size=Vector3(x=s.span_m, y=1.0, z=0.3),
                                 color=colour(s.pad_level))],
            texts=[TextPrimitive(pose=pose(mid, 2.5), billboard=True, font_size=12.0,
                                 scale_invariant=True, color=colour(s.level),
                                 text=name.rsplit('/', 2)[-2] if name.count('/') > 1 else name)]))
    for train, x in sorted(state.trains.items()):
        entities.append(SceneEntity(
            frame_id=FRAME, id=f'train:{train}',
            spheres=[SpherePrimitive(pose=pose(x, 2.0), size=Vector3(x=4.0, y=4.0, z=4.0),
                                     color=Color(r=0.1, g=0.3, b=0.9, a=1.0))],
            texts=[TextPrimitive(pose=pose(x, 5.0), billboard=True, font_size=12.0,
                                 scale_invariant=True, text=train,
                                 color=Color(r=0.1, g=0.3, b=0.9, a=1.0))]))
    return SceneUpdate(entities=entities)


def figure_along_line(state: LineState, figure: str) -> dict:
    """Give ``{'figure', 'chainage_m': [...], 'value': [...], 'section': [...]}`` (XY plot)."""
    placed = state.placed()
    return {'figure': figure,
            'chainage_m': [s.chainage_m + s.span_m / 2 for _, s in placed],
            'value': [s.figure if math.isfinite(s.figure) else None for _, s in placed],
            'section': [n for n, _ in placed]}
