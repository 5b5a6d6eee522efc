"""
The train-rail-bridge (TRB) spectral model: dynamic flexibility method, CS and FDS pads.

Public catalogue (everything else is private):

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
Names of axes
    :data:`MODELS` (CS, FDS), :data:`COMPONENTS`, :data:`BANDS`.

This package imports numpy, scipy and PyYAML only (never rclpy).
"""
from ._bands import band_summary, BANDS, BandTable
from ._cost import check_cost, CostEstimate, estimate_cost
from ._coupling import PAD_SOLVERS
from ._pads import MODELS
from ._paramfile import FileFormatError, load_parameter_file, read_parameter_file
from ._params import (Analysis, Bridge, Excitation, Fastener, PARAMETER_SPECS, ParameterError,
                      ParamSpec, Rail, TRBParameters, Vehicle)
from ._response import (COMPONENTS, compute_spectra, GeometryCache, NonFiniteResult,
                        SpectraResult, TRBModel)

__all__ = ['BANDS', 'BandTable', 'band_summary', 'FileFormatError', 'load_parameter_file',
           'read_parameter_file', 'MODELS', 'PAD_SOLVERS', 'PARAMETER_SPECS', 'Analysis', 'Bridge',
           'Excitation', 'Fastener', 'ParameterError', 'ParamSpec', 'Rail', 'TRBParameters',
           'Vehicle', 'COMPONENTS', 'SpectraResult', 'TRBModel', 'compute_spectra',
           'NonFiniteResult', 'GeometryCache', 'CostEstimate', 'estimate_cost', 'check_cost']
