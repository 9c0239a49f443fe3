"""The walking robot as a first-order (Duncan) system, its complex modes, and modal state spaces.

Lisitano et al. (2021), Appendix B: ``M ẍ + (C_np + C) ẋ + K x = f`` (A1) with the distributed
damping ``C = Tᵀ(α M_g + β K_g)T`` and the non-proportional wheel-contact dampers ``C_np``; the
Duncan form ``A ẏ + B y = F`` with ``A = [[C_np + C, M], [M, 0]]``, ``B = [[K, 0], [0, −M]]``,
``y = [x; ẋ]`` (A2–A3); the complex eigenproblem ``(s_r A + B) ψ_r = 0`` (A4); the A,B-orthogonality
``ψᵀAψ = diag(a_r)``, ``ψᵀBψ = diag(b_r)``, ``s_r = −b_r/a_r`` (A5–A6) that decouples the
equations into ``η̇_r − s_r η_r = ψ_rᵀF / a_r`` (A7–A8).

The full problem has ``2n ≈ 4640`` unknowns; :func:`duncan_modes` solves it in the subspace of
the ``basis`` lowest undamped modes ``Φ`` (``M_r = I``, ``K_r = Ω²``, ``C_r = Φᵀ C_g Φ``), a dense
``2m × 2m`` problem, and keeps the ``count`` lowest complex modes (R = 20 in the paper). The
modes are scaled to ``a_r = 1`` so that ``b_r = −s_r`` and the receptance is
``Σ_r φ_r φ_rᵀ/(s − s_r)`` over the poles and their conjugates.

Two cases the textbook derivation skips are handled explicitly:

* **repeated poles**: on the floor the robot can translate in x and z and yaw; with the wheel
  dampers each of these rigid-body modes has a pole at ``s = 0`` (a position that stays) and a
  real pole at ``−c/m``. The three zero poles share one eigenspace, in which an eigen-solver
  returns vectors that are not A-orthogonal; every cluster of equal poles is A-orthonormalised
  (a symmetric LDLᵀ factorisation of its block of ``ψᵀAψ``), and A6 is checked afterwards.
* **free modes**: without any damping on a rigid-body mode (the undamped walking case) its
  Duncan eigenvalue ``0`` is defective (a Jordan block, ``q̈ = f``); such modes are kept apart
  as double integrators (:attr:`DuncanModes.free`).

A :class:`ModalSystem` is the input–output view used by the simulation and the absorber:
``ξ̇_j = λ_j ξ_j + B_j f``, outputs ``y = Σ_j w_j Re(C_j ξ_j) + D f`` (``w_j = 2`` for a complex
pole standing for its conjugate too, 1 for a real pole), plus the free modes. Its outputs are
displacements ``x = Σ φ η`` and velocities ``ẋ = Σ s φ η`` (the two blocks of ``y = ψη``) and
accelerations ``d/dt ẋ = Σ s² φ η + (Σ s φ φᵀ) f``.
"""

from __future__ import annotations

import functools
import math
from pathlib import Path
from dataclasses import dataclass
from types import MappingProxyType
from typing import Any, Literal, Mapping, Sequence

import numpy as np
import scipy.linalg as la
import scipy.sparse as sp

from ema import DOF, InputError, NumericalError
from ema.dof import as_dofs
from ema.modal import PoleProperties
from ema.synthesis import pole_residue_frf
from correlation.fe.assembly import Assembly
from ema.threads import serial_blas
from correlation.fe.damped import DuncanModes, clean_eigenpairs, duncan_modes_dense, modes_in_basis, upper_and_real
from correlation.fe.eigen import Modes, solve_modes
from correlation.fe.model import AbsorberDeclaration, FEModel

__all__ = [
    "WalkingDamping",
    "declared_rayleigh",
    "WalkingModel",
    "walking_model",
    "DuncanModes",
    "duncan_modes",
    "duncan_modes_dense",
    "Quantity",
    "ModalSystem",
    "modal_system",
    "RealStateSpace",
    "diagonalize",
    "second_order_equations",
    "reduced_equations",
]

