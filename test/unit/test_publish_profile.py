"""trb-publish's own Fast DDS profile (trb_ros.ros.publish.use_fast_acks), without ROS."""
import xml.etree.ElementTree as ET

from trb_ros.ros.publish import FAST_ACKS_PROFILE, use_fast_acks

NS = {'f': 'http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles'}


def test_the_profile_is_a_default_writer_profile_with_a_50_ms_heartbeat():
    # Fast DDS 2.x's profile schema: a data_writer marked is_default_profile applies to every
    # writer the process makes; rmw_fastrtps then sets the ROS QoS over it
    root = ET.parse(FAST_ACKS_PROFILE).getroot()
    writers = root.findall('f:data_writer', NS)
    assert len(writers) == 1 and writers[0].get('is_default_profile') == 'true'
    hb = writers[0].find('f:times/f:heartbeatPeriod', NS)
    assert int(hb.find('f:sec', NS).text) + int(hb.find('f:nanosec', NS).text) * 1e-9 == 0.05


def test_it_is_used_unless_the_user_names_a_profile_or_another_middleware():
    env = {}
    assert use_fast_acks(env) and env['FASTRTPS_DEFAULT_PROFILES_FILE'] == str(FAST_ACKS_PROFILE)
    env = {'RMW_IMPLEMENTATION': 'rmw_fastrtps_cpp'}
    assert use_fast_acks(env)
    for own in ({'FASTRTPS_DEFAULT_PROFILES_FILE': '/etc/mine.xml'},
                {'FASTDDS_DEFAULT_PROFILES_FILE': '/etc/mine.xml'},
                {'RMW_IMPLEMENTATION': 'rmw_cyclonedds_cpp'}):
        env = dict(own)
        assert not use_fast_acks(env) and env == own
