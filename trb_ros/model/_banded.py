"""
Banded linear algebra of the pad solver, vectorised over frequencies (docs/model.md §7).

Band storage: a tridiagonal matrix is ``t`` (3, ..., N) = [super, diag, sub] with entry
(n, n+1) of the super-diagonal stored at n and (n, n-1) of the sub-diagonal at n; a
pentadiagonal one is (5, ..., N) = diagonals +2, +1, 0, -1, -2, entry (n, n+d) at n.

- :func:`kms_inverse_bands`: T̃ = (1 - q²) E⁻¹ of the Kac-Murdock-Szegő matrix
  E[n, m] = q^{|n-m|}, which is tridiagonal (with a free last corner for the mirror halves);
- :func:`tridiag_apply`, :func:`tridiag_transpose`, :func:`tridiag_product_bands`;
- :func:`penta_factor` / :func:`penta_substitute`: pentadiagonal solves without pivoting,
  the batch on the last axes (contiguous: every operation runs over the whole batch).

Every function is checked against dense numpy in ``test/unit/test_banded.py``.
"""
from __future__ import annotations

import numpy as np

__all__ = ['kms_inverse_bands', 'tridiag_apply', 'tridiag_transpose', 'tridiag_product_bands',
           'penta_factor', 'penta_substitute']


def kms_inverse_bands(q, n, corner=1.0):
    """
    Return the bands (3, nf, n) of T̃ = (1 - q²) E⁻¹ for E[n, m] = q^{|n-m|} (n × n).

    T̃ = tridiag(-q, 1+q², -q) with first corner 1 and last corner ``corner`` (1 for E
    itself; the mirror halves use 1 ∓ q(1 ∓ q)).  ``q`` has shape (nf,).
    """
    q = np.asarray(q)
    nf = q.size
    t = np.empty((3, nf, n), complex)
    t[0] = -q[:, None]
    t[2] = -q[:, None]
    t[1] = (1 + q ** 2)[:, None]
    t[1][:, 0] = 1.0
    t[1][:, -1] = corner
    t[0][:, -1] = 0.0      # super-diagonal entry (n, n+1) stored at n; none for n = N-1
    t[2][:, 0] = 0.0       # sub-diagonal entry (n, n-1) stored at n; none for n = 0
    return t


def tridiag_apply(t, x):
    """Return y = T x for T given by bands t (3, nf, N) [super, diag, sub]; x (nf, N, r)."""
    y = t[1][..., None] * x
    y[:, :-1] += t[0][:, :-1, None] * x[:, 1:]
    y[:, 1:] += t[2][:, 1:, None] * x[:, :-1]
    return y


def tridiag_transpose(t):
    """Return the bands of Tᵀ for T given by bands t (3, nf, N)."""
    return np.stack([np.roll(t[2], -1, axis=1), t[1], np.roll(t[0], 1, axis=1)])


def tridiag_product_bands(a, b):
    """Return the bands (5, nf, N) [+2, +1, 0, -1, -2; entry (n, n+d) at n] of A·B."""
    au, ad, al = a
    bu, bd, bl = b
    nf, N = ad.shape
    p = np.zeros((5, nf, N), complex)
    p[2] = ad * bd
    p[2][:, :-1] += au[:, :-1] * bl[:, 1:]
    p[2][:, 1:] += al[:, 1:] * bu[:, :-1]
    p[1][:, :-1] = ad[:, :-1] * bu[:, :-1] + au[:, :-1] * bd[:, 1:]
    p[3][:, 1:] = al[:, 1:] * bd[:, :-1] + ad[:, 1:] * bl[:, 1:]
    p[0][:, :-2] = au[:, :-2] * bu[:, 1:-1]
    p[4][:, 2:] = al[:, 2:] * bl[:, 1:-1]
    return p


def penta_factor(p0, p1=None, s=None):
    """
    Factor the pentadiagonal systems P = P0 + s·P1 (LU), vectorised over the batch axes.

    ``p0`` and ``p1`` (5, N, ...) hold the diagonals +2, +1, 0, -1, -2 with entry (n, n+d)
    at n; ``s`` broadcasts against their batch axes (one scalar per system).  P is written
    straight into the factor arrays (no copy of it is made), which the elimination then
    overwrites a row at a time.  Gaussian elimination without pivoting: row n becomes
    x_n + alpha_n x_{n+1} + beta_n x_{n+2} = z_n.  Returns (e2, cc, inv, alpha, beta), each
    (N, *batch), for :func:`penta_substitute`.
    """
    if p1 is None:
        p1, s = np.zeros_like(p0), 0.0
    N = p0.shape[1]
    batch = np.broadcast_shapes(p0.shape[2:], p1.shape[2:], np.shape(s))
    e2, cc, inv, alpha, beta = (np.empty((N,) + batch, complex) for _ in range(5))

    def rows(x):                            # (N, *b) -> (N, 1, ..., *b) against (N, *batch)
        return x.reshape(x.shape[:1] + (1,) * (len(batch) + 1 - x.ndim) + x.shape[1:])

    for d, out in zip(range(5), (beta, alpha, inv, cc, e2)):     # bands +2 ... -2 of P
        np.multiply(rows(p1[d]), s, out=out)
        out += rows(p0[d])
    tmp = np.empty(batch, complex)
    for n in range(N):
        e, c, d, a = e2[n], cc[n], inv[n], alpha[n]
        if n >= 2:
            np.multiply(e, alpha[n - 2], out=tmp)
            c -= tmp
            np.multiply(e, beta[n - 2], out=tmp)
            d -= tmp
        if n >= 1:
            np.multiply(c, alpha[n - 1], out=tmp)
            d -= tmp
            np.multiply(c, beta[n - 1], out=tmp)
            a -= tmp
        np.divide(1.0, d, out=d)            # inv[n]
        a *= d
        beta[n] *= d
    return e2, cc, inv, alpha, beta


def penta_substitute(fac, rhs, lo=0):
    """
    Solve with the factors of :func:`penta_factor`: rows lo..N-1 of the solution.

    ``rhs`` (N - lo, r, ...) holds rows lo..N-1 of ``r`` right-hand sides per system that
    vanish on the rows above lo, their trailing axes broadcasting against the factors'
    batch axes; the solution is (N - lo, r, *batch).  The forward sweep starts at row lo
    (exact: the rows above are zero) and the backward sweep stops there.
    """
    e2, cc, inv, alpha, beta = (v[lo:] for v in fac)
    n_rows = rhs.shape[0]
    shape = np.broadcast_shapes(rhs.shape[1:], (1,) + inv.shape[1:])
    z = np.empty((n_rows,) + shape, complex)
    tmp = np.empty(shape, complex)
    for n in range(n_rows):
        zn = z[n]
        if n >= 2:
            np.multiply(e2[n], z[n - 2], out=zn)
            np.subtract(rhs[n], zn, out=zn)
        else:
            zn[...] = rhs[n]
        if n >= 1:
            np.multiply(cc[n], z[n - 1], out=tmp)
            zn -= tmp
        zn *= inv[n]
    for n in range(n_rows - 2, -1, -1):
        np.multiply(alpha[n], z[n + 1], out=tmp)
        z[n] -= tmp
        if n + 2 < n_rows:
            np.multiply(beta[n], z[n + 2], out=tmp)
            z[n] -= tmp
    return z