Quantity = Literal["displacement", "velocity", "acceleration"]
_QUANTITIES = ("displacement", "velocity", "acceleration")

@functools.lru_cache(maxsize=8)
def _rayleigh_fit(table: str, weights: str, exclude: tuple[int, ...]) -> tuple[float, float]:
    from correlation.update.damping_table import read_damping_table
    from correlation.update.rayleigh import fit_rayleigh

    data = read_damping_table(table)
    lacking = [m for m in exclude if m not in data.modes]
    if lacking:
        raise InputError(f"exclude names mode(s) {lacking} the table does not have; its modes: {list(data.modes)}", file=table, field="exclude")
    fit = fit_rayleigh(data.frequency, data.damping, weights=weights, exclude=[data.modes.index(m) for m in exclude])  # type: ignore[arg-type]
    return float(fit.alpha), float(fit.beta)


def declared_rayleigh(declaration: AbsorberDeclaration | None) -> tuple[float, float] | None:
    """α (rad/s), β (s/rad) of the Rayleigh fit the model file's ``[absorber]`` ``damping`` names
    (a table of measured modes, the weighting and the modes left out, as ``modalcorr fit-rayleigh``
    takes them), None if it names none. Rollo's: Table 1's modes 2–10 with relative weights (the
    same as ``modalcorr fit-rayleigh data/tables/table1.csv --weights relative --exclude 1``):
    α = 0.6506, β = 7.863e-4; mode 1 (0.49 Hz, ζ 54.9 %) is the paper's unreliable suspension mode."""
    d = None if declaration is None else declaration.damping
    if d is None or "table" not in d:
        return None
    if not Path(d["table"]).is_file():
        raise InputError(f"no such damping table {d['table']!r}", file=d.get("file"), record="absorber.damping", field="table")
    return _rayleigh_fit(str(d["table"]), str(d["weights"]), tuple(d["exclude"]))


@dataclass(frozen=True)
class WalkingDamping:
    """The damping of the walking model: ``C = α M_g + β K_g + C_local + C_np(wheel_c)``.

    Parameters
    ----------
    alpha
        Mass-proportional coefficient, rad/s. On the floor it is a dashpot from every mass to
        the ground, i.e. a drag on the robot's rigid-body motion (see ``docs/absorber.md``).
    beta
        Stiffness-proportional coefficient, s/rad (the walking studies default it to the β of
        the model file's declared fit, :func:`declared_rayleigh`, else 0).
    wheel_c
        Viscous coefficient of each contact damper (the dampers of the model's declared
        ``contact_region``, e.g. z at Rollo's four driving-wheel contacts), N·s/m; ``None`` keeps
        the model file's coefficient.
    name
        A label for tables.
    calibrated_zeta
        The head mode's damping ratio that ``wheel_c`` was solved for
        (:func:`~correlation.absorber.design.calibrate_contact_damping`), None if it was not: a
        report then says "calibrated", not "met", for that ζ.
    """

    alpha: float = 0.0
    beta: float = 0.0
    wheel_c: float | None = None
    name: str = ""
    calibrated_zeta: float | None = None

    def __post_init__(self) -> None:
        for key in ("alpha", "beta"):
            value = float(getattr(self, key))
            if not (math.isfinite(value) and value >= 0):
                raise InputError(f"{key} must be a finite number >= 0; got {getattr(self, key)!r}", field=key)
            object.__setattr__(self, key, value)
        if self.wheel_c is not None:
            value = float(self.wheel_c)
            if not (math.isfinite(value) and value >= 0):
                raise InputError(f"wheel_c must be a finite number >= 0 N·s/m; got {self.wheel_c!r}", field="wheel_c")
            object.__setattr__(self, "wheel_c", value)

    def with_wheel_c(self, wheel_c: float) -> "WalkingDamping":
        """The same damping with another contact coefficient (no longer calibrated)."""
        return WalkingDamping(self.alpha, self.beta, wheel_c, self.name)


