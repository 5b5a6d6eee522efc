"""
Parameters of the ROS node beyond the model's, declared once, read back typed (no rclpy).

As generate_parameter_library does for C++ nodes: every node-only parameter is declared
once below, as a field of a keyword-only dataclass with its type, default, range and a
description with its unit (declared with :mod:`trb_ros.model.declare`, as the model's
parameters are).  :data:`NODE_PARAMETER_SPECS` (what the node declares) is
derived from them, and the node reads its values back as one typed, validated struct,
:class:`NodeSettings` (``settings.input.min_speed_mps``, ``settings.record.directory``,
``settings.alarm.wheelset.warn_rms_m_s2``).  The offline tools skip these names when they
read the node's parameter file.
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from pathlib import PurePosixPath
from typing import Any, Mapping

from .interface import RECORDABLE_TOPICS
from ..measurement import DEFAULT_FIT, FITTABLE
from ..model import BANDS, COMPONENTS, PAD_SOLVERS, PARAMETER_SPECS
from ..model.declare import FlatNames, parameter, ParameterError, ParameterGroup, ParamSpec
from ..model.declare import spec_of
from ..recording.options import RecordOptions

__all__ = ['NODE_PARAMETER_SPECS', 'ALL_PARAMETER_SPECS', 'DEFAULT_RECORD_ROOT',
           'SECTION_ID_PATTERN', 'default_record_directory', 'NODE_ONLY_PARAMETERS',
           'NodeSettings', 'validate_node_values', 'MIN_FILE_BYTES', 'MIN_FILE_DURATION_S',
           'startup_settings', 'apply_changes', 'parameter_tables', 'memory_bound', 'load_case',
           'RECORDABLE_TOPICS']


def _n(default, unit, description, **kw):
    return parameter(default, unit, description, stage='node', **kw)


def _r(default, unit, description, **kw):
    """Declare a node parameter that is fixed at start-up (what is kept on disk, where)."""
    return _n(default, unit, description, read_only=True, **kw)


#: the smallest file size limit (B): one chunk of the writer, so never a file per message
MIN_FILE_BYTES = 256 * 1024
#: the shortest file duration limit (s)
MIN_FILE_DURATION_S = 1.0
#: where a node records when ``record.directory`` is '': ``<this>/<its full name>``
DEFAULT_RECORD_ROOT = 'trb_recordings'
#: what a section id may be: it names files, directories and every output's hardware_id
SECTION_ID_PATTERN = r'[A-Za-z0-9_-]{1,64}'


def default_record_directory(node_full_name: str) -> str:
    """Return the directory of a node whose ``record.directory`` is '' (by its full name)."""
    return str(PurePosixPath(DEFAULT_RECORD_ROOT, *node_full_name.strip('/').split('/')))


@dataclass(frozen=True, kw_only=True)
class InputSettings(ParameterGroup):
    """How speed inputs are filtered."""

    _prefix = 'input'
    speed_tolerance_mps: float = _n(0.05, 'm/s', 'A speed change smaller than this does not '
                                    'recompute', low=0.0, high=10.0)
    min_speed_mps: float = _n(1.0, 'm/s', 'Below this speed the node keeps its last results '
                              '(train stopped or absent)', low=0.0, high=150.0)
    position_timeout_s: float = _n(10.0, 's', 'A train on the span not heard of on '
                                   'train_position for this long: its passage is closed as '
                                   'incomplete', low=0.1, high=3600.0)
    temperature_tolerance_c: float = _n(1.0, 'degC', 'A pad_temperature change smaller than '
                                        'this does not set fastener.temperature_c (nor '
                                        'recompute)', low=0.0, high=50.0)


#: ``section.chainage_m`` of a section that is not on a line
OFF_THE_LINE = -1.0


@dataclass(frozen=True, kw_only=True)
class SectionSettings(ParameterGroup):
    """Where the section is on its line."""

    _prefix = 'section'
    chainage_m: float = _r(OFF_THE_LINE, 'm', 'Chainage of the left bearing on the line (the '
                           'span is bridge.span_m from it): the node then takes train_position '
                           'and computes when a train is on its span; -1 = not on a line (every '
                           'speed message)', low=-1.0, high=1.0e+8)

    def _check(self):
        c = self.chainage_m
        if c < 0 and c != OFF_THE_LINE:
            raise ParameterError('section.chainage_m', c, f'>= 0 m, or {OFF_THE_LINE:g} (not '
                                 'on a line)')


@dataclass(frozen=True, kw_only=True)
class FitSettings(ParameterGroup):
    """Acceptance of a measured-stiffness fit."""

    _prefix = 'fastener_fit'
    min_r_squared: float = _n(0.5, '', 'A measured-stiffness fit (Eq. 28 in log-log) with a '
                              'lower R^2 is rejected', low=0.0, high=1.0)


@dataclass(frozen=True, kw_only=True)
class ModelSettings(ParameterGroup):
    """How the node runs the model."""

    _prefix = 'model'
    pad_solver: str = _n(
        'eigen', '', "How new pad parameters are solved: 'eigen' diagonalises the "
        'rail-pad-deck system once per geometry (built in the background after a sweep '
        "result; fastest pad updates), 'sweep' re-solves banded systems (fast start, slower "
        "pad updates); 'eigen' needs pads mirror-symmetric about mid-span, else 'sweep' is "
        'used', kind='str', choices=PAD_SOLVERS)
    max_memory_bytes: int = _r(1 << 30, 'B', 'A parameter set whose estimated peak memory '
                               '(trb_ros.model.estimate_cost) exceeds this is rejected before any '
                               "work, naming the parameter that drives it; 'eigen' is built only "
                               'where the sweep and the eigen solution fit together',
                               kind='int', low=1 << 26, high=1 << 40)
    math_threads: int = _r(1, '', 'Threads of the maths library (OpenBLAS) in the node; 1 '
                           'keeps several nodes on a shared machine from fighting for the '
                           'cores, 0 = the library default (one per core)', kind='int',
                           low=0, high=256)


@dataclass(frozen=True, kw_only=True)
class DiagnosticsSettings(ParameterGroup):
    """The /diagnostics report."""

    _prefix = 'diagnostics'
    period_s: float = _n(1.0, 's', 'Period of the /diagnostics health report', low=0.05,
                         high=3600.0)


@dataclass(frozen=True, kw_only=True)
class RecordSettings(ParameterGroup):
    """MCAP recording."""

    _prefix = 'record'
    enabled: bool = _r(True, '', 'Record inputs, outputs and parameter changes to MCAP',
                       kind='bool')
    directory: str = _r('', '', "Directory of the .mcap files (created if missing); '' = "
                        f"{DEFAULT_RECORD_ROOT}/<the node's full name>, so that nodes in other "
                        'namespaces never share one; one recording node per directory (a '
                        'lock); the security boundary: where the node writes', kind='str')
    max_file_bytes: int = _r(100 * 1024 * 1024, 'B', 'Start a new file when one reaches this '
                             'size; 0 = no limit, else at least 256 KiB', kind='int', low=0,
                             high=2 ** 62)
    max_file_duration_s: float = _r(3600.0, 's', 'Start a new file when one spans this long; '
                                    '0 = no limit', low=0.0, high=1.0e+7)
    flush_period_s: float = _r(1.0, 's', 'Close the open chunk and fsync this often: the most '
                               'a crash loses', low=0.05, high=60.0)
    spectra_period_s: float = _r(60.0, 's', 'Record ~/spectra at most this often, and '
                                 'whenever the model changes (anything but the speed); bands '
                                 'are recorded at every recompute; 0 = every recompute',
                                 low=0.0, high=1.0e+6)
    diagnostics_period_s: float = _r(10.0, 's', 'Record /diagnostics at most this often, and '
                                     'whenever a status level or message changes (it is '
                                     'published every diagnostics.period_s); 0 = every report',
                                     low=0.0, high=1.0e+6)
    max_total_bytes: int = _r(200 * 1000 ** 3, 'B', "Retention: delete this node's oldest "
                              'finished files while its files in the directory hold more; the '
                              'default holds a year of a 10 Hz feed on a metro line '
                              '(docs/recording.md); 0 = no limit', kind='int', low=0, high=2 ** 62)
    max_age_s: float = _r(366 * 86400.0, 's', "Retention: delete this node's finished files "
                          'older than this (by the UTC start stamp in the name; default a '
                          'year); 0 = no limit', low=0.0, high=1.0e+10)
    topics: tuple = _r(RECORDABLE_TOPICS, '', "Topics to record (the node's own, names as "
                       'given here)', kind='str_list', choices=RECORDABLE_TOPICS)

    def _check(self):
        for name, floor, unit in (('max_file_bytes', MIN_FILE_BYTES, 'B'),
                                  ('max_file_duration_s', MIN_FILE_DURATION_S, 's')):
            v = getattr(self, name)
            if 0 < v < floor:
                raise ParameterError(f'record.{name}', v, f'0 (no limit) or at least {floor:g} '
                                     f'{unit}', f'record.{name} = {v:g} {unit} would make a file '
                                     f'of a few messages; allowed: 0 (no limit) or at least '
                                     f'{floor:g} {unit}')

    def options(self, *, directory, prefix: str, name: str = '') -> RecordOptions:
        """
        Render the recorder's :class:`~trb_ros.recording.options.RecordOptions`.

        ``directory`` is where the files go (the node resolves '' to its own), ``prefix`` the
        file-name prefix, ``name`` who records; the rest are the ``record.*`` values of the
        same names.
        """
        shared = {f: getattr(self, f) for f in RecordOptions.field_names() if hasattr(self, f)
                  and f != 'directory'}
        return RecordOptions(directory=directory, prefix=prefix, name=name, **shared)


@dataclass(frozen=True, kw_only=True)
class AlarmLimits(ParameterGroup):
    """
    WARN and ERROR limits of one component's band RMS (low, medium, high) and VLz; 0 disables.

    One subclass per component carries its prefix (``alarm.<component>``).
    """

    _prefix = 'alarm'
    warn_rms_m_s2: tuple = _n((0.0, 0.0, 0.0), 'm/s^2', 'WARN when the band RMS (low, medium, '
                              'high) reaches this; 0 disables', kind='float_list', low=0.0)
    error_rms_m_s2: tuple = _n((0.0, 0.0, 0.0), 'm/s^2', 'ERROR when the band RMS (low, '
                               'medium, high) reaches this; 0 disables', kind='float_list',
                               low=0.0)

    warn_vlz_db: float = _n(0.0, 'dB', 'WARN when the VLz (vlz_max_db, the largest Wk-weighted '
                            'third-octave level of 1-80 Hz, re 1e-6 m/s^2) reaches this; 0 '
                            'disables', low=0.0, high=250.0)
    error_vlz_db: float = _n(0.0, 'dB', 'ERROR when the VLz (vlz_max_db) reaches this; 0 '
                             'disables', low=0.0, high=250.0)

    def _check(self):
        p = self._prefix
        w, e = self.warn_vlz_db, self.error_vlz_db
        if w > 0 and e > 0 and e < w:
            raise ParameterError(f'{p}.error_vlz_db', e, f'>= {p}.warn_vlz_db ({w:g}) or 0',
                                 f'{p}.error_vlz_db = {e:g} dB is below the warning threshold '
                                 f'{p}.warn_vlz_db = {w:g} dB; allowed: >= warn or 0')
        for name in ('warn_rms_m_s2', 'error_rms_m_s2'):
            v = getattr(self, name)
            if len(v) != len(BANDS):
                raise ParameterError(f'{p}.{name}', list(v),
                                     f'{len(BANDS)} values (low, medium, high)')
        w, e = self.warn_rms_m_s2, self.error_rms_m_s2
        for b, (wv, ev) in enumerate(zip(w, e)):
            if wv > 0 and ev > 0 and ev < wv:
                raise ParameterError(
                    f'{p}.error_rms_m_s2', list(e), f'values >= {p}.warn_rms_m_s2 ({list(w)}) '
                    'or 0', f'{p}.error_rms_m_s2 = {list(e)} is below the warning threshold '
                    f'{list(w)} in the {BANDS[b]} band; allowed: >= warn or 0')


@dataclass(frozen=True, kw_only=True)
class PadDriftLimits(ParameterGroup):
    """How far the identified pads may drift from the declared before ``~/pad_estimate`` warns."""

    _prefix = 'alarm.pad_drift'
    warn_ratio: float = _n(0.2, '', 'WARN when the identified dynamic stiffness at the '
                           'identified frequency differs from the declared by this fraction '
                           '(|K/K_declared - 1|); 0 disables', low=0.0, high=100.0)
    error_ratio: float = _n(0.5, '', 'ERROR when it differs by this fraction; 0 disables',
                            low=0.0, high=100.0)

    def _check(self):
        w, e = self.warn_ratio, self.error_ratio
        if w > 0 and e > 0 and e < w:
            raise ParameterError('alarm.pad_drift.error_ratio', e,
                                 f'>= alarm.pad_drift.warn_ratio ({w:g}) or 0')


@dataclass(frozen=True, kw_only=True)
class ResidualLimits(ParameterGroup):
    """How far the model may miss the measured levels before ``~/pad_estimate`` warns."""

    _prefix = 'alarm.residual'
    warn_db: float = _n(3.0, 'dB', 'WARN when the RMS residual of the fitted model (measured - '
                        'model third-octave levels) reaches this; 0 disables', low=0.0,
                        high=100.0)


#: One AlarmLimits class per component (its prefix names the component).
_ALARM_CLASSES = {c: type(f'AlarmLimits_{c}', (AlarmLimits,),
                          {'_prefix': f'alarm.{c}', '__doc__': f'Alarm limits of the {c}.'})
                  for c in COMPONENTS}
#: ``alarm.<component>``: the alarm limits of every component.
Alarms = dataclasses.make_dataclass(
    'Alarms', [(c, AlarmLimits, field(default_factory=cls)) for c, cls in _ALARM_CLASSES.items()]
    + [('pad_drift', PadDriftLimits, field(default_factory=PadDriftLimits)),
       ('residual', ResidualLimits, field(default_factory=ResidualLimits))],
    frozen=True, kw_only=True)
Alarms.__doc__ = ('Alarm limits per component (fields in COMPONENTS order), then of the '
                  'identified pads (pad_drift) and of the residual.')


@dataclass(frozen=True, kw_only=True)
class MeasureSettings(ParameterGroup):
    """Measured vibration: raw accelerations to passage spectra."""

    _prefix = 'measure'
    acceleration: tuple = _r((), '', 'Components whose raw vertical acceleration the node '
                             'takes (sensor_msgs/Imu on acceleration/<component>, best effort); '
                             'empty = none', kind='str_list', choices=COMPONENTS)
    window_s: float = _n(0.0, 's', 'Passage window of the raw accelerations: open while the '
                         'train speed is at or above input.min_speed_mps; > 0: also cut into '
                         'windows of this length; 0 = no cut', low=0.0, high=600.0)
    idle_s: float = _n(2.0, 's', 'Close a raw window when no sample came for this long (by '
                       "the node's steady clock): a sensor that stops streaming once the train "
                       'has gone', low=0.1, high=600.0)
    max_gap_s: float = _n(0.05, 's', 'The longest interval between two samples of a component '
                          'that is filled (band-limited, docs/measurement.md); a longer gap '
                          "refuses that component's window", low=0.0, high=10.0)
    max_missing_share: float = _n(0.05, '', "The largest share of a window's samples a "
                                  'component may lose (filled); more refuses its window',
                                  low=0.0, high=0.5)
    max_fill_uncertainty_db: float = _n(1.0, 'dB', 'Refuse a component whose filled samples '
                                        'leave its band levels this uncertain (measured by '
                                        'filling it again with as many samples lost, '
                                        'docs/measurement.md)', low=0.0, high=100.0)
    max_samples: int = _r(1_000_000, '', 'The most samples a component buffers for one window '
                          '(a window longer is cut into passages of this many)', kind='int',
                          low=1024, high=6_000_000)


@dataclass(frozen=True, kw_only=True)
class IdentifySettings(ParameterGroup):
    """Identification of the pads' state from measured passages."""

    _prefix = 'identify'
    parameters: tuple = _n(DEFAULT_FIT, '', 'Pad parameters fitted to the measured passages, '
                           "each passage at its pads' temperature (K0 at T_ref: compensated); "
                           'fastener.wlf_c1 needs passages 10 degC or more apart '
                           '(docs/measurement.md)', kind='str_list', choices=tuple(FITTABLE))
    passages: int = _n(5, '', 'The fit uses the last this many measured passages', kind='int',
                       low=1, high=1000)
    excitation_offset: bool = _n(True, '', 'Fit a level offset (dB) per passage: the pads are '
                                 "read from the spectra's shape, not their level (the roughness "
                                 'of a real line is rarely known)', kind='bool')
    max_evaluations: int = _n(100, '', 'The most model evaluations of one fit', kind='int',
                              low=10, high=100000)
    apply: bool = _n(False, '', 'Apply an estimate to the declared pads (as a fastener_params '
                     'message would) when the pads moved by at least alarm.pad_drift.warn_ratio, '
                     'the declared value lies outside its 90 % interval and the interval is '
                     'narrow enough', kind='bool')
    apply_max_interval_ratio: float = _n(1.2, '', 'identify.apply applies only an estimate '
                                         'whose 90 % interval (high/low) is narrower than this',
                                         low=1.0, high=100.0, low_open=True)

    def _check(self):
        if not self.parameters or len(set(self.parameters)) != len(self.parameters):
            raise ParameterError('identify.parameters', list(self.parameters),
                                 'one or more distinct of ' + ', '.join(FITTABLE))


