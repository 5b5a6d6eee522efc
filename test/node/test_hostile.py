"""
Hostile input to the node in-process (issue 9).

Malformed CDR, values that would silence it, work that would not fit.  Every case: the
node stays alive, answers parameter calls, keeps its last good results, and says why.
"""
import math
import struct
import time

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import TwistStamped
import numpy as np
import pytest
from rclpy.serialization import serialize_message
from test_node import make_node, Probe
from trb_ros.ros import messages as conv


def _health(probe):
    h = probe.health()
    return (h[0], h[1]) if h else (None, {})


def _fuzz_messages(rng, n):
    """Seeded hostile inputs: (topic, raw CDR bytes)."""
    twist = bytearray(serialize_message(conv.twist_message(12.0)))
    diag = bytearray(serialize_message(conv.fastener_message(slope='0.2')))
    out = []
    for k in range(n):
        kind = k % 6
        if kind == 0:                                    # truncated
            src, topic = (twist, 'speed') if k % 12 == 0 else (diag, 'fastener_params')
            out.append((topic, bytes(src[:int(rng.integers(0, len(src) - 1))])))
        elif kind == 1:                                  # garbage of any length
            out.append((('speed', 'fastener_params')[k % 2],
                        bytes(rng.integers(0, 256, int(rng.integers(0, 200)), dtype=np.uint8))))
        elif kind == 2:                                  # huge string / sequence lengths
            x = bytearray(diag)
            i = x.find(b'fastener monitor')
            x[i - 4:i] = struct.pack('<I', int(rng.integers(1 << 20, 1 << 31)))
            out.append(('fastener_params', bytes(x)))
        elif kind == 3:                                  # well-formed, non-finite speed
            out.append(('speed', serialize_message(conv.twist_message(
                [math.nan, math.inf, -math.inf, 1e308][k % 4]))))
        elif kind == 4:                                  # well-formed, hostile fastener values
            bad = [{'stiffness_n_per_m': '5e-324'}, {'stiffness_n_per_m': '1e-308'},
                   {'spacing_m': '0.05'}, {'slope': 'nan'}, {'stiffness_n_per_m': '٤٠٠٠٠٠٠٠'},
                   {'x' * 5000: '1'}, {'loss_factor': '9' * 400}][k % 7]
            out.append(('fastener_params', serialize_message(conv.fastener_message(**bad))))
        else:                                            # header bytes only
            out.append((('speed', 'fastener_params')[k % 2], bytes(twist[:4])))
    return out


def test_seeded_fuzz_of_both_inputs_keeps_the_node_alive_and_its_results(ros, tmp_path):
    node = make_node(ros, tmp_path, **{'diagnostics.period_s': 0.2})
    probe = Probe(ros)
    probe.wait_connected()
    assert ros.spin_until(lambda: probe.bands, 20)
    before = node.last_result
    n_bands = len(probe.bands)
    raw = {t: probe.n.create_publisher(cls, t, 10) for t, cls in
           (('speed', TwistStamped), ('fastener_params', DiagnosticArray))}
    assert ros.spin_until(lambda: all(p.get_subscription_count() for p in raw.values()), 10)
    msgs = _fuzz_messages(np.random.default_rng(20261214), 420)
    worst = 0.0
    for i, (topic, data) in enumerate(msgs):
        raw[topic].publish(data)
        ros.executor.spin_once(timeout_sec=0.001)
        if i % 60 == 0:                                  # parameter gets keep answering
            t0 = time.monotonic()
            assert probe.get('fastener.stiffness_n_per_m')[0].double_value == 4.0e7
            worst = max(worst, time.monotonic() - t0)
    ros.spin_for(1.0)
    assert worst < 1.0 * 3
    assert node.last_result is before                    # nothing replaced the good results
    assert len(probe.bands) == n_bands
    st = node.health
    assert st.malformed_messages >= 140 and st.rejected >= 100
    assert len(st.last_rejection) <= 200 and len(st.last_malformed) <= 200
    assert ros.spin_until(lambda: _health(probe)[1].get('malformed_messages') ==
                          str(st.malformed_messages), 10)
    # and it still computes
    probe.send_speed(18.0, sec=6)
    assert ros.spin_until(lambda: probe.bands_with_stamp(6), 15)


