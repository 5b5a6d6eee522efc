"""Independent finite-element reference of the TRB system (for verification and benchmarks)."""
from ._fe import fe_spectra, FEModel, irregularity_m, semi_infinite_stiffness, timoshenko_element

__all__ = ['FEModel', 'fe_spectra', 'irregularity_m', 'semi_infinite_stiffness',
           'timoshenko_element']
