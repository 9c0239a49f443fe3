"""The library of candidate effects, the model they make, and the fit of each to the test data.

A :class:`Candidate` is one effect of the virtual-test library (:mod:`correlation.virtual.effects`)
on one region, joint, spring, point or damper location, with one parameter and a prior range:

================  =========================================  ==========================  ===============
``type``          what changes                               parameter (unit)            prior
================  =========================================  ==========================  ===============
``stiffness``     stiffness of a region or group ×           scale                       log-uniform 0.3–3
``mass``          mass (density) of a region or group ×      scale                       log-uniform 0.5–2
``joint``         a rigid joint → rotational springs         k (N·m/rad)                 log-uniform 30–3e5
                  (translation held at 1e8 N/m)
``spires``        locked spires per end of one spring        n (multiple of ½)           uniform on a grid
``added_mass``    a lumped mass at a named point             m (kg)                      log-uniform 0.005–1
``bands``         the suspension bands' stiffness            k (N/m per direction)       log-uniform 2–200
``damper``        viscous dampers (x and z) across a module  c (N·s/m)                   log-uniform 0.2–100
                  or at a point to ground
``region_damping`` stiffness-proportional damping of a       β (s/rad)                   log-uniform 1e-4–5e-2
                  region (a lossy component)
================  =========================================  ==========================  ===============

The distributed damping (Rayleigh α, β) is part of every model, the null model included, and is
fitted with every candidate (nuisance parameters, uniform priors α ∈ [0, 30] rad/s, β ∈ [0, 5e-3]
s/rad): a change of distributed damping is never read as a gap.

:class:`Engine` holds the nominal model prepared once — the sensors' masses (which a lab knows)
and, at zero value, every candidate's unit element (masses at the candidate points, dampers at
the candidate locations) — its structural variants (a joint made flexible, another number of
locked spires) and their Ritz spaces (:mod:`.reduced`), so that evaluating a model with any set of
effects is a dense eigenproblem of size ≈ 60–120. :func:`fit_effects` fits the parameters of a set
of effects (and α, β) by a grid over the newest effect's prior range followed by Levenberg–
Marquardt on all of them, and returns the misfit, the Laplace evidence ingredients and the
standard errors.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Any, Literal, Mapping, Sequence

import numpy as np
from scipy.optimize import linear_sum_assignment, nnls

from ema import DOF
from ema.errors import InputError

from .observations import Observations
from .reduced import (
    CANDIDATE_PREFIX,
    Direction,
    PoleSet,
    Space,
    Undamped,
    Variant,
    build_space,
    build_variant,
    damped_modes,
    exact_modes,
    proportional_modes,
    synthesize_inertance,
    undamped_modes,
)

__all__ = [
    "Candidate",
    "candidate_library",
    "Engine",
    "Prediction",
    "Residuals",
    "Fit",
    "fit_effects",
    "EFFECT_TYPES",
    "JOINT_TRANSLATIONAL",
]

_TWO_PI = 2.0 * math.pi
#: The candidate effect types, in the order tables list them.
EFFECT_TYPES: tuple[str, ...] = ("stiffness", "mass", "joint", "spires", "added_mass", "bands", "damper", "region_damping")
#: Translational stiffness of a flexible joint candidate (N/m): rigid for this structure (it moves
#: no frequency of the band by more than 2e-5), so that the candidate has one parameter.
JOINT_TRANSLATIONAL = 1.0e8
#: The reference rotational stiffness (N·m/rad) at which a joint variant's modes are solved, and
#: the soft one whose exact modes are added to its Ritz spaces.
_JOINT_REFERENCE = 3.0e3
_JOINT_SOFT = 100.0
#: Rayleigh nuisance parameters: scales and prior upper bounds (rad/s; s/rad).
_ALPHA_SCALE, _ALPHA_MAX = 1.0, 30.0
_BETA_SCALE, _BETA_MAX = 1.0e-3, 5.0e-3


@dataclass(frozen=True)
class Candidate:
    """One candidate effect with one parameter.

    Attributes
    ----------
    type
        Effect type (:data:`EFFECT_TYPES`).
    target
        The region or group, joint, spring, point, or damper location it acts on.
    lower, upper
        Prior range of the parameter (physical units); the prior is uniform in ``log`` of the
        parameter (``scale="log"``) or uniform on ``grid``.
    unit
        Unit of the parameter.
    null
        The value at which the effect vanishes (1 for scales, 0 for masses and dampers, the
        model's value for bands and spires, ∞ for a joint).
    points, directions
        For dampers: the two points (or one, to ground) and the directions; for added masses the point.
    """

    type: str
    target: str
    lower: float
    upper: float
    unit: str
    null: float
    scale: Literal["log", "grid"] = "log"
    grid: tuple[float, ...] = ()
    points: tuple[str, ...] = ()
    directions: tuple[int, ...] = ()
    description: str = ""

    def __post_init__(self) -> None:
        if self.type not in EFFECT_TYPES:
            raise InputError(f"unknown candidate type {self.type!r}; expected one of {', '.join(EFFECT_TYPES)}", field="type")
        if self.scale == "log" and not 0 < self.lower < self.upper:
            raise InputError(f"candidate {self.name}: prior range must have 0 < lower < upper; got [{self.lower}, {self.upper}]", field="lower")
        if self.scale == "grid" and not self.grid:
            raise InputError(f"candidate {self.name}: a grid candidate needs grid values", field="grid")

    @property
    def name(self) -> str:
        return f"{self.type}:{self.target}"

    @property
    def region(self) -> str:
        return self.target

    @property
    def part(self) -> str:
        """The name of the candidate's own unit element (added mass, damper)."""
        return f"{CANDIDATE_PREFIX}{self.type}:{self.target}"

    @property
    def variant_changing(self) -> bool:
        return self.type in ("joint", "spires")

    def to_unit(self, value: float) -> float:
        """Internal coordinate of a value (log for log-uniform priors)."""
        return math.log(value) if self.scale == "log" else float(value)

    def from_unit(self, u: float) -> float:
        return math.exp(u) if self.scale == "log" else float(u)

    @property
    def unit_bounds(self) -> tuple[float, float]:
        if self.scale == "log":
            return math.log(self.lower), math.log(self.upper)
        return float(min(self.grid)), float(max(self.grid))

    def effect(self, value: float) -> Any:
        """The effects-library object that puts this candidate at ``value`` into a model."""
        from correlation.virtual import effects as fx

        v = float(value)
        if self.type == "stiffness":
            return fx.StiffnessScale(self.target, v)
        if self.type == "mass":
            return fx.MassScale(self.target, v)
        if self.type == "joint":
            return fx.JointFlexibility(self.target, JOINT_TRANSLATIONAL, v)
        if self.type == "spires":
            return fx.InactiveSpires(self.target, v)
        if self.type == "added_mass":
            return fx.AddedMass(self.points, v)
        if self.type == "bands":
            return fx.BandStiffness(v)
        if self.type == "damper":
            return fx.LocalDamper(self.points[0], v, self.directions, self.points[1] if len(self.points) > 1 else None)
        return fx.RegionDamping(self.target, v)

    def size(self, value: float) -> float:
        """The effect's size as a number comparable across cases: the relative change of a scale,
        of a band or spring-locking value, or the value itself for a quantity that is 0 without
        the effect (kg, N·s/m, s/rad), and the compliance 1/k for a joint (rad/(N·m))."""
        if self.type in ("stiffness", "mass"):
            return float(value) - 1.0
        if self.type == "joint":
            return 1.0 / float(value)
        if self.type in ("bands", "spires"):
            return float(value) - self.null
        return float(value)


def candidate_library(model: Any, *, sensor_points: Sequence[str] = ()) -> tuple[Candidate, ...]:
    """The candidates for a model: every effect type over the regions, joints, springs, points and
    damper locations the model names (Rollo's names; a model without them gets fewer candidates).

    ``sensor_points`` are the accelerometers' points: added-mass candidates sit there (a heavier
    sensor, a cable) as well as at the head, the feet and the knees.
    """
    s = model.structure
    known = set(s.regions) | set(s.groups)
    out: list[Candidate] = []

    def regions(names: Sequence[str]) -> list[str]:
        return [n for n in names if n in known]

    for r in regions(["left_leg", "right_leg", "lower_module_left", "upper_module_left", "lower_module_right", "upper_module_right",
                      "top_beam", "wheels_left", "wheels_right", "head"]):
        out.append(Candidate("stiffness", r, 0.3, 3.0, "", 1.0, description=f"stiffness of {r} ×"))
    for r in regions(["left_foot", "right_foot", "left_leg", "right_leg", "top_beam", "head"]):
        out.append(Candidate("mass", r, 0.5, 2.0, "", 1.0, description=f"mass of {r} ×"))
    joints = [l.name for l in s.rigid_links if l.name and len(l.slaves) == 1 and l.region == "joints"]
    for j in joints:
        out.append(Candidate("joint", j, 30.0, 3.0e5, "N·m/rad", math.inf, description=f"rotational stiffness of joint {j}"))
    for name, info in model.springs.items():
        if name.startswith("test"):
            continue
        n0 = float(info.spring.n_inactive)
        step = 0.5
        grid = tuple(v for v in np.arange(max(0.0, n0 - 1.5), n0 + 1.5 + 1e-9, step) if abs(v - n0) > 1e-9 and info.spring.n_total - 2 * v >= 3)
        out.append(Candidate("spires", name, min(grid), max(grid), "spires per end", n0, scale="grid", grid=grid, description=f"locked spires per end of {name}"))
    # one candidate per node: a sensor on a named point (acc_left_mid on knee_left) is the same
    # candidate, named by the structural point, the others' names in its description
    points = list(dict.fromkeys(["head_point", "foot_left", "foot_right", "knee_left", "knee_right"] + list(sensor_points)))
    by_node: dict[int, list[str]] = {}
    for p in points:
        if p in model.points:
            by_node.setdefault(int(model.points[p].node), []).append(p)
    for names in by_node.values():
        p = names[0]
        also = f" (where {', '.join(names[1:])} sits)" if len(names) > 1 else ""
        out.append(Candidate("added_mass", p, 0.005, 1.0, "kg", 0.0, points=(p,), description=f"lumped mass at {p}{also}"))
    if [x for x in s.springs if x.region == "bands"]:
        k0 = [x for x in s.springs if x.region == "bands"][0].value
        out.append(Candidate("bands", "bands", 2.0, 200.0, "N/m", float(k0), description="suspension bands' stiffness"))
    for side in ("left", "right"):
        for a, b, what in (("knee", "hip", "upper_module"), ("ankle", "knee", "lower_module")):
            pa, pb = f"{a}_{side}", f"{b}_{side}"
            if pa in model.points and pb in model.points:
                out.append(Candidate("damper", f"{pa}-{pb}", 0.2, 100.0, "N·s/m", 0.0, points=(pa, pb), directions=(1, 3),
                                     description=f"viscous damper (x, z) across the {what}_{side}"))
    if "head_point" in model.points:
        out.append(Candidate("damper", "head_point", 0.2, 100.0, "N·s/m", 0.0, points=("head_point",), directions=(1, 2, 3),
                             description="viscous damper to ground at the suspension point (lossy bands)"))
    for r in regions(["wheels_left", "wheels_right", "left_leg", "right_leg", "top_beam"]):
        out.append(Candidate("region_damping", r, 1.0e-4, 5.0e-2, "s/rad", 0.0, description=f"stiffness-proportional damping of {r}"))
    return tuple(out)


# ---------------------------------------------------------------------------------------------
# Predictions and residuals


@dataclass(frozen=True, eq=False)
class Prediction(PoleSet):
    """The model's modes in the search band: undamped frequency (Hz), complex poles, damping,
    shapes at the test DOFs and at the sensors (complex, scaled ``ψᵀAψ = 1``)."""

    poles: np.ndarray
    shapes: np.ndarray
    outputs: np.ndarray
    undamped_frequency: np.ndarray


@dataclass(frozen=True, eq=False)
class Residuals:
    """Normalised residuals of a prediction against the observations.

    ``raw`` holds, per test mode, the four normalised scalars ``(r_f, r_ζ, r_s, r_l)`` (frequency,
    damping, ``√(1 − MAC)``, participation; NaN for an unpaired mode); ``vector`` their robust
    pseudo-residuals (:meth:`NoiseModel.robust`), an unpaired test mode charged a constant;
    ``pairs`` maps test mode → model mode.
    """

    vector: np.ndarray
    raw: np.ndarray
    pairs: Mapping[int, int]
    mac: np.ndarray
    modes: tuple[int, ...]

    @property
    def chi2(self) -> float:
        return float(self.vector @ self.vector)

    def block(self, k: int) -> np.ndarray:
        """The robust pseudo-residuals of one kind (0 frequency, 1 damping, 2 shape, 3 participation)."""
        return self.vector.reshape(-1, 4)[:, k]


def _mac(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    num = np.abs(a.conj().T @ b) ** 2
    den = np.outer(np.sum(np.abs(a) ** 2, axis=0), np.sum(np.abs(b) ** 2, axis=0))
    return num / np.where(den > 0, den, 1.0)


def pair_prediction(obs: Observations, pred: Prediction, *, min_mac: float = 0.4, max_df: float = 0.15, frequency_weight: float = 0.5) -> dict[int, int]:
    """Test mode → model mode by MAC, with a frequency penalty (Hungarian assignment); a pair
    needs MAC ≥ ``min_mac`` and a frequency difference within ``max_df``."""
    if pred.frequency.size == 0:
        return {}
    mac = _mac(obs.shapes, pred.shapes)
    f_t = obs.frequency[:, None]
    df = np.abs(pred.frequency[None, :] - f_t) / f_t
    ok = (mac >= min_mac) & (df <= max_df)
    gain = np.where(ok, mac - frequency_weight * df + 1.0, 0.0)
    rows, cols = linear_sum_assignment(gain, maximize=True)
    return {int(r): int(c) for r, c in zip(rows, cols) if ok[r, c]}


def residuals(obs: Observations, pred: Prediction, *, modes: Sequence[int] | None = None, pairs: Mapping[int, int] | None = None) -> Residuals:
    """The normalised residuals of ``pred`` against ``obs`` (all test modes, or ``modes``)."""
    idx = tuple(range(obs.n_modes)) if modes is None else tuple(int(m) for m in modes)
    if pairs is None:
        pairs = pair_prediction(obs, pred)
    raw = np.full((len(idx), 4), np.nan)
    macs = np.full(len(idx), np.nan)
    rows = [a for a, i in enumerate(idx) if i in pairs]
    if rows:
        ti = np.array([idx[a] for a in rows])
        mj = np.array([pairs[int(i)] for i in ti])
        U = obs.shapes[:, ti]
        V = pred.shapes[:, mj]
        vv = np.sum(np.abs(V) ** 2, axis=0)
        uv = np.sum(V.conj() * U, axis=0)
        mac = np.minimum(np.abs(uv) ** 2 / vv, 1.0)
        r_f = (pred.frequency[mj] - obs.frequency[ti]) / obs.frequency_sigma[ti]
        r_z = (pred.damping[mj] - obs.damping[ti]) / obs.damping_sigma[ti]
        r_s = np.sqrt(1.0 - mac) / obs.shape_sigma[ti]
        if obs.participation is not None and pred.outputs.shape[0] > 0:
            c_raw = np.sum(V.conj() * obs.raw_shapes[:, ti], axis=0) / vv
            L = obs.participation[:, ti]
            err = np.linalg.norm(L - pred.outputs[:, mj] / c_raw[None, :], axis=0) / np.linalg.norm(L, axis=0)
            r_l = err / obs.participation_sigma[ti]
        else:
            r_l = np.zeros(ti.size)
        raw[rows] = np.column_stack([r_f, r_z, r_s, r_l])
        macs[rows] = mac
    vec = obs.noise.robust(np.where(np.isnan(raw), obs.noise.unpaired, raw))
    return Residuals(vec.ravel(), raw, dict(pairs), macs, idx)


# ---------------------------------------------------------------------------------------------
# The engine: prepared model, variants, spaces


def _sensor_masses(model: Any, sensors: Sequence[tuple[str, float]]) -> list[Any]:
    from correlation.fe.assembly import LumpedMass

    return [LumpedMass(model.point(p).node, float(m), region="sensors", name=f"sensor:{p}") for p, m in sensors if m > 0]


def _prepared(nominal: Any, candidates: Sequence[Candidate], sensors: Sequence[tuple[str, float]]) -> Any:
    """The nominal model with the sensors' masses and every candidate's unit element (at zero)."""
    from correlation.fe.assembly import Damper, LumpedMass

    masses = _sensor_masses(nominal, sensors)
    dampers = []
    for c in candidates:
        if c.type == "added_mass":
            masses += [LumpedMass(nominal.point(p).node, 1.0, region=c.part, name=f"{c.part}:{p}") for p in c.points]
        elif c.type == "damper":
            a = nominal.point(c.points[0]).node
            b = nominal.point(c.points[1]).node if len(c.points) > 1 else None
            dampers += [Damper(DOF(a, d), None if b is None else DOF(b, d), 1.0, region=c.part, name=f"{c.part}:{d}") for d in c.directions]
    return nominal.with_elements(masses=masses, dampers=dampers)


def _with_joint(model: Any, joint: str) -> Any:
    """The model with ``joint`` replaced by unit springs in the regions ``cand:joint:<j>:t``/``:r``."""
    from correlation.virtual.effects import JointFlexibility, apply_effects

    truth = apply_effects(model, [JointFlexibility(joint, 1.0, 1.0)])
    structure = truth.model.structure
    springs = []
    for x in structure.springs:
        if x.region == f"joint:{joint}":
            x = replace(x, region=f"{CANDIDATE_PREFIX}joint:{joint}:{'r' if x.a.axis >= 4 else 't'}", value=1.0)
        springs.append(x)
    return replace(truth.model, structure=replace(structure, springs=tuple(springs)))


@dataclass(frozen=True)
class _State:
    effects: tuple[tuple[Candidate, float], ...]
    alpha: float
    beta: float


class Engine:
    """The nominal model prepared for the diagnosis, its variants and Ritz spaces, and the test
    DOFs: evaluates the model with any set of candidate effects.

    Parameters
    ----------
    nominal
        The nominal FE model (:class:`~correlation.fe.model.FEModel`).
    candidates
        The library (:func:`candidate_library`).
    sensors
        ``(point, mass kg)`` of the accelerometers, added to the model as the lab knows them.
    mapping
        Test DOFs and sensor DOFs on the model (:class:`~correlation.compare.geometry.DOFMapping`
        of ``test_dofs + sensor_dofs``).
    test_dofs, sensor_dofs
        The DOFs of the test shapes (hammer) and of the participation factors (sensors).
    band_hz
        The test band; model modes up to 1.3× its top are paired, up to 1.5× enter the damped basis
        (the complex modes of the default lab campaign's truth are reproduced to 1e-4 in ζ).
    """

    def __init__(
        self,
        nominal: Any,
        candidates: Sequence[Candidate],
        *,
        sensors: Sequence[tuple[str, float]] = (),
        mapping: Any,
        test_dofs: Sequence[DOF],
        sensor_dofs: Sequence[DOF] = (),
        band_hz: tuple[float, float] = (0.0, 40.0),
        count: int = 40,
        cache: dict | None = None,
    ) -> None:
        self.nominal = nominal
        self.candidates = tuple(candidates)
        self.sensors = tuple((str(p), float(m)) for p, m in sensors)
        self.band_hz = (float(band_hz[0]), float(band_hz[1]))
        self.count = int(count)
        self.test_dofs = tuple(test_dofs)
        self.sensor_dofs = tuple(sensor_dofs)
        self.mapping_test = mapping.select(self.test_dofs)
        self.mapping_out = mapping.select(self.sensor_dofs) if self.sensor_dofs else None
        # model-side caches: variants and spaces depend on the model and the library only
        self._cache = cache if cache is not None else {}
        key = ("prepared", getattr(nominal, "file", ""), getattr(nominal, "config", ""), self.sensors, tuple(c.name for c in self.candidates))
        if key not in self._cache:
            self._cache[key] = {"model": _prepared(nominal, self.candidates, self.sensors), "variants": {}, "spaces": {}}
        self._store = self._cache[key]
        self.prepared = self._store["model"]
        self._selections: dict[Any, Any] = {}
        self._undamped: dict[Any, Undamped] = {}
        self._local: dict[Any, Space] = {}
        self._extra: dict[Any, list] = {}
        self.n_evaluations = 0

    # ---------------------------------------------------------------- variants
    def variant(self, key: tuple = ()) -> Variant:
        key = tuple(sorted(key))
        hit = self._store["variants"].get(key)
        if hit is not None:
            return hit
        model = self.prepared
        defaults: dict[str, dict[str, float]] = {"K": {}}
        for item in key:
            if item[0] == "joint":
                model = _with_joint(model, item[1])
                defaults["K"][f"{CANDIDATE_PREFIX}joint:{item[1]}:t"] = JOINT_TRANSLATIONAL
                defaults["K"][f"{CANDIDATE_PREFIX}joint:{item[1]}:r"] = _JOINT_REFERENCE
            elif item[0] == "spires":
                model = model.with_inactive_spires(float(item[2]), springs=[item[1]])
            else:  # pragma: no cover - keys are made here
                raise InputError(f"unknown variant {item!r}", field="key")
        variant = build_variant(model, key, defaults=defaults, count=self.count)
        # a flexible joint changes the modes a lot over its range: its variant's spaces also hold
        # the exact modes near the soft end (a two-point Ritz basis)
        extra = []
        for item in key:
            if item[0] == "joint":
                w2, phi = exact_modes(variant, {"K": {f"{CANDIDATE_PREFIX}joint:{item[1]}:r": _JOINT_SOFT}}, count=self.count)
                extra.append(phi)
        self._store["variants"][key] = variant
        self._store.setdefault("extra", {})[key] = extra
        return variant

    def space(self, vkey: tuple, directions: Sequence[Direction]) -> Space:
        vkey = tuple(sorted(vkey))
        dkey = (vkey, tuple(sorted((d.matrix, d.parts) for d in directions)))
        local = self._local.get(dkey)
        if local is not None:
            return local
        hit = self._store["spaces"].get(dkey)
        if hit is not None:
            return hit
        variant = self.variant(vkey)
        space = build_space(variant, directions, band_hz=max(1.15 * self.band_hz[1], 1.0), extra=self._store.get("extra", {}).get(vkey, ()))
        self._store["spaces"][dkey] = space
        return space

    def enrich(self, effects: Sequence[tuple[Candidate, float]], *, tolerance: float = 2e-5) -> float:
        """Check the Ritz model of ``effects`` against the sparse eigen-solution; if the band's
        frequencies differ by more than ``tolerance`` (relative), add the exact modes at these
        values to the state's Ritz space — for this engine only, so that a diagnosis never
        depends on what another diagnosis fitted — and return the error before enrichment."""
        err = self.exact_check(effects)
        if err <= tolerance:
            return err
        space = self.state_space(effects)
        mult, _ = self.multipliers(space, effects)
        _, phi = exact_modes(space.variant, mult, count=self.count)
        cands = [c for c, _ in effects]
        dirs: list[Direction] = []
        for c in cands:
            if c.type != "spires":
                dirs += self.directions(c)
        dkey = (space.variant.key, tuple(sorted((d.matrix, d.parts) for d in dirs)))
        extra = list(self._store.get("extra", {}).get(space.variant.key, ())) + list(self._extra.get(dkey, [])) + [phi]
        self._extra[dkey] = extra[len(self._store.get("extra", {}).get(space.variant.key, ())):]
        self._local[dkey] = build_space(space.variant, dirs, band_hz=max(1.15 * self.band_hz[1], 1.0), extra=extra)
        self._undamped.clear()
        return err

    def _selection(self, variant: Variant, which: str) -> Any:
        key = (variant.key, which)
        hit = self._selections.get(key)
        if hit is None:
            mapping = self.mapping_test if which == "test" else self.mapping_out
            hit = variant.selection(mapping)
            self._selections[key] = hit
        return hit

    # -------------------------------------------------------------- the model
    def _leaves(self, region: str, parts: Mapping[str, Any]) -> list[str]:
        return [l for l in self.prepared.structure.expand_region(region) if l in parts]

    def directions(self, candidate: Candidate) -> list[Direction]:
        """The parameter directions of a candidate (``∂K``, ``∂M`` or ``∂C`` parts) for the Ritz basis."""
        v = self.variant(self.variant_key([candidate]))
        t = candidate.type
        if t == "stiffness":
            return [Direction("K", tuple((l, 1.0) for l in self._leaves(candidate.target, v.K)))]
        if t == "mass":
            return [Direction("M", tuple((l, 1.0) for l in self._leaves(candidate.target, v.M)))]
        if t == "added_mass":
            return [Direction("M", ((candidate.part, 1.0),))]
        if t == "bands":
            return [Direction("K", (("bands", 1.0),))]
        if t == "joint":
            return [Direction("K", ((f"{CANDIDATE_PREFIX}joint:{candidate.target}:r", 1.0),))]
        if t == "damper":
            return [Direction("C", ((candidate.part, 1.0),))]
        if t == "region_damping":
            # the damping forces β K_r φ: their static response enriches the basis of the
            # complex shapes (the undamped modes do not change)
            return [Direction("K", tuple((l, 1.0) for l in self._leaves(candidate.target, v.K)))]
        return []

    @staticmethod
    def variant_key(effects: Sequence[Candidate], values: Sequence[float] | None = None) -> tuple:
        key = []
        for k, c in enumerate(effects):
            if c.type == "joint":
                key.append(("joint", c.target))
            elif c.type == "spires":
                value = c.null if values is None else float(values[k])
                if abs(value - c.null) > 1e-12:
                    key.append(("spires", c.target, round(value * 8) / 8))
        return tuple(sorted(key))

    def multipliers(self, space: Space, effects: Sequence[tuple[Candidate, float]]) -> tuple[dict[str, dict[str, float]], list[tuple[str, float]]]:
        """Part multipliers for the effects, and the lossy regions' ``(leaf, β)``."""
        v = space.variant
        mult: dict[str, dict[str, float]] = {"K": {}, "M": {}, "C": {}}
        band_ref = None
        lossy: list[tuple[str, float]] = []
        for c, value in effects:
            t = c.type
            if t == "stiffness":
                for l in self._leaves(c.target, v.K):
                    mult["K"][l] = mult["K"].get(l, v.defaults["K"].get(l, 1.0)) * value
            elif t == "mass":
                for l in self._leaves(c.target, v.M):
                    mult["M"][l] = mult["M"].get(l, v.defaults["M"].get(l, 1.0)) * value
            elif t == "added_mass":
                mult["M"][c.part] = mult["M"].get(c.part, 0.0) + value
            elif t == "bands":
                band_ref = c.null
                mult["K"]["bands"] = mult["K"].get("bands", 1.0) * value / band_ref
            elif t == "joint":
                mult["K"][f"{CANDIDATE_PREFIX}joint:{c.target}:r"] = value
            elif t == "damper":
                mult["C"][c.part] = mult["C"].get(c.part, 0.0) + value
            elif t == "region_damping":
                for l in self._leaves(c.target, v.K):
                    lossy.append((l, value))
        # lossy regions scale with their (possibly changed) stiffness
        lossy = [(l, b * mult["K"].get(l, v.defaults["K"].get(l, 1.0))) for l, b in lossy]
        return mult, lossy

    def _damping_matrix(self, space: Space, K: np.ndarray, M: np.ndarray, C: np.ndarray, alpha: float, beta: float, lossy: Sequence[tuple[str, float]]) -> np.ndarray:
        D = alpha * M + beta * K + C
        for leaf, b in lossy:
            D = D + b * space.part("K", leaf)
        return D

    def state_space(self, effects: Sequence[tuple[Candidate, float]], *, directions_of: Sequence[Candidate] | None = None) -> Space:
        cands = [c for c, _ in effects]
        vkey = self.variant_key(cands, [v for _, v in effects])
        dirs: list[Direction] = []
        for c in (directions_of if directions_of is not None else cands):
            if c.type != "spires":
                dirs += self.directions(c)
        return self.space(vkey, dirs)

    def solve(self, effects: Sequence[tuple[Candidate, float]], alpha: float, beta: float, *, space: Space | None = None) -> tuple[Space, Undamped, np.ndarray, bool]:
        """Undamped Ritz modes of the model with ``effects``; returns the space, the modes, the
        damping matrix (space coordinates) and whether the damping is proportional."""
        space = space or self.state_space(effects)
        mult, lossy = self.multipliers(space, effects)
        K, M, C = space.matrices(mult)
        # the undamped modes do not depend on the damping: a damping-only change re-uses them.
        # Keyed by the space itself (held, so never freed while cached): an id() key could be
        # reused by a new space allocated where an enriched-away one was freed
        key = (space, tuple(sorted(mult["K"].items())), tuple(sorted(mult["M"].items())))
        und = self._undamped.get(key)
        if und is None:
            und = undamped_modes(K, M)
            if len(self._undamped) > 64:
                self._undamped.clear()
            self._undamped[key] = und
        D = self._damping_matrix(space, K, M, C, alpha, beta, lossy)
        proportional = not mult["C"] and not lossy
        self.n_evaluations += 1
        return space, und, D, proportional

    def predict(self, effects: Sequence[tuple[Candidate, float]], alpha: float, beta: float, *, space: Space | None = None) -> Prediction:
        """The model's modes in the search band with the given effects and Rayleigh damping."""
        space, und, D, proportional = self.solve(effects, alpha, beta, space=space)
        f = und.frequency
        lo, hi = self.band_hz
        flexible = np.flatnonzero(f > 0.02)
        basis = flexible[f[flexible] <= max(1.5 * hi, 1.0)]
        if proportional:
            dm = proportional_modes(und, alpha, beta, basis)
        else:
            dm = damped_modes(und, D, basis)
        keep = np.flatnonzero((dm.frequency <= 1.3 * hi) & (dm.frequency >= 0.5 * lo))
        St = space.at(("test", space.variant.key, self.test_dofs), self._selection(space.variant, "test"))
        shapes = St @ dm.shapes[:, keep]
        if self.mapping_out is not None:
            So = space.at(("out", space.variant.key, self.sensor_dofs), self._selection(space.variant, "out"))
            outs = So @ dm.shapes[:, keep]
        else:
            outs = np.zeros((0, keep.size), dtype=complex)
        return Prediction(dm.poles[keep], shapes, outs, np.abs(dm.poles[keep]) / _TWO_PI)

    def inertance(self, effects: Sequence[tuple[Candidate, float]], alpha: float, beta: float, frequency: np.ndarray, *, decay: float = 0.0) -> np.ndarray:
        """Model inertance at the sensors (outputs) × test DOFs (inputs), ``(n_out, n_in, n_f)``,
        at ``s = decay + iω`` (the exponential window's decay, 1/s, as the test FRFs were estimated)."""
        if self.mapping_out is None:
            raise InputError("no sensor DOFs: the model FRFs need them", field="sensor_dofs")
        space, und, D, _ = self.solve(effects, alpha, beta)
        So = space.at(("out", space.variant.key, self.sensor_dofs), self._selection(space.variant, "out"))
        St = space.at(("test", space.variant.key, self.test_dofs), self._selection(space.variant, "test"))
        keep = np.flatnonzero(und.frequency <= max(4.0 * self.band_hz[1], 1.0))
        s = decay + 1j * _TWO_PI * np.asarray(frequency, dtype=float)
        return synthesize_inertance(und, D, So, St, s, keep)

    def exact_check(self, effects: Sequence[tuple[Candidate, float]]) -> float:
        """Largest relative difference of the band's undamped frequencies between the Ritz model
        and the sparse eigen-solution at the same parameters."""
        space, und, _, _ = self.solve(effects, 0.0, 0.0)
        mult, _ = self.multipliers(space, effects)
        w2, _ = exact_modes(space.variant, mult, count=self.count)
        fe = np.sqrt(w2) / _TWO_PI
        fr = und.frequency[: fe.size]
        sel = (fe > 0.02) & (fe <= 1.3 * self.band_hz[1])
        return float(np.max(np.abs(fr[sel] - fe[sel]) / fe[sel])) if sel.any() else 0.0


# ---------------------------------------------------------------------------------------------
# Fitting


@dataclass(frozen=True, eq=False)
class Fit:
    """A fitted set of effects (with Rayleigh α, β).

    Attributes
    ----------
    effects
        ``(candidate, value)`` pairs, physical units.
    alpha, beta
        Rayleigh damping (rad/s, s/rad).
    chi2
        Misfit (sum of squared normalised residuals) over the modes fitted.
    n_residuals
        Length of the residual vector.
    log_evidence
        Laplace approximation of ``log p(data | model class)`` (up to the constant shared by all
        models): ``−χ²/2 + log prior(θ̂) + (P/2) log 2π − ½ log det H`` (H = JᵀJ), or the grid
        marginal for a spires candidate.
    bic
        ``χ² + P ln n`` (for comparison).
    std
        Standard error of each effect's value (physical units; from the internal coordinate).
    interval
        90 % interval of each effect's value (from the Laplace posterior in the internal coordinate).
    at_bound
        Whether each effect's value ended on its prior's bound.
    residuals
        The residuals at the optimum.
    prediction
        The model's modes at the optimum.
    """

    effects: tuple[tuple[Candidate, float], ...]
    alpha: float
    beta: float
    chi2: float
    n_residuals: int
    log_evidence: float
    bic: float
    std: tuple[float, ...]
    interval: tuple[tuple[float, float], ...]
    at_bound: tuple[bool, ...]
    residuals: Residuals
    prediction: Prediction
    evaluations: int = 0
    modes: tuple[int, ...] | None = None

    @property
    def candidates(self) -> tuple[Candidate, ...]:
        return tuple(c for c, _ in self.effects)

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(c.name for c in self.candidates)

    @property
    def n_parameters(self) -> int:
        return len(self.effects) + 2


#: The continuation of a fit: every standard deviation × these factors in turn (the likelihood of
#: precise frequencies is narrow; a wide one first finds the basin, then it is narrowed).
SCHEDULE: tuple[float, ...] = (25.0, 4.0, 1.0)


def _rayleigh_profile(obs: Observations, pred: Prediction, res: Residuals, alpha: float, beta: float, modes: Sequence[int] | None) -> tuple[float, float]:
    """(α, β) ≥ 0 minimising the damping residuals, linearised at the prediction: ∂ζ/∂α = 1/2ω,
    ∂ζ/∂β = ω/2 (exact for the Rayleigh part, first order with localised damping)."""
    ti = [i for i in res.pairs if modes is None or i in modes]
    if len(ti) < 2:
        return alpha, beta
    mj = [res.pairs[i] for i in ti]
    w = _TWO_PI * pred.undamped_frequency[mj]
    s = obs.damping_sigma[ti]
    A = np.column_stack([1.0 / (2 * w) * _ALPHA_SCALE / s, w / 2 * _BETA_SCALE / s])
    rhs = (obs.damping[ti] - pred.damping[mj]) / s + A[:, 0] * alpha / _ALPHA_SCALE + A[:, 1] * beta / _BETA_SCALE
    x, _ = nnls(A, rhs)
    return min(float(x[0]) * _ALPHA_SCALE, _ALPHA_MAX), min(float(x[1]) * _BETA_SCALE, _BETA_MAX)


def _evaluate(engine: Engine, obs: Observations, effects: Sequence[tuple[Candidate, float]], alpha: float, beta: float, modes: Sequence[int] | None,
              pairs: Mapping[int, int] | None = None) -> tuple[Prediction, Residuals]:
    pred = engine.predict(effects, alpha, beta)
    res = residuals(obs, pred, modes=modes, pairs=pairs)
    return pred, res


def _profiled(engine: Engine, obs: Observations, effects: Sequence[tuple[Candidate, float]], alpha: float, beta: float,
              modes: Sequence[int] | None, iterations: int = 2) -> tuple[Prediction, Residuals, float, float]:
    """Evaluate with (α, β) re-fitted to the damping (exactly for proportional damping)."""
    proportional = not any(c.type in ("damper", "region_damping") for c, _ in effects)
    pred, res = _evaluate(engine, obs, effects, alpha, beta, modes)
    for _ in range(1 if proportional else iterations):
        a2, b2 = _rayleigh_profile(obs, pred, res, alpha, beta, modes)
        if abs(a2 - alpha) < 1e-9 and abs(b2 - beta) < 1e-12:
            break
        alpha, beta = a2, b2
        pred, res = _evaluate(engine, obs, effects, alpha, beta, modes)
    return pred, res, alpha, beta


def _to_x(effects: Sequence[tuple[Candidate, float]], alpha: float, beta: float) -> np.ndarray:
    return np.array([c.to_unit(v) for c, v in effects] + [alpha / _ALPHA_SCALE, beta / _BETA_SCALE])


def _from_x(cands: Sequence[Candidate], x: np.ndarray) -> tuple[list[tuple[Candidate, float]], float, float]:
    effects = [(c, c.from_unit(float(u))) for c, u in zip(cands, x[:-2])]
    return effects, float(x[-2]) * _ALPHA_SCALE, float(x[-1]) * _BETA_SCALE


def _bounds(cands: Sequence[Candidate]) -> tuple[np.ndarray, np.ndarray]:
    lo = [c.unit_bounds[0] for c in cands] + [0.0, 0.0]
    hi = [c.unit_bounds[1] for c in cands] + [_ALPHA_MAX / _ALPHA_SCALE, _BETA_MAX / _BETA_SCALE]
    return np.array(lo), np.array(hi)


def _robust_slope(obs: Observations, raw: np.ndarray) -> np.ndarray:
    """d r̃ / d r of the robust pseudo-residual."""
    nu = obs.noise.nu
    rt = obs.noise.robust(raw)
    with np.errstate(invalid="ignore", divide="ignore"):
        slope = np.where(np.abs(raw) > 1e-12, (nu + 1.0) * raw / ((nu + raw * raw) * rt), math.sqrt((nu + 1.0) / nu))
    return slope


def _rayleigh_jacobian(obs: Observations, pred: Prediction, res: Residuals) -> np.ndarray:
    """∂r̃/∂(α/α_s, β/β_s) under Rayleigh damping only: only the damping residuals move,
    ζ = α/2ω + βω/2 exactly."""
    n = len(res.modes)
    J = np.zeros((n, 4, 2))
    for a, i in enumerate(res.modes):
        j = res.pairs.get(i)
        if j is None:
            continue
        w = _TWO_PI * pred.undamped_frequency[j]
        s = obs.damping_sigma[i]
        slope = float(_robust_slope(obs, np.array([res.raw[a, 1]]))[0])
        J[a, 1, 0] = slope * _ALPHA_SCALE / (2 * w) / s
        J[a, 1, 1] = slope * _BETA_SCALE * w / 2 / s
    return J.reshape(n * 4, 2)


def _lm(engine: Engine, obs: Observations, cands: Sequence[Candidate], x0: np.ndarray, free: np.ndarray, modes: Sequence[int] | None,
        *, max_iterations: int = 12, tolerance: float = 1e-5) -> tuple[np.ndarray, Residuals, Prediction, np.ndarray]:
    """Levenberg–Marquardt with box bounds on the free coordinates; forward-difference Jacobian
    with the pairing held within one Jacobian (a re-pairing is taken at every accepted step)."""
    lo, hi = _bounds(cands)
    x = np.clip(x0.astype(float), lo, hi)

    def evaluate(xv: np.ndarray, pairs: Mapping[int, int] | None = None) -> tuple[Prediction, Residuals]:
        eff, a, b = _from_x(cands, xv)
        return _evaluate(engine, obs, eff, a, b, modes, pairs)

    pred, res = evaluate(x)
    cost = res.chi2
    lam = 1e-2
    steps = np.where(np.arange(x.size) < len(cands), 1e-4, 1e-3)

    proportional = not any(c.type in ("damper", "region_damping") for c in cands)

    def jacobian(xv: np.ndarray, r0: Residuals, p0: Prediction) -> np.ndarray:
        J = np.zeros((r0.vector.size, x.size))
        for k in np.flatnonzero(free):
            if proportional and k >= len(cands):
                continue
            h = steps[k] if xv[k] + steps[k] <= hi[k] else -steps[k]
            x2 = xv.copy()
            x2[k] += h
            _, r2 = evaluate(x2, r0.pairs)
            J[:, k] = (r2.vector - r0.vector) / h
        if proportional:
            J[:, len(cands):] = _rayleigh_jacobian(obs, p0, r0)
        return J

    J = jacobian(x, res, pred)
    fi = np.flatnonzero(free)
    for _ in range(max_iterations):
        g = J.T @ res.vector
        H = J.T @ J
        accepted = False
        for _ in range(8):
            A = H + lam * np.diag(np.maximum(np.diag(H), 1e-12))
            step = np.zeros_like(x)
            try:
                step[fi] = np.linalg.solve(A[np.ix_(fi, fi)], -g[fi])
            except np.linalg.LinAlgError:
                step[fi] = np.linalg.lstsq(A[np.ix_(fi, fi)], -g[fi], rcond=None)[0]
            x_new = np.clip(x + step, lo, hi)
            if np.max(np.abs(x_new - x)) < 1e-10:
                break
            p2, r2 = evaluate(x_new)
            if r2.chi2 < cost:
                accepted = True
                break
            lam *= 10.0
        if not accepted:
            break
        rel = (cost - r2.chi2) / max(cost, 1e-300)
        x, pred, res, cost = x_new, p2, r2, r2.chi2
        lam = max(lam / 10.0, 1e-9)
        J = jacobian(x, res, pred)
        if rel < tolerance:
            break
    return x, res, pred, J


def fit_effects(
    engine: Engine,
    obs: Observations,
    effects: Sequence[Candidate],
    *,
    start: Sequence[float] | None = None,
    alpha: float = 0.5,
    beta: float = 5e-4,
    search: Sequence[int] = (),
    modes: Sequence[int] | None = None,
    grid_points: int = 9,
    schedule: Sequence[float] = SCHEDULE,
) -> Fit:
    """Fit the parameters of ``effects`` (and α, β) to the observations.

    Parameters
    ----------
    engine, obs
        The model side and the test side.
    effects
        The candidates of the model (none: the null model, α and β only).
    start
        Starting values (physical units; default each candidate's null value, or the middle of its
        range on a log scale for a joint).
    search
        Indices of effects whose parameter is first searched on a grid over its prior range (the
        others start at ``start``): the newly added effect in a stepwise step.
    modes
        Test modes fitted (indices into ``obs``; default all): the rest are held out.
    grid_points
        Points of the grid search (log-spaced over the prior range).
    schedule
        The continuation: the fit is made with every standard deviation × each factor in turn
        (the grid search at the first), the last being 1.
    """
    cands = list(effects)
    n0 = engine.n_evaluations
    values = []
    for k, c in enumerate(cands):
        if start is not None and start[k] is not None:
            values.append(float(start[k]))
        elif c.type == "joint":
            values.append(math.sqrt(c.lower * c.upper))
        elif c.scale == "grid":
            values.append(c.grid[0])
        else:
            values.append(min(max(c.null if 0 < c.null < math.inf else math.sqrt(c.lower * c.upper), c.lower), c.upper))
    schedule = tuple(schedule) or (1.0,)
    grid_idx = [k for k in search if cands[k].scale == "grid"]
    if grid_idx:
        return _fit_grid(engine, obs, cands, values, alpha, beta, grid_idx[0], search, modes, grid_points, n0, schedule)
    return _fit_continuous(engine, obs, cands, values, alpha, beta, search, modes, grid_points, n0, schedule)


def _fit_continuous(engine, obs, cands, values, alpha, beta, search, modes, grid_points, n0, schedule, *, log_prior_extra: float = 0.0) -> Fit:
    values = list(values)
    wide = obs.with_scale(schedule[0])
    free_idx = [k for k, c in enumerate(cands) if c.scale != "grid"]
    one_d = len(free_idx) == 1 and list(search) == free_idx
    # 1. grid over the searched parameters (one at a time, the others held), α, β profiled, wide
    for k in search:
        c = cands[k]
        if c.scale == "grid":
            continue
        lo, hi = c.unit_bounds
        best = None
        for u in np.linspace(lo, hi, grid_points):
            trial = list(values)
            trial[k] = c.from_unit(u)
            _, res, a, b = _profiled(engine, wide, list(zip(cands, trial)), alpha, beta, modes)
            if best is None or res.chi2 < best[0]:
                best = (res.chi2, trial[k], a, b)
        assert best is not None
        values[k], alpha, beta = best[1], best[2], best[3]
    if not cands or not search:
        _, _, alpha, beta = _profiled(engine, wide, list(zip(cands, values)), alpha, beta, modes)
    free = np.array([c.scale != "grid" for c in cands] + [True, True])
    if one_d:
        # 2a. one parameter: a bounded scalar search of the profiled misfit at each width
        from scipy.optimize import minimize_scalar

        k = free_idx[0]
        c = cands[k]
        lo, hi = c.unit_bounds
        half = 1.5 * (hi - lo) / max(grid_points - 1, 1)
        u = c.to_unit(values[k])
        state = {"alpha": alpha, "beta": beta}
        for factor in schedule:
            scaled = obs.with_scale(factor)

            def objective(uv: float) -> float:
                trial = list(values)
                trial[k] = c.from_unit(uv)
                _, res, a, b = _profiled(engine, scaled, list(zip(cands, trial)), state["alpha"], state["beta"], modes, iterations=1)
                return res.chi2

            a_, b_ = max(lo, u - half), min(hi, u + half)
            tol = (1e-3 if factor > 1.0 else 2e-5) * (hi - lo)
            r = minimize_scalar(objective, bounds=(a_, b_), method="bounded", options={"xatol": tol, "maxiter": 20})
            if r.fun <= objective(u):
                u = float(r.x)
            trial = list(values)
            trial[k] = c.from_unit(u)
            _, _, state["alpha"], state["beta"] = _profiled(engine, scaled, list(zip(cands, trial)), state["alpha"], state["beta"], modes)
            half = max(half / 4.0, 1e-4 * (hi - lo))
        values[k] = c.from_unit(u)
        x = _to_x(list(zip(cands, values)), state["alpha"], state["beta"])
        x, res, pred, J = _lm(engine, obs, cands, x, free, modes, max_iterations=4)
    else:
        # 2b. Levenberg–Marquardt on everything, narrowing the likelihood step by step
        x = _to_x(list(zip(cands, values)), alpha, beta)
        for factor in schedule:
            x, res, pred, J = _lm(engine, obs.with_scale(factor), cands, x, free, modes, max_iterations=12 if factor <= 1.0 else 5)
    eff, a, b = _from_x(cands, x)
    return _finish(cands, eff, a, b, x, res, pred, J, free, engine.n_evaluations - n0, modes, log_prior_extra)


def _finish(cands, eff, a, b, x, res, pred, J, free, n_eval, modes, log_prior_extra=0.0) -> Fit:
    lo, hi = _bounds(cands)
    fi = np.flatnonzero(free)
    H = J[:, fi].T @ J[:, fi]
    widths = (hi - lo)[fi]
    # Laplace: prior density uniform in the internal coordinates; a direction the data do not
    # constrain has a posterior no wider than its prior (H floored at the prior's curvature).
    floor = (2 * np.pi) / widths**2
    Hf = H + np.diag(floor * 1e-3)
    try:
        sign, logdet = np.linalg.slogdet(Hf)
        cov = np.linalg.inv(Hf)
    except np.linalg.LinAlgError:
        sign, logdet, cov = 1.0, float(np.sum(np.log(np.diag(Hf)))), np.diag(1.0 / np.diag(Hf))
    sd = np.sqrt(np.clip(np.diag(cov), 0.0, None))
    occam = []
    for k in range(fi.size):
        # min(σ_post √(2π), width) / width: never more than the prior's mass
        occam.append(min(math.log(sd[k] * math.sqrt(2 * math.pi)), math.log(widths[k])) - math.log(widths[k]))
    chi2 = res.chi2
    # use the joint determinant when every direction is informative (correlations matter)
    joint = -math.log(float(np.prod(widths))) + 0.5 * fi.size * math.log(2 * math.pi) - 0.5 * logdet
    log_occam = joint if all(sd[k] * math.sqrt(2 * math.pi) < widths[k] for k in range(fi.size)) else float(sum(occam))
    log_z = -0.5 * chi2 + log_occam + log_prior_extra
    n = res.vector.size
    bic = chi2 + len(fi) * math.log(max(n, 1))
    std, interval, at_bound = [], [], []
    pos = {int(k): j for j, k in enumerate(fi)}
    for k, (c, v) in enumerate(eff):
        if k in pos:
            su = float(sd[pos[k]])
            u = float(x[k])
            if c.scale == "log":
                std.append(v * su)
                interval.append((c.from_unit(u - 1.645 * su), c.from_unit(u + 1.645 * su)))
            else:
                std.append(su)
                interval.append((u - 1.645 * su, u + 1.645 * su))
            at_bound.append(bool(x[k] <= lo[k] + 1e-6 or x[k] >= hi[k] - 1e-6))
        else:
            std.append(float("nan"))
            interval.append((float(v), float(v)))
            at_bound.append(False)
    return Fit(tuple(eff), a, b, chi2, n, log_z, bic, tuple(std), tuple(interval), tuple(at_bound), res, pred, n_eval,
               None if modes is None else tuple(int(m) for m in modes))


def _fit_grid(engine, obs, cands, values, alpha, beta, k, search, modes, grid_points, n0, schedule) -> Fit:
    """A discrete parameter (spires): the misfit at every grid value with α, β profiled (and the
    other effects held); the two best grid values fitted fully (with the other parameters). The
    evidence is the grid marginal ``log Σ_n (1/K) Z_n`` (the values not fitted fully use their
    profiled misfit and the best fit's Occam factor); the value is the best grid point and its
    uncertainty the posterior standard deviation over the grid."""
    c = cands[k]
    K = len(c.grid)
    others = [j for j in search if j != k]
    prof = []
    for g in c.grid:
        trial = list(values)
        trial[k] = g
        _, res, _, _ = _profiled(engine, obs, list(zip(cands, trial)), alpha, beta, modes)
        prof.append(res.chi2)
    top = list(np.argsort(prof)[:2])
    fits = {}
    for t in top:
        trial = list(values)
        trial[k] = c.grid[t]
        fits[t] = _fit_continuous(engine, obs, cands, trial, alpha, beta, others, modes, grid_points, n0, schedule, log_prior_extra=-math.log(K))
    best_t = min(fits, key=lambda t: -fits[t].log_evidence)
    best = fits[best_t]
    occam = best.log_evidence + 0.5 * best.chi2
    logz = np.array([fits[t].log_evidence if t in fits else -0.5 * prof[t] + occam for t in range(K)])
    m = float(logz.max())
    total = m + math.log(float(np.sum(np.exp(logz - m))))
    post = np.exp(logz - total)
    grid = np.array(c.grid)
    mean = float(post @ grid)
    sd = float(math.sqrt(max(post @ (grid - mean) ** 2, 0.0)))
    order = np.argsort(grid)
    cum = np.cumsum(post[order])
    g_sorted = grid[order]
    lo90 = float(g_sorted[min(int(np.searchsorted(cum, 0.05)), K - 1)])
    hi90 = float(g_sorted[min(int(np.searchsorted(cum, 0.95)), K - 1)])
    std, interval, at_bound = list(best.std), list(best.interval), list(best.at_bound)
    std[k] = sd
    interval[k] = (lo90, hi90)
    far = max(abs(g - c.null) for g in c.grid)
    at_bound[k] = bool(abs(c.grid[best_t] - c.null) >= far - 1e-9)
    return replace(best, log_evidence=total, std=tuple(std), interval=tuple(interval), at_bound=tuple(at_bound), evaluations=engine.n_evaluations - n0)
