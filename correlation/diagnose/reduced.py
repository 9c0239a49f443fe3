"""Reduced-order models of the nominal structure and its variants, for fast candidate fits.

The gap diagnosis fits dozens of candidate effects, each a parametric change of the nominal FE
model. Re-solving the sparse eigenproblem (n ≈ 2300 reduced DOFs) at every evaluation would
cost 0.1–0.2 s; instead every candidate is evaluated in a **Ritz subspace** (Rayleigh–Ritz;
Friswell & Mottershead 1995, ch. 6) built once:

- a :class:`Variant` is one structural form of the model (the nominal; the nominal with one
  rigid joint replaced by springs; another number of locked spires in one spring), assembled
  once, with its reduced region parts ``K_r = TᵀK_r,gT``, ``M_r``, ``C_r``. Every parameter of
  the library acts on these parts *linearly* (region scales, unit lumped masses, unit dampers,
  unit joint springs), so ``∂K/∂p`` is a region part exactly;
- a :class:`Space` is a Ritz basis of a variant: its lowest undamped modes plus, for every
  parameter direction ``D = ∂K/∂p`` (or ``∂M/∂p``, ``∂C/∂p``), the static corrections
  ``(K₀ − σM₀)⁻¹ D φ_r`` of the modes in the band (the first-order change of the modes lies in
  their span: Nelson's shape derivative is a combination of the other modes and these vectors).
  All parts are projected once (``VᵀK_rV``); an evaluation is a dense eigenproblem of size m ≈ 60–120;
- :func:`damped_modes` adds the damping (Rayleigh, lossy regions, dampers) in the basis of the
  undamped Ritz modes: the complex modes of the Duncan form (Lisitano et al. 2021, A2–A6),
  scaled to ``ψᵀAψ = 1`` so that the residue of mode r between DOFs d and k is ``φ_d φ_k``.

:func:`exact_modes` solves the sparse problem of a variant at given multipliers, to verify a
Ritz result (the fits of the candidates that matter are checked against it).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Iterable, Mapping, Sequence

import numpy as np
import scipy.linalg as la
import scipy.sparse as sp

from correlation.fe.damped import duncan_in_basis
from correlation.fe.elements import lumped_mass_matrix
from correlation.fe.eigen import eigenpairs, factor_shifted, lanczos_shift
from ema.errors import InputError, NumericalError

__all__ = [
    "CANDIDATE_PREFIX",
    "Direction",
    "Variant",
    "Space",
    "Undamped",
    "Damped",
    "build_variant",
    "build_space",
    "undamped_modes",
    "damped_modes",
    "proportional_modes",
    "exact_modes",
    "synthesize_inertance",
]

_TWO_PI = 2.0 * math.pi
#: Shift of the factorisation (:func:`correlation.fe.eigen.lanczos_shift`): ``K − σM`` is
#: positive definite for a free–free structure.
_SIGMA = lanczos_shift()
#: Parts whose region name starts with this are candidate elements (unit masses, unit dampers,
#: joint springs): their multiplier is 0 in the nominal model.
CANDIDATE_PREFIX = "cand:"


@dataclass(frozen=True)
class Direction:
    """A parameter direction: which matrix (``"K"``, ``"M"`` or ``"C"``) and which parts, with
    weights, make ``∂(matrix)/∂p`` (e.g. a stiffness scale of a group is the sum of its leaf parts)."""

    matrix: str
    parts: tuple[tuple[str, float], ...]

    def __post_init__(self) -> None:
        if self.matrix not in ("K", "M", "C"):
            raise InputError(f"direction matrix must be 'K', 'M' or 'C'; got {self.matrix!r}", field="matrix")


@dataclass(frozen=True, eq=False)
class Variant:
    """One structural form of the model, assembled and reduced once.

    Attributes
    ----------
    key
        What makes it differ from the nominal (``()`` for the nominal, e.g.
        ``(("joint", "<joint name>"),)``).
    model
        The prepared FE model (sensor masses and the candidates' unit elements included).
    K, M, C
        Reduced region parts (``n × n`` sparse), by region.
    defaults
        Multiplier of every part in the nominal state (``K``/``M``/``C`` → part → value): 1 for
        the structure, 0 for candidate elements, the reference stiffness for joint springs.
    transform
        ``T`` (``N × n``), global DOFs from the reduced ones.
    omega2, phi
        The variant's lowest undamped modes at the default multipliers (``ϕᵀM₀ϕ = 1``).
    """

    key: tuple
    model: Any
    K: Mapping[str, sp.csr_matrix]
    M: Mapping[str, sp.csr_matrix]
    C: Mapping[str, sp.csr_matrix]
    defaults: Mapping[str, Mapping[str, float]]
    transform: sp.csr_matrix
    omega2: np.ndarray
    phi: np.ndarray
    K0: sp.csr_matrix = field(repr=False)
    M0: sp.csr_matrix = field(repr=False)
    _lu: Any = field(repr=False)

    @property
    def n(self) -> int:
        return int(self.K0.shape[0])

    def parts(self, matrix: str) -> Mapping[str, sp.csr_matrix]:
        return {"K": self.K, "M": self.M, "C": self.C}[matrix]

    def add_unit_mass(self, name: str, node: int) -> None:
        """Give the variant a unit point mass at FE node ``node`` as the mass part ``name``, zero
        at the defaults, unless it has that part: reduced as every part is (``TᵀM_nT``), a pure
        function of the variant and the node (a resonator's, where a test locates it), so that
        engines whose resonators sit elsewhere share the variant."""
        if name in self.M:
            return
        N = int(self.transform.shape[0])
        rows = 6 * self.model.structure.index[int(node)] + np.arange(6)
        unit = sp.coo_matrix((lumped_mass_matrix(1.0).reshape(-1), (np.repeat(rows, 6), np.tile(rows, 6))), shape=(N, N)).tocsr()
        unit.sum_duplicates()
        self.M[name] = _reduce({name: unit}, self.transform)[name]  # type: ignore[index]
        self.defaults["M"][name] = 0.0  # type: ignore[index]

    def solve(self, rhs: np.ndarray) -> np.ndarray:
        """``(K₀ − σM₀)⁻¹ rhs``."""
        return self._lu.solve(np.asarray(rhs, dtype=float))

    # pickling (a Dask worker): the LU factors do not pickle; they are made again, identically
    def __getstate__(self) -> dict:
        return {k: v for k, v in self.__dict__.items() if k != "_lu"}

    def __setstate__(self, state: dict) -> None:
        self.__dict__.update(state)
        object.__setattr__(self, "_lu", factor_shifted(self.K0, self.M0))

    def selection(self, mapping: Any) -> sp.csr_matrix:
        """The reduced-DOF selection ``S T`` of a DOF mapping made for the nominal model (joints
        append nodes at the end of the global DOF list; their columns are zero)."""
        S = mapping.matrix
        N = int(self.transform.shape[0])
        if S.shape[1] < N:
            S = sp.hstack([S, sp.csr_matrix((S.shape[0], N - S.shape[1]))]).tocsr()
        elif S.shape[1] > N:
            raise InputError(f"the DOF mapping is for {S.shape[1]} FE DOFs; the variant has {N}", field="mapping")
        return (S @ self.transform).tocsr()


def _reduce(parts: Mapping[str, sp.spmatrix], T: sp.csr_matrix) -> dict[str, sp.csr_matrix]:
    Tt = T.T.tocsr()
    return {k: (Tt @ v @ T).tocsr() for k, v in parts.items()}


def _lowest(K: sp.csr_matrix, M: sp.csr_matrix, lu: Any, count: int) -> tuple[np.ndarray, np.ndarray]:
    """The ``count`` lowest modes by the shift-invert Lanczos of :func:`correlation.fe.eigen.eigenpairs`
    on the caller's factors of ``K − σM``."""
    return eigenpairs(K, M, min(count, K.shape[0] - 2), factor=lu)


def build_variant(model: Any, key: tuple = (), *, defaults: Mapping[str, Mapping[str, float]] | None = None, count: int = 40) -> Variant:
    """Assemble and reduce ``model`` once; its ``count`` lowest modes at the default multipliers.

    ``defaults`` overrides the multiplier of given parts (``{"K": {"cand:joint:<joint>:r": 1e5}}``);
    every other part is 1, or 0 when its region starts with :data:`CANDIDATE_PREFIX`.
    """
    asm = model.assemble()
    T = asm.transform.tocsr()
    K, M, C = _reduce(asm.stiffness_parts, T), _reduce(asm.mass_parts, T), _reduce(asm.damping_parts, T)
    dflt: dict[str, dict[str, float]] = {}
    for name, parts in (("K", K), ("M", M), ("C", C)):
        dflt[name] = {k: (0.0 if k.startswith(CANDIDATE_PREFIX) else 1.0) for k in parts}
        dflt[name].update({k: float(v) for k, v in (defaults or {}).get(name, {}).items() if k in parts})
    n = T.shape[1]
    K0 = sp.csr_matrix((n, n))
    M0 = sp.csr_matrix((n, n))
    for k, v in K.items():
        if dflt["K"][k] != 0.0:
            K0 = K0 + dflt["K"][k] * v
    for k, v in M.items():
        if dflt["M"][k] != 0.0:
            M0 = M0 + dflt["M"][k] * v
    K0, M0 = sp.csr_matrix(K0), sp.csr_matrix(M0)
    try:
        lu = factor_shifted(K0, M0)
    except NumericalError as err:
        raise NumericalError(f"the model {key or 'nominal'} has a singular shifted stiffness: {err}") from err
    w, v = _lowest(K0, M0, lu, count)
    return Variant(tuple(key), model, K, M, C, {k: dict(v2) for k, v2 in dflt.items()}, T, w, v, K0, M0, lu)


class Space:
    """A Ritz basis ``V`` (``n × m``, ``VᵀM₀V = I``) of a variant, with the parts projected on it
    on first use (``VᵀK_rV``, ``m × m``) and ``K0``/``M0``/``C0``, the sums at the defaults."""

    def __init__(self, variant: Variant, V: np.ndarray, directions: Sequence[Direction] = ()) -> None:
        self.variant = variant
        self.V = V
        self.directions = tuple(directions)
        self._proj: dict[tuple[str, str], np.ndarray] = {}
        self._rows: dict[Any, np.ndarray] = {}
        self.K0 = _sym(V.T @ (variant.K0 @ V))
        self.M0 = _sym(V.T @ (variant.M0 @ V))
        C0 = np.zeros((V.shape[1], V.shape[1]))
        for k, f in variant.defaults["C"].items():
            if f != 0.0:
                C0 += f * self.part("C", k)
        self.C0 = C0

    @property
    def m(self) -> int:
        return int(self.V.shape[1])

    def part(self, matrix: str, name: str) -> np.ndarray:
        """The projected part ``Vᵀ P V`` of region ``name`` of ``matrix`` (``K``, ``M``, ``C``)."""
        key = (matrix, name)
        hit = self._proj.get(key)
        if hit is None:
            parts = self.variant.parts(matrix)
            if name not in parts:
                raise InputError(f"no {matrix} part {name!r} in the reduced model {self.variant.key or 'nominal'}", field="multipliers")
            hit = _sym(self.V.T @ (parts[name] @ self.V))
            self._proj[key] = hit
        return hit

    def at(self, key: Any, selection: sp.csr_matrix) -> np.ndarray:
        """``S V`` for a reduced-DOF selection (cached under ``key``)."""
        hit = self._rows.get(key)
        if hit is None:
            hit = np.asarray(selection @ self.V)
            self._rows[key] = hit
        return hit

    def matrices(self, multipliers: Mapping[str, Mapping[str, float]]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``K``, ``M``, ``C`` (``m × m``) with the given multipliers (part → value) changed from
        the defaults (``C`` holds the dampers' and nothing else: Rayleigh and lossy regions are
        added by the caller, who knows their coefficients)."""
        out = []
        d = self.variant.defaults
        for name, base in (("K", self.K0), ("M", self.M0), ("C", self.C0)):
            A = base.copy()
            for part, value in multipliers.get(name, {}).items():
                delta = float(value) - d[name].get(part, 0.0)
                if delta != 0.0:
                    A += delta * self.part(name, part)
            out.append(A)
        return out[0], out[1], out[2]


def _orthonormal(V: np.ndarray, M: sp.csr_matrix, rtol: float = 1e-11) -> np.ndarray:
    """An M-orthonormal basis of span(V), dependent columns dropped."""
    scale = np.sqrt(np.einsum("ir,ir->r", V, M @ V))
    V = V / np.where(scale > 0, scale, 1.0)[None, :]
    G = V.T @ (M @ V)
    G = 0.5 * (G + G.T)
    w, U = np.linalg.eigh(G)
    keep = w > rtol * w.max()
    return V @ (U[:, keep] / np.sqrt(w[keep])[None, :])


def build_space(
    variant: Variant,
    directions: Sequence[Direction] = (),
    *,
    band_hz: float = 45.0,
    extra: Iterable[np.ndarray] = (),
) -> Space:
    """The Ritz space of ``variant``: its modes, the static corrections of the modes below
    ``band_hz`` for each direction, and any ``extra`` vectors (reduced DOFs, ``n × k``).

    The directions are taken in one canonical order (by matrix and parts), so that the space is
    a function of the *set* of directions: the M-orthonormalisation keeps nearly dependent
    corrections (down to :func:`_orthonormal`'s ``rtol``), whose combinations round-off fixes only
    to ~ε/rtol, and two orders of the same set gave Ritz frequencies 2.6e-7 apart (the lab model,
    the structure's and the springs' stiffness) — so that a space cached for one order and
    reused for the other made a diagnosis depend on the one before it."""
    directions = sorted(directions, key=lambda d: (d.matrix, d.parts))
    omega_band = _TWO_PI * band_hz
    band = np.flatnonzero(variant.omega2 <= omega_band**2)
    phi_b = variant.phi[:, band]
    cols = [variant.phi]
    for d in directions:
        parts = variant.parts(d.matrix)
        rhs = np.zeros_like(phi_b)
        for part, w in d.parts:
            if part not in parts:
                raise InputError(f"no {d.matrix} part {part!r} in the variant {variant.key or 'nominal'}", field="directions")
            rhs += w * (parts[part] @ phi_b)
        if d.matrix == "M":
            rhs = rhs * variant.omega2[band][None, :]
        if np.any(rhs):
            cols.append(variant.solve(rhs))
    cols.extend(np.atleast_2d(np.asarray(x, dtype=float).T).T for x in extra)
    V = _orthonormal(np.hstack(cols), variant.M0)
    return Space(variant, V, directions)


def _sym(A: np.ndarray) -> np.ndarray:
    return 0.5 * (A + A.T)


@dataclass(frozen=True, eq=False)
class Undamped:
    """Undamped Ritz modes: ``omega2`` (rad²/s², ascending) and ``Y`` (``m × m``, ``YᵀMY = I``)
    in the space's coordinates (reduced shapes ``V Y``)."""

    omega2: np.ndarray
    Y: np.ndarray
    K: np.ndarray
    M: np.ndarray

    @property
    def frequency(self) -> np.ndarray:
        return np.sqrt(np.clip(self.omega2, 0.0, None)) / _TWO_PI


def undamped_modes(K: np.ndarray, M: np.ndarray) -> Undamped:
    """Dense generalised eigenproblem of the projected matrices."""
    try:
        w, Y = la.eigh(K, M, check_finite=False)
    except la.LinAlgError as err:
        raise NumericalError(f"the projected mass matrix is not positive definite: {err}") from err
    return Undamped(np.clip(w, 0.0, None), Y, K, M)


class PoleSet:
    """Natural frequency (Hz, ``|λ|/2π``) and damping ratio (``−Re λ/|λ|``) of ``self.poles``."""

    poles: np.ndarray

    @property
    def frequency(self) -> np.ndarray:
        return np.abs(self.poles) / _TWO_PI

    @property
    def damping(self) -> np.ndarray:
        return -self.poles.real / np.abs(self.poles)


@dataclass(frozen=True, eq=False)
class Damped(PoleSet):
    """Complex modes in the space's coordinates.

    ``poles`` (Im > 0, ascending |s|), ``shapes`` (``m × R`` complex, space coordinates) scaled to
    ``ψᵀAψ = 1``: the receptance residue between DOFs d and k is ``φ_d φ_k`` with ``φ = S V shapes``.
    """

    poles: np.ndarray
    shapes: np.ndarray


def proportional_modes(und: Undamped, alpha: float, beta: float, keep: np.ndarray) -> Damped:
    """Complex modes under Rayleigh damping only (exact: the undamped shapes, ζ = α/2ω + βω/2)."""
    w = np.sqrt(und.omega2[keep])
    zeta = alpha / (2.0 * w) + beta * w / 2.0
    ok = zeta < 1.0
    w, zeta, idx = w[ok], zeta[ok], keep[ok]
    wd = w * np.sqrt(1.0 - zeta**2)
    poles = -zeta * w + 1j * wd
    eta = 1.0 / np.sqrt(2j * wd)
    return Damped(poles, und.Y[:, idx] * eta[None, :])


def damped_modes(und: Undamped, C: np.ndarray, keep: np.ndarray) -> Damped:
    """Complex modes of damping ``C`` (space coordinates) in the basis of the undamped modes
    ``keep``: the Duncan solver of :func:`correlation.fe.damped.duncan_in_basis` (A-orthonormal
    clusters, A6 checked); underdamped modes only, scaled ``ψᵀAψ = 1``."""
    Yk = und.Y[:, keep]
    Cr = _sym(Yk.T @ C @ Yk)
    bm = duncan_in_basis(np.sqrt(und.omega2[keep]), Cr)
    scale = max(float(np.sqrt(und.omega2[keep].max())) if keep.size else 1.0, 1.0)
    sel = np.flatnonzero(bm.poles.imag > 1e-9 * scale)
    sel = sel[np.argsort(np.abs(bm.poles[sel]), kind="stable")]
    return Damped(bm.poles[sel], Yk @ bm.coordinates[:, sel])


def exact_modes(variant: Variant, multipliers: Mapping[str, Mapping[str, float]], count: int = 40) -> tuple[np.ndarray, np.ndarray]:
    """The sparse eigen-solution of ``variant`` with part multipliers changed from the defaults:
    ``(ω² (count,), ϕ (n × count))``, mass-normalised."""
    mats = []
    for name, base in (("K", variant.K0), ("M", variant.M0)):
        A = base
        parts = variant.parts(name)
        for part, value in multipliers.get(name, {}).items():
            delta = float(value) - variant.defaults[name].get(part, 0.0)
            if delta != 0.0:
                A = A + delta * parts[part]
        mats.append(sp.csr_matrix(A))
    K, M = mats
    try:
        lu = factor_shifted(K, M)
    except NumericalError as err:
        raise NumericalError(f"singular shifted stiffness at the given parameters: {err}") from err
    return _lowest(K, M, lu, count)


def synthesize_inertance(
    und: Undamped,
    C: np.ndarray,
    out_rows: np.ndarray,
    in_rows: np.ndarray,
    s: np.ndarray,
    keep: np.ndarray,
) -> np.ndarray:
    """Inertance ``s² Φ_o (s²I + sC_r + Ω²)⁻¹ Φ_iᵀ`` at complex ``s`` (rad/s), ``(n_out, n_in, n_s)``,
    by modal superposition over the undamped modes ``keep`` (rigid-body modes included).
    ``out_rows``/``in_rows`` are ``S V`` of the output and input DOFs (``n × m``)."""
    Yk = und.Y[:, keep]
    Cr = _sym(Yk.T @ C @ Yk)
    W = np.diag(und.omega2[keep])
    Po = out_rows @ Yk
    Pi = in_rows @ Yk
    I = np.eye(keep.size)
    H = np.empty((Po.shape[0], Pi.shape[0], s.size), dtype=complex)
    for j, sj in enumerate(s):
        X = np.linalg.solve(sj * sj * I + sj * Cr + W, Pi.T)
        H[:, :, j] = (sj * sj) * (Po @ X)
    return H
