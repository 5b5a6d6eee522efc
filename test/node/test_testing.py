"""trb_ros.testing, the installed helper for integrators' launch-free node tests (issue 12)."""
from diagnostic_msgs.msg import DiagnosticArray
from trb_ros.ros.interface import LATCHED
from trb_ros.testing import RosHarness, start_node
from trb_ros.testing import trb_ros_harness, trb_spectra_node  # noqa: F401 - the fixtures


def test_the_readme_example(tmp_path):
    # the example of docs/testing.md, as written there
    with RosHarness() as ros:
        node = start_node(ros, tmp_path, **{'speed_mps': 20.0})
        probe = ros.node('my_probe')
        got = []
        probe.create_subscription(DiagnosticArray, '/trb_spectra/bands', got.append,
                                  LATCHED.profile())
        assert ros.spin_until(lambda: got, 30)
        assert node.last_result.parameters.speed_mps == 20.0
        # it records into tmp_path, not into the working directory
        assert node.get_parameter('record.directory').value == str(tmp_path)
    assert not ros.context.ok()                          # the Context is shut down
    assert list(tmp_path.glob('*.mcap'))                 # and the recording is there


def test_the_fixtures(trb_ros_harness, trb_spectra_node, tmp_path):  # noqa: F811
    assert trb_ros_harness.spin_until(lambda: trb_spectra_node.last_result is not None, 30)
    assert trb_spectra_node.get_fully_qualified_name() == '/trb_spectra'
    assert str(tmp_path / 'recordings') == trb_spectra_node.get_parameter(
        'record.directory').value


def test_a_call_whose_answer_is_lost_is_sent_again_and_answered(ros):
    # rmw_fastrtps drops a server's answer when the server has not yet matched the client's
    # response reader (trb_ros.ros.service_call).  Here the first request goes to a server in
    # a Context of its own (a participant, as another process is) that takes it and never
    # answers; that server goes, and one that answers takes its place.  RosHarness.call
    # sends the request again and gets the answer.
    from lost_answers import Dropped, take_without_answering
    from rcl_interfaces.srv import GetParameters
    taken, answered, sent = [], [], []

    def drop(request, response):
        taken.append(list(request.names))
        raise Dropped

    def answer(request, response):
        answered.append(list(request.names))
        return response
    lost = RosHarness()
    lost.node('lossy').create_service(GetParameters, '/lossy/get', drop)
    client = ros.node('asker').create_client(GetParameters, '/lossy/get')

    def send():
        sent.append(client.call_async(GetParameters.Request(names=['x'])))
        if len(sent) == 1:                  # the lossy server takes it, then goes
            take_without_answering(lost, taken)
            ros.node('answering').create_service(GetParameters, '/lossy/get', answer)
        return sent[-1]
    try:
        assert ros.spin_until(client.service_is_ready, 20)
        assert ros.call(send, timeout=30) is not None
    finally:
        lost.close()                        # closed already, unless the test failed first
    assert taken == [['x']] and answered and len(sent) >= 2, (taken, answered, len(sent))
    assert sent[0].cancelled()              # the lost one: forgotten by the client
