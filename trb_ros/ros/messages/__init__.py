"""
Messages to model inputs and model results to messages: every conversion of the node.

One codec a module: :mod:`.inputs` (the inputs' decoders and encoders), :mod:`.results`
(the results), :mod:`.pads` (the pads' state), :mod:`.common` (the refusal, stamps, numbers
in text, statuses); this package gives them under one name, ``messages``.

Imports message classes only (no rclpy), so it is tested without a ROS graph.

Inputs
    ``geometry_msgs/TwistStamped`` -> speed (m/s);
    ``diagnostic_msgs/DiagnosticArray`` -> fastener parameter changes (with a log-log fit
    of Eq. (28) to a measured dynamic-stiffness curve), and -> a measured roughness
    spectrum (``excitation.measured_*``), and -> a measured passage (``measured_vibration``).
Outputs
    ``~/bands`` (DiagnosticArray), ``~/band_levels``, ``~/third_octave`` and ``~/spectra``
    (Float64MultiArray); ``~/pad_estimate`` and ``~/residual`` (DiagnosticArray).

Every format is written here once, each encoder beside its decoder
(:func:`bands_message` / :func:`bands_from_message`, :func:`band_levels_message` /
:func:`band_levels_from_message`, :func:`third_octave_message` /
:func:`third_octave_from_message`, :func:`spectra_message` / :func:`spectra_from_message`,
:func:`twist_message` / :func:`speed_from_twist`, :func:`fastener_message` /
:func:`fastener_update_from_diagnostics`, :func:`roughness_message` /
:func:`roughness_from_diagnostics`, :func:`measured_vibration_message` /
:func:`passage_from_diagnostics`, :func:`pad_estimate_message` /
:func:`pad_estimate_from_message`, and :func:`parameter_value` for the
``rcl_interfaces/ParameterValue`` of recorded parameter events); review, replay, the demo
and the tests decode through these, never ad hoc.
"""
from .common import *  # noqa: F401,F403 - the codecs under one name
from .common import __all__ as _common
from .inputs import *  # noqa: F401,F403
from .inputs import __all__ as _inputs
from .pads import *  # noqa: F401,F403
from .pads import __all__ as _pads
from .results import *  # noqa: F401,F403
from .results import __all__ as _results
from ..interface import BAND_STATUS_PREFIX  # noqa: F401 - where the statuses are named
from ...model import fit_fds_law, FitResult  # noqa: F401 - the Eq. (28) fit lives in the model

__all__ = [*_common, *_inputs, *_pads, *_results, 'BAND_STATUS_PREFIX', 'fit_fds_law',
           'FitResult']
