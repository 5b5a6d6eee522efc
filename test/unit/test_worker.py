"""The node's parts without ROS: model pool (sweep first, eigen swapped in), worker, health."""
import threading
import time

from diagnostic_msgs.msg import DiagnosticStatus
import numpy as np
from trb_ros.live.alarms import Level
from trb_ros.live.health import Health, REJECTION_WARN_S
from trb_ros.live.worker import EigenState, Job, ModelPool, RecomputeWorker, WorkerStats
from trb_ros.model import TRBModel, TRBParameters
from trb_ros.ros.settings import NodeSettings

# a coarse grid keeps the eigen set-up short; the default layout mirrors (30 m = 50 x 0.6 m);
# from 2 Hz, so that every third-octave band holds a point of the 0.5 Hz grid
COARSE = TRBParameters().replace(**{'analysis.df_hz': 0.5, 'analysis.f_min_hz': 2.0,
                                    'analysis.f_max_hz': 100.0,
                                    'analysis.band_edges_hz': [2.0, 10.0, 60.0, 100.0]})


def _close(a, b):
    np.testing.assert_allclose(a.bands.rms_m_s2, b.bands.rms_m_s2, rtol=1e-9, atol=0)


def test_pool_serves_sweep_first_then_eigen():
    pool = ModelPool(background=False)
    r1, s1 = pool.compute(COARSE, 'eigen')
    assert s1 == 'sweep' and pool.eigen_state == 'ready'     # built right after, in the caller
    assert pool.eigen is EigenState.READY
    assert pool.solver_for(COARSE, 'eigen') == 'eigen'
    soft = COARSE.replace(**{'fastener.stiffness_n_per_m': 3.0e7})
    r2, s2 = pool.compute(soft, 'eigen')
    assert s2 == 'eigen'
    _close(r1, TRBModel(pad_solver='sweep').compute(COARSE))
    _close(r2, TRBModel(pad_solver='sweep').compute(soft))
    # a new geometry is answered by the sweep again, then gets its own eigen solution
    wide = soft.replace(**{'bridge.mass_per_length_kg_m': 14500.0})
    r3, s3 = pool.compute(wide, 'eigen')
    assert s3 == 'sweep' and pool.solver_for(wide, 'eigen') == 'eigen'
    assert pool.solver_for(soft, 'eigen') == 'sweep'
    _close(r3, TRBModel(pad_solver='sweep').compute(wide))
    # asking for 'sweep' drops the eigen solution
    assert pool.compute(wide, 'sweep')[1] == 'sweep' and pool.eigen_state == 'not requested'


def test_pool_says_when_eigen_cannot_serve_a_layout():
    events = []
    pool = ModelPool(on_event=events.append, background=False)
    odd = COARSE.replace(**{'bridge.span_m': 24.0, 'fastener.spacing_m': 0.625})  # no mirror
    assert pool.compute(odd, 'eigen')[1] == 'sweep'
    assert pool.eigen_state.startswith('unavailable') and 'mirror-symmetric' in events[-1]
    assert pool.eigen is EigenState.UNAVAILABLE
    assert pool.compute(odd, 'eigen')[1] == 'sweep'            # not built again
    assert len(events) == 1


def test_background_build_of_an_old_geometry_is_aborted():
    pool = ModelPool(background=True)
    try:
        pool.compute(COARSE, 'eigen')                 # starts the background build
        other = COARSE.replace(**{'bridge.mass_per_length_kg_m': 15000.0})
        pool.compute(other, 'eigen')                  # the first build stops at a chunk
        end = time.monotonic() + 120
        while pool.solver_for(other, 'eigen') != 'eigen' and time.monotonic() < end:
            time.sleep(0.05)
        assert pool.solver_for(other, 'eigen') == 'eigen'
        assert pool.solver_for(COARSE, 'eigen') == 'sweep'
    finally:
        pool.close()


def test_worker_coalesces_and_counts():
    gate = threading.Event()
    published = []

    def publish(job, result, solver):
        published.append((job.cause, solver))
        if job.cause == 'first':
            gate.wait(60)                             # hold the worker inside the first job

    w = RecomputeWorker(publish, ModelPool(background=False))
    settings = NodeSettings().replace(**{'model.pad_solver': 'sweep'})

    def job(cause, v):
        return Job(params=COARSE.replace(speed_mps=v), settings=settings,
                   stamp=type('T', (), {'sec': 1, 'nanosec': 2})(), received=time.monotonic(),
                   cause=cause)
    try:
        w.submit(job('first', 10.0))
        end = time.monotonic() + 60
        while not published and time.monotonic() < end:
            time.sleep(0.01)
        for i in range(5):                            # arrive while the first is published
            w.submit(job(f'later {i}', 11.0 + i))
        gate.set()
        while w.stats.recomputes < 2 and time.monotonic() < end:
            time.sleep(0.01)
        time.sleep(0.2)
        assert [c for c, _ in published] == ['first', 'later 4']   # the rest coalesced
        assert w.stats.recomputes == 2 and w.stats.last_cause == 'later 4'
        assert w.stats.last_stamp == '1.000000002' and w.stats.last_pad_solver == 'sweep'
        assert w.last_result.parameters.speed_mps == 15.0
    finally:
        w.close()


def test_health_levels():
    h = Health()
    st = WorkerStats(recomputes=3)
    ok = h.status(name='n: health', section_id='s', stats=st, speed_mps=20.0,
                  pad_solver='sweep', eigen_state='building')
    assert ok.level == Level.OK and ok.message == 'ok'
    assert ok.values['recomputes'] == 3 and ok.values['eigen_solver_state'] == 'building'
    h.reject('speed rejected: x')
    assert h.status(name='n', section_id='s', stats=st, speed_mps=1.0, pad_solver='sweep',
                    eigen_state='').level == Level.WARN
    later = time.monotonic() + REJECTION_WARN_S + 1
    assert h.status(name='n', section_id='s', stats=st, speed_mps=1.0, pad_solver='sweep',
                    eigen_state='', now=later).level == Level.OK
    st.error = 'recompute failed: boom'
    err = h.status(name='n', section_id='s', stats=st, speed_mps=1.0, pad_solver='sweep',
                   eigen_state='')
    assert err.level == Level.ERROR and err.message == 'recompute failed: boom'


def test_the_core_levels_are_the_diagnostic_status_bytes():
    # the live core names the levels without the message package; they must be its bytes
    for level in Level:
        assert level.byte() == getattr(DiagnosticStatus, level.name)


def test_health_says_computing_when_a_compute_runs_long():
    h = Health()
    st = WorkerStats(computing_since=time.monotonic() - 5.0)
    s = h.status(name='n', section_id='s', stats=st, speed_mps=1.0, pad_solver='sweep',
                 eigen_state='', stale_after_s=1.0)
    assert s.message.startswith('computing for 5.') and 'stale' in s.message
    assert float(s.values['computing_s']) >= 5.0
