"""The node's parts without ROS: model pool (sweep first, eigen swapped in), worker, health."""
import subprocess
import sys
import threading
import time

from diagnostic_msgs.msg import DiagnosticStatus
import numpy as np
import pytest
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


def _malloc_cases(code, cases):
    """Run ``code`` once per case in a fresh process (glibc's thresholds move with use)."""
    import platform
    if platform.libc_ver()[0] != 'glibc':
        pytest.fail("this package is tested on glibc (Linux): mallopt is glibc's")
    out = {}
    for case in cases:
        r = subprocess.run([sys.executable, '-c', code, case], capture_output=True, text=True,
                           timeout=120)
        assert r.returncode == 0, r.stderr
        out[case] = [int(v) for v in r.stdout.split()]
    return out


def test_keep_freed_memory_serves_large_arrays_from_the_heap():
    # glibc maps a block over its mmap threshold on its own and unmaps it when freed; with
    # keep_freed_memory a 24 MB array comes from the heap (mallinfo2: no new mapped bytes)
    # and its memory stays with the process when it is freed; numpy no longer asks for huge
    # pages.  Each case in a fresh process (glibc's threshold moves with what was freed).
    code = """if True:
        import ctypes, sys, numpy as np
        from trb_ros.host import keep_freed_memory

        class Info(ctypes.Structure):
            _fields_ = [(n, ctypes.c_size_t) for n in (
                'arena', 'ordblks', 'smblks', 'hblks', 'hblkhd', 'usmblks', 'fsmblks',
                'uordblks', 'fordblks', 'keepcost')]
        libc = ctypes.CDLL(None)
        libc.mallinfo2.restype = Info
        from numpy._core import multiarray
        if sys.argv[1] == 'kept':
            assert keep_freed_memory() is True and keep_freed_memory() is True
            assert multiarray._set_madvise_hugepage(False) is False   # numpy: small pages
        else:
            assert multiarray._set_madvise_hugepage(True) is True     # numpy's default
        base = libc.mallinfo2().hblkhd
        a = np.ones((24 << 20) // 8)
        mapped = libc.mallinfo2().hblkhd - base
        del a
        print(mapped, libc.mallinfo2().fordblks)
    """
    out = _malloc_cases(code, ('default', 'kept'))
    assert out['default'][0] >= 24 << 20        # the default: a mapping of its own
    assert out['kept'][0] < 1 << 20             # kept: from the heap ...
    assert out['kept'][1] >= 24 << 20           # ... and still the process's once freed


def test_keep_freed_memory_keeps_one_heap_per_core_not_per_thread():
    # What glibc keeps is kept per heap ("arena"), and it gives each thread that allocates
    # a heap of its own up to eight per core: eight long-lived threads (a fleet's section
    # workers), each in turn allocating and freeing 64 MB, kept 8 x 64 MB; keep_freed_memory
    # limits the heaps to one per core (at least 2): here two cores (the process's affinity
    # set to two, so that the bound is the same on any machine).  'unlimited' sets the same
    # thresholds without the limit, to show the test tells the two apart.  Each case in a
    # fresh process.
    code = """if True:
        import ctypes, os, sys, threading, numpy as np
        from trb_ros.host import available_cores, keep_freed_memory

        def rss():
            return int(open('/proc/self/statm').read().split()[1]) * os.sysconf('SC_PAGE_SIZE')
        os.sched_setaffinity(0, sorted(os.sched_getaffinity(0))[:2])
        if sys.argv[1] == 'kept':
            assert keep_freed_memory() is True
        else:
            libc = ctypes.CDLL(None)
            assert libc.mallopt(-3, 32 << 20) and libc.mallopt(-1, 1 << 30)
        turns = [threading.Event() for _ in range(9)]
        turns[0].set()
        done = threading.Event()

        def work(i):
            turns[i].wait()
            arrays = [np.ones((8 << 20) // 8) for _ in range(8)]      # 64 MB, 8 MB each
            del arrays
            turns[i + 1].set()
            done.wait()
        base = rss()
        threads = [threading.Thread(target=work, args=(i,)) for i in range(8)]
        for t in threads:
            t.start()
        turns[8].wait()
        grown = rss() - base
        done.set()
        for t in threads:
            t.join()
        print(grown >> 20, available_cores())
    """
    out = _malloc_cases(code, ('unlimited', 'kept'))
    assert out['unlimited'][0] >= 6 * 64                # a heap per thread, each at its peak
    assert out['kept'][1] <= 2
    assert out['kept'][0] <= 3 * 64                     # one peak per heap, two heaps
