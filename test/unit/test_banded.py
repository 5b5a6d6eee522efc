"""The banded helpers of the pad solver against dense numpy (trb_ros.model._banded)."""
import numpy as np
import pytest

from trb_ros.model import _banded as bd

RNG = np.random.default_rng(3)


def _dense_tridiag(t):
    """Dense matrices (nf, N, N) of bands t (3, nf, N) [super, diag, sub]."""
    nf, N = t.shape[1:]
    A = np.zeros((nf, N, N), complex)
    i = np.arange(N)
    A[:, i, i] = t[1]
    A[:, i[:-1], i[:-1] + 1] = t[0][:, :-1]
    A[:, i[1:], i[1:] - 1] = t[2][:, 1:]
    return A


def _rand(*shape):
    return RNG.normal(size=shape) + 1j * RNG.normal(size=shape)


@pytest.mark.parametrize('sign', [0, 1, -1])
def test_kms_inverse_is_the_inverse(sign):
    # E[n, m] = q^|n-m| (Kac-Murdock-Szegő) has the inverse tridiag(-q, 1+q², -q) / (1 - q²)
    # with unit corners; the mirror halves E ± q^(2M-1-n-m) (B11 ± B12 J of a centrosymmetric
    # E of 2M rows) have the same inverse with the last corner 1 ∓ q(1 ∓ q)
    q = np.array([0.3 + 0.4j, -0.5 + 0.1j])
    M = 7
    n = np.arange(M)
    Q = q[:, None, None]
    E = Q ** np.abs(n[:, None] - n[None, :]) + sign * Q ** (2 * M - 1 - n[:, None] - n[None, :])
    corner = 1.0 if sign == 0 else 1 - sign * q * (1 - sign * q)
    T = _dense_tridiag(bd.kms_inverse_bands(q, M, corner))
    ident = T @ E / (1 - q ** 2)[:, None, None]
    np.testing.assert_allclose(ident, np.broadcast_to(np.eye(M), ident.shape), atol=1e-13)


def test_tridiag_apply_transpose_and_product():
    t, u = _rand(3, 4, 9), _rand(3, 4, 9)
    t[0][:, -1] = t[2][:, 0] = 0.0              # unused band entries
    u[0][:, -1] = u[2][:, 0] = 0.0
    A, B = _dense_tridiag(t), _dense_tridiag(u)
    x = _rand(4, 9, 3)
    np.testing.assert_allclose(bd.tridiag_apply(t, x), A @ x, rtol=1e-13, atol=1e-13)
    np.testing.assert_allclose(_dense_tridiag(bd.tridiag_transpose(t)),
                               np.swapaxes(A, 1, 2), atol=0)
    p = bd.tridiag_product_bands(t, u)
    AB = A @ B
    N = 9
    i = np.arange(N)
    for d, row in zip((2, 1, 0, -1, -2), p):
        ok = (i + d >= 0) & (i + d < N)
        np.testing.assert_allclose(row[:, ok], AB[:, i[ok], i[ok] + d], rtol=1e-13, atol=1e-13)


def _dense_penta(bands):
    """Dense matrices (..., N, N) of bands (5, N, ...) [+2, +1, 0, -1, -2; (n, n+d) at n]."""
    N = bands.shape[1]
    A = np.zeros(bands.shape[2:] + (N, N), complex)
    i = np.arange(N)
    for d, row in zip((2, 1, 0, -1, -2), bands):
        ok = (i + d >= 0) & (i + d < N)
        A[..., i[ok], i[ok] + d] = np.moveaxis(row[ok], 0, -1)
    return A


@pytest.mark.parametrize('lo', [0, 3])
def test_penta_solve_equals_dense_solve(lo):
    N, nb, r = 10, 5, 2
    bands = _rand(5, N, nb)
    bands[2] += 8.0                             # diagonally dominant: no pivoting needed
    rhs = np.zeros((N, r, nb), complex)
    rhs[lo:] = _rand(N - lo, r, nb)
    x = bd.penta_substitute(bd.penta_factor(bands), rhs[lo:], lo)          # (N - lo, r, nb)
    ref = np.linalg.solve(_dense_penta(bands), np.moveaxis(rhs, 2, 0))    # (nb, N, r)
    np.testing.assert_allclose(x, np.moveaxis(ref, 0, 2)[lo:], rtol=1e-11, atol=1e-12)


def test_penta_factor_of_a_pencil_over_several_scalars():
    # P = P0 + s·P1 for n_s scalars per system (the pad flexibilities of several pad models),
    # the right-hand sides shared by all of them (broadcast on a length-1 axis)
    N, nb, r, n_s = 9, 4, 3, 2
    p0, p1 = _rand(5, N, nb), _rand(5, N, nb)
    p0[2] += 8.0
    s = 0.3 * _rand(n_s, nb)
    rhs = _rand(N, r, 1, nb)
    x = bd.penta_substitute(bd.penta_factor(p0, p1, s), rhs, 0)           # (N, r, n_s, nb)
    assert x.shape == (N, r, n_s, nb)
    for j in range(n_s):
        A = _dense_penta(p0 + s[j] * p1)                                   # (nb, N, N)
        ref = np.linalg.solve(A, np.moveaxis(rhs[:, :, 0], 2, 0))          # (nb, N, r)
        np.testing.assert_allclose(x[:, :, j], np.moveaxis(ref, 0, 2), rtol=1e-11, atol=1e-12)