@dataclass(frozen=True, eq=False)
class WalkingModel:
    """What the walking studies need from an FE model in its service configuration.

    What is particular to the structure — the configuration, the target point, the excitation
    points by group, the contact dampers — is its model file's ``[absorber]`` table
    (:attr:`declaration`, :class:`~correlation.fe.model.AbsorberDeclaration`).

    Attributes
    ----------
    model
        The FE model (in its declaration's configuration).
    assembly
        Its assembly.
    stiffness_scale, mass_scale
        Region scales (from effects; empty for a nominal model).
    local_damping
        Global non-proportional damping other than the wheel contacts (N·s/m, ``N × N``):
        localised dampers and region damping of a model with effects.
    contact_damping
        The contact dampers (the declared ``contact_region``) at the model file's coefficient
        (global, ``N × N``).
    wheel_c_file
        The model file's coefficient of those dampers (N·s/m).
    label
        Where the model came from (``nominal``, ``truth: rollo_lab`` …).
    """

    model: FEModel
    assembly: Assembly
    stiffness_scale: Mapping[str, float]
    mass_scale: Mapping[str, float]
    local_damping: sp.csr_matrix
    contact_damping: sp.csr_matrix
    wheel_c_file: float
    label: str = ""

    def stiffness(self) -> sp.csr_matrix:
        """Global stiffness ``K_g`` (region scales applied), N/m."""
        if "_K" not in self.__dict__:
            object.__setattr__(self, "_K", self.assembly.stiffness(self.stiffness_scale))
        return self.__dict__["_K"]

    def mass(self) -> sp.csr_matrix:
        """Global mass ``M_g`` (region scales applied), kg."""
        if "_M" not in self.__dict__:
            object.__setattr__(self, "_M", self.assembly.mass(self.mass_scale))
        return self.__dict__["_M"]

    def nonproportional(self, damping: WalkingDamping) -> sp.csr_matrix:
        """``C_np``: the wheel-contact dampers at ``damping.wheel_c`` plus the local damping."""
        return sp.csr_matrix(self.local_damping + self.contact_damping * self._contact_factor(damping))

    def damping(self, damping: WalkingDamping) -> sp.csr_matrix:
        """Global damping ``α M_g + β K_g + C_local + (wheel_c / wheel_c_file) C_contacts``."""
        C = self.local_damping + self.contact_damping * self._contact_factor(damping)
        if damping.alpha:
            C = C + damping.alpha * self.mass()
        if damping.beta:
            C = C + damping.beta * self.stiffness()
        return sp.csr_matrix(C)

    def _contact_factor(self, damping: WalkingDamping) -> float:
        if damping.wheel_c is None:
            return 1.0
        if self.wheel_c_file == 0:
            if damping.wheel_c == 0:
                return 0.0
            raise InputError("the model's wheel contacts have wheel_c = 0, so no other value can be scaled from them", field="wheel_c")
        return damping.wheel_c / self.wheel_c_file

    def point_dof(self, point: str, direction: int) -> DOF:
        return DOF(self.model.point(point).node, direction)

    @property
    def declaration(self) -> AbsorberDeclaration:
        """The model file's ``[absorber]`` table."""
        return self.model.absorber  # type: ignore[return-value]  # walking_model requires one

    @property
    def target_dof(self) -> DOF:
        """The target point's DOF along the declared direction."""
        d = self.declaration
        return self.point_dof(d.target, d.target_direction)

    @property
    def feet(self) -> Mapping[str, tuple[str, ...]]:
        """The excitation points by group (for a walking robot: by foot)."""
        return self.declaration.excitation

    @property
    def excitation_labels(self) -> tuple[str, ...]:
        """The excitation points' names, group by group."""
        return self.declaration.excitation_points

    @property
    def excitation_dofs(self) -> list[DOF]:
        """The excitation points' DOFs along the declared direction, in :attr:`excitation_labels`' order."""
        d = self.declaration.excitation_direction
        return [self.point_dof(p, d) for p in self.excitation_labels]

    @property
    def total_mass(self) -> float:
        """Total mass, kg (region mass scales applied)."""
        Mg = self.mass()
        ez = np.zeros(Mg.shape[0])
        ez[2::6] = 1.0  # unit translation along z of every node
        return float(ez @ (Mg @ ez))


