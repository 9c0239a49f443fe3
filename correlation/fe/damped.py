"""Complex modes of a viscously damped FE model: the Duncan form, by modal reduction.

For ``M ẍ + C ẋ + K x = f`` the Duncan first-order form (Lisitano et al. 2021, Eqs. A2–A4) is
``A ẏ + B y = F`` with ``A = [[C, M], [M, 0]]``, ``B = [[K, 0], [0, −M]]``, ``y = [x, ẋ]``; its
eigenvectors ``ψ_r = [φ_r, s_r φ_r]`` are A,B-orthogonal (A6). Scaled to ``ψ_rᵀ A ψ_r = 1``, the
receptance is ``H(s) = Σ_r φ_r φ_rᵀ/(s − s_r)`` over all poles.

The full problem has ``2n`` unknowns (≈ 4700 for Rollo); the lowest modes are found in the
subspace of the ``m`` lowest undamped modes ``Φ`` (mass-normalised): ``M_r = I``, ``K_r = Ω²``,
``C_r = Φᵀ C Φ`` (full when the damping is not proportional), a dense ``2m × 2m`` problem
(:func:`modes_in_basis`). With proportional damping the reduction is exact; with localised
dampers its error falls as ``m`` grows (tested against :func:`duncan_modes_dense`).

Two cases the textbook derivation skips are handled:

* **repeated poles** (rigid-body modes: a suspension point that leaves rotations free, a robot
  on the floor): an eigen-solver returns a cluster of equal poles with vectors that are not
  A-orthogonal; every cluster is A-orthonormalised (a symmetric LDLᵀ of its block of
  ``ψᵀAψ``) and A6 is checked afterwards;
* **free modes**: an undamped rigid-body mode has a defective Duncan eigenvalue 0 (a Jordan
  block, ``q̈ = ϕᵀ f``); such modes are kept apart as double integrators
  (:attr:`DuncanModes.free`, receptance ``−ϕϕᵀ/ω²``).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Sequence

import numpy as np
import scipy.linalg as la
import scipy.sparse as sp

from ema import DOF, InputError, ModalModel, NumericalError
from ema.modal import PoleProperties
from ema.dof import as_dofs
from ema.threads import serial_blas  # re-exported for diagnose/ until it imports ema.threads

from .eigen import Modes

__all__ = ["serial_blas", "DuncanModes", "BasisModes", "duncan_in_basis", "modes_in_basis", "complex_modes", "duncan_modes_dense", "clean_eigenpairs", "upper_and_real"]


@dataclass(frozen=True, eq=False)
class DuncanModes(PoleProperties):
    """Complex modes of a damped structure, scaled to ``a_r = ψ_rᵀ A ψ_r = 1``.

    Attributes
    ----------
    poles
        ``s_r`` (rad/s), one per underdamped pair (Im > 0, the conjugate implied) and every real
        pole, by increasing ``|s|``.
    shapes
        Displacement part ``φ_r`` of ``ψ_r = [φ_r; s_r φ_r]`` on ``dofs``, ``(N, R)`` complex.
        For a real pole whose A-norm is negative the shape is real and :attr:`signs` is −1
        (``ψᵀAψ = −1``), so the residue is ``sign · φ φᵀ``.
    signs
        ``+1`` for every complex pole; ``±1`` for real poles.
    dofs
        The ``N`` DOFs of the shapes.
    free
        Undamped zero-frequency modes (double integrators, ``q̈ = ϕᵀ f``), mass-normalised
        real shapes ``(N, q)``; ``q = 0`` when every rigid-body motion is damped.
    basis
        The undamped modes the problem was solved in (``None`` for :func:`duncan_modes_dense`).
    participation
        ``(m, R)``: the coordinates ``η_r`` of every complex mode in the undamped basis.
    a_check, b_check
        Largest off-diagonal magnitude of ``ψᵀAψ`` and ``ψᵀBψ`` over the kept modes relative to
        the diagonal (A6; round-off size when the decoupling holds).
    """

    poles: np.ndarray
    shapes: np.ndarray
    signs: np.ndarray
    dofs: tuple[DOF, ...]
    free: np.ndarray
    basis: Modes | None = None
    participation: np.ndarray | None = None
    a_check: float = 0.0
    b_check: float = 0.0

    @property
    def count(self) -> int:
        return int(self.poles.size)

    #: ζ = −Re s/|s| is 1 for the real poles, by convention also for s = 0
    damping_at_zero = 1.0

    @property
    def weights(self) -> np.ndarray:
        """2 for a complex pole (it stands for its conjugate too), 1 for a real pole."""
        return np.where(self.poles.imag > 0, 2.0, 1.0)

    def rows(self, dofs: Sequence[DOF | str]) -> np.ndarray:
        index = self.__dict__.get("_index")
        if index is None:
            index = {(d.node, d.axis): i for i, d in enumerate(self.dofs)}
            object.__setattr__(self, "_index", index)
        out = []
        for d in as_dofs(dofs):
            if (d.node, d.axis) not in index:
                raise InputError(f"DOF {d} is not in the model", field="dofs")
            out.append(index[(d.node, d.axis)])
        return np.asarray(out, dtype=np.int64)

    def at(self, dofs: Sequence[DOF | str]) -> np.ndarray:
        """Shapes at DOFs ``(len(dofs), R)``; a negative direction flips the sign."""
        d = as_dofs(dofs)
        sign = np.array([x.sign for x in d], dtype=float)[:, None]
        return self.shapes[self.rows(d)] * sign

    def free_at(self, dofs: Sequence[DOF | str]) -> np.ndarray:
        d = as_dofs(dofs)
        sign = np.array([x.sign for x in d], dtype=float)[:, None]
        return self.free[self.rows(d)] * sign

    def receptance(self, frequency: Any, outputs: Sequence[DOF], inputs: Sequence[DOF]) -> np.ndarray:
        """``H(iω) = Σ φφᵀ/(iω − s) + conj − ϕϕᵀ/ω²``, ``(n_out, n_in, n_f)`` (m/N)."""
        from ema.synthesis import synthesize_frf

        return synthesize_frf(self.to_modal_model(outputs, inputs), frequency).data

    def to_modal_model(self, dofs: Sequence[DOF | str], references: Sequence[DOF | str]) -> ModalModel:
        """A :class:`ModalModel` with shapes at ``dofs`` and participation at ``references``
        whose receptance ``Σ ψ_d l_k/(iω − λ) + conj − LR/ω²`` is this model's: a complex pole
        stands for its conjugate, a real pole's residue ``sign·φφᵀ`` is split over the implied
        pair, free modes are the lower residual ``LR = ϕϕᵀ``."""
        dofs, references = as_dofs(dofs), as_dofs(references)
        scale = np.where(self.poles.imag > 0, 1.0, 0.5) * self.signs
        lower = None
        if self.free.shape[1]:
            lower = self.free_at(dofs) @ self.free_at(references).T
        return ModalModel(
            self.poles,
            self.at(dofs),
            dofs,
            participation=self.at(references) * scale[None, :],
            references=references,
            lower_residual=lower,
            metadata={"source": "complex modes of an FE model"},
        )


def _a_form(eta_i: np.ndarray, eta_j: np.ndarray, lam_i: np.ndarray, lam_j: np.ndarray, C: np.ndarray, M: np.ndarray | None) -> np.ndarray:
    """``ψ_iᵀ A ψ_j = η_iᵀ C η_j + (λ_i + λ_j) η_iᵀ M η_j`` for ψ = [η; λη] (M = I when None)."""
    Meta_j = eta_j if M is None else M @ eta_j
    return eta_i.T @ (C @ eta_j) + (lam_i[:, None] + lam_j[None, :]) * (eta_i.T @ Meta_j)


def _clusters(lam: np.ndarray, scale: float, rtol: float = 1e-7) -> list[np.ndarray]:
    """Groups of (numerically) equal poles, by increasing |λ|: a pole joins the first group whose
    first pole is within ``rtol · max(|λ|, scale)`` of it. A pole with no such neighbour either
    way (most of them) is a group of its own, found at once; only the others are compared one
    by one (the same groups, in the same order, as comparing every pole with every group)."""
    lam = np.asarray(lam)
    order = np.argsort(np.abs(lam), kind="stable")
    tol = rtol * np.maximum(np.abs(lam), scale)
    close = np.abs(lam[:, None] - lam[None, :]) <= tol[None, :]  # close[i, j]: i may join j's group
    np.fill_diagonal(close, False)
    alone = ~(close.any(axis=0) | close.any(axis=1))
    groups: list[list[int]] = []
    shared: list[list[int]] = []  # the groups of poles that have a neighbour
    for i in order:
        if alone[i]:
            groups.append([int(i)])
            continue
        for g in shared:
            if abs(lam[i] - lam[g[0]]) <= rtol * max(abs(lam[g[0]]), scale):
                g.append(int(i))
                break
        else:
            shared.append([int(i)])
            groups.append(shared[-1])
    return [np.asarray(g) for g in groups]


def _orthonormalise(lam: np.ndarray, eta: np.ndarray, real: np.ndarray, C: np.ndarray, M: np.ndarray | None, scale: float) -> tuple[np.ndarray, np.ndarray]:
    """A-orthonormalise the eigenvectors: clusters of equal poles by a symmetric LDLᵀ of their
    A-block, then every vector to ``|ψᵀAψ| = 1``. Returns (η, sign of ψᵀAψ)."""
    eta = eta.astype(complex, copy=True)
    for g in _clusters(lam, scale):
        if g.size < 2:
            continue
        block = _a_form(eta[:, g], eta[:, g], lam[g], lam[g], C, M)
        block = 0.5 * (block + block.T)
        try:
            lu, d, perm = la.ldl(block, hermitian=False)
        except (ValueError, la.LinAlgError) as err:  # pragma: no cover - LAPACK failure
            raise NumericalError(f"cannot A-orthogonalise a cluster of {g.size} equal poles at {lam[g[0]]:.4g} rad/s: {err}") from err
        if not np.allclose(np.diag(np.diag(d)), d, atol=1e-12 * max(1.0, float(np.max(np.abs(d))))):
            raise NumericalError(f"the A-form of {g.size} equal poles at {lam[g[0]]:.4g} rad/s is indefinite with 2×2 pivots")
        # block = L D Lᵀ  →  (η L⁻ᵀ)ᵀ A (η L⁻ᵀ) = D
        eta[:, g] = eta[:, g] @ np.linalg.inv(lu).T
    norm = np.einsum("ir,ir->r", eta, (C @ eta)) + 2 * lam * np.einsum("ir,ir->r", eta, eta if M is None else M @ eta)
    if np.any(np.abs(norm) < 1e-14 * max(1.0, float(np.max(np.abs(norm))))):
        raise NumericalError("a complex mode has zero A-norm (a defective pole: repeated critically damped or undamped rigid-body mode)")
    signs = np.ones(lam.size)
    out = np.empty_like(eta)
    # complex poles: ψᵀAψ = 1 (complex square root); real poles: real vectors, |ψᵀAψ| = 1
    out[:, ~real] = eta[:, ~real] / np.sqrt(norm[~real])[None, :]
    if real.any():
        er = eta[:, real]
        # an eigenvector of a real pole is real up to a complex factor: rotate it real
        k = np.argmax(np.abs(er), axis=0)
        phase = er[k, np.arange(er.shape[1])] / np.abs(er[k, np.arange(er.shape[1])])
        er = (er / phase[None, :]).real
        nr = norm[real] / phase**2
        signs[real] = np.sign(nr.real)
        out[:, real] = er / np.sqrt(np.abs(nr.real))[None, :]
    return out, signs


def clean_eigenpairs(lam: np.ndarray, vec: np.ndarray, scale: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Clean the eigenpairs of a real matrix (or real pencil): poles below ``1e-10 × scale`` are
    set to 0 and their eigenvectors replaced by a real basis of the span they share (LAPACK may
    return a zero cluster as a conjugate pair); a pole is real iff LAPACK returned it with a
    zero imaginary part (it returns exact conjugate pairs otherwise).
    Returns (poles, vectors, real mask)."""
    lam = np.array(lam, dtype=complex)
    vec = np.array(vec, dtype=complex)
    zero = np.abs(lam) <= 1e-10 * scale
    if zero.any():
        Z = vec[:, zero]
        U, sv, _ = np.linalg.svd(np.hstack([Z.real, Z.imag]), full_matrices=False)
        k = int(zero.sum())
        if sv.size < k or sv[k - 1] <= 1e-8 * sv[0]:
            raise NumericalError(f"the {k} zero poles do not have {k} independent eigenvectors (defective rigid-body modes)")
        vec[:, zero] = U[:, :k]
        lam[zero] = 0.0
    real = (lam.imag == 0) | zero
    return lam, vec, real


