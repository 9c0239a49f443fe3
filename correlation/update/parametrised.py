"""The FE model as a function of updating parameters, and its eigen-sensitivities.

The model depends on parameters ``p`` through region scales of its stiffness and mass parts
(stiffness and mass scales, added masses, band and joint stiffnesses: :mod:`.parameters`), which
are exactly linear in the part matrices, or through model-file overrides (moduli, dimensions),
which are not. For the first kind the derivatives are analytic (Fox and Kapoor 1968; Nelson 1976):

- eigenvalue: ``∂λ_r/∂p = ϕ_rᵀ (∂K/∂p − λ_r ∂M/∂p) ϕ_r`` with ``ϕᵀMϕ = 1``, where ``∂K/∂p`` is the
  sum of the region parts the parameter scales (``K = Σ s_r K_r``, so ``∂K/∂s = K_region`` exactly);
- shape: Nelson's method in its bordered form, ``[[K − λM, Mϕ], [(Mϕ)ᵀ, 0]] [∂ϕ; μ] =
  [−(∂K − λ∂M)ϕ + ∂λ Mϕ; −½ ϕᵀ∂Mϕ]``: exact, one sparse factorisation per paired mode.

For model-file overrides both come from forward finite differences (the model is reloaded; modes
of the perturbed model are matched to the unperturbed ones by the mass-weighted MAC through
:func:`correlation.compare.pairing.assign_modes`). Matrices are assembled and reduced once per
model variant; an evaluation only re-sums the reduced region parts. The minimiser that uses all
this is :mod:`.sensitivity`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Any, Callable, Mapping, Sequence

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from ema.errors import InputError, ModelError, NumericalError
from ema.mac import correlation_matrix
from ema.modal import ModalModel

from ..compare.geometry import DOFMapping
from ..compare.pairing import PairingResult, assign_modes
from ..fe.eigen import eigenpairs
from .parameters import Parameter, check_target

__all__ = ["ParametrisedModel", "Evaluation", "Sensitivities", "eigen_sensitivities"]

_TWO_PI = 2.0 * math.pi

@dataclass(frozen=True, eq=False)
class _Variant:
    """One model variant (one set of model-file overrides): assembly and reduced parts."""

    model: Any
    assembly: Any
    K_parts: Mapping[str, sp.csr_matrix]
    M_parts: Mapping[str, sp.csr_matrix]
    S: sp.csr_matrix  # test DOFs × reduced DOFs
    suspension: frozenset[str]


@dataclass(frozen=True, eq=False)
class Evaluation:
    """The model at one parameter vector: modes, their test-DOF shapes and the pairing."""

    p: np.ndarray
    eigenvalue: np.ndarray  # (R,) rad²/s²
    frequency: np.ndarray  # (R,) Hz
    phi: np.ndarray  # (n, R) reduced, mass-normalised
    psi: np.ndarray  # (n_test, R) at the test DOFs
    rigid: np.ndarray  # (R,)
    K: sp.csr_matrix
    M: sp.csr_matrix
    variant: _Variant
    multipliers: tuple[Mapping[str, float], Mapping[str, float]]
    dofs: tuple = ()  # the test DOFs (rows of psi)
    pairing: PairingResult | None = None
    flexible: np.ndarray | None = None  # indices of the flexible modes (FE model columns)

    def fe_model(self, band_hz: tuple[float, float] | None = None) -> ModalModel:
        """The flexible modes as a ModalModel at the test DOFs (``metadata['fe_modes']``: indices)."""
        keep = ~self.rigid
        if band_hz is not None:
            keep &= (self.frequency >= band_hz[0]) & (self.frequency <= band_hz[1])
        idx = np.flatnonzero(keep)
        if idx.size == 0:
            raise NumericalError("the model has no flexible mode among those solved; ask for more modes")
        return ModalModel.from_normal_modes(self.frequency[idx], np.zeros(idx.size), self.psi[:, idx], self.dofs, metadata={"fe_modes": idx.tolist()})

    def global_shapes(self, modes: Sequence[int] | None = None) -> np.ndarray:
        """Shapes on the global DOFs, ``φ = T ϕ`` (``N × len(modes)``)."""
        idx = slice(None) if modes is None else np.asarray(modes, dtype=int)
        return np.asarray(self.variant.assembly.transform @ self.phi[:, idx])

    def descriptions(self, modes: Sequence[int]) -> list[str]:
        """The model's description of the given modes (Table 1 wording)."""
        out = []
        for r in modes:
            if self.rigid[r]:
                out.append("rigid-body mode")
                continue
            shape = np.asarray(self.variant.assembly.transform @ self.phi[:, r]).ravel()
            out.append(self.variant.model.describe(self.variant.assembly, shape, float(self.frequency[r])))
        return out