def walking_model(source: Any, *, label: str | None = None) -> WalkingModel:
    """A :class:`WalkingModel` from an FE model or a model with effects applied.

    Parameters
    ----------
    source
        An :class:`~correlation.fe.model.FEModel` whose file declares an ``[absorber]`` table,
        in that table's configuration, or a :class:`~correlation.virtual.effects.TruthModel`
        built on one (an updated model, or the truth of a campaign). A TruthModel's own Rayleigh damping is *not* taken: the damping is
        the :class:`WalkingDamping` handed to :func:`duncan_modes`; its localised dampers and
        region damping are.
    """
    from correlation.virtual.effects import TruthModel

    if isinstance(source, TruthModel):
        model, assembly = source.model, source.assembly
        stiffness_scale, mass_scale = dict(source.stiffness_scale), dict(source.mass_scale)
        region_damping = dict(source.region_damping)
        default_label = "model with effects"
    elif isinstance(source, FEModel):
        model, assembly = source, source.assemble()
        stiffness_scale, mass_scale, region_damping = {}, {}, {}
        default_label = "nominal"
    else:
        raise InputError(f"expected an FEModel or a TruthModel in its service configuration; got {type(source).__name__}", field="model")
    declared = model.absorber
    if declared is None:
        raise InputError("the model file declares no [absorber] table (configuration, target, excitation, contact_region)", file=model.file, field="absorber")
    if model.config != declared.configuration:
        raise InputError(f"the absorber study runs in the configuration {declared.configuration!r} the file declares; got {model.config!r}", file=model.file, field="config")
    N = assembly.N
    region_name = declared.contact_region
    contact = assembly.damping_parts.get(region_name)
    if contact is None:
        raise InputError(f"the configuration {model.config!r} has no dampers in the declared contact region {region_name!r}", file=model.file, field="contact_region")
    local = sp.csr_matrix((N, N))
    for region, part in assembly.damping_parts.items():
        if region != region_name:
            local = local + part
    if region_damping:
        Ks = assembly.stiffness_parts
        for region, beta in region_damping.items():
            if region in Ks:
                local = local + beta * _leaf_scale(assembly, stiffness_scale, region) * Ks[region]
    values = {float(d.value) for d in model.structure.dampers if d.region == region_name}
    if len(values) != 1:
        raise InputError(f"the dampers of the contact region {region_name!r} have {len(values)} different coefficients ({sorted(values)}); one is needed to scale them", file=model.file, field="contact_region")
    wheel_c = values.pop()
    return WalkingModel(
        model, assembly, MappingProxyType(stiffness_scale), MappingProxyType(mass_scale),
        sp.csr_matrix(local), sp.csr_matrix(contact), wheel_c, label or default_label,
    )


def _leaf_scale(assembly: Assembly, scale: Mapping[str, float], leaf: str) -> float:
    out = 1.0
    for name, s in scale.items():
        if leaf in assembly.structure.expand_region(name):
            out *= float(s)
    return out


# ---------------------------------------------------------------------------------------------
# Complex modes of the Duncan form


def duncan_modes(
    walking: WalkingModel,
    damping: WalkingDamping,
    *,
    count: int | None = 20,
    basis: int | Modes = 60,
) -> DuncanModes:
    """The ``count`` lowest complex modes of the walking model (A1–A8), by modal reduction.

    Parameters
    ----------
    walking
        The model (:func:`walking_model`).
    damping
        The damping model (:class:`WalkingDamping`).
    count
        R, complex modes kept (an underdamped pair counts once), by increasing ``|s|``;
        ``None``: all ``2m`` of the reduced problem.
    basis
        Number of undamped modes the Duncan problem is reduced on, or the undamped
        :class:`~correlation.fe.eigen.Modes` themselves (reuse across damping models).

    Raises
    ------
    NumericalError
        If the decoupling (A6) fails or a pole is defective.
    """
    with serial_blas():
        return _duncan_modes(walking, damping, count, basis)


