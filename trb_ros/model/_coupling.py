"""
Rail-bridge coupling through discrete pads (paper Eqs. 8, 12-17; model-notes §3, §7).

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
one banded solve for all frequencies at once, O(N) per frequency ('sweep').

Mirror split.  When the pads mirror about mid-span (span a multiple of the spacing, an
even pad count) B_r is centrosymmetric and the deck modes are symmetric or antisymmetric,
so Eq. (16) splits into two half systems of N/2 pads on the symmetric and antisymmetric
vectors.  Each half keeps the KMS structure (the last corner of T̃ becomes 1 ∓ q(1 ∓ q))
and carries only its own modes: about half the work.

'eigen' pad solver.  On the halves, B(ω) = B_r + Φ_d D_q⁻¹ Φ_dᵀ of Eq. (16) does not
depend on the pads, so its eigensolutions B = V Λ V⁻¹ are computed once per geometry and a
pad update is (B + sI)⁻¹ = V (Λ + sI)⁻¹ V⁻¹: a diagonal scaling and one small product
per frequency.  The set-up costs an eigensolution per frequency (a slower cold start).

:meth:`RailBridge.solve_dense` solves Eq. (16) densely, as the paper writes it, for
checking; the tests hold both solvers to it.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ._bridge import BridgeModes
from ._params import TRBParameters
from ._rail import RailWaves

__all__ = ['PAD_SOLVERS', 'pad_positions_m', 'RailBridge', 'RailBridgeResponse',
           'ComputeAborted']

#: How a pad update is solved: 'sweep' (banded solves, fast set-up) or 'eigen'
#: (eigensolutions of the half systems at set-up, faster pad updates; mirror-symmetric
#: layouts only, otherwise 'sweep').
PAD_SOLVERS = ('sweep', 'eigen')
#: 'eigen' is used only where the eigenvector matrices have a 1-norm condition number below
#: this at every frequency (the error of V(Λ + sI)⁻¹V⁻¹ is about that times 1e-16).
EIGEN_MAX_CONDITION = 1.0e+6
#: Frequencies per chunk of the 'eigen' set-up (between two checks of ``abort``).
EIGEN_CHUNK = 128


class ComputeAborted(Exception):
    """A set-up stopped by its ``abort`` callable (nothing of it is kept)."""


def check_pad_solver(pad_solver: str) -> str:
    """Return ``pad_solver`` if it is one of :data:`PAD_SOLVERS`, else raise ValueError."""
    if pad_solver not in PAD_SOLVERS:
        raise ValueError(f'pad_solver = {pad_solver!r}: allowed {", ".join(PAD_SOLVERS)}')
    return pad_solver


def pad_positions_m(params: TRBParameters):
    """
    Pad positions (m from the left bearing) and a mask of those on the deck.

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
    """
    Rail-bridge transfer for unit wheel loads, on the frequency grid.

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
    """
    Speed- and pad-independent part of the rail-bridge flexibility on a frequency grid.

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
    pad_solver : {'sweep', 'eigen'}
        How :meth:`solve` answers a new pad flexibility (see the module notes); 'eigen'
        needs the mirror split and falls back to 'sweep' without it (``self.pad_solver``
        says which is used, ``self.mirror_split`` whether the layout splits).
    abort : callable returning bool, optional
        Checked between frequency chunks of the 'eigen' set-up; when it returns True the
        set-up stops with :class:`ComputeAborted`.

    """

    def __init__(self, waves: RailWaves, modes: BridgeModes, pad_x_m, deck_mask, wheel_x_m,
                 output_x_m, omega, pad_solver: str = 'sweep', abort=None):
        check_pad_solver(pad_solver)
        self._abort = abort or (lambda: False)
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
        if N < 4 or np.ptp(a) > 1e-9 * a[0]:
            raise ValueError('the fast pad solver needs at least 4 uniformly spaced pads')
        self.spacing = a[0]
        q = (np.exp(-1j * waves.k1 * self.spacing), np.exp(-1j * waves.k2 * self.spacing))
        nm = self.Phi_d.shape[1]
        parity = self._mirror_parity()
        self.mirror_split = parity is not None
        # One or two pad systems, stacked along the batch axis b = block * n_freq + f.
        # Each holds M pads and the vectors U = [wheels (4) | rail output (1) | its modes (k)]
        # (W = U, halved on the halves), so that with V = [G_pw | G_op | Φ_d]
        # Vᵀ (B_r + sI)⁻¹ V = Σ_blocks Uᵀ (A_block + sI)⁻¹ W (modes of its own parity).
        if parity is None:
            M, corners = N, [(1.0, 1.0)]
            folds = [lambda v: v]
            halves = [1.0]
            mode_idx = [np.arange(nm)]
        else:
            # Pads mirror-symmetric about mid-span (N = 2M): B_r is centrosymmetric, so it
            # splits into A_± = B11 ± B12 J on the symmetric and antisymmetric vectors, each
            # again a sum of two KMS-like matrices whose inverses are tridiagonal with the last
            # corner 1 ∓ q(1 ∓ q) (Sherman-Morrison on E12 J = q v vᵀ, v_n = q^(M-1-n)).
            # With v_± = v_top ± J v_bottom: uᵀ(B_r + sI)⁻¹w = Σ_± u_±ᵀ (A_± + sI)⁻¹ w_± / 2.
            M = N // 2
            corners = [(1 - sg * q[0] * (1 - sg * q[0]), 1 - sg * q[1] * (1 - sg * q[1]))
                       for sg in (1.0, -1.0)]
            folds = [lambda v, sg=sg: v[:, :M] + sg * v[:, M:][:, ::-1] for sg in (1.0, -1.0)]
            halves = [0.5, 0.5]
            mode_idx = list(parity)
        k = max(len(i) for i in mode_idx)
        self.n_blocks = len(folds)
        # padded mode index per block: -1 is an empty column (zero vectors, unit stiffness)
        self._mode_idx = np.full((len(folds), k), -1)
        for b, idx in enumerate(mode_idx):
            self._mode_idx[b, :len(idx)] = idx
        phi_pad = np.concatenate([self.Phi_d, np.zeros((N, 1))], axis=1)   # column -1: zero
        Wr, Ur, Dq, Po = [], [], [], []
        for b, (fold, half) in enumerate(zip(folds, halves)):
            phi = fold(np.broadcast_to(phi_pad[:, self._mode_idx[b]], (nf, N, k)))
            ub = np.concatenate([fold(self.G_pw), fold(self.G_op[:, :, None]), phi], axis=2)
            Ur.append(ub)                                   # (nf, M, 5 + k)
            Wr.append(half * ub)
            idx = self._mode_idx[b]
            ok = idx >= 0
            Db = np.broadcast_to(np.eye(k, dtype=complex), (nf, k, k)).copy()
            Db[np.ix_(np.arange(nf), ok, ok)] = self.Dq[np.ix_(np.arange(nf), idx[ok], idx[ok])]
            Dq.append(Db)
            Po.append(np.where(ok, np.append(self.Phi_o, 0.0)[idx], 0.0))
        self._Dq_b = np.concatenate(Dq)                                          # (B, k, k)
        self._phi_o_b = np.repeat(np.stack(Po), nf, axis=0)[:, None, :]          # (B, 1, k)
        # 'eigen' needs the halves of a mirror-symmetric layout (a full-size eigensolution
        # would cost more than the finite-element reference)
        self.eigen_condition = None
        self.pad_solver = pad_solver if self.mirror_split else 'sweep'
        if self.pad_solver == 'eigen' and not self._setup_eigen(M, Wr, Ur):
            self.pad_solver = 'sweep'           # eigenvectors too ill-conditioned somewhere
        if self.pad_solver == 'sweep':
            self._setup_sweep(q, M, corners, Wr, Ur)

    def _setup_sweep(self, q, M, corners, Wr, Ur):
        """Banded data of the KMS transform: s-independent bands, T̃₁W and T̃₂ᵀU."""
        t1, t2, W, U = [], [], [], []
        for b in range(self.n_blocks):
            t1b = self._kms_inverse_bands(q[0], M, corners[b][0])      # (3, nf, M)
            t2b = self._kms_inverse_bands(q[1], M, corners[b][1])
            t1.append(t1b)
            t2.append(t2b)
            W.append(self._tridiag_apply(t1b, Wr[b]))                  # W̃ = T̃₁W
            t2T = np.stack([np.roll(t2b[2], -1, axis=1), t2b[1],
                            np.roll(t2b[0], 1, axis=1)])              # bands of T̃₂ᵀ
            U.append(self._tridiag_apply(t2T, Ur[b]))                  # Ũ = T̃₂ᵀU
        t1, t2 = np.concatenate(t1, axis=1), np.concatenate(t2, axis=1)   # (3, B, M)
        c2u1 = np.tile(self.waves.u1 * (1 - q[0] ** 2), self.n_blocks)
        c1u2 = np.tile(self.waves.u2 * (1 - q[1] ** 2), self.n_blocks)
        # P = T̃₁(B_r + sI)T̃₂ = c2u1 T̃₂ + c1u2 T̃₁ + s T̃₁T̃₂, (B_r + sI)⁻¹ = T̃₂ P⁻¹ T̃₁;
        # store the s-independent bands (5, M, B)
        p0 = np.zeros((5,) + t1.shape[1:], complex)
        p0[1:4] = c2u1[None, :, None] * t2 + c1u2[None, :, None] * t1
        self._p0t = np.ascontiguousarray(p0.transpose(0, 2, 1))
        self._p1t = np.ascontiguousarray(self._tridiag_product_bands(t1, t2).transpose(0, 2, 1))
        # The mode vectors vanish on the pads off the deck, and only their products with
        # the mode vectors are needed (the wheel-mode block follows by symmetry), so the
        # mode right-hand sides are solved on the deck rows only (``_rows``).
        W, U = np.concatenate(W), np.concatenate(U)           # (B, M, 5 + k)
        nz = np.flatnonzero(np.any(U[:, :, 5:] != 0, axis=(0, 2)))
        lo = int(nz[0]) if nz.size else M - 1
        self._rows = slice(lo, M)
        self._w_g = np.ascontiguousarray(W[:, :, :5].transpose(1, 0, 2))        # (M, B, 5)
        self._w_m = np.ascontiguousarray(W[:, lo:, 5:].transpose(1, 0, 2))      # (M-lo, B, k)
        self._u_g = np.ascontiguousarray(np.swapaxes(U[:, :, :5], 1, 2))        # (B, 5, M)
        self._u_m = np.ascontiguousarray(np.swapaxes(U[:, lo:, 5:], 1, 2))      # (B, k, M-lo)

    def _setup_eigen(self, M, Wr, Ur):
        """
        Eigensolutions of the two half systems of Eq. (16) without s (s-independent).

        With the deck folded in, B_± = A_± + ½ F D_q⁻¹ Fᵀ (A_± the rail halves, F the folded
        mode vectors of that parity) = V Λ V⁻¹, and every transfer is
        uᵀ(B_± + sI)⁻¹w = (Vᵀu)ᵀ (Λ + sI)⁻¹ (V⁻¹w): a pad update is a diagonal scaling and
        one 6 × M × 4 product per frequency, no Woodbury step.  Returns False, keeping
        nothing, where the eigenvector matrices are too ill-conditioned
        (:data:`EIGEN_MAX_CONDITION`); the caller then sets up the sweep.
        """
        # A_±[n, m] = β_r((n-m)a) ± β_r((2M-1-n-m)a): B11 ± B12 J (Eq. 8 terms, Toeplitz)
        g = self.waves.receptance(self.spacing * np.arange(2 * M))                 # (nf, 2M)
        n = np.arange(M)
        lag, mirror = np.abs(n[:, None] - n[None, :]), 2 * M - 1 - n[:, None] - n[None, :]
        A = np.concatenate([g[:, lag] + sg * g[:, mirror] for sg in (1.0, -1.0)])  # (B, M, M)
        U, W = np.concatenate(Ur), np.concatenate(Wr)                               # (B, M, 5+k)
        F = U[:, :, 5:]                                                             # (B, M, k)
        # deck flexibility at the pads (Eq. 12 terms) and its output row Φ_d D_q⁻¹ Φ_o
        DiF = np.linalg.solve(self._Dq_b, np.concatenate(
            [np.swapaxes(F, 1, 2), np.swapaxes(self._phi_o_b, 1, 2)], axis=2))      # (B, k, M+1)
        A += 0.5 * F @ DiF[:, :, :M]                                                # Eq. (16)
        lam = np.empty(A.shape[:2], complex)
        V = np.empty(A.shape, complex)
        Vi = np.empty(A.shape, complex)
        for c in range(0, A.shape[0], EIGEN_CHUNK):         # chunks: a set-up can be aborted
            if self._abort():
                raise ComputeAborted('eigen set-up aborted')
            sl = slice(c, c + EIGEN_CHUNK)
            lam[sl], V[sl] = np.linalg.eig(A[sl])
            Vi[sl] = np.linalg.inv(V[sl])
        # the error of V(Λ + sI)⁻¹V⁻¹ grows with the condition of V: use it only when small

        def norm1(X):                                   # matrix 1-norm per frequency
            return np.abs(X).sum(axis=1).max(axis=1)
        self.eigen_condition = float(np.max(norm1(V) * norm1(Vi)))
        if not self.eigen_condition <= EIGEN_MAX_CONDITION:
            return False
        self._lam = lam                                                             # (B, M)
        self._w_hat = Vi @ W[:, :, :4]                                              # (B, M, 4)
        rows = np.concatenate([U[:, :, :5], F @ DiF[:, :, M:]], axis=2)             # (B, M, 6)
        self._u_hat = np.ascontiguousarray(np.swapaxes(np.swapaxes(V, 1, 2) @ rows, 1, 2))
        return True

    def _mirror_parity(self):
        """
        Mode indices (symmetric, antisymmetric) if pads and deck mirror about mid-span.

        None when the pad layout is not symmetric (span not a multiple of the spacing), the
        pad count is odd, or a deck mode or the modal stiffness does not split.
        """
        N, L = self.n_pads, self.modes.span_m
        if N % 2 or np.max(np.abs(self.x_p[::-1] - (L - self.x_p))) > 1e-9 * self.spacing \
                or np.any(self.deck[::-1] != self.deck):
            return None
        phi = self.Phi_d
        scale = np.max(np.abs(phi)) or 1.0
        sym = np.max(np.abs(phi[::-1] - phi), axis=0) <= 1e-9 * scale
        anti = np.max(np.abs(phi[::-1] + phi), axis=0) <= 1e-9 * scale
        if not np.all(sym ^ anti):
            return None
        i_s, i_a = np.flatnonzero(sym), np.flatnonzero(anti)
        cross = np.abs(self.Dq[:, i_s][:, :, i_a])
        if cross.size and cross.max() > 1e-12 * np.abs(self.Dq).max():
            return None
        return i_s, i_a

    # -- structured linear algebra ---------------------------------------------------------
    @staticmethod
    def _kms_inverse_bands(q, n, corner=1.0):
        """
        Return the bands of T̃ = (1 - q²) E⁻¹ for E[n, m] = q^{|n-m|} (n × n).

        T̃ = tridiag(-q, 1+q², -q), first corner 1, last corner ``corner`` (1 for E itself).
        """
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

    @staticmethod
    def _tridiag_apply(t, x):
        """Return y = T x for T given by bands t (3, nf, N) [super, diag, sub]; x (nf, N, r)."""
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
        sb = np.tile(s, self.n_blocks)
        nb, nf = self.n_blocks, self.omega.size
        if self.pad_solver == 'eigen':
            # [G_wp; G_op; Φ_oᵀD_q⁻¹Φ_dᵀ] (B + sI)⁻¹ G_pw, Eq. (16), by blocks
            R = self._u_hat @ (self._w_hat * (1.0 / (self._lam + sb[:, None]))[:, :, None])
            R = R.reshape(nb, nf, 6, 4).sum(axis=0)
            return self._outputs(R[:, :5], deck_out=R[:, 5])
        # P = P0 + s P1 (Eq. 16 transformed, pentadiagonal): bands (5, M, B).
        # S = Uᵀ (A + sI)⁻¹ W per block, rows and columns [wheels(4) | rail output(1) |
        # modes(k)]; (B_r + sI)⁻¹ and A_± are symmetric, so the wheel-mode block is the
        # transpose of the mode-wheel one
        fac = _penta_factor(self._p0t + sb[None, None, :] * self._p1t)
        yg = _penta_substitute(fac, self._w_g, 0).transpose(1, 0, 2)       # (B, M, 5)
        ym = _penta_substitute(fac, self._w_m, self._rows.start).transpose(1, 0, 2)
        Sgg = self._u_g @ yg[:, :, :4]                           # (B, 5, 4)
        Smg = self._u_m @ yg[:, self._rows]                      # (B, k, 5)
        Smm = self._u_m @ ym                                     # (B, k, k)
        X = np.linalg.solve(self._Dq_b + Smm, Smg[:, :, :4])     # modal amplitudes (Woodbury)
        R = np.concatenate([np.swapaxes(Smg, 1, 2), self._phi_o_b], axis=1) @ X   # (B, 6, 4)
        R = R.reshape(nb, nf, 6, 4).sum(axis=0)
        Sgg = Sgg.reshape(nb, nf, 5, 4).sum(axis=0)
        # [G_wp; G_op] F with F of Eq. (16); deck displacement Φ_oᵀ q of Eq. (12)
        return self._outputs(Sgg - R[:, :5], deck_out=R[:, 5])

    # -- public ---------------------------------------------------------------------------
    def solve_many(self, s):
        """
        Rail-bridge transfer for several pad flexibilities at once.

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
        """Solve the same by assembling Eq. (16) densely, as the paper does (for checks)."""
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
        return self._outputs(CF, deck_out=np.einsum('m,fmj->fj', self.Phi_o, q))  # Eq. (12)

    def _outputs(self, CF, deck_out) -> RailBridgeResponse:
        """Transfers from CF = [G_wp; G_op] F (n_freq, 5, 4) and the deck output (n_freq, 4)."""
        return RailBridgeResponse(beta_tb=self.G_ww - CF[:, :4],                 # Eq. (17)
                                  rail_out=self.G_ow - CF[:, 4],                 # Eq. (8)
                                  deck_out=deck_out)


