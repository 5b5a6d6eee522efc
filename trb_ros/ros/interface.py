"""
The node's external contract, declared once: its name, every topic, type and QoS.

Nothing here needs rclpy to be read: :data:`TOPICS` is plain data.  The node creates its
endpoints from it, the recorder takes channel types and ``offered_qos_profiles`` from it,
replay rebuilds QoS from what the recorder wrote (:meth:`QoS.from_metadata`, the decoder
beside :meth:`QoS.to_metadata`), and the tools and tests take their names from it.

Topic keys are the names of ``record.topics``: relative names resolve in the node's
namespace (``speed``), private names under the node (``~/bands``), absolute names are
global (``/diagnostics``).
"""
from __future__ import annotations

from dataclasses import dataclass
import functools

import yaml

from .._yaml import safe_dump, safe_load
from ..model import COMPONENTS
from ..recording.mcap import split_type_name

__all__ = ['NODE_NAME', 'QoS', 'Topic', 'TOPICS', 'RECORDABLE_TOPICS', 'INPUTS', 'OUTPUTS',
           'LATCHED', 'SENSOR_DATA', 'RAW_SAMPLES', 'node_topic', 'BAND_STATUS_PREFIX',
           'message_class', 'ACCELERATION_TOPICS']

#: The node's name (``ros2 node list`` shows ``/<namespace>/trb_spectra``).
NODE_NAME = 'trb_spectra'
#: Prefix of the ``~/bands`` status names (``trb_spectra/<model>/<component>``).
BAND_STATUS_PREFIX = NODE_NAME

_RELIABILITY = ('reliable', 'best_effort')
_DURABILITY = ('volatile', 'transient_local')
_HISTORY = ('keep_last', 'keep_all')
#: rmw's "infinite" duration as rosbag2 writes it (deadline, lifespan, lease duration).
_INFINITE = {'sec': 9223372036, 'nsec': 854775807}


@dataclass(frozen=True)
class QoS:
    """
    A QoS profile as words (``reliable``/``best_effort``, ``volatile``/``transient_local``).

    Deadline, lifespan and liveliness lease are infinite and liveliness automatic, as for
    every endpoint of the node.
    """

    reliability: str = 'reliable'
    durability: str = 'volatile'
    depth: int = 10
    history: str = 'keep_last'

    def __post_init__(self):
        for name, allowed in (('reliability', _RELIABILITY), ('durability', _DURABILITY),
                              ('history', _HISTORY)):
            if getattr(self, name) not in allowed:
                raise ValueError(f'QoS {name} = {getattr(self, name)!r}; allowed: '
                                 + ', '.join(allowed))
        if not (isinstance(self.depth, int) and self.depth >= 1):
            raise ValueError(f'QoS depth = {self.depth!r}; allowed: an integer >= 1')

    def profile(self):
        """Return the rclpy ``QoSProfile`` (imports rclpy)."""
        from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
        return QoSProfile(
            depth=self.depth,
            history=HistoryPolicy.KEEP_LAST if self.history == 'keep_last'
            else HistoryPolicy.KEEP_ALL,
            reliability=ReliabilityPolicy.RELIABLE if self.reliability == 'reliable'
            else ReliabilityPolicy.BEST_EFFORT,
            durability=DurabilityPolicy.TRANSIENT_LOCAL
            if self.durability == 'transient_local' else DurabilityPolicy.VOLATILE)

    def to_dict(self) -> dict:
        """One entry of rosbag2's (Jazzy) ``offered_qos_profiles`` list, nine keys."""
        return {'history': self.history, 'depth': self.depth, 'reliability': self.reliability,
                'durability': self.durability, 'deadline': dict(_INFINITE),
                'lifespan': dict(_INFINITE), 'liveliness': 'automatic',
                'liveliness_lease_duration': dict(_INFINITE),
                'avoid_ros_namespace_conventions': False}

    def to_metadata(self) -> str:
        """``offered_qos_profiles`` YAML of one publisher, as rosbag2 writes it."""
        return safe_dump([self.to_dict()], sort_keys=False).rstrip('\n')

    @classmethod
    def from_metadata(cls, text: str) -> 'QoS':
        """
        Decode the first profile of an ``offered_qos_profiles`` YAML list.

        Defaults where the text is empty or unreadable: reliable, volatile, keep_last,
        depth 10.
        """
        try:
            profiles = safe_load(text) if text else None
        except yaml.YAMLError:
            profiles = None
        p = profiles[0] if isinstance(profiles, list) and profiles and isinstance(
            profiles[0], dict) else {}

        def word(key, allowed, default):
            v = str(p.get(key, default))
            return v if v in allowed else default
        try:
            depth = max(int(p.get('depth', 10) or 10), 1)
        except (TypeError, ValueError):
            depth = 10
        return cls(reliability=word('reliability', _RELIABILITY, 'reliable'),
                   durability=word('durability', _DURABILITY, 'volatile'),
                   depth=depth, history=word('history', _HISTORY, 'keep_last'))