def _solve(K: sp.csr_matrix, M: sp.csr_matrix, count: int, shift_hz: float = 0.05) -> tuple[np.ndarray, np.ndarray]:
    """The ``count`` lowest eigenpairs of ``(K, M)`` (:func:`correlation.fe.eigen.eigenpairs`)."""
    return eigenpairs(K, M, min(count, K.shape[0] - 1), shift_hz=shift_hz)


class ParametrisedModel:
    """An FE model as a function of updating parameters, with the matrices assembled once.

    Parameters
    ----------
    model
        The FE model the parameters act on (any spires change already made).
    parameters
        The continuous parameters.
    mapping
        Test DOFs on the model (:func:`correlation.compare.geometry.map_dofs`).
    count
        Modes solved per evaluation (rigid-body modes included).
    reload
        ``reload(overrides) -> FEModel`` for ``model`` parameters; default
        ``load_model(model.file, config=model.config, overrides=...)``.
    suspension
        Regions whose stiffness is not structural (a mode with less than half of its strain energy
        elsewhere is rigid), as in :func:`correlation.fe.eigen.solve_modes`.
    """

    def __init__(
        self,
        model: Any,
        parameters: Sequence[Parameter],
        mapping: DOFMapping,
        *,
        count: int = 20,
        reload: Callable[[Mapping[str, float]], Any] | None = None,
        suspension: Sequence[str] | None = None,
    ) -> None:
        self.model = model
        self.parameters = tuple(parameters)
        self.mapping = mapping
        self.count = int(count)
        self.suspension = None if suspension is None else tuple(suspension)
        self._reload = reload
        self._variants: dict[tuple[float, ...], _Variant] = {}
        self.n_evaluations = 0
        self.model_params = [j for j, p in enumerate(self.parameters) if p.kind == "model"]
        for p in self.parameters:
            check_target(p.kind, p.target, model, file=getattr(model, "file", ""), record=f"parameter {p.name!r}")
        self._band_ref = None
        if any(p.kind == "bands" for p in self.parameters):
            self._band_ref = model.structure.suspension_springs()[0].value

    # -------------------------------------------------------------- variants
    def _prepare(self, model: Any) -> Any:
        """Add the elements the parameters act on: unit added masses and unit joint springs."""
        from correlation.fe.assembly import LumpedMass
        from correlation.virtual.effects import JointFlexibility, apply_effects

        masses = []
        for p in self.parameters:
            if p.kind == "added_mass":
                masses += [LumpedMass(model.point(pt).node, 1.0, region=f"update:{p.name}", name=f"update:{p.name}:{pt}") for pt in p.target]
        if masses:
            model = model.with_elements(masses=masses)
        for p in self.parameters:
            if p.kind != "joint":
                continue
            truth = apply_effects(model, [JointFlexibility(str(p.target), 1.0, 1.0)])
            structure = truth.model.structure
            rot = p.component == "rotational"
            springs = []
            for x in structure.springs:
                if x.region == f"joint:{p.target}":
                    updated = (x.a.axis >= 4) == rot
                    x = replace(x, region=f"update:{p.name}" if updated else f"update:{p.name}:other", value=1.0 if updated else p.other)
                springs.append(x)
            model = replace(truth.model, structure=replace(structure, springs=tuple(springs)))
        return model

    def _variant(self, p: np.ndarray) -> _Variant:
        key = tuple(float(p[j]) for j in self.model_params)
        hit = self._variants.get(key)
        if hit is not None:
            return hit
        if self.model_params:
            overrides = {str(self.parameters[j].target): float(p[j]) for j in self.model_params}
            if self._reload is not None:
                base = self._reload(overrides)
            else:
                from correlation.fe.model import load_model

                base = load_model(self.model.file, config=self.model.config, overrides=overrides)
            if not np.array_equal(base.structure.node_ids, self.model.structure.node_ids):
                raise ModelError(f"model parameters {sorted(overrides)} change the mesh (node ids); they cannot be updated by this method", field="parameters")
        else:
            base = self.model
        model = self._prepare(base)
        assembly = model.assemble()
        T = assembly.transform
        K_parts = {k: (T.T @ v @ T).tocsr() for k, v in assembly.stiffness_parts.items()}
        M_parts = {k: (T.T @ v @ T).tocsr() for k, v in assembly.mass_parts.items()}
        S = (self._selection(model, assembly.N) @ T).tocsr()
        suspension = model.structure.suspension if self.suspension is None else self.suspension
        susp = frozenset(leaf for s in suspension for leaf in model.structure.expand_region(s))
        variant = _Variant(model, assembly, K_parts, M_parts, S, susp)
        if len(self._variants) > 16:
            self._variants.pop(next(iter(self._variants)))
        self._variants[key] = variant
        return variant

    def _selection(self, model: Any, N: int) -> sp.csr_matrix:
        """The mapping's selection matrix for a prepared model (joints append nodes at the end)."""
        S = self.mapping.matrix
        n0 = self.mapping.n_fe_dofs
        ids0 = self.model.structure.node_ids
        if N == n0:
            return S
        if N > n0 and np.array_equal(model.structure.node_ids[: ids0.size], ids0):
            return sp.hstack([S, sp.csr_matrix((S.shape[0], N - n0))]).tocsr()
        raise InputError(f"the DOF mapping is for {n0} FE DOFs; the model has {N}", field="mapping")

    # ----------------------------------------------------------- multipliers
    def _leaves(self, p: Parameter, variant: _Variant) -> tuple[str, list[str], float]:
        """Which matrix (``K``/``M``), which leaf parts, and the reference value of a parameter."""
        s = variant.model.structure
        if p.kind == "stiffness":
            return "K", [l for l in s.expand_region(str(p.target)) if l in variant.K_parts], 1.0
        if p.kind == "mass":
            return "M", [l for l in s.expand_region(str(p.target)) if l in variant.M_parts], 1.0
        if p.kind == "added_mass":
            return "M", [f"update:{p.name}"], 1.0
        if p.kind == "bands":
            return "K", [r for r in s.suspension if r in variant.K_parts], float(self._band_ref)
        if p.kind == "joint":
            return "K", [f"update:{p.name}"], 1.0
        return "", [], 1.0

    def multipliers(self, p: np.ndarray, variant: _Variant) -> tuple[dict[str, float], dict[str, float]]:
        """Leaf part → factor, for K and for M (product over the parameters that scale it)."""
        mk = {k: 1.0 for k in variant.K_parts}
        mm = {k: 1.0 for k in variant.M_parts}
        for j, par in enumerate(self.parameters):
            which, leaves, ref = self._leaves(par, variant)
            target = mk if which == "K" else mm
            for leaf in leaves:
                target[leaf] *= float(p[j]) / ref
        return mk, mm

    def _derivative_parts(self, j: int, p: np.ndarray, variant: _Variant) -> tuple[sp.csr_matrix | None, sp.csr_matrix | None]:
        """Exact ∂K/∂p_j and ∂M/∂p_j (reduced) of an analytic parameter."""
        par = self.parameters[j]
        which, leaves, ref = self._leaves(par, variant)
        parts = variant.K_parts if which == "K" else variant.M_parts
        total = None
        for leaf in leaves:
            factor = 1.0 / ref
            for i, other in enumerate(self.parameters):
                if i == j:
                    continue
                w, ls, r = self._leaves(other, variant)
                if w == which and leaf in ls:
                    factor *= float(p[i]) / r
            total = factor * parts[leaf] if total is None else total + factor * parts[leaf]
        if total is None:
            total = sp.csr_matrix(parts[next(iter(parts))].shape)
        return (total, None) if which == "K" else (None, total)

    # ------------------------------------------------------------ evaluation
    def evaluate(self, p: Any) -> Evaluation:
        """Modes of the model at parameter values ``p`` (physical units, one per parameter)."""
        p = np.asarray(p, dtype=float)
        if p.shape != (len(self.parameters),):
            raise InputError(f"p has shape {p.shape}; expected ({len(self.parameters)},)", field="p")
        variant = self._variant(p)
        mk, mm = self.multipliers(p, variant)
        K = sum((f * variant.K_parts[k] for k, f in mk.items() if f != 0.0), sp.csr_matrix(variant.K_parts[next(iter(variant.K_parts))].shape))
        M = sum((f * variant.M_parts[k] for k, f in mm.items() if f != 0.0), sp.csr_matrix(variant.M_parts[next(iter(variant.M_parts))].shape))
        K, M = sp.csr_matrix(K), sp.csr_matrix(M)
        w, v = _solve(K, M, self.count)
        self.n_evaluations += 1
        K_struct = K
        for leaf in variant.suspension:
            if leaf in variant.K_parts and mk.get(leaf, 0.0) != 0.0:
                K_struct = K_struct - mk[leaf] * variant.K_parts[leaf]
        strain = np.einsum("ir,ir->r", v, K_struct @ v)
        omega2 = np.clip(w, 0.0, None)
        rigid = (strain < 0.5 * omega2) | (omega2 < 1e-8 * max(float(omega2.max()), 1.0))
        freq = np.sqrt(omega2) / _TWO_PI
        psi = np.asarray(variant.S @ v)
        return Evaluation(p.copy(), w, freq, v, psi, rigid, K, M, variant, (mk, mm), self.mapping.test_dofs)

    def sensitivities(self, ev: Evaluation, modes: Sequence[int], *, shapes: bool = True) -> "Sensitivities":
        """``∂f/∂p`` (Hz per unit of p) and ``∂ψ/∂p`` at the test DOFs for the given modes."""
        modes = [int(r) for r in modes]
        P, R = len(self.parameters), len(modes)
        df = np.zeros((R, P))
        dpsi = np.zeros((len(self.mapping.test_dofs), R, P))
        analytic = [j for j in range(P) if self.parameters[j].analytic]
        if analytic:
            dK = {}
            dM = {}
            for j in analytic:
                dK[j], dM[j] = self._derivative_parts(j, ev.p, ev.variant)
            for a, r in enumerate(modes):
                lam, phi = float(ev.eigenvalue[r]), ev.phi[:, r]
                f_r = float(ev.frequency[r])
                dlam = {}
                for j in analytic:
                    value = 0.0
                    if dK[j] is not None:
                        value += float(phi @ (dK[j] @ phi))
                    if dM[j] is not None:
                        value -= lam * float(phi @ (dM[j] @ phi))
                    dlam[j] = value
                    df[a, j] = value / (8 * math.pi**2 * f_r) if f_r > 0 else 0.0
                if shapes:
                    dphi = _nelson(ev.K, ev.M, lam, phi, [(dK[j], dM[j], dlam[j]) for j in analytic])
                    for k, j in enumerate(analytic):
                        dpsi[:, a, j] = ev.variant.S @ dphi[:, k]
        for j in self.model_params:
            par = self.parameters[j]
            h = par.step * (abs(ev.p[j]) if ev.p[j] != 0 else par.typical)
            if ev.p[j] + h > par.upper:
                h = -h
            p2 = ev.p.copy()
            p2[j] += h
            ev2 = self.evaluate(p2)
            match = _match_modes(ev, ev2, modes)
            for a, (r, r2) in enumerate(zip(modes, match)):
                df[a, j] = (ev2.frequency[r2] - ev.frequency[r]) / h
                if shapes:
                    psi2 = ev2.psi[:, r2]
                    # same sign as the unperturbed mode (shapes are defined up to a sign)
                    sgn = np.sign(float(ev2.phi[:, r2] @ (ev.M @ ev.phi[:, r]))) or 1.0
                    dpsi[:, a, j] = (sgn * psi2 - ev.psi[:, r]) / h
        return Sensitivities(tuple(modes), df, dpsi)