def upper_and_real(lam: np.ndarray, real: np.ndarray, count: int | None) -> np.ndarray:
    """One pole per conjugate pair (Im > 0) and every real pole, by increasing |s|."""
    idx = np.flatnonzero((lam.imag > 0) | real)
    idx = idx[np.argsort(np.abs(lam[idx]), kind="stable")]
    return idx if count is None else idx[:count]


def _normalised_modes(lam: np.ndarray, vec: np.ndarray, n: int, count: int | None, scale: float, C: np.ndarray, M: np.ndarray | None,
                      K: np.ndarray | None, omega2: np.ndarray | None) -> tuple[np.ndarray, np.ndarray, np.ndarray, float, float]:
    """From the state-space eigenpairs (displacement part: the first ``n`` rows): one pole per
    conjugate pair and every real pole, A-orthonormalised, with the A6 check enforced. Returns
    (λ, η, signs, A off-diagonal, B off-diagonal)."""
    lam, vec, real = clean_eigenpairs(lam, vec, scale)
    idx = upper_and_real(lam, real, count)
    lam, real = lam[idx], real[idx]
    eta, signs = _orthonormalise(lam, vec[:n, idx], real, C, M, scale)
    a_off, b_off = _check_a6(lam, eta, signs, C, M, K, omega2)
    if a_off > 1e-6 or b_off > 1e-6:
        raise NumericalError(f"A,B-orthogonality (A6) fails: relative off-diagonal {a_off:.2e} (A), {b_off:.2e} (B)")
    return lam, eta, signs, a_off, b_off