def _duncan_modes(walking: WalkingModel, damping: WalkingDamping, count: int | None, basis: int | Modes) -> DuncanModes:
    if count is not None and count < 1:
        raise InputError(f"count must be >= 1; got {count}", field="count")
    if isinstance(basis, Modes):
        undamped = basis
    else:
        if count is not None and basis < count:
            raise InputError(f"basis ({basis}) must be at least count ({count})", field="basis")
        undamped = solve_modes(
            walking.assembly, count=basis, stiffness_scale=walking.stiffness_scale, mass_scale=walking.mass_scale,
            suspension=(), describe=lambda *_: "",
        )
    # Φ is mass-normalised on the same (scaled) matrices, so Φᵀ(αM_g + βK_g)Φ = αI + βΩ² exactly
    Cnp = walking.nonproportional(damping)
    Cr = np.asarray(undamped.shapes.T @ (Cnp @ undamped.shapes))
    Cr = 0.5 * (Cr + Cr.T) + np.diag(damping.alpha + damping.beta * undamped.omega**2)
    return modes_in_basis(undamped, Cr, count=count)


# ---------------------------------------------------------------------------------------------
# Modal state spaces


def read_only(a: np.ndarray) -> np.ndarray:
    """A read-only copy of ``a`` (the arrays of the frozen state-space containers)."""
    a = np.array(a)
    a.setflags(write=False)
    return a


