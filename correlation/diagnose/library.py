"""The library of candidate effects: declared with the model, or made from the model's own parts.

A :class:`Candidate` is one hypothesis with one parameter and a prior range: an effect of the
virtual-test library (:mod:`correlation.virtual.effects`) on a region, a group of regions, the
whole structure, a joint, a spring, a point or a damper location — or a fault of the test chain
itself (the hammer's calibration, one sensor's gain, sign, axis or mass):

==================  ===========================================  =========================  =================
``type``            what changes                                 parameter (unit)           prior (default)
==================  ===========================================  =========================  =================
``stiffness``       stiffness of the target's regions ×          scale                      log-uniform 0.3–3
``mass``            mass (density) of the target's regions ×     scale                      log-uniform 0.5–2
``region_damping``  stiffness-proportional damping of the        β (s/rad)                  log-uniform: loss factor
                    target's regions (a lossy component)                                    β ω 1e-3–1 at the band's
                                                                                            top (1e-4–5e-2 s/rad
                                                                                            without a band)
``joint``           the target's rigid joints → rotational       k (N·m/rad)                log-uniform 30–3e5
                    springs (translation held at 1e8 N/m)
``spires``          locked spires per end of the target's springs n (multiple of ½)         uniform on a grid
``added_mass``      a lumped mass at a named point               m (kg)                     log-uniform 0.005–1
``bands``           the suspension's stiffness (ground springs)  k (N/m per direction)      log-uniform 2–200
``damper``          viscous dampers across two points or to      c (N·s/m)                  log-uniform 0.2–100
                    ground at one
``hammer_calibration`` every FRF × (a wrong hammer sensitivity)  factor                     log-uniform 0.5–2
``sensor_gain``     one sensor's FRFs × (a wrong sensitivity)    factor                     log-uniform 0.5–2
``sensor_sign``     one sensor mounted reversed                  −1                         one value
``sensor_axis``     one sensor turned: it records another axis   the axis recorded (±1…3)   uniform on a grid
``sensor_mass``     one sensor heavier than declared             extra m (kg)               log-uniform 0.002–0.5
``resonator``       a mass on a spring and a damper at one       m (kg), with companions    log-uniform, made
                    test DOF: an unmodelled subsystem            f_a (Hz) and ζ_a           per lone test mode
==================  ===========================================  =========================  =================

A **resonator** has three parameters: its mass (the candidate, ``resonator:<DOF>``), its
tuning frequency and its damper's damping ratio (companion candidates of types
``resonator_tuning`` and ``resonator_damping``, :attr:`Candidate.companions`), added to and
taken out of a model together (:mod:`.stepwise`). It is not declared with the model: the
diagnosis makes one per test mode that no model mode pairs and that a force at a test DOF or
at a named point reproduces, one per lone mode in a window holding more test modes than model
modes (a subsystem tuned into a cluster), one per pole the identification set aside that
no model mode is near, and one (isotropic, its tuning searched on a grid) at each place where
a point effect ends at the far end of its prior or several point masses sit together — the
library's reading of a subsystem whose own mode is unseen (:func:`.subsystem.resonator_candidate`;
:mod:`.diagnosis`, :func:`.diagnosis.subsystem_signs`).

Each candidate has a **level**: ``structure`` (every region), ``group`` (like parts: a target
whose members hold mirror images of each other — both legs, all springs, both knees), ``region``
(one part, possibly several regions: a module, one leg), ``point`` (a joint, a point mass, a
damper) or ``test`` (the test chain). The selection searches coarse to fine
(:mod:`.stepwise`): the prior of "one more effect" is shared equally among the levels, then
among the candidates of a level.

**Declared library.** A model file's ``[diagnosis]`` table declares the candidates
(``[[diagnosis.candidates]]``: ``type``, ``targets``, optional ``lower``/``upper``, for dampers
``between`` pairs or ``points`` to ground and ``directions``) and named sets of targets acted on
together (``[diagnosis.sets]``: ``pair = ["part_a", "part_b"]``).
A target is a region or group of the model, ``"structure"`` (every region), a set, a joint, a
spring or a point, as the type wants. **Default library** (:func:`default_library`): a model
that declares nothing gets every region (stiffness, mass, damping), every group of the file,
the whole structure and every mirror-image pair of regions, groups, joints or springs found by
reflecting the structure in its coordinate mid-planes, every named single-slave rigid link as a
joint, every spring's locked spires, an added mass at every named point (one per node), a
damper across every spring and to ground at every suspension node, and the suspension's
stiffness. The test-chain candidates come from the test's own sensors (:func:`chain_candidates`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Literal, Mapping, Sequence

import numpy as np

from ema import DOF
from ema.errors import InputError, ModelError

from .reduced import CANDIDATE_PREFIX

__all__ = [
    "Candidate",
    "EFFECT_TYPES",
    "STRUCTURAL_TYPES",
    "SUBSYSTEM_TYPES",
    "TEST_TYPES",
    "LEVELS",
    "JOINT_TRANSLATIONAL",
    "STRUCTURE",
    "candidate_library",
    "declared_library",
    "default_library",
    "chain_candidates",
    "mirror_pairs",
    "MERGEABLE_TYPES",
    "acts_on",
]

#: Structural candidate types (a change of the model), in the order tables list them.
STRUCTURAL_TYPES: tuple[str, ...] = ("stiffness", "mass", "joint", "spires", "added_mass", "bands", "damper", "region_damping")
#: Faults of the test chain (the model is right, the test is not).
TEST_TYPES: tuple[str, ...] = ("hammer_calibration", "sensor_gain", "sensor_sign", "sensor_axis", "sensor_mass")
#: An unmodelled subsystem's parameters (made by the diagnosis from a lone test mode, never declared).
SUBSYSTEM_TYPES: tuple[str, ...] = ("resonator", "resonator_tuning", "resonator_damping")
EFFECT_TYPES: tuple[str, ...] = STRUCTURAL_TYPES + TEST_TYPES + SUBSYSTEM_TYPES
#: The types whose candidates act on parts that a coarser candidate of the same type may hold
#: all of (a group's regions, a set's joints or springs): members that can be merged into it.
MERGEABLE_TYPES: tuple[str, ...] = ("stiffness", "mass", "region_damping", "joint", "spires")
#: Levels, coarse to fine, and the test chain.
LEVELS: tuple[str, ...] = ("structure", "group", "region", "point", "test")
#: The target name of the whole structure.
STRUCTURE = "structure"
#: Translational stiffness of a flexible joint candidate (N/m): rigid for a structure of this
#: size (it moves no frequency of the band by more than 2e-5), so that the candidate has one parameter.
JOINT_TRANSLATIONAL = 1.0e8
#: Default prior ranges by type (physical units).
PRIORS: Mapping[str, tuple[float, float]] = {
    "stiffness": (0.3, 3.0),
    "mass": (0.5, 2.0),
    "region_damping": (1.0e-4, 5.0e-2),  # without a band; with one, LOSS_FACTOR at its top
    "joint": (30.0, 3.0e5),
    "added_mass": (0.005, 1.0),
    "bands": (2.0, 200.0),
    "damper": (0.2, 100.0),
    "hammer_calibration": (0.5, 2.0),
    "sensor_gain": (0.5, 2.0),
    "sensor_mass": (0.002, 0.5),
}
#: The default prior of a lossy region as its loss factor ``β ω`` at the top of the test's band:
#: from a bolted metal assembly's (≈ 1e-3) to an elastomer's (≈ 1; above, the region's damping
#: force would exceed its elastic force, the blind generator's bound too). A fixed β range would
#: be one structure's: β = 1e-4 s/rad is a loss factor of 0.025 at 40 Hz but of 0.075 at 120 Hz,
#: five times the own β ω ≈ 0.015 of the steel frame of the tests.
LOSS_FACTOR: tuple[float, float] = (1.0e-3, 1.0)
_UNITS = {"stiffness": "", "mass": "", "region_damping": "s/rad", "joint": "N·m/rad", "spires": "spires per end", "added_mass": "kg",
          "bands": "N/m", "damper": "N·s/m", "hammer_calibration": "", "sensor_gain": "", "sensor_sign": "", "sensor_axis": "axis", "sensor_mass": "kg",
          "resonator": "kg", "resonator_tuning": "Hz", "resonator_damping": ""}


@dataclass(frozen=True)
class Candidate:
    """One candidate effect with one parameter.

    Attributes
    ----------
    type
        Effect type (:data:`EFFECT_TYPES`).
    target
        Its name: the region, group, set, joint, spring, point, damper location or sensor.
    lower, upper
        Prior range of the parameter (physical units); the prior is uniform in ``log`` of the
        parameter (``scale="log"``) or uniform on ``grid``.
    unit
        Unit of the parameter.
    null
        The value at which the effect vanishes (1 for scales and factors, 0 for masses and
        dampers, the model's value for bands and spires, ∞ for a joint, the declared axis).
    members
        What the effect acts on: regions or groups (stiffness, mass, region damping), joints,
        springs; default ``(target,)``.
    points, directions
        For dampers: the two points (or one, to ground) and the directions; for added and
        sensor masses the point.
    level
        :data:`LEVELS`.
    sensor
        For a test fault of one sensor: the index of its channel among the test's references.
    companions
        Further parameters of the same hypothesis (a resonator's tuning), candidates of their
        own that enter and leave a model with this one, before it.
    attachment
        For a resonator: the test DOF (:class:`~ema.DOF`) it is attached at.
    initial
        The value a fit starts from, if not the default (:meth:`start`).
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
    members: tuple[str, ...] = ()
    level: str = "region"
    sensor: int = -1
    companions: tuple["Candidate", ...] = ()
    attachment: Any = None
    initial: float | None = None

    def __post_init__(self) -> None:
        if self.type not in EFFECT_TYPES:
            raise InputError(f"unknown candidate type {self.type!r}; expected one of {', '.join(EFFECT_TYPES)}", field="type")
        if self.level not in LEVELS:
            raise InputError(f"unknown level {self.level!r}; expected one of {', '.join(LEVELS)}", field="level")
        if self.scale == "log" and not 0 < self.lower < self.upper:
            raise InputError(f"candidate {self.name}: prior range must have 0 < lower < upper; got [{self.lower}, {self.upper}]", field="lower")
        if self.scale == "grid" and not self.grid:
            raise InputError(f"candidate {self.name}: a grid candidate needs grid values", field="grid")
        if not self.members:
            object.__setattr__(self, "members", (self.target,))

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
    def is_test(self) -> bool:
        """A fault of the test chain (not a change of the structure)."""
        return self.type in TEST_TYPES

    @property
    def changes_outputs_only(self) -> bool:
        """A fault that changes what the sensors record, not the structure."""
        return self.type in ("hammer_calibration", "sensor_gain", "sensor_sign", "sensor_axis")

    @property
    def damping(self) -> bool:
        """Whether it adds non-proportional damping (a damper, a lossy region, a resonator's damper)."""
        return self.type in ("damper", "region_damping", "resonator")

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

    def start(self) -> float:
        """The value a fit starts from: the null where it is finite and inside the range, else
        the middle of the range (log scale), or the first grid value; ``initial`` if given
        (within the range)."""
        if self.scale == "grid":
            return self.grid[0]
        if self.initial is not None:
            return min(max(float(self.initial), self.lower), self.upper)
        if 0 < self.null < math.inf and self.lower <= self.null <= self.upper:
            return self.null
        return math.sqrt(self.lower * self.upper)

    def effects(self, value: float) -> list[Any]:
        """The effects-library objects that put this structural candidate at ``value`` into a
        model (:func:`correlation.virtual.effects.apply_effects`); none for a test fault."""
        from correlation.virtual import effects as fx

        v = float(value)
        t = self.type
        if t == "stiffness":
            return [fx.StiffnessScale(m, v) for m in self.members]
        if t == "mass":
            return [fx.MassScale(m, v) for m in self.members]
        if t == "region_damping":
            return [fx.RegionDamping(m, v) for m in self.members]
        if t == "joint":
            return [fx.JointFlexibility(m, JOINT_TRANSLATIONAL, v) for m in self.members]
        if t == "spires":
            return [fx.InactiveSpires(m, v) for m in self.members]
        if t in ("added_mass", "sensor_mass"):
            return [fx.AddedMass(self.points, v)]
        if t == "bands":
            return [fx.StiffnessScale(m, v / self.null) for m in self.members]
        if t == "damper":
            return [fx.LocalDamper(self.points[0], v, self.directions, self.points[1] if len(self.points) > 1 else None)]
        return []

    def size(self, value: float) -> float:
        """The effect's size as a number comparable across cases: the relative change of a scale
        or factor, of a band or spring-locking value, the value itself for a quantity that is 0
        without the effect (kg, N·s/m, s/rad), the compliance 1/k for a joint (rad/(N·m)), and 1
        for a sign or an axis."""
        if self.type in ("stiffness", "mass", "hammer_calibration", "sensor_gain"):
            return float(value) - 1.0
        if self.type == "joint":
            return 1.0 / float(value)
        if self.type in ("bands", "spires"):
            return float(value) - self.null
        if self.type in ("sensor_sign", "sensor_axis"):
            return 1.0
        return float(value)

    def describe(self, value: float) -> str:
        """A sentence: what the candidate at ``value`` means."""
        v = float(value)
        return _SENTENCES[self.type].format(
            type=self.type, target=self.target, v=v, null=self.null, inverse=1.0 / v if v else float("inf"), axis=_axis_label(v) if self.type == "sensor_axis" else "",
            where="across" if len(self.points) > 1 else "to ground at")


#: What a candidate at a value means, by type (:meth:`Candidate.describe`).
_SENTENCES: Mapping[str, str] = {
    "stiffness": "{type} of {target} × {v:.3g}",
    "mass": "{type} of {target} × {v:.3g}",
    "region_damping": "{target} lossy: stiffness-proportional damping β = {v:.3g} s/rad",
    "joint": "joint {target} flexible: {v:.3g} N·m/rad",
    "spires": "{target}: {v:g} locked spires per end (model {null:g})",
    "added_mass": "a mass of {v:.3g} kg at {target}",
    "bands": "suspension stiffness {v:.3g} N/m (model {null:.3g})",
    "damper": "a damper of {v:.3g} N·s/m {where} {target}",
    "hammer_calibration": "the hammer's calibration: every FRF × {v:.3g} (the hammer's sensitivity {inverse:.3g} × its true value)",
    "sensor_gain": "sensor {target}'s calibration: its FRFs × {v:.3g}",
    "sensor_sign": "sensor {target} mounted reversed (sign × −1)",
    "sensor_axis": "sensor {target} records axis {axis}, not its declared one",
    "sensor_mass": "sensor {target} {v:.3g} kg heavier than declared",
    "resonator": "an unmodelled subsystem: a mass of {v:.3g} kg on a spring at {target}",
    "resonator_tuning": "the resonator at {target} tuned to {v:.3g} Hz",
    "resonator_damping": "the resonator at {target} damped at ζ = {v:.3g}",
}


def _axis_label(code: float) -> str:
    a = int(round(code))
    return f"{'+' if a > 0 else '−'}{'XYZ'[abs(a) - 1]}"


# ---------------------------------------------------------------------------------------------
# Mirror images


@dataclass(frozen=True)
class _Footprint:
    centroid: np.ndarray
    extent: np.ndarray
    count: int


def _footprint(coords: np.ndarray) -> _Footprint | None:
    if coords.size == 0:
        return None
    return _Footprint(coords.mean(axis=0), coords.max(axis=0) - coords.min(axis=0), int(coords.shape[0]))


def _mirrored(a: _Footprint, b: _Footprint, axis: int, centre: np.ndarray, tol: float) -> bool:
    """Whether ``b`` is ``a`` reflected in the plane ``x_axis = centre_axis`` (centroid and
    extent within ``tol``, the same node count), and not ``a`` itself."""
    m = a.centroid.copy()
    m[axis] = 2.0 * centre[axis] - m[axis]
    if np.linalg.norm(a.centroid - b.centroid) <= tol:
        return False
    return a.count == b.count and bool(np.linalg.norm(m - b.centroid) <= tol) and bool(np.all(np.abs(a.extent - b.extent) <= tol))


def mirror_pairs(footprints: Mapping[str, np.ndarray], structure_coords: np.ndarray, *, rtol: float = 0.01) -> list[tuple[str, str]]:
    """Pairs of names whose node sets (``footprints``: name → coordinates ``(k, 3)``) are mirror
    images in one of the structure's coordinate mid-planes (its bounding box's): equal node
    counts, centroids and extents within ``rtol`` of the structure's size. Each pair once, in
    the order of ``footprints``."""
    lo, hi = structure_coords.min(axis=0), structure_coords.max(axis=0)
    centre = 0.5 * (lo + hi)
    tol = rtol * float(np.linalg.norm(hi - lo))
    fps = {k: _footprint(np.asarray(v, dtype=float).reshape(-1, 3)) for k, v in footprints.items()}
    names = [k for k, v in fps.items() if v is not None]
    out = []
    taken: set[str] = set()
    for i, a in enumerate(names):
        if a in taken:
            continue
        for b in names[i + 1:]:
            if b in taken:
                continue
            if any(_mirrored(fps[a], fps[b], ax, centre, tol) for ax in range(3)):  # type: ignore[arg-type]
                out.append((a, b))
                taken |= {a, b}
                break
    return out


# ---------------------------------------------------------------------------------------------
# Library


class _Model:
    """What the library needs of an FE model, computed once."""

    def __init__(self, model: Any) -> None:
        self.model = model
        s = model.structure
        self.structure = s
        self.coords = np.asarray(s.coords, dtype=float)
        # regions with structural matter (beams, masses), suspension springs apart
        beam_regions = {b.region for b in s.beams}
        mass_regions = {m.region for m in s.masses}
        self.leaves = tuple(sorted(beam_regions | mass_regions))
        self.stiff = tuple(sorted(beam_regions))  # regions with stiffness (and so with a lossy variant)
        self.suspension = tuple(sorted({x.region for x in s.springs if x.b is None}))
        self.groups = dict(s.groups)
        self.joints = tuple(l.name for l in getattr(model, "other_links", ()) if l.name and len(l.slaves) == 1)
        self.links = {l.name: l for l in getattr(model, "other_links", ()) if l.name}

    def leaves_of(self, target: str, sets: Mapping[str, Sequence[str]]) -> tuple[str, ...]:
        if target == STRUCTURE:
            return self.leaves
        names = sets.get(target, (target,))
        out: list[str] = []
        for n in names:
            out += [l for l in self.structure.expand_region(n) if l not in out]
        return tuple(out)

    def nodes(self, leaves: Sequence[str]) -> np.ndarray:
        ids = set()
        for l in leaves:
            ids |= set(int(n) for n in self.structure.region_nodes(l))
        idx = [self.structure.index[n] for n in sorted(ids)]
        return self.coords[idx] if idx else np.zeros((0, 3))

    def node_coords(self, nodes: Sequence[int]) -> np.ndarray:
        return self.coords[[self.structure.index[int(n)] for n in nodes]]


def _region_level(m: _Model, leaves: Sequence[str], pairs: Sequence[tuple[str, str]]) -> str:
    """``structure`` for every region, ``group`` when the leaves hold both members of a mirror
    pair of leaves (like parts), otherwise ``region``."""
    ls = set(leaves)
    if ls >= set(m.leaves):
        return "structure"
    if any(a in ls and b in ls for a, b in pairs):
        return "group"
    return "region"


def _leaf_pairs(m: _Model) -> list[tuple[str, str]]:
    return mirror_pairs({l: m.nodes([l]) for l in m.leaves}, m.coords)


def _candidate(t: str, target: str, *, members: Sequence[str] = (), level: str, lower: float | None = None, upper: float | None = None,
               null: float | None = None, description: str = "", band_hz: tuple[float, float] | None = None, **kw: Any) -> Candidate:
    lo, hi = PRIORS.get(t, (0.0, 0.0))
    if t == "region_damping" and band_hz is not None and float(band_hz[1]) > 0:
        omega = 2.0 * math.pi * float(band_hz[1])
        lo, hi = LOSS_FACTOR[0] / omega, LOSS_FACTOR[1] / omega
    lo = lo if lower is None else float(lower)
    hi = hi if upper is None else float(upper)
    if null is None:
        null = {"stiffness": 1.0, "mass": 1.0, "joint": math.inf, "hammer_calibration": 1.0, "sensor_gain": 1.0}.get(t, 0.0)
    return Candidate(t, target, lo, hi, _UNITS[t], float(null), members=tuple(members) or (target,), level=level, description=description, **kw)


def _spires_candidate(m: _Model, target: str, springs: Sequence[str], level: str) -> Candidate | None:
    infos = [m.model.springs[s] for s in springs]
    n0s = {float(i.spring.n_inactive) for i in infos}
    if len(n0s) != 1:
        return None
    n0 = n0s.pop()
    n_total = min(float(i.spring.n_total) for i in infos)
    grid = tuple(float(v) for v in np.arange(max(0.0, n0 - 1.5), n0 + 1.5 + 1e-9, 0.5) if abs(v - n0) > 1e-9 and n_total - 2 * v >= 3)
    if not grid:
        return None
    return Candidate("spires", target, min(grid), max(grid), _UNITS["spires"], n0, scale="grid", grid=grid, members=tuple(springs), level=level,
                     description=f"locked spires per end of {target}")


def _dedupe(m: _Model, cands: Sequence[Candidate]) -> tuple[Candidate, ...]:
    """One candidate per (type, what it acts on): a group and a set with the same leaf regions
    are the same hypothesis (the first name is kept)."""
    seen: dict[tuple, Candidate] = {}
    for c in cands:
        acts_on = m.leaves_of(c.target, {c.target: c.members}) if c.type in ("stiffness", "mass", "region_damping") else c.members
        key = (c.type, tuple(sorted(acts_on)), tuple(c.points), tuple(c.directions), c.sensor)
        if key not in seen:
            seen[key] = c
    return tuple(seen.values())


def default_library(model: Any, *, band_hz: tuple[float, float] | None = None) -> tuple[Candidate, ...]:
    """The default library of a model that declares none (see the module notes); ``band_hz``
    the test's band (the lossy regions' prior, :data:`LOSS_FACTOR`)."""
    m = _Model(model)
    s = m.structure
    leaf_pairs = _leaf_pairs(m)
    targets: list[tuple[str, tuple[str, ...]]] = [(STRUCTURE, m.leaves)]
    for g in m.groups:
        leaves = tuple(l for l in s.expand_region(g) if l in m.leaves)
        if leaves:
            targets.append((g, leaves))
    # mirror pairs of groups too (both legs when only each leg is a group)
    group_pairs = mirror_pairs({g: m.nodes(lv) for g, lv in targets[1:]}, m.coords)
    for a, b in leaf_pairs + group_pairs:
        la, lb = m.leaves_of(a, {}), m.leaves_of(b, {})
        targets.append((f"{a}+{b}", tuple(dict.fromkeys(la + lb))))
    targets += [(l, (l,)) for l in m.leaves]
    out: list[Candidate] = []
    for t in ("stiffness", "mass", "region_damping"):
        for name, leaves in targets:
            acts = [l for l in leaves if t == "mass" or l in m.stiff]
            if not acts:
                continue  # a lumped mass alone has no stiffness to change or to make lossy
            members = tuple(name.split("+")) if "+" in name else ((name,) if name != STRUCTURE else tuple(acts))
            out.append(_candidate(t, name, members=members, level=_region_level(m, leaves, leaf_pairs), description=f"{t} of {name}", band_hz=band_hz))
    out += _joint_and_spring_candidates(m, m.joints, list(model.springs))
    by_node: dict[int, list[str]] = {}
    for p, pt in model.points.items():
        by_node.setdefault(int(pt.node), []).append(p)
    for names in by_node.values():
        out.append(_candidate("added_mass", names[0], points=(names[0],), level="point", description=f"a lumped mass at {names[0]}"))
    for name, info in model.springs.items():
        pa, pb = _point_at(model, info.base_master), _point_at(model, info.top_master)
        if pa and pb:
            out.append(_candidate("damper", f"{pa}-{pb}", points=(pa, pb), directions=(1, 2, 3), level="point",
                                  description=f"a viscous damper across {name}"))
    for r in m.suspension:
        k0 = [x for x in s.springs if x.region == r][0].value
        out.append(_candidate("bands", r, level="region", null=float(k0), description=f"the suspension's stiffness ({r})"))
        for node in sorted({x.a.node for x in s.springs if x.region == r}):
            p = _point_at(model, node)
            if p:
                out.append(_candidate("damper", p, points=(p,), directions=(1, 2, 3), level="point", description=f"a viscous damper to ground at {p}"))
    return _dedupe(m, out)


def acts_on(model: Any, cand: Candidate) -> frozenset[str]:
    """What ``cand`` changes, as the finest parts of the model: the leaf regions of a stiffness,
    mass or damping candidate (its groups and sets expanded), the joints or springs of a joint
    or spires candidate; empty for the other types (a point, the test chain). A candidate whose
    parts are the union of others' is their group (:data:`MERGEABLE_TYPES`)."""
    if cand.type in ("stiffness", "mass", "region_damping"):
        s = model.structure
        return frozenset(l for m in cand.members for l in s.expand_region(m))
    if cand.type in ("joint", "spires"):
        return frozenset(cand.members)
    return frozenset()


def _point_at(model: Any, node: int) -> str | None:
    for p, pt in model.points.items():
        if int(pt.node) == int(node):
            return p
    return None


def _joint_and_spring_candidates(m: _Model, joints: Sequence[str], springs: Sequence[str]) -> list[Candidate]:
    """Every joint and spring alone, and every mirror pair of them as one candidate."""
    out: list[Candidate] = []
    jfp = {j: m.node_coords([m.links[j].slaves[0]]) for j in joints}
    for a, b in mirror_pairs(jfp, m.coords):
        out.append(_candidate("joint", f"{a}+{b}", members=(a, b), level="group", description=f"rotational stiffness of joints {a} and {b}"))
    for j in joints:
        out.append(_candidate("joint", j, level="point", description=f"rotational stiffness of joint {j}"))
    sfp = {x: m.node_coords(list(m.model.springs[x].node_ids)) for x in springs}
    for a, b in mirror_pairs(sfp, m.coords):
        c = _spires_candidate(m, f"{a}+{b}", (a, b), "group")
        if c is not None:
            out.append(c)
    for x in springs:
        c = _spires_candidate(m, x, (x,), "region")
        if c is not None:
            out.append(c)
    return out


def declared_library(model: Any, table: Mapping[str, Any], *, file: str | None = None, band_hz: tuple[float, float] | None = None) -> tuple[Candidate, ...]:
    """The library a model file declares (``[diagnosis]``, see the module notes); every name is
    checked against the model, errors name the file, the entry and the field."""
    m = _Model(model)
    file = file or getattr(model, "file", None)
    sets = {str(k): tuple(str(x) for x in v) for k, v in table.get("sets", {}).items()}
    leaf_pairs = _leaf_pairs(m)
    known_regions = set(m.structure.regions) | set(m.groups) | {STRUCTURE}
    out: list[Candidate] = []
    entries = table.get("candidates", [])
    if not isinstance(entries, list):
        raise ModelError("[[diagnosis.candidates]] must be an array of tables", file=file, record="diagnosis.candidates")
    for k, e in enumerate(entries):
        rec = f"diagnosis.candidates[{k}]"
        t = e.get("type")
        allowed = {"type", "targets", "lower", "upper", "between", "points", "directions", "note"}
        extra = set(e) - allowed
        if extra:
            raise ModelError(f"unknown key(s) {sorted(extra)}; allowed: {sorted(allowed)}", file=file, record=rec, field=sorted(extra)[0])
        if t not in STRUCTURAL_TYPES:
            raise ModelError(f"unknown candidate type {t!r}; expected one of {', '.join(STRUCTURAL_TYPES)}", file=file, record=rec, field="type")
        bounds = {"lower": e.get("lower"), "upper": e.get("upper")}
        targets = [str(x) for x in e.get("targets", [])]
        if t in ("stiffness", "mass", "region_damping"):
            for name in targets:
                members = sets.get(name, (name,))
                for mm in members:
                    if mm not in known_regions:
                        raise ModelError(f"unknown region {mm!r}; known: {', '.join(sorted(known_regions))}", file=file, record=rec, field="targets")
                leaves = m.leaves_of(name, sets)
                out.append(_candidate(t, name, members=leaves if name == STRUCTURE else members, level=_region_level(m, leaves, leaf_pairs),
                                      description=f"{t} of {name}", band_hz=band_hz, **bounds))
        elif t == "joint":
            for name in targets:
                members = sets.get(name, (name,))
                for j in members:
                    if j not in m.joints:
                        raise ModelError(f"unknown joint {j!r}; known: {', '.join(m.joints)}", file=file, record=rec, field="targets")
                out.append(_candidate("joint", name, members=members, level="group" if len(members) > 1 else "point",
                                      description=f"rotational stiffness of joint{'s' if len(members) > 1 else ''} {', '.join(members)}", **bounds))
        elif t == "spires":
            for name in targets:
                members = sets.get(name, (name,))
                for x in members:
                    if x not in model.springs:
                        raise ModelError(f"unknown spring {x!r}; known: {', '.join(model.springs)}", file=file, record=rec, field="targets")
                c = _spires_candidate(m, name, members, "group" if len(members) > 1 else "region")
                if c is not None:
                    out.append(c)
        elif t == "added_mass":
            for p in [str(x) for x in e.get("points", targets)]:
                if p not in model.points:
                    raise ModelError(f"unknown point {p!r}", file=file, record=rec, field="points")
                out.append(_candidate("added_mass", p, points=(p,), level="point", description=f"a lumped mass at {p}", **bounds))
        elif t == "bands":
            for r in targets or list(m.suspension):
                springs = [x for x in m.structure.springs if x.region == r and x.b is None]
                if not springs:
                    raise ModelError(f"no suspension springs in region {r!r} (configuration {model.config!r})", file=file, record=rec, field="targets")
                out.append(_candidate("bands", r, level="region", null=float(springs[0].value), description=f"the suspension's stiffness ({r})", **bounds))
        elif t == "damper":
            directions = tuple(int(d) for d in e.get("directions", (1, 2, 3)))
            for pair in e.get("between", []):
                pa, pb = (str(x) for x in pair)
                for p in (pa, pb):
                    if p not in model.points:
                        raise ModelError(f"unknown point {p!r}", file=file, record=rec, field="between")
                out.append(_candidate("damper", f"{pa}-{pb}", points=(pa, pb), directions=directions, level="point",
                                      description=f"a viscous damper across {pa}–{pb}", **bounds))
            for p in [str(x) for x in e.get("points", [])]:
                if p not in model.points:
                    raise ModelError(f"unknown point {p!r}", file=file, record=rec, field="points")
                out.append(_candidate("damper", p, points=(p,), directions=directions, level="point", description=f"a viscous damper to ground at {p}", **bounds))
    # one candidate per node for point masses (two names of one node are one hypothesis)
    return _dedupe(m, _by_node(model, out))


def _by_node(model: Any, cands: Sequence[Candidate]) -> list[Candidate]:
    seen: dict[int, str] = {}
    out = []
    for c in cands:
        if c.type == "added_mass":
            node = int(model.points[c.points[0]].node)
            if node in seen:
                continue
            seen[node] = c.target
        out.append(c)
    return out


def chain_candidates(references: Sequence[DOF], sensors: Sequence[tuple[str, float]] = (), *, model: Any = None) -> tuple[Candidate, ...]:
    """The test chain's candidates for a test with sensor channels ``references`` (the FRFs'
    outputs): the hammer's calibration (one factor on every FRF), and per channel its gain, its
    sign and its axis; per sensor of ``sensors`` (point, declared mass) its mass (with a model
    to place it). A sensor is named by its point where the model has one at its node."""
    refs = tuple(references)
    out = [_candidate("hammer_calibration", "hammer", level="test", description="the hammer's calibration (every FRF × the factor)")]
    names = {}
    if model is not None:
        for p, _ in sensors:
            if p in model.points:
                names[int(model.points[p].node)] = p
    for k, d in enumerate(refs):
        label = f"{names.get(d.node, d.node)}{d.label[len(str(d.node)):]}"
        out.append(_candidate("sensor_gain", label, level="test", sensor=k, description=f"the calibration of sensor channel {d}"))
        out.append(Candidate("sensor_sign", label, -1.0, -1.0, "", 1.0, scale="grid", grid=(-1.0,), level="test", sensor=k,
                             description=f"sensor channel {d} mounted reversed"))
        axes = tuple(float(s * a) for a in (1, 2, 3) if a != abs(d.axis) for s in (1, -1))
        out.append(Candidate("sensor_axis", label, min(axes), max(axes), "axis", float(d.axis), scale="grid", grid=axes, level="test", sensor=k,
                             description=f"sensor channel {d} records another axis"))
    if model is not None:
        for p, mass in sensors:
            if p in model.points:
                out.append(_candidate("sensor_mass", p, points=(p,), level="test", description=f"the sensor at {p} heavier than its declared {mass:g} kg"))
    return tuple(out)


def candidate_library(model: Any, *, references: Sequence[DOF] = (), sensors: Sequence[tuple[str, float]] = (), test_faults: bool = True,
                      band_hz: tuple[float, float] | None = None) -> tuple[Candidate, ...]:
    """The candidates for a model and a test: the model file's declared library (its
    ``[diagnosis]`` table), or the default library made from its parts, and the test chain's
    candidates (:func:`chain_candidates`) for the test's sensor channels ``references`` and
    sensors ``(point, declared mass)``. An added mass at a sensor's node is the sensor's mass.
    ``band_hz``, the test's band, sets the default prior of a lossy region (:data:`LOSS_FACTOR`)."""
    table = getattr(model, "tables", {}).get("diagnosis")
    lib = declared_library(model, table, band_hz=band_hz) if table and table.get("candidates") else default_library(model, band_hz=band_hz)
    if not test_faults:
        return lib
    tests = chain_candidates(references, sensors, model=model)
    sensor_nodes = {int(model.points[c.points[0]].node) for c in tests if c.type == "sensor_mass"}
    lib = tuple(c for c in lib if not (c.type == "added_mass" and int(model.points[c.points[0]].node) in sensor_nodes))
    return lib + tests
