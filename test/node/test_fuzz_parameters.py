"""
The fuzz suite against the node's parameter services (issue 32), on an in-process graph.

Values drawn from each parameter's declaration (:func:`fuzz.value_strategy`: valid, boundary,
out of range, non-finite, huge, of the wrong type, over-long; those a ROS parameter can
carry) are set through ``/trb_spectra/set_parameters`` by another node, as any participant
may.  The properties: every set is answered, a refusal is one line, what the node holds is
within its declaration, and the node answers a probe speed after every batch.
"""
import math

from fuzz import value_strategy
from hypothesis import given, HealthCheck, settings, strategies as st
import pytest
from rclpy.parameter import Parameter, parameter_value_to_python
from test_node import make_node, Probe
from trb_ros.ros.parameters import parameter_overrides
from trb_ros.ros.settings import ALL_PARAMETER_SPECS

#: settable at run time (the read-only ones are refused whatever the value: their own test)
NAMES = sorted(n for n, s in ALL_PARAMETER_SPECS.items() if not s.read_only)


def _rosable(value) -> bool:
    """Tell whether a ROS parameter can carry ``value`` (no None, dict or mixed list)."""
    if isinstance(value, (bool, int, float, str)):
        return not isinstance(value, int) or isinstance(value, bool) or abs(value) < 2 ** 63
    if isinstance(value, list) and value:
        kinds = {type(v) for v in value}
        return len(kinds) == 1 and kinds <= {float, str} and len(value) < 5000
    return False


@pytest.mark.slow
def test_generated_parameter_sets_are_answered_and_never_stop_the_node(ros, tmp_path):
    node = make_node(ros, tmp_path, **{'model.pad_solver': 'sweep'})
    probe = Probe(ros)
    probe.wait_connected()
    assert ros.spin_until(lambda: probe.bands, 30)
    done = {'n': 0, 'refused': 0, 'probe': 0}

    changed = set()

    def probe_speed():
        # a fuzzed case may be one that cannot be computed (the node then keeps its last
        # results and says why): back to the defaults, atomically, then the probe
        if changed:
            reset = parameter_overrides({n: ALL_PARAMETER_SPECS[n].default for n in changed})
            assert ros.call(probe.params.set_parameters_atomically(reset)).result.successful
            changed.clear()
        k = done['probe'] = done['probe'] + 1
        probe.send_speed(120.0, sec=800_000 + 2 * k)
        probe.send_speed(13.0 + 0.5 * (k % 7), sec=800_001 + 2 * k)
        assert ros.spin_until(lambda: probe.bands_with_stamp(800_001 + 2 * k), 30)

    @settings(max_examples=200, deadline=None, database=None, derandomize=True,
              suppress_health_check=list(HealthCheck))
    @given(data=st.data())
    def one(data):
        name = data.draw(st.sampled_from(NAMES))
        value = data.draw(value_strategy(ALL_PARAMETER_SPECS[name]).filter(_rosable))
        fut = probe.params.set_parameters([Parameter(name, value=value)])
        result = ros.call(fut).results[0]
        if result.successful:
            changed.add(name)
        else:
            done['refused'] += 1
            assert '\n' not in result.reason and len(result.reason) <= 300, result.reason
        held = parameter_value_to_python(probe.get(name)[0])
        if isinstance(held, float):
            assert math.isfinite(held), (name, held)
        ALL_PARAMETER_SPECS[name].check(list(held) if isinstance(held, tuple) else held)
        done['n'] += 1
        if done['n'] % 25 == 0:
            probe_speed()
    one()
    probe_speed()
    assert done['refused'] > 0 and done['n'] >= 200
    assert node.health.unexpected_errors == 0