def _check_a6(lam: np.ndarray, eta: np.ndarray, signs: np.ndarray, C: np.ndarray, M: np.ndarray | None, K: np.ndarray | None, omega2: np.ndarray | None) -> tuple[float, float]:
    """Relative off-diagonal size of ψᵀAψ and ψᵀBψ (A6)."""
    a = _a_form(eta, eta, lam, lam, C, M)
    Keta = (omega2[:, None] * eta) if K is None else K @ eta
    Meta = eta if M is None else M @ eta
    b = eta.T @ Keta - (lam[:, None] * lam[None, :]) * (eta.T @ Meta)
    off = lambda X: float(np.max(np.abs(X - np.diag(np.diag(X))))) if X.shape[0] > 1 else 0.0
    da = max(float(np.max(np.abs(np.diag(a)))), 1e-300)
    db = max(float(np.max(np.abs(np.diag(b)))), 1e-300)
    return off(a) / da, off(b) / db


def _split_free(omega: np.ndarray, Cr: np.ndarray, rigid_tol: float) -> tuple[np.ndarray, np.ndarray]:
    """Rotate the zero-frequency block so that its damping is diagonal; return the rotation of
    the basis (m × m orthogonal) and the mask of free (undamped) rotated rigid modes."""
    m = omega.size
    Q = np.eye(m)
    rigid = np.flatnonzero(omega < rigid_tol)
    free = np.zeros(m, dtype=bool)
    if rigid.size == 0:
        return Q, free
    w, v = np.linalg.eigh(Cr[np.ix_(rigid, rigid)])
    Q[np.ix_(rigid, rigid)] = v
    Crot = Q.T @ Cr @ Q
    scale = max(float(np.max(np.abs(np.diag(Cr)))), 1e-300)
    for j in rigid:
        # Round-off level: a rigid mode's Rayleigh quotient is up to 1e-3 rad²/s² (eigen.py's
        # zero threshold), so stiffness-proportional damping leaves ~β·1e-3 on it.
        if np.max(np.abs(Crot[:, j])) <= 1e-7 * scale:
            free[j] = True
    return Q, free


