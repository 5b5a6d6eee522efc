"""
The compiled 'sweep' pad update (``_csweep.c``), loaded with ctypes; numpy when absent.

The extension is built by ``pip install``/``colcon build`` (setup.py, optional: an install
without a C compiler falls back to the numpy code of :class:`~._coupling.SweepPadSolver`,
with the same results to rounding).  :func:`sweep_transfer` is the one entry point; the
arithmetic is documented in the C file and mirrors ``SweepPadSolver._transfer`` step by step.
ctypes releases the GIL for the call, so two threads' pad updates run at once.
"""
from __future__ import annotations

import ctypes
import importlib.util
import threading

import numpy as np

__all__ = ['available', 'library_path', 'lanes', 'tile', 'sweep_transfer']

_MODULE = 'trb_ros.model._csweep'
_lib = None
_tried = False
_lock = threading.Lock()            # threads (a sweep's, a fleet's) load it once


def library_path():
    """Return the path of the built extension, or None when it is not built."""
    try:
        spec = importlib.util.find_spec(_MODULE)
    except (ImportError, ValueError):
        return None
    return spec.origin if spec is not None and spec.origin else None


def _load():
    global _lib, _tried
    with _lock:
        if not _tried:
            path = library_path()
            lib = None
            if path is not None:
                try:
                    lib = ctypes.CDLL(path)
                except OSError:
                    lib = None
            if lib is not None:
                f = lib.trb_sweep_transfer
                f.restype = ctypes.c_int
                f.argtypes = [ctypes.c_int64] * 7 + [ctypes.c_void_p] * 11
                lib.trb_sweep_lanes.restype = ctypes.c_int
            _lib, _tried = lib, True
    return _lib


def available() -> bool:
    """Tell whether the compiled pad update is built and loads."""
    return _load() is not None


def lanes() -> int:
    """Batch entries the kernel does at once (the tile length of :func:`tile`)."""
    return int(_load().trb_sweep_lanes())


def tile(a):
    """
    Lay out a per-entry array (nb, ...) for the kernel: (n_tiles, ..., 2, lanes) float.

    Complex values give their real lanes then their imaginary lanes; real values (nb, ...)
    give (n_tiles, ..., lanes).  Entries past nb (to a whole tile) repeat the last one.
    """
    L = lanes()
    a = np.asarray(a)
    nb = a.shape[0]
    pad = -nb % L
    if pad:
        a = np.concatenate([a, np.repeat(a[-1:], pad, axis=0)])
    a = a.reshape((-1, L) + a.shape[1:])
    a = np.moveaxis(a, 1, -1)                                   # (n_tiles, ..., lanes)
    if np.iscomplexobj(a):
        a = np.stack([a.real, a.imag], axis=-2)                 # (n_tiles, ..., 2, lanes)
    return np.ascontiguousarray(a, float)


def _ptr(a, dtype):
    if a.dtype != dtype or not a.flags.c_contiguous:
        raise ValueError(f'array of {a.dtype}, contiguous {a.flags.c_contiguous}: '
                         f'the kernel takes C-contiguous {np.dtype(dtype)}')
    return a.ctypes.data


def sweep_transfer(sb, p0, p1, wg, wm, ug, um, dq, phio, lo, n_w):
    """
    Return CF (n_s, nb, n_g, n_w) and the deck output (n_s, nb, n_w) (see ``_csweep.c``).

    ``sb`` (n_s, nb) complex pad flexibilities; the others laid out by :func:`tile`, per
    entry: ``p0``, ``p1`` (M, 5); ``wg``, ``ug`` (M, n_g); ``wm``, ``um`` (M - lo, k); ``dq``
    (k, k); ``phio`` (k,) real.  Raises numpy.linalg.LinAlgError for an exactly singular
    Woodbury matrix, MemoryError when the scratch space cannot be had, RuntimeError when
    the kernel is not built.
    """
    lib = _load()
    if lib is None:
        raise RuntimeError('the compiled sweep kernel is not built (pip install -e . builds it)')
    sb = np.ascontiguousarray(sb, complex)
    n_s, nb = sb.shape
    L = lanes()
    n_t, M, n_g = wg.shape[:3]
    k = dq.shape[1]
    shapes = {'p0': (p0, (M, 5)), 'p1': (p1, (M, 5)), 'wg': (wg, (M, n_g)),
              'ug': (ug, (M, n_g)), 'wm': (wm, (M - lo, k)), 'um': (um, (M - lo, k)),
              'dq': (dq, (k, k))}
    if n_t != -(-nb // L):
        raise ValueError(f'{n_t} tiles for {nb} entries')
    for name, (a, shape) in shapes.items():
        if a.shape != (n_t,) + shape + (2, L):
            raise ValueError(f'{name} has shape {a.shape}; expected {(n_t,) + shape + (2, L)}')
    if phio.shape != (n_t, k, L):
        raise ValueError(f'phio has shape {phio.shape}; expected {(n_t, k, L)}')
    cf = np.empty((n_s, nb, n_g, n_w), complex)
    deck = np.empty((n_s, nb, n_w), complex)
    status = lib.trb_sweep_transfer(
        n_s, nb, M, lo, n_g, n_w, k, sb.ctypes.data,
        *(_ptr(a, float) for a in (p0, p1, wg, wm, ug, um, dq, phio)),
        _ptr(cf, complex), _ptr(deck, complex))
    if status == 1:
        raise np.linalg.LinAlgError('Singular matrix')
    if status == 2:
        raise MemoryError('the sweep kernel could not allocate its scratch space')
    return cf, deck
