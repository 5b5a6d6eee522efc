"""
The train-rail-bridge (TRB) spectral model: dynamic flexibility method, CS and FDS pads.

Public catalogue (everything else is private; the modules named ``_x`` are private):

Inputs
    :class:`TRBParameters` (groups :class:`Vehicle`, :class:`Rail`, :class:`Fastener`,
    :class:`Bridge`, :class:`Excitation`, :class:`Analysis`), :data:`PARAMETER_SPECS`,
    :func:`load_parameter_file`, :class:`ParameterError`.
Model
    :class:`TRBModel` (cached stages), :class:`GeometryCache` (stages shared by models),
    :func:`compute_spectra`, :class:`SpectraResult`,
    :class:`BandTable`, :func:`band_summary`, :data:`PAD_SOLVERS`,
    :class:`NonFiniteResult`; what a case costs before it runs: :func:`estimate_cost`,
    :func:`check_cost`, :class:`CostEstimate`.
Components (closed forms the tools and the FE reference use)
    :func:`pad_stiffness` (Eq. 14, 28), :func:`contact_stiffness` (Eqs. 18-22),
    :func:`yang_fundamental_hz` (Eq. 26), :func:`required_approach_m`,
    :func:`third_octave_summary`, :class:`ThirdOctaveBands` (IEC 61260-1 bands of a range),
    :func:`comfort_reaction` (ISO 2631-1 Annex C),
    :data:`ISO3095_WAVELENGTH_CM`, :data:`ISO3095_LEVEL_DB` (the ISO 3095 limit spectrum),
    :data:`A_REF_M_S2` (the dB reference, 1e-6 m/s^2).
Parameter files
    :func:`load_parameter_file`, :func:`read_parameter_file`, :class:`FileFormatError`,
    :func:`read_text_bounded`, :func:`safe_load_bounded`, :func:`replace_parameter_values`,
    :func:`yaml_number`.
Declaring parameters
    :mod:`trb_ros.model.declare` (public): the framework both the model's and the node's
    parameters are declared with.
Names of axes
    :data:`MODELS` (CS, FDS), :data:`COMPONENTS`, :data:`BANDS`.
Names of figures
    :data:`BAND_FIGURES`, :data:`WEIGHTED_FIGURES`, :data:`FIGURE_UNITS`,
    :func:`figure_names` (the ``~/bands`` values, the sweep's columns, review's tables).
Control
    :class:`ComputeAborted` (an abort flag stopped a computation).

This package imports numpy, scipy and PyYAML only (never rclpy).
"""
from . import declare
from ._bands import A_REF_M_S2, band_summary, BANDS, BandTable
from ._bridge import yang_fundamental_hz
from ._contact import contact_stiffness
from ._cost import check_cost, check_speeds_cost, CostEstimate, estimate_cost
from ._coupling import ComputeAborted, PAD_SOLVERS
from ._figures import BAND_FIGURES, figure_names, FIGURE_UNITS, third_octave_names
from ._figures import WEIGHTED_FIGURES
from ._irregularity import ISO3095_LEVEL_DB, ISO3095_WAVELENGTH_CM
from ._octaves import comfort_reaction, third_octave_summary, ThirdOctaveBands
from ._pads import fit_fds_law, FitResult, MODELS, pad_stiffness
from ._paramfile import (FileFormatError, flatten_parameters, load_parameter_file,
                         read_parameter_file,
                         read_text_bounded, replace_parameter_values, safe_load_bounded,
                         yaml_number)
from ._params import (Analysis, Bridge, Excitation, Fastener, PARAMETER_SPECS, ParameterError,
                      ParamSpec, Rail, required_approach_m, TRBParameters, Vehicle)
from ._response import (COMPONENTS, compute_spectra, GeometryCache, NonFiniteResult,
                        SpectraResult, TRBModel)

__all__ = ['BANDS', 'BandTable', 'band_summary', 'FileFormatError', 'load_parameter_file',
           'read_parameter_file', 'MODELS', 'PAD_SOLVERS', 'PARAMETER_SPECS', 'Analysis', 'Bridge',
           'Excitation', 'Fastener', 'ParameterError', 'ParamSpec', 'Rail', 'TRBParameters',
           'Vehicle', 'COMPONENTS', 'SpectraResult', 'TRBModel', 'compute_spectra',
           'NonFiniteResult', 'GeometryCache', 'CostEstimate', 'estimate_cost', 'check_cost',
           'check_speeds_cost', 'fit_fds_law', 'FitResult',
           'declare', 'A_REF_M_S2', 'yang_fundamental_hz', 'contact_stiffness', 'ComputeAborted',
           'ISO3095_LEVEL_DB', 'ISO3095_WAVELENGTH_CM', 'comfort_reaction',
           'third_octave_summary', 'pad_stiffness', 'read_text_bounded',
           'replace_parameter_values', 'safe_load_bounded', 'yaml_number', 'required_approach_m',
           'BAND_FIGURES', 'WEIGHTED_FIGURES', 'FIGURE_UNITS', 'figure_names',
           'flatten_parameters', 'third_octave_names', 'ThirdOctaveBands']