@pytest.mark.parametrize('value', [5e-324, 1e-308])
def test_vanishing_pad_stiffness_is_rejected_and_alarms_stay(ros, tmp_path, value):
    node = make_node(ros, tmp_path, **{'alarm.wheelset.warn_rms_m_s2': [0.0, 1.0, 0.0],
                                       'diagnostics.period_s': 0.2})
    probe = Probe(ros)
    probe.wait_connected()
    assert ros.spin_until(lambda: probe.bands, 20)
    assert probe.bands[-1].status[2].level == DiagnosticStatus.WARN          # CS wheelset
    r = probe.set(**{'fastener.stiffness_n_per_m': value})
    assert not r.successful and 'fastener.stiffness_n_per_m' in r.reason
    assert '[100000, 1e+11] N/m' in r.reason
    probe.send_fastener(sec=31, stiffness_n_per_m=repr(value))
    assert ros.spin_until(lambda: node.health.rejected >= 2, 10)
    ros.spin_for(0.5)
    assert probe.bands_with_stamp(31) is None
    assert probe.bands[-1].status[2].level == DiagnosticStatus.WARN          # alarm stays
    assert probe.get('fastener.stiffness_n_per_m')[0].double_value == 4.0e7


def test_a_non_finite_result_is_an_error_and_the_last_results_stay(ros, tmp_path):
    node = make_node(ros, tmp_path, **{'alarm.wheelset.warn_rms_m_s2': [0.0, 1.0, 0.0],
                                       'diagnostics.period_s': 0.2})
    probe = Probe(ros)
    probe.wait_connected()
    assert ros.spin_until(lambda: probe.bands, 20)
    before = node.last_result
    pool = node.section.worker.pool
    real = pool.compute

    def poisoned(params, *a, **kw):                      # a fault: NaN out of the model
        result, solver = real(params, *a, **kw)
        if params.speed_mps == 13.0:
            result.acceleration_m_s2[1, 3, 10] = math.nan
        return result, solver
    pool.compute = poisoned
    probe.send_speed(13.0, sec=41)
    assert ros.spin_until(lambda: _health(probe)[0] is not None and
                          _health(probe)[0].level == DiagnosticStatus.ERROR, 15)
    status, values = _health(probe)
    assert 'non-finite spectra' in status.message and 'FDS/rail' in status.message
    assert probe.bands_with_stamp(41) is None and node.last_result is before
    assert probe.bands[-1].status[2].level == DiagnosticStatus.WARN          # alarm stays
    probe.send_speed(14.0, sec=42)                        # the next good input recovers
    assert ros.spin_until(lambda: probe.bands_with_stamp(42), 15)
    assert ros.spin_until(lambda: _health(probe)[0].level != DiagnosticStatus.ERROR, 10)


@pytest.mark.parametrize('change, name', [
    ({'analysis.df_hz': 0.001}, 'analysis.df_hz'),
    ({'analysis.f_max_hz': 2000.0}, 'analysis.f_max_hz'),
    ({'bridge.approach_length_m': 400.0}, 'bridge.approach_length_m'),
])
def test_work_beyond_the_memory_bound_is_rejected_at_once(ros, tmp_path, change, name):
    make_node(ros, tmp_path)
    probe = Probe(ros)
    probe.wait_connected()
    t0 = time.monotonic()
    r = probe.set(**change)
    assert time.monotonic() - t0 < 1.0 * 3
    assert not r.successful and r.reason.startswith(f'{name} = ') and 'too large' in r.reason
    assert 'model.max_memory_bytes' in r.reason


