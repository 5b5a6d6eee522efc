"""
trb-replay sets parameters only on the node its replayed inputs feed (issue 32).

A crafted recording's /parameter_events named an unrelated node, and trb-replay called its
set_parameters_atomically (max_speed 1.0 -> 999.0, exit 0).  No graph: the plan is made
from a recording built in memory of real CDR.
"""
from pathlib import Path

from rcl_interfaces.msg import Parameter, ParameterEvent, ParameterValue
from rclpy.serialization import serialize_message
from trb_ros.recording.mcap import RecordedFile, RecordedMessage
from trb_ros.ros import messages as conv
from trb_ros.ros.interface import TOPICS
from trb_ros.ros.replay import fed_node, plan_replay


def _event(node, name, value):
    ev = ParameterEvent(node=node)
    ev.changed_parameters = [Parameter(name=name, value=ParameterValue(type=3,
                                                                       double_value=value))]
    return serialize_message(ev)


def _recording(ns=''):
    speed = TOPICS['speed']
    msgs = [RecordedMessage(f'{ns}/speed', speed.type_name,
                            serialize_message(conv.twist_message(15.0)), 1, 1, ''),
            RecordedMessage('/parameter_events', 'rcl_interfaces/msg/ParameterEvent',
                            _event('/robot/arm', 'max_speed', 999.0), 2, 2, ''),
            RecordedMessage('/parameter_events', 'rcl_interfaces/msg/ParameterEvent',
                            _event(f'{ns}/trb_spectra', 'fastener.slope', 0.2), 3, 3, '')]
    return RecordedFile(Path('crafted.mcap'), msgs, {}, False)


def test_a_recorded_event_of_another_node_is_skipped_not_replayed():
    plan = plan_replay(_recording())
    assert plan.target == '/trb_spectra'
    assert [s.node for s in plan.parameter_sets] == ['/trb_spectra']
    assert plan.foreign == 1


def test_the_target_is_the_node_the_inputs_feed_in_its_namespace():
    plan = plan_replay(_recording('/line1/bridge_a'))
    assert plan.target == '/line1/bridge_a/trb_spectra' and plan.foreign == 1
    assert fed_node(['/x/acceleration/wheelset']) == '/x/trb_spectra'
    assert fed_node(['/line1/train_position', '/s/speed']) == '/s/trb_spectra'
    assert fed_node(['/trb_spectra/bands']) == ''       # outputs only: sets nothing


def test_a_replay_of_outputs_only_sets_no_parameters():
    rec = _recording()
    plan = plan_replay(rec, topics=['/parameter_events'])
    assert plan.parameter_sets == [] and plan.target == ''