@dataclass(frozen=True, eq=False)
class BasisModes:
    """Complex modes in the coordinates of a mass-normalised undamped basis (m modes).

    Attributes
    ----------
    poles
        As :attr:`DuncanModes.poles` (rad/s).
    coordinates
        ``(m, R)`` complex: the displacement part of every mode in the basis, ``φ_r = Φ η_r``,
        scaled to ``ψᵀAψ = sign``.
    signs
        As :attr:`DuncanModes.signs`.
    free
        ``(m, q)`` real orthonormal combinations of the basis that are undamped rigid-body
        motions (double integrators), kept apart.
    a_check, b_check
        A6 off-diagonal sizes (see :class:`DuncanModes`).
    """

    poles: np.ndarray
    coordinates: np.ndarray
    signs: np.ndarray
    free: np.ndarray
    a_check: float
    b_check: float


def duncan_in_basis(omega: Any, Cr: Any, *, count: int | None = None) -> BasisModes:
    """Complex modes (Duncan form, A2–A6) in the basis of mass-normalised undamped modes.

    The state matrix is ``[[0, I], [−Ω², −C_r]]``; clusters of equal poles are A-orthonormalised,
    undamped rigid-body combinations are kept apart (:attr:`BasisModes.free`) and A6 is checked.
    This is the one Duncan solver: :func:`modes_in_basis` (global shapes) and any reduced model
    (a Ritz basis, ``Ω²`` and ``Yᵀ C Y`` in its coordinates) call it.

    Parameters
    ----------
    omega
        ``(m,)`` natural frequencies of the basis (rad/s, ≥ 0).
    Cr
        The damping projected on the basis (``m × m``, N·s/m per unit modal mass), symmetric.
    count
        Keep the lowest ``count`` modes by ``|s|`` (a conjugate pair counts once); all if None.

    Raises
    ------
    NumericalError
        If the decoupling (A6) fails or a pole is defective.
    """
    if count is not None and count < 1:
        raise InputError(f"count must be >= 1; got {count}", field="count")
    omega = np.asarray(omega, dtype=float).reshape(-1)
    Cr = np.asarray(Cr, dtype=float)
    if Cr.shape != (omega.size, omega.size):
        raise InputError(f"Cr has shape {Cr.shape}; expected ({omega.size}, {omega.size})", field="Cr")
    scale = max(float(omega.max()), 1.0)
    Q, free = _split_free(omega, Cr, rigid_tol=1e-6 * scale)
    Cr = Q.T @ Cr @ Q
    Cr[free, :] = 0.0  # round-off coupling of an undamped rigid-body mode
    Cr[:, free] = 0.0
    keep = ~free
    m = int(keep.sum())
    w2 = omega[keep] ** 2
    Ck = Cr[np.ix_(keep, keep)]
    state = np.block([[np.zeros((m, m)), np.eye(m)], [-np.diag(w2), -Ck]])
    lam, vec = la.eig(state, overwrite_a=True)  # the state matrix is ours: no copy
    if not np.all(np.isfinite(lam)):
        raise NumericalError("the Duncan eigenproblem returned non-finite poles")
    lam, eta, signs, a_off, b_off = _normalised_modes(lam, vec, m, count, scale, Ck, None, None, w2)
    coordinates = np.zeros((omega.size, lam.size), dtype=complex)
    coordinates[keep] = eta
    return BasisModes(lam, Q @ coordinates, signs, np.asarray(Q[:, free]), a_off, b_off)


