"""Undamped normal modes of an assembled structure: ``(K − ω² M) ϕ = 0`` on the reduced DOFs.

The ``R`` lowest modes come from shift-invert Lanczos (:func:`scipy.sparse.linalg.eigsh`) with a
small *negative* shift ``σ``: ``K − σ M`` is then positive definite even for a free–free structure
(rigid-body modes, singular ``K``), so the factorisation never meets a singular matrix. Small
models can use the dense solver (:func:`scipy.linalg.eigh`); the two agree (tested).

Shapes are mass-normalised (``ϕᵀ M ϕ = 1``) and expanded to all ``N`` DOFs, ``φ = T ϕ``
(Lisitano et al. 2021, Eq. 3).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable, Literal, Mapping, Sequence

import numpy as np
import scipy.linalg as la
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from ema.dof import DOF, as_dofs
from ema.errors import InputError, NumericalError

from .assembly import Assembly

__all__ = ["Modes", "solve_modes", "eigenpairs", "lambda_max_estimate", "lanczos_shift", "factor_shifted", "describe_generic"]

_AXIS = ("X", "Y", "Z", "RX", "RY", "RZ")


@dataclass(frozen=True)
class Modes:
    """Normal modes of an FE model.

    Attributes
    ----------
    frequency
        Natural frequencies ``(R,)`` (Hz), ascending.
    shapes
        Mass-normalised shapes expanded to the global DOFs, ``(N, R)`` (``φᵀ M_g φ = 1``).
    dofs
        The ``N`` global DOFs (rows of ``shapes``).
    rigid
        ``(R,)`` True for a rigid-body mode: less than half of its strain energy is in the
        structure (the rest is in the suspension regions, or it has no strain energy at all).
    descriptions
        One text per mode: dominant region and direction, or a model-specific description.
    N, n
        Global and independent DOF counts.
    """

    frequency: np.ndarray
    shapes: np.ndarray
    dofs: tuple[DOF, ...]
    rigid: np.ndarray
    descriptions: tuple[str, ...]
    N: int
    n: int

    def __post_init__(self) -> None:
        f = np.array(self.frequency, dtype=float).reshape(-1)
        s = np.array(self.shapes, dtype=float)
        if s.shape != (len(self.dofs), f.size):
            raise InputError(f"shapes has shape {s.shape}; expected ({len(self.dofs)}, {f.size})", field="shapes")
        rigid = np.array(self.rigid, dtype=bool).reshape(-1)
        if rigid.size != f.size or len(self.descriptions) != f.size:
            raise InputError("rigid and descriptions need one entry per mode", field="rigid")
        for arr in (f, s, rigid):
            arr.setflags(write=False)
        object.__setattr__(self, "frequency", f)
        object.__setattr__(self, "shapes", s)
        object.__setattr__(self, "rigid", rigid)
        object.__setattr__(self, "descriptions", tuple(self.descriptions))

    @property
    def omega(self) -> np.ndarray:
        """Circular natural frequencies (rad/s)."""
        return 2.0 * np.pi * self.frequency

    @property
    def count(self) -> int:
        return int(self.frequency.size)

    def at(self, dofs: Sequence[DOF | str | tuple[int, int]]) -> np.ndarray:
        """Shapes at the given DOFs, ``(len(dofs), R)``; a negative direction flips the sign."""
        wanted = as_dofs(dofs)
        row = self.__dict__.get("_row")
        if row is None:
            row = {(d.node, d.axis): i for i, d in enumerate(self.dofs)}
            object.__setattr__(self, "_row", row)
        idx = []
        for d in wanted:
            key = (d.node, d.axis)
            if key not in row:
                raise InputError(f"DOF {d} is not in the model", field="dofs")
            idx.append(row[key])
        signs = np.array([d.sign for d in wanted], dtype=float)
        return self.shapes[np.asarray(idx, dtype=np.int64)] * signs[:, None]

    def flexible(self) -> "Modes":
        """Only the flexible (non-rigid) modes."""
        keep = np.flatnonzero(~self.rigid)
        return Modes(
            self.frequency[keep], self.shapes[:, keep], self.dofs, self.rigid[keep],
            tuple(self.descriptions[i] for i in keep), self.N, self.n,
        )


Describer = Callable[[Assembly, np.ndarray, float], str]


def describe_generic(assembly: Assembly, shape: np.ndarray, frequency: float) -> str:
    """``"<region> <axis>"``: the region with the largest kinetic energy and its main direction."""
    best, best_e = "", -1.0
    for region, M in assembly.mass_parts.items():
        e = float(shape @ (M @ shape))
        if e > best_e:
            best, best_e = region, e
    M = assembly.mass()
    energy = shape * (M @ shape)
    per_axis = [float(energy[a::6].sum()) for a in range(6)]
    return f"{best} {_AXIS[int(np.argmax(per_axis[:3]))]}"


def lambda_max_estimate(K: sp.spmatrix, M: sp.spmatrix) -> float:
    """The largest diagonal ratio ``K_ii / M_ii`` over DOFs with mass: the order of ``λ_max``."""
    kd, md = np.abs(K.diagonal()), M.diagonal()
    ok = md > 0
    return float(np.max(kd[ok] / md[ok])) if np.any(ok) else 0.0


def lanczos_shift(shift_hz: float = 0.05) -> float:
    """The shift ``σ = −(2π shift_hz)²`` (rad²/s²) of the factorisation ``K − σM``."""
    return -((2 * math.pi * float(shift_hz)) ** 2)


def factor_shifted(K: sp.spmatrix, M: sp.spmatrix, *, shift_hz: float = 0.05) -> spla.SuperLU:
    """The sparse LU factors of ``K − σM`` (:func:`lanczos_shift`), positive definite for a
    free–free structure: the operator of :func:`eigenpairs`, and a static solver
    (``factor.solve(rhs)``) for whoever needs ``(K − σM)⁻¹`` too (Ritz bases, static corrections).

    Raises
    ------
    NumericalError
        If ``K − σM`` is singular.
    """
    try:
        return spla.splu((K - lanczos_shift(shift_hz) * M).tocsc())
    except RuntimeError as err:
        raise NumericalError(f"singular shifted stiffness K − σM (σ = {lanczos_shift(shift_hz):.4g} rad²/s²): {err}") from err


def eigenpairs(
    K: sp.spmatrix,
    M: sp.spmatrix,
    count: int,
    *,
    dense: bool = False,
    shift_hz: float = 0.05,
    factor: spla.SuperLU | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """The ``count`` lowest eigenpairs ``(ω², ϕ)`` of the reduced ``(K, M)``, mass-normalised,
    with a definite sign (largest component positive) and round-off rigid-body eigenvalues set
    to 0. Shift-invert Lanczos at ``σ = −(2π shift_hz)²`` from a fixed start vector
    (reproducible), or the dense solver.

    ``factor``: the factors of ``K − σM`` at the same shift (:func:`factor_shifted`), when the
    caller keeps them for its own solves; made here otherwise. Lanczos needs ``count < n``.
    """
    n = K.shape[0]
    if not dense and count >= n:
        raise InputError(f"shift-invert Lanczos finds at most n − 1 = {n - 1} eigenpairs; asked for {count} (use dense=True)", field="count")
    if dense:
        try:
            w, v = la.eigh(K.toarray(), M.toarray(), subset_by_index=(0, count - 1))
        except la.LinAlgError as err:
            raise NumericalError(f"dense eigensolution failed (mass matrix not positive definite?): {err}") from err
    else:
        sigma = lanczos_shift(shift_hz)
        lu = factor_shifted(K, M, shift_hz=shift_hz) if factor is None else factor
        try:
            OP = spla.LinearOperator(K.shape, matvec=lu.solve, dtype=float)
            w, v = spla.eigsh(K, k=count, M=M, sigma=sigma, which="LM", OPinv=OP, tol=0.0, v0=np.ones(n))
        except (RuntimeError, spla.ArpackError, spla.ArpackNoConvergence) as err:
            raise NumericalError(f"shift-invert Lanczos failed: {err}") from err
        order = np.argsort(w)
        w, v = w[order], v[:, order]
    # Mass-normalise explicitly (eigsh already does, up to round-off).
    modal_mass = np.einsum("ir,ir->r", v, M @ v)
    if np.any(modal_mass <= 0):
        raise NumericalError("non-positive modal mass: the mass matrix is not positive definite")
    v = v / np.sqrt(modal_mass)
    big = np.argmax(np.abs(v), axis=0)
    v = v * np.sign(v[big, np.arange(v.shape[1])])[None, :]
    # Rigid-body eigenvalues come out as ± round-off. A backward-stable solver's absolute error in
    # ω² is of order eps · λ_max (the dense generalized solver on Rollo's free model: −4.3e-3
    # rad²/s² with λ_max ≈ 2e13 under OpenBLAS 0.3.31); λ_max is estimated by the largest
    # diagonal ratio K_ii/M_ii (within 3× of it on Rollo). Below 1e-3 rad²/s² (0.005 Hz), or ten
    # times that round-off, an eigenvalue is 0.
    zero_tol = max(1e-3, 10.0 * np.finfo(float).eps * lambda_max_estimate(K, M)) + 1e-9 * float(np.max(np.abs(w)))
    w = np.where(np.abs(w) < zero_tol, 0.0, w)
    if np.any(w < 0):
        raise NumericalError(f"negative eigenvalue {w.min():.3g} rad²/s²: the stiffness matrix is not positive semi-definite")
    return w, v


def solve_modes(
    assembly: Assembly,
    *,
    count: int = 20,
    method: Literal["auto", "lanczos", "dense"] = "auto",
    stiffness_scale: Mapping[str, float] | None = None,
    mass_scale: Mapping[str, float] | None = None,
    suspension: Sequence[str] | None = None,
    describe: Describer | None = None,
    shift_hz: float = 0.05,
    dense_limit: int = 600,
) -> Modes:
    """The ``count`` lowest undamped modes of an assembled structure.

    Parameters
    ----------
    assembly
        The global matrices and constraint transformation.
    count
        Number of modes ``R``.
    method
        ``"lanczos"`` (shift-invert, sparse), ``"dense"`` (all eigenpairs, for small models), or
        ``"auto"``: dense when ``n <= dense_limit``.
    stiffness_scale, mass_scale
        Region or group → factor, ``K_g = Σ s_r K_r`` (see :meth:`Assembly.stiffness`).
    suspension
        Regions whose stiffness is not structural (the test's elastic bands): a mode with less
        than half of its strain energy in the rest is flagged rigid. None (default): the
        structure's own (:attr:`Structure.suspension`: a model file's configuration ``springs``).
    describe
        ``describe(assembly, shape, frequency) -> str``; default :func:`describe_generic`.
    shift_hz
        The shift is ``σ = −(2π shift_hz)²`` (rad²/s²).

    Raises
    ------
    NumericalError
        If the factorisation or the iteration fails, or the mass matrix is not positive definite.
    """
    if count < 1:
        raise InputError(f"count must be >= 1; got {count}", field="count")
    Kg = assembly.stiffness(stiffness_scale)
    Mg = assembly.mass(mass_scale)
    K = assembly.reduce(Kg)
    M = assembly.reduce(Mg)
    n = K.shape[0]
    count = min(count, n)
    if method not in ("auto", "lanczos", "dense"):
        raise InputError(f"method must be 'auto', 'lanczos' or 'dense'; got {method!r}", field="method")
    w, v = eigenpairs(K, M, count, dense=method == "dense" or (method == "auto" and n <= dense_limit), shift_hz=shift_hz)
    frequency = np.sqrt(np.clip(w, 0.0, None)) / (2 * math.pi)
    phi = np.asarray(assembly.transform @ v)
    # Sign convention: the largest translation component is positive.
    for r in range(phi.shape[1]):
        trans = np.abs(phi[:, r].reshape(-1, 6)[:, :3]).reshape(-1)
        k = int(np.argmax(trans))
        row = (k // 3) * 6 + k % 3
        if phi[row, r] < 0:
            phi[:, r] *= -1
    if suspension is None:
        suspension = assembly.structure.suspension
    suspension_leaves = {leaf for s in suspension for leaf in assembly.structure.expand_region(s)}
    K_struct = assembly._sum({k: m for k, m in assembly.stiffness_parts.items() if k not in suspension_leaves}, stiffness_scale)
    strain = np.einsum("ir,ir->r", phi, K_struct @ phi)
    omega2 = np.clip(w, 0.0, None)
    rigid = strain < 0.5 * omega2
    # A truly free mode has omega² ≈ 0: compare with the scale of the flexible spectrum.
    scale = max(float(omega2.max()), 1.0)
    rigid |= omega2 < 1e-8 * scale
    describe = describe or describe_generic
    descriptions = tuple(
        "rigid-body mode" if rigid[r] else describe(assembly, phi[:, r], float(frequency[r])) for r in range(phi.shape[1])
    )
    return Modes(frequency, phi, assembly.dofs, rigid, descriptions, assembly.N, assembly.n)
