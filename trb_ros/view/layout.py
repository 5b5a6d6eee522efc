"""
The Foxglove layout of a line and one of its sections (no rclpy; the SDK's layout model).

:func:`line_layout` gives the layout docs/foxglove/ ships: the line picture (3D panel on
``/trb_foxglove/line``) over the chosen figure against chainage; beside them one section's
spectra (level against Hz, the latest message), its third octaves, its band levels over time
and its pad trend (K0 and K(f*) with their 90 % intervals, the pads' temperature).  Every path
names a channel :mod:`trb_ros.ros.foxglove_bridge` serves and a field :mod:`.channels` writes.
"""
from __future__ import annotations

__all__ = ['line_layout', 'LINE_TOPIC', 'ALONG_LINE_TOPIC', 'layout_paths']

LINE_TOPIC = '/trb_foxglove/line'
ALONG_LINE_TOPIC = '/trb_foxglove/along_line'
_COMPONENTS = ('wheelset', 'rail', 'bridge')


def line_layout(section: str, figure: str = 'vlz_max_db'):
    """
    Give the layout for ``section`` (its node name, e.g. ``/line1/bridge_017/trb_spectra``).

    Returns a ``foxglove.layouts.Layout``; ``.to_json()`` is the file Foxglove imports.
    """
    import foxglove.layouts as fl

    def xy(topic, x, ys, title, y_label, x_label):
        return fl.PlotPanel(title=title, config=fl.PlotConfig(
            x_axis_val='currentCustom',
            x_axis_path=fl.PlotXAxisPath(value=f'{topic}.{x}[:]', enabled=True),
            x_axis_label=x_label, y_axis_label=y_label, show_legend=True,
            paths=[fl.PlotSeries(value=f'{topic}.{y}[:]', enabled=True, label=label)
                   for y, label in ys]))

    def over_time(topic, ys, title, y_label):
        return fl.PlotPanel(title=title, config=fl.PlotConfig(
            x_axis_val='timestamp', y_axis_label=y_label, show_legend=True,
            paths=[fl.PlotSeries(value=f'{topic}.{y}', enabled=True, label=label,
                                 timestamp_method='receiveTime') for y, label in ys]))
    spectra = xy(f'{section}/spectra', 'frequency_hz',
                 [(f'{m}.{c}', f'{m} {c}') for m in ('CS', 'FDS') for c in _COMPONENTS],
                 'spectra A(f)', 'm/s^2', 'frequency (Hz)')
    octaves = xy(f'{section}/third_octave', 'band_hz',
                 [(f'{m}.{c}', f'{m} {c}') for m in ('CS', 'FDS') for c in _COMPONENTS],
                 'third octaves', 'dB re 1e-6 m/s^2', 'band centre (Hz)')
    bands = over_time(f'{section}/bands', [(f'FDS.{c}.{figure}', f'FDS {c}')
                                           for c in _COMPONENTS], f'{figure} over time', 'dB')
    pads = over_time(f'{section}/pad_estimate', [
        ('k0_n_per_m', 'K0 at T_ref'), ('k0_ci90_low_n_per_m', 'K0 90 % low'),
        ('k0_ci90_high_n_per_m', 'K0 90 % high'), ('k0_declared_n_per_m', 'K0 declared'),
        ('stiffness_at_identified_n_per_m', 'K(f*) at T_ref'),
        ('stiffness_at_temperature_n_per_m', "K(f*) at the pads' temperature")],
        'pad trend', 'N/m')
    temperature = over_time(f'{section}/pad_estimate', [('temperature_c', "pads' temperature")],
                            "pads' temperature", 'degC')
    scene = fl.ThreeDeePanel(title='the line', config=fl.ThreeDeeConfig(
        follow_tf='line', topics={LINE_TOPIC: fl.BaseRendererSceneUpdateTopicSettings(
            visible=True)}))
    along = xy(ALONG_LINE_TOPIC, 'chainage_m', [('value', figure)], f'{figure} along the line',
               figure, 'chainage (m)')

    def column(*panels, proportions=None):
        return fl.SplitContainer(direction='column', items=[
            fl.SplitItem(proportion=(proportions or [1] * len(panels))[i], content=p)
            for i, p in enumerate(panels)])
    return fl.Layout(content=fl.SplitContainer(direction='row', items=[
        fl.SplitItem(proportion=1, content=column(scene, along, proportions=[2, 1])),
        fl.SplitItem(proportion=1, content=column(spectra, octaves)),
        fl.SplitItem(proportion=1, content=column(bands, pads, temperature))]))


def layout_paths(layout_json: str) -> list:
    """Give every message path a layout's panels read (its plots' series and x axes)."""
    import json
    out = []

    def walk(node):
        if isinstance(node, dict):
            for k, v in node.items():
                if k in ('paths',) and isinstance(v, list):
                    out.extend(p['value'] for p in v if isinstance(p, dict) and 'value' in p)
                elif k in ('xAxisPath',) and isinstance(v, dict) and 'value' in v:
                    out.append(v['value'])
                else:
                    walk(v)
        elif isinstance(node, list):
            for v in node:
                walk(v)
    walk(json.loads(layout_json))
    return out
