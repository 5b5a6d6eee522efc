"""Launch-free helpers for node tests: one rclpy Context per test, a spin_until helper."""
import os
import time

import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor


#: Every wait on a condition gets this many times its deadline (the machines are shared:
#: a deadline is how long a test gives up after, never how long it takes).
TIMEOUT_SCALE = float(os.environ.get('TRB_TEST_TIMEOUT_SCALE', '3'))


class RosHarness:
    """A private Context, an executor and the nodes of one test."""

    def __init__(self):
        self.context = Context()
        rclpy.init(context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.nodes = []

    def add(self, node):
        self.executor.add_node(node)
        self.nodes.append(node)
        return node

    def node(self, name):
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
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.executor.spin_once(timeout_sec=0.02)

    def call(self, future, timeout=10.0):
        assert self.spin_until(future.done, timeout), 'service call timed out'
        return future.result()

    def close(self):
        for n in self.nodes:
            self.executor.remove_node(n)
            n.destroy_node()
        self.executor.shutdown()
        self.context.try_shutdown()