@dataclass(frozen=True, kw_only=True)
class NodeSettings(FlatNames):
    """
    Every node-only parameter, typed and validated (the node's typed parameter struct).

    Build from dotted names with :meth:`from_flat`; :meth:`to_flat` gives them back
    (:class:`trb_ros.model.declare.FlatNames`, as the model's parameters).
    """

    section_id: str = _r('nanchang_channel_bridge', '', 'Bridge/track section this node '
                         'models; hardware_id of every output and the prefix of its files',
                         kind='str', pattern=SECTION_ID_PATTERN,
                         pattern_text="1-64 letters, digits, '_' or '-'")
    section: SectionSettings = field(default_factory=SectionSettings)
    input: InputSettings = field(default_factory=InputSettings)  # noqa: A003 - input.*
    fastener_fit: FitSettings = field(default_factory=FitSettings)
    model: ModelSettings = field(default_factory=ModelSettings)
    diagnostics: DiagnosticsSettings = field(default_factory=DiagnosticsSettings)
    record: RecordSettings = field(default_factory=RecordSettings)
    alarm: Alarms = field(default_factory=Alarms)
    measure: MeasureSettings = field(default_factory=MeasureSettings)
    identify: IdentifySettings = field(default_factory=IdentifySettings)

    def __post_init__(self):
        spec = spec_of('', dataclasses.fields(self)[0])
        object.__setattr__(self, 'section_id', spec.check(self.section_id))


