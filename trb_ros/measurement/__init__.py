"""
Measured vibration against the model: residuals and the pads' state (no rclpy).

Public catalogue (the modules named ``_x`` are private):

Measured data
    :class:`Passage`, :class:`MeasuredSpectrum` (third-octave levels, dB re 1e-6 m/s²),
    :func:`read_passages_csv`, :func:`passages_from_rows`, :data:`PASSAGE_COLUMNS`,
    :func:`check_bands` (every band in the analysis range), :func:`at_temperature` (the
    pads' temperature of a passage, its own or the case's, in the WLF law's range),
    :class:`MeasurementError` (one line: what and why).
Raw accelerations
    :func:`window_levels`: third-octave levels of an acceleration record (m/s²), lost
    samples filled (:class:`WindowInfo`: what was lost and how uncertain the fill is).
Identification
    :func:`identify_pads` -> :class:`PadEstimate` (with :class:`ComponentLevels`; its flat
    schema :data:`PAD_ESTIMATE_FIELDS`, :data:`PAD_PARAMETER_FIELDS`, :data:`PAD_LIST_FIELDS`),
    :data:`FITTABLE`, :data:`DEFAULT_FIT`, :func:`check_fit_names`.

This package imports numpy, scipy and :mod:`trb_ros.model` only.
"""
from ._estimate import (ComponentLevels, IDENTIFIABLE_FACTOR, IDENTIFIABLE_SLOPE,
                        LOW_SENSITIVITY_DB, PAD_ESTIMATE_FIELDS, PAD_LIST_FIELDS,
                        PAD_PARAMETER_FIELDS,
                        PadEstimate)
from ._identify import check_fit_names, DEFAULT_FIT, FITTABLE, identify_pads
from ._passages import (at_temperature, check_bands, MeasuredSpectrum, MeasurementError,
                        MIN_BANDS, Passage, PASSAGE_COLUMNS, passages_from_rows,
                        read_passages_csv)
from ._raw import window_levels, WindowInfo

__all__ = ['Passage', 'MeasuredSpectrum', 'read_passages_csv', 'passages_from_rows',
           'PASSAGE_COLUMNS', 'MeasurementError', 'MIN_BANDS', 'identify_pads', 'PadEstimate',
           'ComponentLevels', 'FITTABLE', 'DEFAULT_FIT', 'check_fit_names',
           'IDENTIFIABLE_FACTOR', 'IDENTIFIABLE_SLOPE', 'window_levels', 'check_bands',
           'at_temperature', 'PAD_ESTIMATE_FIELDS', 'PAD_PARAMETER_FIELDS', 'PAD_LIST_FIELDS',
           'WindowInfo', 'LOW_SENSITIVITY_DB']
