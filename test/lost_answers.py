"""A server that takes a request and never answers it: a lost answer, made on purpose."""
import time


class Dropped(Exception):
    """Raised by a stand-in server's callback: the request is taken and not answered."""


def take_without_answering(harness, taken, timeout=60.0):
    """
    Spin ``harness`` (a RosHarness of the server's own) until ``taken`` holds a request.

    The server's callbacks append to ``taken`` and raise :class:`Dropped`.  Then ``harness``
    is closed: the request is gone unanswered, as when rmw_fastrtps drops an answer.
    """
    end = time.monotonic() + timeout
    try:
        while not taken and time.monotonic() < end:
            try:
                harness.executor.spin_once(timeout_sec=0.05)
            except Dropped:
                pass
    finally:
        harness.close()