def test_fastener_spacing_from_a_message(ros, tmp_path):
    node = make_node(ros, tmp_path, **{'diagnostics.period_s': 0.2})
    probe = Probe(ros)
    probe.wait_connected()
    assert ros.spin_until(lambda: probe.bands, 20)
    probe.send_fastener(sec=51, spacing_m='0.05')        # outside the physical bound
    assert ros.spin_until(lambda: node.health.rejected >= 1, 10)
    assert 'fastener.spacing_m = 0.05 is out of range' in node.health.last_rejection
    probe.send_fastener(sec=52, spacing_m='0.3')         # fits with the sweep, not with eigen
    probe.send_speed(19.0, sec=53)                       # a speed change behind it is served
    # (by its own recompute or by the pad one it was coalesced into: inputs on two topics
    # may arrive in either order)
    assert ros.spin_until(lambda: node.last_result.parameters.fastener.spacing_m == 0.3 and
                          node.last_result.parameters.speed_mps == 19.0, 60)
    assert ros.spin_until(lambda: probe.bands_with_stamp(52) or probe.bands_with_stamp(53), 10)
    assert ros.spin_until(lambda: 'not fit' in _health(probe)[1].get('eigen_solver_state', ''),
                          10)


def test_wrong_types_and_bad_stamps_are_counted_and_said(ros, tmp_path):
    from builtin_interfaces.msg import Time
    node = make_node(ros, tmp_path)
    probe = Probe(ros)
    probe.wait_connected()
    assert ros.spin_until(lambda: probe.bands, 20)
    r = probe.set(**{'bridge.rails': 'two'})            # an integer parameter given text
    assert not r.successful
    assert ros.spin_until(lambda: node.health.rejected >= 1, 10)
    assert 'bridge.rails given as string' in node.health.last_rejection
    m = conv.twist_message(17.0, Time(sec=5, nanosec=4_000_000_000))
    probe.speed_pub.publish(m)
    assert ros.spin_until(lambda: node.health.rejected >= 2, 10)
    assert 'header.stamp.nanosec = 4000000000' in node.health.last_rejection
    ros.spin_for(0.5)
    assert not any(b.header.stamp.nanosec >= 1_000_000_000 for b in probe.bands)


def test_an_exception_planted_in_every_kind_of_callback_leaves_the_node_answering(
        ros, tmp_path, monkeypatch):
    # issue 32: no exception leaves a callback.  Each input's handler and both timers raise
    # once; the node counts each as an unexpected error and answers a speed within a second.
    from nav_msgs.msg import Odometry
    node = make_node(ros, tmp_path, **{'diagnostics.period_s': 0.2, 'section.chainage_m': 0.0})
    probe = Probe(ros)
    probe.wait_connected()
    assert ros.spin_until(lambda: probe.bands, 20)
    planted = []

    def boom_once(name, real):
        def boom(*args, **kwargs):
            if name not in planted:
                planted.append(name)
                raise RuntimeError(f'planted in {name}')
            return real(*args, **kwargs)
        return boom
    for name in ('on_speed', 'on_fastener', 'on_position', 'housekeep'):
        monkeypatch.setattr(node.section, name, boom_once(name, getattr(node.section, name)))
    monkeypatch.setattr(node.health, 'status', boom_once('status', node.health.status))
    pos = probe.n.create_publisher(Odometry, 'train_position', 10)
    assert ros.spin_until(lambda: pos.get_subscription_count() > 0, 10)
    probe.send_speed(13.0, sec=1)
    probe.send_fastener(sec=2, slope='0.15')
    pos.publish(conv.odometry_message('T1', 5.0, 13.0))
    assert ros.spin_until(lambda: len(planted) == 5, 10), planted
    assert node.health.unexpected_errors >= 5
    t0 = time.monotonic()
    probe.send_speed(17.0, sec=3)
    assert ros.spin_until(lambda: probe.bands_with_stamp(3), 10)
    assert time.monotonic() - t0 < 1.0 * 3      # a second (x3 for a loaded machine)
    assert ros.spin_until(lambda: _health(probe)[1].get('unexpected_errors', '0') != '0', 5)