@dataclass(frozen=True, eq=False)
class ModalSystem(PoleProperties):
    """A diagonal (modal) state space with named inputs and outputs.

    ``ξ̇_j = λ_j ξ_j + B_j f``; outputs ``y = Σ_j w_j Re(C_j ξ_j) + D f`` plus the free modes
    (``q̈ = B_free f``, ``y += C_free,q q + C_free,v q̇``); ``w_j = 2`` for a complex pole (its
    conjugate implied), 1 for a real one.

    Attributes
    ----------
    poles
        ``(p,)`` complex, rad/s.
    B
        ``(p, n_in)``; for the structure ``B_r = φ_r(inputs)ᵀ`` (A8: ``ψ_rᵀF`` with ``a_r = 1``).
    C
        ``(n_out, p)``.
    D
        ``(n_out, n_in)`` real feedthrough (accelerations).
    free_B, free_Cq, free_Cv
        The free modes: ``(q, n_in)``, ``(n_out, q)``, ``(n_out, q)`` real.
    inputs
        Input labels (DOFs or names).
    outputs
        Output labels: (DOF or name, quantity).
    """

    poles: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    free_B: np.ndarray
    free_Cq: np.ndarray
    free_Cv: np.ndarray
    inputs: tuple[Any, ...]
    outputs: tuple[tuple[Any, str], ...]

    def __post_init__(self) -> None:
        p = np.asarray(self.poles, dtype=complex).reshape(-1)
        B = np.asarray(self.B, dtype=complex)
        C = np.asarray(self.C, dtype=complex)
        D = np.asarray(self.D, dtype=float)
        n_in, n_out = len(self.inputs), len(self.outputs)
        if B.shape != (p.size, n_in) or C.shape != (n_out, p.size) or D.shape != (n_out, n_in):
            raise InputError(f"B {B.shape}, C {C.shape}, D {D.shape}: expected ({p.size}, {n_in}), ({n_out}, {p.size}), ({n_out}, {n_in})", field="shapes")
        fB = np.asarray(self.free_B, dtype=float).reshape(-1, n_in)
        q = fB.shape[0]
        fCq = np.asarray(self.free_Cq, dtype=float).reshape(n_out, q)
        fCv = np.asarray(self.free_Cv, dtype=float).reshape(n_out, q)
        if np.any(p.real > 1e-9 * np.maximum(np.abs(p), 1.0)):
            raise NumericalError(f"unstable pole(s): max Re s = {p.real.max():.3g} rad/s")
        for name, arr in (("poles", p), ("B", B), ("C", C), ("D", D), ("free_B", fB), ("free_Cq", fCq), ("free_Cv", fCv)):
            object.__setattr__(self, name, read_only(arr))
        object.__setattr__(self, "inputs", tuple(self.inputs))
        object.__setattr__(self, "outputs", tuple((o, str(q_)) for o, q_ in self.outputs))

    @property
    def weights(self) -> np.ndarray:
        return np.where(self.poles.imag > 0, 2.0, 1.0)

    #: ζ = −Re s/|s| (frequency and damping from :class:`ema.modal.PoleProperties`) is 1 at s = 0
    damping_at_zero = 1.0

    def output_index(self, label: Any, quantity: str) -> int:
        for i, (o, q) in enumerate(self.outputs):
            if o == label and q == quantity:
                return i
        raise InputError(f"no output {label!r} ({quantity}); outputs: {list(self.outputs)}", field="outputs")

    def input_index(self, label: Any) -> int:
        try:
            return self.inputs.index(label)
        except ValueError:
            raise InputError(f"no input {label!r}; inputs: {list(self.inputs)}", field="inputs") from None

    def frf(self, frequency: Any) -> np.ndarray:
        """``G(iω) = Σ_j [C_j B_j/(iω − λ_j) + conj] + D + free``, ``(n_out, n_in, n_f)``.

        The pole–residue sum of :func:`ema.synthesis.pole_residue_frf`: residues ``C_j B_j``,
        the conjugate term for the complex poles only, ``D`` as the upper residual and the free
        modes as its ``1/s²`` (displacement) and ``1/s`` (velocity) terms, left out at 0 Hz.
        """
        f = np.asarray(frequency, dtype=float).reshape(-1)
        R = self.C[:, None, :] * self.B.T[None, :, :]  # (n_out, n_in, p) residues
        free = self.free_B.shape[0] > 0
        return pole_residue_frf(
            2j * np.pi * f,
            self.poles,
            R,
            conjugate=self.poles.imag > 0,
            upper=self.D,
            lower=self.free_Cq @ self.free_B if free else None,
            inverse=self.free_Cv @ self.free_B if free else None,
        )

    def real_realization(self) -> "RealStateSpace":
        """An equivalent real state space (``Re ξ``, ``Im ξ`` per complex pole; q, q̇ per free mode)."""
        blocks, Bs, Cs = [], [], []
        n_out = len(self.outputs)
        for j, lam in enumerate(self.poles):
            b, c = self.B[j], self.C[:, j]
            if lam.imag > 0:
                sr, si = lam.real, lam.imag
                blocks.append(np.array([[sr, -si], [si, sr]]))
                Bs.append(np.vstack([b.real, b.imag]))
                Cs.append(np.column_stack([2 * c.real, -2 * c.imag]))
            else:
                blocks.append(np.array([[lam.real]]))
                Bs.append(b.real[None, :])
                Cs.append(c.real[:, None])
        for k in range(self.free_B.shape[0]):
            blocks.append(np.array([[0.0, 1.0], [0.0, 0.0]]))
            Bs.append(np.vstack([np.zeros(len(self.inputs)), self.free_B[k]]))
            Cs.append(np.column_stack([self.free_Cq[:, k], self.free_Cv[:, k]]))
        S = la.block_diag(*blocks) if blocks else np.zeros((0, 0))
        Bm = np.vstack(Bs) if Bs else np.zeros((0, len(self.inputs)))
        Cm = np.hstack(Cs) if Cs else np.zeros((n_out, 0))
        return RealStateSpace(S, Bm, Cm, np.array(self.D), self.inputs, self.outputs)