def modes_in_basis(undamped: Modes, Cr: np.ndarray, *, count: int | None = None) -> DuncanModes:
    """Complex modes in the subspace of mass-normalised undamped modes (:func:`duncan_in_basis`
    on the basis's ω and ``Cr``, mapped to its global shapes).

    ``undamped`` is the basis Φ (mass-normalised global shapes) and its frequencies, ``Cr`` the
    damping projected on it, ``Φᵀ C Φ``; ``count`` and the errors as :func:`duncan_in_basis`.
    """
    Phi = undamped.shapes
    sol = duncan_in_basis(undamped.omega, Cr, count=count)
    return DuncanModes(
        sol.poles, Phi @ sol.coordinates, sol.signs, undamped.dofs, np.asarray(Phi @ sol.free), undamped, sol.coordinates, sol.a_check, sol.b_check,
    )




def complex_modes(
    frequency: np.ndarray,
    shapes: np.ndarray,
    damping_matrix: Any,
    dofs: Sequence[DOF],
    *,
    count: int | None = None,
) -> DuncanModes:
    """Complex modes of ``C`` (global, ``N × N``) in the basis of undamped modes ``(frequency
    Hz, shapes N × m)`` on ``dofs``: :func:`modes_in_basis` with ``C_r = Φᵀ C Φ``."""
    f = np.asarray(frequency, dtype=float)
    Phi = np.asarray(shapes, dtype=float)
    if Phi.shape != (len(dofs), f.size):
        raise InputError(f"shapes have shape {Phi.shape}; expected ({len(dofs)}, {f.size})", field="shapes")
    Cr = np.asarray(Phi.T @ (damping_matrix @ Phi))
    basis = Modes(f, Phi, tuple(dofs), np.zeros(f.size, dtype=bool), ("",) * f.size, len(dofs), len(dofs))
    with serial_blas():
        return modes_in_basis(basis, 0.5 * (Cr + Cr.T), count=count)