#: ``{dotted name: ParamSpec}`` of the node-only parameters, derived from NodeSettings.
NODE_PARAMETER_SPECS: dict[str, ParamSpec] = NodeSettings.flat_specs()
#: every parameter a node declares: the model's (``PARAMETER_SPECS``), then the node's own
ALL_PARAMETER_SPECS: dict[str, ParamSpec] = {**PARAMETER_SPECS, **NODE_PARAMETER_SPECS}


def validate_node_values(values: Mapping[str, Any]) -> NodeSettings:
    """
    Check and coerce node-only values (``{name: value}``) into :class:`NodeSettings`.

    Raises ParameterError naming the first bad one.
    """
    return NodeSettings.from_flat(values)


def startup_settings(values: Mapping[str, Any]):
    """
    Check a node's start-up values as the node does; return (TRBParameters, NodeSettings).

    ``values`` holds model and node-only parameters by dotted name (missing ones take their
    defaults).  Raises ParameterError naming the first bad one, or the one that drives a
    case (or a pad fit of ``identify.passages``) over ``model.max_memory_bytes``.
    """
    from ..model import check_cost, check_speeds_cost, PARAMETER_SPECS, TRBParameters
    core = TRBParameters.from_flat({n: v for n, v in values.items() if n in PARAMETER_SPECS})
    settings = NodeSettings.from_flat({n: v for n, v in values.items()
                                       if n in NODE_PARAMETER_SPECS})
    check_cost(core, settings.model.max_memory_bytes)
    check_speeds_cost(core, settings.identify.passages, settings.model.max_memory_bytes)
    return core, settings