@dataclass(frozen=True, eq=False)
class RealStateSpace:
    """``ẏ = S y + B f``, ``out = C y + D f`` (real)."""

    S: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    inputs: tuple[Any, ...]
    outputs: tuple[tuple[Any, str], ...]


def diagonalize(system: RealStateSpace, *, max_condition: float = 1e10) -> ModalSystem:
    """The modal form of a real state space (distinct, non-defective poles).

    The eigenvectors of a real matrix come in conjugate pairs, so the upper-half poles with
    weight 2 and the real poles with weight 1 represent the system exactly.
    """
    with serial_blas():
        lam, V = la.eig(system.S)
    scale = max(float(np.max(np.abs(lam))), 1.0)
    lam, V, real = clean_eigenpairs(lam, V, scale)
    cond = np.linalg.cond(V)
    if not np.isfinite(cond) or cond > max_condition:
        raise NumericalError(f"the state matrix is (nearly) defective: eigenvector condition number {cond:.2e}")
    W = np.linalg.solve(V, system.B.astype(complex))  # V⁻¹ B
    Cm = system.C @ V
    idx = upper_and_real(lam, real, None)
    poles = lam[idx]
    B = W[idx]
    C = Cm[:, idx]
    # a real pole of a real matrix has a real eigenvector, hence a real residue
    for k, j in enumerate(idx):
        if real[j]:
            r = C[:, k][:, None] * B[k][None, :]
            if np.max(np.abs(r.imag), initial=0.0) > 1e-8 * max(float(np.max(np.abs(r), initial=0.0)), 1e-300):
                raise NumericalError("a real pole has a complex residue")
    n_in = len(system.inputs)
    return ModalSystem(poles, B, C, system.D, np.zeros((0, n_in)), np.zeros((len(system.outputs), 0)), np.zeros((len(system.outputs), 0)), system.inputs, system.outputs)


def modal_system(
    modes: DuncanModes,
    inputs: Sequence[DOF],
    outputs: Sequence[tuple[DOF, str]],
    *,
    input_labels: Sequence[Any] | None = None,
    output_labels: Sequence[Any] | None = None,
) -> ModalSystem:
    """The structure's modal state space between force inputs and response outputs (A7–A9).

    Parameters
    ----------
    modes
        Complex modes (:func:`duncan_modes`).
    inputs
        Force DOFs (N).
    outputs
        ``(DOF, quantity)`` with quantity ``displacement`` (m), ``velocity`` (m/s) or
        ``acceleration`` (m/s²).
    input_labels, output_labels
        Labels to use instead of the DOFs (e.g. ``"head_z"``).
    """
    inputs = as_dofs(inputs)
    out_dofs = as_dofs([o for o, _ in outputs])
    quantities = [q for _, q in outputs]
    for q in quantities:
        if q not in _QUANTITIES:
            raise InputError(f"output quantity must be one of {_QUANTITIES}; got {q!r}", field="outputs")
    lam = modes.poles
    phi_in = modes.at(inputs)  # (n_in, p)
    phi_out = modes.at(out_dofs)  # (n_out, p)
    B = (phi_in * modes.signs[None, :]).T
    power = np.array([_QUANTITIES.index(q) for q in quantities])
    C = phi_out * lam[None, :] ** power[:, None]
    w = modes.weights
    D = np.zeros((len(out_dofs), len(inputs)))
    acc = power == 2
    if acc.any():
        D[acc] = np.real(np.einsum("op,p,ip->oi", phi_out[acc], w * lam * modes.signs, phi_in))
    fin = modes.free_at(inputs) if modes.free.shape[1] else np.zeros((len(inputs), 0))
    fout = modes.free_at(out_dofs) if modes.free.shape[1] else np.zeros((len(out_dofs), 0))
    free_B = fin.T
    free_Cq = np.where((power == 0)[:, None], fout, 0.0)
    free_Cv = np.where((power == 1)[:, None], fout, 0.0)
    if acc.any() and fout.shape[1]:
        D[acc] += fout[acc] @ fin.T
    labels_in = tuple(input_labels) if input_labels is not None else tuple(inputs)
    labels_out = tuple(output_labels) if output_labels is not None else tuple(out_dofs)
    if len(labels_in) != len(inputs) or len(labels_out) != len(out_dofs):
        raise InputError("one label per input and per output", field="labels")
    return ModalSystem(lam, B, C, D, free_B, free_Cq, free_Cv, labels_in, tuple(zip(labels_out, quantities)))