def _nelson(K: sp.csr_matrix, M: sp.csr_matrix, lam: float, phi: np.ndarray, derivs: Sequence[tuple[Any, Any, float]]) -> np.ndarray:
    """Shape derivatives by Nelson's method, bordered form (one factorisation for all parameters)."""
    n = phi.size
    Mphi = M @ phi
    A = sp.bmat([[K - lam * M, sp.csr_matrix(Mphi[:, None])], [sp.csr_matrix(Mphi[None, :]), None]], format="csc")
    try:
        lu = spla.splu(A)
    except RuntimeError as err:
        raise NumericalError(f"shape sensitivity: the bordered matrix of the mode at {math.sqrt(max(lam, 0)) / _TWO_PI:.4g} Hz is singular (a repeated eigenvalue?): {err}") from err
    rhs = np.zeros((n + 1, len(derivs)))
    for k, (dK, dM, dlam) in enumerate(derivs):
        f = np.zeros(n)
        if dK is not None:
            f -= dK @ phi
        if dM is not None:
            f += lam * (dM @ phi)
            rhs[n, k] = -0.5 * float(phi @ (dM @ phi))
        f += dlam * Mphi
        rhs[:n, k] = f
    sol = lu.solve(rhs)
    return sol[:n]


def _match_modes(ev: Evaluation, ev2: Evaluation, modes: Sequence[int]) -> list[int]:
    """For each mode of ``ev``, its partner in ``ev2`` (a perturbed model): the one
    :func:`~correlation.compare.pairing.assign_modes` on the mass-weighted MAC, on the shape
    alone (no frequency weight, no window: the step is small)."""
    modes = list(modes)
    mac = correlation_matrix(ev.phi[:, modes], ev2.phi, weight=ev.M)
    rows, cols = assign_modes(mac, ev.frequency[modes], ev2.frequency, min_measure=0.0, frequency_weight=0.0, frequency_window=None)
    if rows.size != len(modes):
        raise NumericalError(f"a finite-difference step lost {len(modes) - rows.size} of {len(modes)} modes (no shape correlation left); use a smaller step")
    out = [0] * len(modes)
    for r, c in zip(rows, cols):
        out[int(r)] = int(c)
    return out


@dataclass(frozen=True, eq=False)
class Sensitivities:
    """Derivatives of modes with respect to the parameters (physical units).

    ``frequency[a, j] = ∂f_{modes[a]}/∂p_j`` (Hz per unit), ``shapes[:, a, j] = ∂ψ/∂p_j`` at the test DOFs.
    """

    modes: tuple[int, ...]
    frequency: np.ndarray
    shapes: np.ndarray


def eigen_sensitivities(model: ParametrisedModel, p: Any, modes: Sequence[int] | None = None, *, shapes: bool = True) -> tuple[Evaluation, Sensitivities]:
    """Evaluate ``model`` at ``p`` and the derivatives of the given (default: flexible) modes."""
    ev = model.evaluate(p)
    idx = list(np.flatnonzero(~ev.rigid)) if modes is None else list(modes)
    return ev, model.sensitivities(ev, idx, shapes=shapes)
