"""keep_freed_memory in fresh processes (glibc's thresholds move with use)."""
import subprocess
import sys

import pytest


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