def second_order_equations(
    M: Any,
    C: Any,
    K: Any,
    inputs: np.ndarray,
    outputs: Sequence[tuple[np.ndarray, str]],
    *,
    input_labels: Sequence[Any],
    output_labels: Sequence[Any],
) -> RealStateSpace:
    """``M q̈ + C q̇ + K q = Pᵀ f`` as a real first-order system with state ``[q; q̇]``.

    ``inputs`` is ``P`` (``n_in × n``: force on input i is ``P[i] · generalised forces``);
    each output is a row ``c`` (``n``) and a quantity: ``c q``, ``c q̇`` or ``c q̈``. This is the
    "direct" form that :func:`~correlation.absorber.walking.simulate_direct` integrates.
    """
    M, C, K = (np.asarray(x.toarray() if sp.issparse(x) else x, dtype=float) for x in (M, C, K))
    n = M.shape[0]
    P = np.asarray(inputs, dtype=float).reshape(-1, n)
    Minv = np.linalg.inv(M)
    S = np.block([[np.zeros((n, n)), np.eye(n)], [-Minv @ K, -Minv @ C]])
    B = np.vstack([np.zeros((n, P.shape[0])), Minv @ P.T])
    rows, D = [], []
    for c, q in outputs:
        c = np.asarray(c, dtype=float).reshape(n)
        if q == "displacement":
            rows.append(np.concatenate([c, np.zeros(n)]))
            D.append(np.zeros(P.shape[0]))
        elif q == "velocity":
            rows.append(np.concatenate([np.zeros(n), c]))
            D.append(np.zeros(P.shape[0]))
        elif q == "acceleration":
            rows.append(np.concatenate([-(c @ Minv @ K), -(c @ Minv @ C)]))
            D.append(c @ Minv @ P.T)
        else:
            raise InputError(f"output quantity must be one of {_QUANTITIES}; got {q!r}", field="outputs")
    return RealStateSpace(S, B, np.array(rows), np.array(D), tuple(input_labels), tuple(zip(output_labels, [q for _, q in outputs])))


def reduced_equations(
    walking: WalkingModel,
    damping: WalkingDamping,
    basis: Modes,
    inputs: Sequence[DOF],
    outputs: Sequence[tuple[DOF, str]],
    *,
    input_labels: Sequence[Any] | None = None,
    output_labels: Sequence[Any] | None = None,
) -> RealStateSpace:
    """The equations of motion (A1) projected on the undamped ``basis`` (``q̈ + C_r q̇ + Ω² q = Φᵀ f``),
    coupled by the non-proportional damping: what :func:`duncan_modes` decouples."""
    Phi = basis.shapes
    Cr = np.asarray(Phi.T @ (walking.nonproportional(damping) @ Phi))
    Cr = 0.5 * (Cr + Cr.T) + np.diag(damping.alpha + damping.beta * basis.omega**2)
    m = Phi.shape[1]
    ins = as_dofs(inputs)
    outs = as_dofs([o for o, _ in outputs])
    P = basis.at(ins)
    O = basis.at(outs)
    return second_order_equations(
        np.eye(m), Cr, np.diag(basis.omega**2), P, [(O[i], q) for i, (_, q) in enumerate(outputs)],
        input_labels=tuple(input_labels) if input_labels is not None else tuple(ins),
        output_labels=tuple(output_labels) if output_labels is not None else tuple(outs),
    )
