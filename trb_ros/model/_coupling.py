"""Rail-bridge coupling through discrete pads (paper Eqs. 8, 12-17; model-notes §3, §7).

Unknowns are the pad forces F_n = K_f (z_r(x_n) - z_b(x_n)) (Eq. 13a); the bearing
reactions (Eq. 13b) are kept inside the deck's modal dynamic stiffness
(:mod:`._bridge`).  With the rail displacement of Eq. (8) and the deck displacement
of Eq. (12) the pad equations (15a, b) become, for unit wheel loads,

    (B(ω) + s(ω) I) F = G_pw,    B = B_r + Φ_d D_q⁻¹ Φ_dᵀ,   s = 1/K_f         (Eq. 16)

where B_r[n, m] = β_r(x_n, x_m) (rail, Eq. 4) and Φ_d the deck mode shapes at the
pads (zero for the pads on rigid ground).  The rail-bridge flexibility at the wheels is

    β^TB = G_ww - G_wp F                                                        (Eq. 17)

Pads sit at x = a/2 + n·a from the left bearing: on the deck for 0 < x < L, on rigid
ground over the approach lengths beyond each end.  Nothing here depends on the
train speed, and a uniform pad change changes only the scalar s (model-notes §7).

Fast solution (exact, not an approximation).  On uniformly spaced pads
B_r = u₁E₁ + u₂E₂ with E_k[n, m] = q_k^{|n-m|}, q_k = e^{-ik_k a}, whose inverses are
tridiagonal (Kac-Murdock-Szegő matrices).  With T̃_k = (1 - q_k²) E_k⁻¹,

    (B_r + sI)⁻¹ = T̃₂ P⁻¹ T̃₁,   P = u₁(1-q₁²) T̃₂ + u₂(1-q₂²) T̃₁ + s T̃₁T̃₂ (pentadiagonal)

and the deck's low-rank term is added by the Woodbury identity.  A pad update is then
one banded solve for all frequencies at once, O(N) per frequency.
:meth:`RailBridge.solve_dense` solves Eq. (16) densely, as the paper writes it, for
checking.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ._bridge import BridgeModes
from ._params import TRBParameters
from ._rail import RailWaves

__all__ = ['pad_positions_m', 'RailBridge', 'RailBridgeResponse']


def pad_positions_m(params: TRBParameters):
    """Pad positions (m from the left bearing) and a mask of those on the deck.

    x_n = a/2 + n·a for every n with -approach ≤ x_n ≤ L + approach.
    """
    a = params.fastener.spacing_m
    L = params.bridge.span_m
    ap = params.bridge.approach_length_m
    eps = 1e-9 * a
    n_min = int(np.ceil((-ap - a / 2 - eps) / a))
    n_max = int(np.floor((L + ap - a / 2 + eps) / a))
    x = a / 2 + a * np.arange(n_min, n_max + 1)
    deck = (x > 0) & (x < L)
    return x, deck


@dataclass(frozen=True)
class RailBridgeResponse:
    """Rail-bridge transfer for unit wheel loads, on the frequency grid.

    Attributes
    ----------
    beta_tb : (n_freq, 4, 4) complex
        β^TB of Eq. (17): rail displacement at wheel i per unit downward load at wheel j (m/N).
    rail_out : (n_freq, 4) complex
        Rail displacement at the output point per unit load at wheel j (m/N).
    deck_out : (n_freq, 4) complex
        Deck displacement at the output point per unit load at wheel j (m/N).
    """

    beta_tb: np.ndarray
    rail_out: np.ndarray
    deck_out: np.ndarray


class RailBridge:
    """Speed- and pad-independent part of the rail-bridge flexibility on a frequency grid.

    Parameters
    ----------
    waves : RailWaves
        Rail wavenumbers and amplitudes on the grid (per modelled rail).
    modes : BridgeModes
        Deck modal basis (per modelled rail).
    pad_x_m, deck_mask : ndarray
        Pad positions (uniformly spaced, m) and which of them are on the deck.
    wheel_x_m : sequence of 4 floats
        Wheel positions (m), exact.
    output_x_m : float
        Rail/deck response point (m).
    omega : ndarray
        Circular frequencies (rad/s).
    """

    def __init__(self, waves: RailWaves, modes: BridgeModes, pad_x_m, deck_mask, wheel_x_m,
                 output_x_m, omega):
        self.waves = waves
        self.modes = modes
        self.x_p = np.asarray(pad_x_m, float)
        self.deck = np.asarray(deck_mask, bool)
        self.x_w = np.asarray(wheel_x_m, float)
        self.x_o = float(output_x_m)
        self.omega = np.asarray(omega, float)
        nf, N = self.omega.size, self.x_p.size
        self.n_pads = N
        # Green's functions of the free rail (Eq. 4, the terms of Eq. 8)
        self.G_pw = waves.receptance(self.x_p[:, None] - self.x_w[None, :])     # (nf, N, 4)
        self.G_ww = waves.receptance(self.x_w[:, None] - self.x_w[None, :])     # (nf, 4, 4)
        self.G_op = waves.receptance(self.x_o - self.x_p)                       # (nf, N)
        self.G_ow = waves.receptance(self.x_o - self.x_w)                       # (nf, 4)
        # deck modes at pads (zero on rigid ground) and at the output (Eqs. 9-12)
        self.Phi_d = modes.shapes(self.x_p) * self.deck[:, None]                 # (N, nm)
        self.Phi_o = modes.shapes([self.x_o])[0]                                 # (nm,)
        self.Dq = modes.modal_dynamic_stiffness(self.omega)                      # (nf, nm, nm)
        # KMS structure of B_r on uniform pads
        a = np.diff(self.x_p)
        if N < 3 or np.ptp(a) > 1e-9 * a[0]:
            raise ValueError('the fast pad solver needs at least 3 uniformly spaced pads')
        self.spacing = a[0]
        q1 = np.exp(-1j * waves.k1 * self.spacing)
        q2 = np.exp(-1j * waves.k2 * self.spacing)
        self._t1 = self._kms_inverse_bands(q1)      # (3, nf, N): super, diag, sub
        self._t2 = self._kms_inverse_bands(q2)
        c1u2 = waves.u2 * (1 - q2 ** 2)
        c2u1 = waves.u1 * (1 - q1 ** 2)
        # P = c2u1 T̃₂ + c1u2 T̃₁ + s T̃₁T̃₂ ; store the s-independent bands (5, nf, N)
        p0 = np.zeros((5, nf, N), complex)
        p0[1:4] = c2u1[None, :, None] * self._t2 + c1u2[None, :, None] * self._t1
        self._p0t = np.ascontiguousarray(p0.transpose(0, 2, 1))       # (5, N, nf)
        self._p1t = np.ascontiguousarray(
            self._tridiag_product_bands(self._t1, self._t2).transpose(0, 2, 1))
        # right-hand sides premultiplied by T̃₁: W̃ = T̃₁[G_pw | Φ_d]; output vectors
        # premultiplied by T̃₂ᵀ: Ũ = T̃₂ᵀ[G_pw | G_op | Φ_d], so that Uᵀ(B_r+sI)⁻¹W = ŨᵀP⁻¹W̃
        phi = np.broadcast_to(self.Phi_d, (nf,) + self.Phi_d.shape)
        w = self._tridiag_apply(self._t1, np.concatenate([self.G_pw, phi], axis=2))
        self._w_t = np.ascontiguousarray(w.transpose(1, 0, 2))       # (N, nf, r)
        t2T = np.stack([np.roll(self._t2[2], -1, axis=1), self._t2[1],
                        np.roll(self._t2[0], 1, axis=1)])            # bands of T̃₂ᵀ
        u = np.concatenate([self.G_pw, self.G_op[:, :, None], phi], axis=2)
        self._uT = np.ascontiguousarray(np.swapaxes(self._tridiag_apply(t2T, u), 1, 2))

    # -- structured linear algebra ---------------------------------------------------------
    def _kms_inverse_bands(self, q):
        """Bands of T̃ = (1 - q²) E⁻¹ for E[n, m] = q^{|n-m|}: tridiag(-q, 1+q², -q), corners 1."""
        nf, N = q.size, self.n_pads
        t = np.empty((3, nf, N), complex)
        t[0] = -q[:, None]
        t[2] = -q[:, None]
        t[1] = (1 + q ** 2)[:, None]
        t[1][:, 0] = 1.0
        t[1][:, -1] = 1.0
        t[0][:, -1] = 0.0      # super-diagonal entry (n, n+1) stored at n; none for n = N-1
        t[2][:, 0] = 0.0       # sub-diagonal entry (n, n-1) stored at n; none for n = 0
        return t

    @staticmethod
    def _tridiag_apply(t, x):
        """y = T x for T given by bands t (3, nf, N) [super, diag, sub]; x (nf, N, r)."""
        y = t[1][..., None] * x
        y[:, :-1] += t[0][:, :-1, None] * x[:, 1:]
        y[:, 1:] += t[2][:, 1:, None] * x[:, :-1]
        return y

    @staticmethod
    def _tridiag_product_bands(a, b):
        """Bands (5, nf, N) [+2, +1, 0, -1, -2; entry (n, n+d) stored at n] of A·B."""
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

    def _solve_one(self, s) -> RailBridgeResponse:
        """Rail-bridge transfer for one pad flexibility s = 1/K_f(ω), shape (n_freq,)."""
        # P = P0 + s P1 (Eq. 16 transformed, pentadiagonal): bands (5, N, nf)
        bands = self._p0t + s[None, None, :] * self._p1t
        y = _penta_solve(bands, self._w_t)                  # P⁻¹ W̃, (N, nf, 4 + nm)
        # S = Uᵀ (B_r + sI)⁻¹ W = Ũᵀ P⁻¹ W̃: rows [wheels(4) | rail output(1) | modes],
        # columns [wheels(4) | modes]
        S = self._uT @ y.transpose(1, 0, 2)
        Sgg, Sgm = S[:, :5, :4], S[:, :5, 4:]
        Smg, Smm = S[:, 5:, :4], S[:, 5:, 4:]
        q = np.linalg.solve(self.Dq + Smm, Smg)   # deck modal amplitudes (Woodbury identity)
        return self._outputs(Sgg - Sgm @ q, q)    # [G_wp; G_op] F with F of Eq. (16)

    # -- public ---------------------------------------------------------------------------
    def solve_many(self, s):
        """Rail-bridge transfer for several pad flexibilities at once.

        Parameters
        ----------
        s : array_like, complex, shape (n_freq, n_s)
            Pad flexibilities s = 1/K_f(ω) (m/N), one column per pad model.

        Returns
        -------
        list of RailBridgeResponse, one per column.
        """
        s = np.asarray(s, complex)
        return [self._solve_one(s[:, j]) for j in range(s.shape[1])]

    def solve(self, s) -> RailBridgeResponse:
        """Rail-bridge transfer for pad flexibility s = 1/K_f(ω) (m/N), shape (n_freq,)."""
        return self._solve_one(np.asarray(s, complex))

    def solve_dense(self, s) -> RailBridgeResponse:
        """The same, assembling and solving Eq. (16) densely, as the paper does (for checks)."""
        s = np.asarray(s, complex)
        Br = self.waves.receptance(self.x_p[:, None] - self.x_p[None, :])      # Eq. (8) terms
        Hb = self.Phi_d[None] @ np.linalg.solve(self.Dq, np.broadcast_to(
            self.Phi_d.T, (self.omega.size,) + self.Phi_d.T.shape))              # Eq. (12) terms
        B = Br + Hb
        idx = np.arange(self.n_pads)
        B[:, idx, idx] += s[:, None]
        F = np.linalg.solve(B, self.G_pw)                                        # Eq. (16)
        q = np.linalg.solve(self.Dq, self.Phi_d.T[None] @ F)
        CF = np.concatenate([np.swapaxes(self.G_pw, 1, 2), self.G_op[:, None, :]], axis=1) @ F
        return self._outputs(CF, q)

    def _outputs(self, CF, q) -> RailBridgeResponse:
        """Transfers from CF = [G_wp; G_op] F (n_freq, 5, 4) and deck modal amplitudes q."""
        return RailBridgeResponse(beta_tb=self.G_ww - CF[:, :4],                 # Eq. (17)
                                  rail_out=self.G_ow - CF[:, 4],                 # Eq. (8)
                                  deck_out=np.einsum('m,fmj->fj', self.Phi_o, q))  # Eq. (12)


def _penta_solve(bands, rhs):
    """Solve pentadiagonal systems, vectorised over every axis but the first.

    ``bands`` (5, N, ...) holds the diagonals +2, +1, 0, -1, -2 with entry (n, n+d) at n;
    ``rhs`` (N, ..., r) is broadcast over the leading batch axes of ``bands``.
    Gaussian elimination without pivoting (checked against dense LU in the tests).
    """
    b2, b1, d0, c1, e2 = bands
    N = d0.shape[0]
    batch = d0.shape[1:]
    # factorisation: row n becomes x_n + alpha_n x_{n+1} + beta_n x_{n+2} = z_n
    alpha = np.zeros((N,) + batch, complex)
    beta = np.zeros((N,) + batch, complex)
    inv = np.empty((N,) + batch, complex)
    cc = np.zeros((N,) + batch, complex)      # the sub-diagonal after elimination
    for n in range(N):
        c = c1[n].copy()
        d = d0[n].copy()
        a = b1[n].copy()
        if n >= 2:
            c -= e2[n] * alpha[n - 2]
            d -= e2[n] * beta[n - 2]
        if n >= 1:
            d -= c * alpha[n - 1]
            a -= c * beta[n - 1]
        inv[n] = 1.0 / d
        alpha[n] = a * inv[n]
        beta[n] = b2[n] * inv[n]
        cc[n] = c
    # forward substitution on all right-hand sides
    z = np.empty((N,) + batch + rhs.shape[-1:], complex)
    tmp = np.empty(batch + rhs.shape[-1:], complex)
    e2x, ccx, invx = e2[..., None], cc[..., None], inv[..., None]
    for n in range(N):
        zn = z[n]
        zn[...] = rhs[n]
        if n >= 2:
            np.multiply(e2x[n], z[n - 2], out=tmp)
            zn -= tmp
        if n >= 1:
            np.multiply(ccx[n], z[n - 1], out=tmp)
            zn -= tmp
        zn *= invx[n]
    alphax, betax = alpha[..., None], beta[..., None]
    for n in range(N - 2, -1, -1):
        np.multiply(alphax[n], z[n + 1], out=tmp)
        z[n] -= tmp
        if n + 2 < N:
            np.multiply(betax[n], z[n + 2], out=tmp)
            z[n] -= tmp
    return z