def duncan_modes_dense(
    M: Any, C: Any, K: Any, dofs: Sequence[DOF], *, count: int | None = None
) -> DuncanModes:
    """The full Duncan eigenproblem (A4) of a small dense model, ``2n`` unknowns (reference).

    Undamped zero-frequency modes (free) are found from the null space of ``K`` with zero damping
    and kept apart as in :func:`duncan_modes`.
    """
    M, C, K = (np.asarray(x.toarray() if sp.issparse(x) else x, dtype=float) for x in (M, C, K))
    n = M.shape[0]
    if M.shape != (n, n) or C.shape != (n, n) or K.shape != (n, n) or len(dofs) != n:
        raise InputError(f"M, C, K must be {n} × {n} with {n} DOFs; got {M.shape}, {C.shape}, {K.shape}, {len(dofs)} DOFs", field="matrices")
    # Free modes: M-orthonormal null space of K on which C vanishes.
    w, v = la.eigh(K, M)
    scale = max(float(np.sqrt(np.abs(w).max())), 1.0)
    zero = np.sqrt(np.abs(w)) < 1e-6 * scale
    free = np.zeros((n, 0))
    if zero.any():
        z = v[:, zero]
        cw, cv = np.linalg.eigh(z.T @ C @ z)
        cscale = max(float(np.max(np.abs(np.diag(C)))), 1e-300)
        undamped = np.abs(cw) <= 1e-10 * cscale
        free = z @ cv[:, undamped]
    A = np.block([[C, M], [M, np.zeros((n, n))]])
    B = np.block([[K, np.zeros((n, n))], [np.zeros((n, n)), -M]])
    if free.shape[1]:
        # project the free modes out: work in the M-orthogonal complement (exactly decoupled)
        P = np.eye(n) - free @ free.T @ M
        Tc = la.orth(P)
        Mc, Cc, Kc = Tc.T @ M @ Tc, Tc.T @ C @ Tc, Tc.T @ K @ Tc
        modes = duncan_modes_dense(Mc, Cc, Kc, [DOF(i, 1) for i in range(Tc.shape[1])], count=count)
        return DuncanModes(modes.poles, Tc @ modes.shapes, modes.signs, tuple(dofs), free, None, None, modes.a_check, modes.b_check)
    lam, vec = la.eig(-B, A)
    lam, eta, signs, a_off, b_off = _normalised_modes(lam, vec, n, count, scale, C, M, K, None)
    return DuncanModes(lam, eta, signs, tuple(dofs), free, None, None, a_off, b_off)
