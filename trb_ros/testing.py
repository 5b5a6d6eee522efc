"""
Launch-free node tests for integrators: a private rclpy Context per test, and the node in it.

Use from your own pytest suite (no launch, no ros2cli)::

    from trb_ros.testing import RosHarness, start_node

    def test_my_pipeline_gets_bands(tmp_path):
        with RosHarness() as ros:
            node = start_node(ros, tmp_path, **{'speed_mps': 20.0})
            probe = ros.node('my_probe')
            got = []
            probe.create_subscription(DiagnosticArray, '/trb_spectra/bands', got.append,
                                      LATCHED.profile())
            assert ros.spin_until(lambda: got, 30)

or the pytest fixtures ``trb_ros_harness`` and ``trb_spectra_node`` (add
``pytest_plugins = ['trb_ros.testing']`` to your ``conftest.py``).  Set
``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` and a ``ROS_DOMAIN_ID`` of your own before rclpy
starts (in ``conftest.py``), so that parallel test runs do not see each other.  Every wait is on
a condition with a deadline multiplied by ``TRB_TEST_TIMEOUT_SCALE`` (default 3): shared
machines are slow at times, and a deadline is when a test gives up, not how long it takes.
"""
from __future__ import annotations

import os
import time

import pytest
import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor

__all__ = ['RosHarness', 'start_node', 'start_fleet', 'TIMEOUT_SCALE', 'trb_ros_harness',
           'trb_spectra_node']

#: Every wait on a condition gets this many times its deadline.
TIMEOUT_SCALE = float(os.environ.get('TRB_TEST_TIMEOUT_SCALE', '3'))


class RosHarness:
    """A private Context, a single-threaded executor and the nodes of one test."""

    def __init__(self):
        self.context = Context()
        rclpy.init(context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.nodes = []

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def add(self, node):
        """Spin ``node`` with this harness (destroyed at ``close``); return it."""
        self.executor.add_node(node)
        self.nodes.append(node)
        return node

    def node(self, name):
        """Create a plain node ``name`` in this Context."""
        return self.add(rclpy.create_node(name, context=self.context))

    def spin_until(self, predicate, timeout=10.0, step=0.02):
        """Spin until ``predicate()`` is true; return its value (falsy on time-out)."""
        end = time.monotonic() + timeout * TIMEOUT_SCALE
        while True:
            value = predicate()
            if value or time.monotonic() > end:
                return value
            self.executor.spin_once(timeout_sec=step)

    def spin_for(self, seconds):
        """Spin for ``seconds`` (s) of wall time."""
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.executor.spin_once(timeout_sec=0.02)

    def call(self, send, timeout=10.0):
        """
        Call a service and spin until it answers; return the answer.

        ``send`` sends the request and gives its future, e.g.
        ``lambda: client.call_async(request)``: it is sent again while unanswered, since a
        server's answer to another process can be lost while discovery settles
        (:mod:`trb_ros.ros.service_call`).  A future (a request already sent) is waited
        for as it is: enough within one Context.
        """
        if hasattr(send, 'done'):
            assert self.spin_until(send.done, timeout), 'service call timed out'
            return send.result()
        from .ros.service_call import call
        future = call(send, lambda s: self.executor.spin_once(timeout_sec=s),
                      timeout * TIMEOUT_SCALE)
        assert future is not None, 'service call timed out'
        return future.result()

    def close(self):
        """Destroy the nodes, the executor and the Context."""
        for n in self.nodes:
            self.executor.remove_node(n)
            n.destroy_node()
        self.nodes = []
        self.executor.shutdown()
        self.context.try_shutdown()


def start_node(ros: RosHarness, record_dir, namespace: str | None = None, **parameters):
    """
    Start a ``trb_spectra`` node in ``ros``'s Context, recording into ``record_dir``.

    ``parameters`` are dotted names (``**{'fastener.slope': 0.2}``); ``record.directory``
    defaults to ``record_dir`` so that a test never writes into the working directory.
    """
    from .ros.node import TRBSpectraNode
    from .ros.parameters import parameter_overrides
    parameters.setdefault('record.directory', str(record_dir))
    kw = {'namespace': namespace} if namespace else {}
    return ros.add(TRBSpectraNode(context=ros.context,
                                  parameter_overrides=parameter_overrides(parameters), **kw))


def start_fleet(ros: RosHarness, record_dir, sections, workers: int | None = None):
    """
    Start a fleet in ``ros``'s Context: one node per section, recording under ``record_dir``.

    ``sections`` is a :class:`trb_ros.ros.sections.SectionsFile` or a list of
    :class:`trb_ros.ros.sections.Section`; each section records into
    ``record_dir/<section_id>`` unless it sets ``record.directory``.  Returns the
    :class:`trb_ros.ros.fleet.TRBSpectraFleet` (its nodes are spun and destroyed by ``ros``).
    """
    from .ros.fleet import TRBSpectraFleet
    from .ros.sections import SectionsFile
    if not isinstance(sections, SectionsFile):
        sections = SectionsFile(sections=tuple(sections))
    fleet = TRBSpectraFleet(sections.resolve(record_root=record_dir), context=ros.context,
                            workers=workers or sections.workers or None)
    for node in fleet.nodes:
        ros.add(node)
    if fleet.node is not None:
        ros.add(fleet.node)             # the fleet's own node: line inputs, housekeeping
    return fleet


@pytest.fixture
def trb_ros_harness():
    """Give a :class:`RosHarness`, torn down after the test."""
    h = RosHarness()
    try:
        yield h
    finally:
        h.close()


@pytest.fixture
def trb_spectra_node(trb_ros_harness, tmp_path):
    """Give a running ``trb_spectra`` node (default case), recording into ``tmp_path``."""
    return start_node(trb_ros_harness, tmp_path / 'recordings')