#: Reliable, transient-local, depth 1: late joiners get the last results at once.
LATCHED = QoS(reliability='reliable', durability='transient_local', depth=1)
#: rclpy's ``qos_profile_sensor_data``: best effort, volatile, depth 5.
SENSOR_DATA = QoS(reliability='best_effort', durability='volatile', depth=5)
#: A raw sensor stream: best effort (it takes best-effort and reliable publishers), volatile,
#: 2048 deep: the node's executor may fall 2 s behind a 1024 Hz stream (8 s at 256 Hz)
#: before a sample is lost (docs/measurement.md, "Which QoS for which sample rate")
RAW_SAMPLES = QoS(reliability='best_effort', durability='volatile', depth=2048)


@dataclass(frozen=True)
class Topic:
    """
    One endpoint of the node.

    Attributes
    ----------
    key : str
        Name as the node creates it and as ``record.topics`` lists it.
    type_name : str
        ``pkg/msg/Type``.
    qos : QoS
        What the node offers (outputs) or asks for (inputs).
    direction : {'in', 'out', 'observed'}
        Subscribed input, published output, or a topic the node only records.
    description : str
        Content, with units.

    """

    key: str
    type_name: str
    qos: QoS
    direction: str
    description: str

    @property
    def name(self) -> str:
        """Give the name for ``create_publisher``/``create_subscription`` (= the key)."""
        return self.key

    def message_class(self):
        """Return the Python message class (imports the message package)."""
        return message_class(self.type_name)


@functools.lru_cache(maxsize=None)
def message_class(type_name: str):
    """Return the Python message class of ``pkg/msg/Type`` (imports its package; cached)."""
    import importlib
    pkg, name = split_type_name(type_name)
    return getattr(importlib.import_module(f'{pkg}.msg'), name)