def _penta_factor(bands):
    """
    LU factors of pentadiagonal systems, vectorised over every axis but the first.

    ``bands`` (5, N, ...) holds the diagonals +2, +1, 0, -1, -2 with entry (n, n+d) at n.
    Gaussian elimination without pivoting (checked against dense solves in the tests):
    row n becomes x_n + alpha_n x_{n+1} + beta_n x_{n+2} = z_n.  Returns the arrays
    (e2, cc, inv, alpha, beta), each (N, ...), for :func:`_penta_substitute`.
    """
    b2, b1, d0, c1, e2 = bands
    N = d0.shape[0]
    batch = d0.shape[1:]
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
    return tuple(v[..., None] for v in (e2, cc, inv, alpha, beta))


def _penta_substitute(fac, rhs, lo=0):
    """
    Rows lo..N-1 of the solution for right-hand sides that vanish on rows < lo.

    ``rhs`` (N - lo, ..., r) holds rows lo..N-1; the forward sweep starts at row lo
    (exact: the rows above are zero) and the backward sweep stops there.
    """
    e2, cc, inv, alpha, beta = (v[lo:] for v in fac)
    n_rows = rhs.shape[0]
    z = np.empty(rhs.shape, complex)
    tmp = np.empty(rhs.shape[1:], complex)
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