def apply_changes(params, settings, changes: Mapping[str, Any]):
    """
    Give (TRBParameters, NodeSettings, model changes) after ``changes`` on the values in use.

    ``changes`` is ``{dotted name: value}`` of model and node-only parameters; raises
    ParameterError (one line) for a value out of its range, or a case (or a pad fit of
    ``identify.passages``) over ``model.max_memory_bytes``.  The node's on-set check of
    every set, whoever asks.
    """
    from ..model import check_cost, check_speeds_cost, PARAMETER_SPECS, TRBParameters
    core = {n: v for n, v in changes.items() if n in PARAMETER_SPECS}
    node = {n: v for n, v in changes.items() if n not in PARAMETER_SPECS}
    new_params = TRBParameters.from_flat(core, base=params) if core else params
    new_settings = settings.from_flat(node, base=settings)
    bound = new_settings.model.max_memory_bytes
    check_cost(new_params, bound)                   # the sweep must fit
    check_speeds_cost(new_params, new_settings.identify.passages, bound)     # and a fit
    return new_params, new_settings, core


#: Names a parameter file may hold for the ROS node only; the offline tools skip them.
NODE_ONLY_PARAMETERS: frozenset = frozenset(NODE_PARAMETER_SPECS)


def parameter_tables(markdown=True) -> str:
    """Both tables: the model's parameters, then the node-only ones."""
    from ..model import PARAMETER_SPECS
    from ..model.declare import parameter_table
    return (f'Model parameters:\n\n{parameter_table(PARAMETER_SPECS, markdown)}\n\n'
            f'Node-only parameters:\n\n{parameter_table(NODE_PARAMETER_SPECS, markdown)}')


def memory_bound(params_file, node, given):
    """
    Give (bytes, name) of the memory bound: ``given``, else the file's, else the default.

    The name is what an error cites: ``--max-memory-bytes`` or ``model.max_memory_bytes``.
    """
    if given is not None:
        return given, '--max-memory-bytes'
    spec = NODE_PARAMETER_SPECS['model.max_memory_bytes']
    if params_file:
        from ..model import read_parameter_file
        flat = read_parameter_file(params_file, node)
        if 'model.max_memory_bytes' in flat:
            return spec.check(flat['model.max_memory_bytes']), 'model.max_memory_bytes'
    return spec.default, '--max-memory-bytes'


def load_case(params_file, node=None, overrides=None):
    """
    Return the TRBParameters of a node parameter file (or the defaults) with ``overrides``.

    Node-only names in the file are skipped; ``overrides`` is ``{dotted name: value}``.
    """
    from ..model import load_parameter_file, TRBParameters
    base = (load_parameter_file(params_file, node, ignore=NODE_ONLY_PARAMETERS)
            if params_file else TRBParameters())
    return base.replace(**(overrides or {}))