_TOPICS = (
    Topic('speed', 'geometry_msgs/msg/TwistStamped', SENSOR_DATA, 'in',
          'train speed, |twist.linear.x| in m/s'),
    Topic('fastener_params', 'diagnostic_msgs/msg/DiagnosticArray', QoS(depth=10), 'in',
          'KeyValues stiffness_n_per_m, loss_factor, reference_frequency_hz, slope, '
          'spacing_m; or a measured curve measured_frequency_hz + measured_stiffness_n_per_m'),
    Topic('roughness', 'diagnostic_msgs/msg/DiagnosticArray', QoS(depth=10), 'in',
          'measured rail roughness: KeyValues wavelength_m and level_db (comma-separated '
          'third-octave levels in dB re 1 um, EN 15610)'),
    Topic('pad_temperature', 'sensor_msgs/msg/Temperature', QoS(depth=10), 'in',
          "the pads' temperature: temperature in degC (header.stamp its time); sets "
          "fastener.temperature_c through the node's parameter service when it moves by "
          'input.temperature_tolerance_c or more'),
    Topic('train_position', 'nav_msgs/msg/Odometry', QoS(depth=10), 'in',
          "where a train is: pose.pose.position.x its leading wheelset's chainage (m), "
          'twist.twist.linear.x its speed (m/s, the sign its direction), child_frame_id the '
          'train id; subscribed when section.chainage_m puts the section on a line'),
    Topic('measured_vibration', 'diagnostic_msgs/msg/DiagnosticArray', QoS(depth=10), 'in',
          'a measured passage: one status per component (name car_body, bogie, wheelset, rail '
          'or bridge; hardware_id the sensor), KeyValues band_hz (nominal third-octave '
          'centres, Hz), level_db (dB re 1e-6 m/s^2), speed_mps, optionally temperature_c (the '
          "pads' degC; else fastener.temperature_c at arrival); header.stamp the passage"),
    *(Topic(f'acceleration/{c}', 'sensor_msgs/msg/Imu', RAW_SAMPLES, 'in',
            f'raw acceleration of the {c.replace("_", " ")}: linear_acceleration.z (m/s^2, '
            'vertical, gravity included or not), timing from header.stamp; subscribed when '
            'measure.acceleration lists the component') for c in COMPONENTS),
    Topic('~/bands', 'diagnostic_msgs/msg/DiagnosticArray', LATCHED, 'out',
          'one status per model x component with the band figures (m/s^2, Hz, dB)'),
    Topic('~/band_levels', 'std_msgs/msg/Float64MultiArray', LATCHED, 'out',
          'band RMS (m/s^2), 3-D model x component x band'),
    Topic('~/third_octave', 'std_msgs/msg/Float64MultiArray', LATCHED, 'out',
          'third-octave band RMS (m/s^2), 3-D model x component x band (nominal centres in Hz '
          'in the band_hz label)'),
    Topic('~/spectra', 'std_msgs/msg/Float64MultiArray', LATCHED, 'out',
          'row 0 the frequency axis (Hz), then A(f) (m/s^2) per model x component'),
    Topic('~/passage', 'diagnostic_msgs/msg/DiagnosticArray', LATCHED, 'out',
          'one record per train passage over the span, when the train has left: the ~/bands '
          "statuses of the passage (the worst of the train's own results) with train_id, "
          'direction, entry_stamp, exit_stamp, speed_min_mps, speed_mean_mps, speed_max_mps, '
          'complete, results (own/span), other_trains (and then span_worst.<key>: the '
          "span's worst, maybe another train's)"),
    Topic('~/pad_estimate', 'diagnostic_msgs/msg/DiagnosticArray', LATCHED, 'out',
          "the pads' state identified from the last identify.passages measured passages: "
          'estimate, 90 % interval, identified frequency and stiffness there, residuals (dB), '
          'level against alarm.pad_drift.* and alarm.residual.warn_db'),
    Topic('~/residual', 'diagnostic_msgs/msg/DiagnosticArray', LATCHED, 'out',
          'the last measured passage per component: measured, CS, FDS and fitted third-octave '
          'levels (dB re 1e-6 m/s^2) per band'),
    Topic('/diagnostics', 'diagnostic_msgs/msg/DiagnosticArray', QoS(depth=10), 'out',
          'health and recorder status of the node'),
    Topic('/parameter_events', 'rcl_interfaces/msg/ParameterEvent', QoS(depth=1000),
          'observed', 'parameter changes (recorded)'),
)

#: ``{key: Topic}`` of every endpoint, in a fixed order.
TOPICS: dict[str, Topic] = {t.key: t for t in _TOPICS}
#: The raw acceleration input of each component (subscribed only when measure.acceleration
#: lists it).
ACCELERATION_TOPICS: dict[str, str] = {c: f'acceleration/{c}' for c in COMPONENTS}
#: Keys allowed in ``record.topics`` (every topic).
RECORDABLE_TOPICS: tuple[str, ...] = tuple(TOPICS)
INPUTS: tuple[str, ...] = tuple(k for k, t in TOPICS.items() if t.direction == 'in')
OUTPUTS: tuple[str, ...] = tuple(k for k, t in TOPICS.items() if t.direction == 'out')


def node_topic(key: str, namespace: str = '/', node_name: str = NODE_NAME) -> str:
    """
    Return the full name of topic ``key`` of a node in ``namespace``, without remapping.

    ``~/bands`` -> ``/trb_spectra/bands``; ``speed`` -> ``/speed``.
    """
    key = key if key in TOPICS or key.startswith(('~', '/')) else f'~/{key}'
    ns = '/' + namespace.strip('/') if namespace.strip('/') else ''
    if key.startswith('/'):
        return key
    if key.startswith('~/'):
        return f'{ns}/{node_name}/{key[2:]}'
    return f'{ns}/{key}'
