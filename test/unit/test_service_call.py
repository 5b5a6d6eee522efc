"""
A service call whose answer is lost is sent again (trb_ros.ros.service_call), without ROS.

The futures here are stand-ins with rclpy's Future's three methods; the clock is the test's,
so every resend time is exact.  The real race (a server that drops its answer) is shown with
rclpy in test/node/test_testing.py and with trb-foxglove in test/process/test_foxglove.py.
"""
from trb_ros.ros.service_call import call, ServiceCall


class Clock:
    def __init__(self):
        self.t = 0.0

    def __call__(self):
        return self.t


class Future:
    def __init__(self):
        self.value, self._cancelled = None, False

    def done(self):
        return self.value is not None or self._cancelled

    def cancelled(self):
        return self._cancelled

    def cancel(self):
        if self.value is None:
            self._cancelled = True

    def result(self):
        return self.value


class Server:
    """Gives a new future each send; answers the sends it is told to."""

    def __init__(self):
        self.sent = []

    def send(self):
        self.sent.append(Future())
        return self.sent[-1]


def test_an_unanswered_request_is_sent_again_after_1_2_4_8_8_s():
    clock, server = Clock(), Server()
    pending = ServiceCall(server.send, clock=clock)
    sends_at = {0.0: 1}
    for step in range(400):                 # 40 s in steps of 0.1 s
        clock.t = round(step * 0.1, 1)
        assert pending.poll() is None
        sends_at.setdefault(len(server.sent), clock.t)
    # first send at 0, then 1, 1+2, 3+4, 7+8, 15+8, 23+8, 31+8 (s)
    assert [sends_at[n] for n in range(2, 9)] == [1.0, 3.0, 7.0, 15.0, 23.0, 31.0, 39.0]
    assert pending.sends == len(server.sent) == 8


def test_the_first_answer_wins_and_the_other_requests_are_cancelled():
    clock, server = Clock(), Server()
    pending = ServiceCall(server.send, clock=clock)
    clock.t = 1.0
    pending.poll()
    clock.t = 3.0
    pending.poll()
    assert len(server.sent) == 3
    server.sent[1].value = 'answer to the second'     # a late answer to an earlier send
    assert pending.poll().result() == 'answer to the second'
    assert server.sent[0].cancelled() and server.sent[2].cancelled()
    clock.t = 100.0
    assert pending.poll().result() == 'answer to the second'
    assert len(server.sent) == 3                        # answered: never sent again


def test_an_answer_at_once_is_one_send():
    clock, server = Clock(), Server()
    spins = []

    def spin(s):
        spins.append(s)
        server.sent[-1].value = 'ok'
    assert call(server.send, spin, 10.0, clock=clock).result() == 'ok'
    assert len(server.sent) == 1 and len(spins) == 1


def test_call_gives_none_after_its_timeout_and_cancels_every_send():
    clock, server = Clock(), Server()

    def spin(s):
        clock.t += s
    assert call(server.send, spin, 5.0, clock=clock) is None
    assert 5.0 <= clock.t < 5.1
    assert len(server.sent) == 3                        # at 0, 1 and 3 s
    assert all(f.cancelled() for f in server.sent)
