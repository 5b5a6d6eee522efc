"""
A service call to another process that survives a lost answer, written once.

A ROS 2 service is two topics, a request and a response.  A client that sees the server
(``service_is_ready``) has matched the server's request reader and response writer, but
the server may not yet have matched the client's response reader: rmw_fastrtps then waits
the response writer's ``max_blocking_time`` (100 ms by default) and drops the answer with
"client will not receive response" (ros2/rclc#390 and ros2/rmw_fastrtps#704 describe the
race; rclpy only warns).  On a loaded machine discovery lags by seconds, so the caller waits
forever for an answer that was never sent.  :class:`ServiceCall` sends the request again
when no answer has come within :data:`RESEND_S`, then after twice as long, and so on up
to :data:`RESEND_MAX_S` apart; the first answer wins and the other requests are cancelled
(rclpy forgets them).  Only for requests that may be made twice: every service our
processes call is one (get parameters, set parameters to the same values).

:class:`ServiceCall` is polled (the bridge's discovery timer does so); :func:`call` spins
until the answer comes (the test harness, trb-replay).  No rclpy here: a ``send`` gives
anything with ``done()``, ``result()`` and ``cancel()`` (an rclpy Future).
"""
from __future__ import annotations

import time
from typing import Callable

__all__ = ['ServiceCall', 'call', 'RESEND_S', 'RESEND_MAX_S']

#: the first resend of an unanswered request, after this many seconds (s); an answer over
#: loopback takes milliseconds, a busy node's a fraction of a second
RESEND_S = 1.0
#: the longest wait between two sends (s)
RESEND_MAX_S = 8.0


class ServiceCall:
    """
    One request, sent again while unanswered (see the module docstring).

    Parameters
    ----------
    send : callable
        Sends the request and gives its future (e.g. ``lambda: client.call_async(req)``).
    resend_s, resend_max_s : float
        The first wait before a resend and the longest one (s); each wait doubles.
    clock : callable
        Monotonic seconds (a test's own clock).

    Attributes
    ----------
    sends : int
        How many times the request was sent.

    """

    def __init__(self, send: Callable, *, resend_s: float = RESEND_S,
                 resend_max_s: float = RESEND_MAX_S, clock: Callable = time.monotonic):
        self._send, self._clock, self._max = send, clock, resend_max_s
        self._wait = resend_s
        self._futures = [send()]
        self.sends = 1
        self._due = clock() + resend_s
        self._answer = None

    def poll(self):
        """Give the answered future, or None (sending the request again when it is due)."""
        if self._answer is None:
            self._answer = next((f for f in self._futures
                                 if f.done() and not f.cancelled()), None)
            if self._answer is not None:
                for f in self._futures:
                    if f is not self._answer:
                        f.cancel()
            elif self._clock() >= self._due:
                self._futures.append(self._send())
                self.sends += 1
                self._wait = min(2 * self._wait, self._max)
                self._due = self._clock() + self._wait
        return self._answer

    def cancel(self):
        """Give up: cancel every request still unanswered."""
        for f in self._futures:
            f.cancel()


def call(send: Callable, spin: Callable[[float], None], timeout_s: float, **kw):
    """
    Send a request and spin until it is answered, sending it again while it is not.

    ``spin(seconds)`` runs the caller's executor for at most that long.  Gives the answered
    future, or None when no answer came within ``timeout_s`` (s); ``kw`` go to
    :class:`ServiceCall`.
    """
    clock = kw.get('clock', time.monotonic)
    end = clock() + timeout_s
    pending = ServiceCall(send, **kw)
    while True:
        answer = pending.poll()
        if answer is not None:
            return answer
        if clock() >= end:
            pending.cancel()
            return None
        spin(0.02)
