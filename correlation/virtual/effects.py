"""Effects: named, parametric changes of a nominal FE model in a region.

An effect is data (a frozen dataclass); :func:`apply_effects` turns a nominal
:class:`~correlation.fe.model.FEModel` and a list of effects into a :class:`TruthModel`: the
changed structure plus the stiffness/mass scales by region and the damping model. Nothing is
mutated, so removing an effect from the list gives the nominal model back.

Regions and groups are the model file's (``left_leg``, ``lower_module_left``, ``top_beam``,
``feet``, ``bands`` …), points its named points, joints its named rigid links (``hip_joint_left``,
``knee_right``, ``ankle_left`` …), springs its helical springs (``spring_lower_left`` …), so that
effects, campaigns and the gap diagnosis speak the same names.

Effect types (``type`` in a campaign file):

========================  ==========================================================================
``stiffness``             scale the stiffness of a region or group (``scale``, 1 = nominal)
``mass``                  scale the mass (density) of a region or group (``scale``)
``joint``                 a rigid joint replaced by springs: ``translational`` (N/m) and ``rotational``
                          (N·m/rad) stiffness between the joint's master and slave
``spires``                another number of inactive spires per end in one spring (``n_inactive``)
``added_mass``            a lumped mass (kg) at named points (``mass`` each; accelerometers, cables)
``bands``                 the suspension's stiffness (the springs to ground, ``stiffness`` N/m per direction)
``damper``                viscous dampers at named points (``value`` N·s/m, ``directions``; to ground, or
                          between ``point`` and ``to``): localised, non-proportional damping
``region_damping``        stiffness-proportional damping of one region (``beta`` s/rad): a lossy
                          component (rubber wheels, an interference fit), non-proportional
``rayleigh``              the distributed damping ``C = α M_g + β K_g`` (``alpha`` rad/s, ``beta`` s/rad)
========================  ==========================================================================
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Any, Iterable, Mapping, Sequence

import numpy as np
import scipy.sparse as sp

from ema import DOF, InputError, ModelError
from correlation.fe.assembly import Assembly, Damper, LumpedMass, RigidLink, Spring, Structure
from correlation.fe.model import FEModel

__all__ = [
    "Effect",
    "StiffnessScale",
    "MassScale",
    "JointFlexibility",
    "InactiveSpires",
    "AddedMass",
    "BandStiffness",
    "LocalDamper",
    "RegionDamping",
    "Rayleigh",
    "TruthModel",
    "apply_effects",
    "effect_from_entry",
    "EFFECT_TYPES",
]


@dataclass(frozen=True)
class StiffnessScale:
    region: str
    scale: float
    type: str = field(default="stiffness", init=False)


@dataclass(frozen=True)
class MassScale:
    region: str
    scale: float
    type: str = field(default="mass", init=False)


@dataclass(frozen=True)
class JointFlexibility:
    joint: str
    translational: float
    rotational: float
    type: str = field(default="joint", init=False)

    @property
    def region(self) -> str:
        return self.joint


@dataclass(frozen=True)
class InactiveSpires:
    spring: str
    n_inactive: float
    type: str = field(default="spires", init=False)

    @property
    def region(self) -> str:
        return self.spring


@dataclass(frozen=True)
class AddedMass:
    points: tuple[str, ...]
    mass: float
    type: str = field(default="added_mass", init=False)

    @property
    def region(self) -> str:
        return "+".join(self.points)


@dataclass(frozen=True)
class BandStiffness:
    stiffness: float
    type: str = field(default="bands", init=False)

    @property
    def region(self) -> str:
        return "bands"


@dataclass(frozen=True)
class LocalDamper:
    point: str
    value: float
    directions: tuple[int, ...] = (1, 2, 3)
    to: str | None = None
    type: str = field(default="damper", init=False)

    @property
    def region(self) -> str:
        return self.point if self.to is None else f"{self.point}-{self.to}"


@dataclass(frozen=True)
class RegionDamping:
    region: str
    beta: float
    type: str = field(default="region_damping", init=False)


@dataclass(frozen=True)
class Rayleigh:
    alpha: float
    beta: float
    type: str = field(default="rayleigh", init=False)

    @property
    def region(self) -> str:
        return "all"


Effect = StiffnessScale | MassScale | JointFlexibility | InactiveSpires | AddedMass | BandStiffness | LocalDamper | RegionDamping | Rayleigh
EFFECT_TYPES: Mapping[str, type] = {
    "stiffness": StiffnessScale,
    "mass": MassScale,
    "joint": JointFlexibility,
    "spires": InactiveSpires,
    "added_mass": AddedMass,
    "bands": BandStiffness,
    "damper": LocalDamper,
    "region_damping": RegionDamping,
    "rayleigh": Rayleigh,
}


@dataclass(frozen=True, eq=False)
class TruthModel:
    """A model with effects applied: structure, region scales and damping.

    ``assembly`` is assembled once; ``stiffness_scale``/``mass_scale`` act on its parts;
    ``rayleigh`` is (α, β) on the global matrices; ``region_damping`` maps regions to β.
    """

    model: FEModel
    assembly: Assembly
    stiffness_scale: Mapping[str, float]
    mass_scale: Mapping[str, float]
    rayleigh: tuple[float, float]
    region_damping: Mapping[str, float]
    effects: tuple[Any, ...]

    def stiffness(self) -> sp.csr_matrix:
        return self.assembly.stiffness(self.stiffness_scale)

    def mass(self) -> sp.csr_matrix:
        return self.assembly.mass(self.mass_scale)

    def damping(self) -> sp.csr_matrix:
        """Global viscous damping ``α M_g + β K_g + Σ β_r s_r K_r + C_dampers`` (N·s/m)."""
        alpha, beta = self.rayleigh
        C = alpha * self.mass() + beta * self.stiffness() + self.assembly.damping()
        for region, b in self.region_damping.items():
            if region in self.assembly.stiffness_parts:
                C = C + (b * self._leaf_scale(region)) * self.assembly.stiffness_parts[region]
        return sp.csr_matrix(C)

    def _leaf_scale(self, leaf: str) -> float:
        """The stiffness scale that acts on one leaf region (groups expanded, scales multiplied)."""
        out = 1.0
        for name, s in self.stiffness_scale.items():
            if leaf in self.assembly.structure.expand_region(name):
                out *= float(s)
        return out


def _check_region(structure: Structure, name: str, *, where: str) -> None:
    known = set(structure.regions) | set(structure.groups)
    if name not in known:
        raise ModelError(f"{where}: no region or group {name!r}; known: {', '.join(sorted(known))}", field="region")


def _positive(value: float, name: str, where: str, *, allow_zero: bool = False) -> float:
    v = float(value)
    if not np.isfinite(v) or v < 0 or (v == 0 and not allow_zero):
        raise ModelError(f"{where}: {name} must be {'>= 0' if allow_zero else '> 0'}; got {value!r}", field=name)
    return v


def _joint(structure: Structure, effect: JointFlexibility) -> Structure:
    """Replace a named rigid link by a rigid link to a new node at the slave, and six springs
    between that node and the slave (coincident nodes: the springs carry no load in a rigid motion)."""
    links = list(structure.rigid_links)
    names = [l.name for l in links]
    if effect.joint not in names:
        raise ModelError(f"effect joint: no rigid joint {effect.joint!r}; known: {', '.join(n for n in names if n)}", field="joint")
    link = links[names.index(effect.joint)]
    if len(link.slaves) != 1:
        raise ModelError(f"effect joint: {effect.joint!r} links {len(link.slaves)} slaves; only single-slave joints can be made flexible", field="joint")
    slave = link.slaves[0]
    new_id = int(structure.node_ids.max()) + 1
    coords = np.vstack([structure.coords, structure.coords[structure.index[slave]]])
    links[names.index(effect.joint)] = RigidLink(link.master, (new_id,), region=link.region, name=link.name)
    springs = [
        Spring(DOF(new_id, d), DOF(slave, d), effect.translational if d <= 3 else effect.rotational, region=f"joint:{effect.joint}", name=f"{effect.joint}:{d}")
        for d in range(1, 7)
    ]
    return replace(structure, node_ids=np.append(structure.node_ids, new_id), coords=coords, rigid_links=tuple(links), springs=structure.springs + tuple(springs))


def apply_effects(nominal: FEModel, effects: Sequence[Any], *, rayleigh: tuple[float, float] = (0.0, 0.0)) -> TruthModel:
    """The nominal model with ``effects`` applied (in order), as a :class:`TruthModel`.

    ``rayleigh`` is the starting (α, β); a ``Rayleigh`` effect replaces it. Stiffness and mass
    scales of the same region multiply.
    """
    model = nominal
    stiffness: dict[str, float] = {}
    mass: dict[str, float] = {}
    region_damping: dict[str, float] = {}
    alpha, beta = rayleigh
    structural: list[Any] = []
    for k, e in enumerate(effects):
        where = f"effect {k + 1} ({getattr(e, 'type', type(e).__name__)})"
        s = model.structure
        if isinstance(e, StiffnessScale):
            _check_region(s, e.region, where=where)
            stiffness[e.region] = stiffness.get(e.region, 1.0) * _positive(e.scale, "scale", where)
        elif isinstance(e, MassScale):
            _check_region(s, e.region, where=where)
            mass[e.region] = mass.get(e.region, 1.0) * _positive(e.scale, "scale", where)
        elif isinstance(e, BandStiffness):
            bands = s.suspension_springs()
            if not bands:
                raise ModelError(f"{where}: the model has no suspension (no springs to ground in configuration {model.config!r})", field="type")
            factor = _positive(e.stiffness, "stiffness", where, allow_zero=True) / bands[0].value
            for region in s.suspension:
                stiffness[region] = stiffness.get(region, 1.0) * factor
        elif isinstance(e, InactiveSpires):
            if e.spring not in model.springs:
                raise ModelError(f"{where}: no spring {e.spring!r}; known: {', '.join(model.springs)}", field="spring")
            model = model.with_inactive_spires(_positive(e.n_inactive, "n_inactive", where, allow_zero=True), springs=[e.spring])
        elif isinstance(e, JointFlexibility):
            _positive(e.translational, "translational", where)
            _positive(e.rotational, "rotational", where)
            model = replace(model, structure=_joint(s, e))
        elif isinstance(e, AddedMass):
            _positive(e.mass, "mass", where)
            masses = [LumpedMass(model.point(p).node, e.mass, region="added_mass", name=f"added:{p}") for p in e.points]
            model = model.with_elements(masses=masses)
        elif isinstance(e, LocalDamper):
            _positive(e.value, "value", where)
            a = model.point(e.point).node
            b = None if e.to is None else model.point(e.to).node
            dampers = [Damper(DOF(a, d), None if b is None else DOF(b, d), e.value, region="local_dampers", name=f"damper:{e.region}:{d}") for d in e.directions]
            model = model.with_elements(dampers=dampers)
        elif isinstance(e, RegionDamping):
            _check_region(s, e.region, where=where)
            for leaf in s.expand_region(e.region):
                region_damping[leaf] = region_damping.get(leaf, 0.0) + _positive(e.beta, "beta", where, allow_zero=True)
        elif isinstance(e, Rayleigh):
            alpha = _positive(e.alpha, "alpha", where, allow_zero=True)
            beta = _positive(e.beta, "beta", where, allow_zero=True)
        else:
            raise ModelError(f"{where}: unknown effect {e!r}", field="type")
        structural.append(e)
    return TruthModel(model, model.assemble(), stiffness, mass, (alpha, beta), region_damping, tuple(structural))


_FIELDS: Mapping[str, tuple[str, ...]] = {
    "stiffness": ("region", "scale"),
    "mass": ("region", "scale"),
    "joint": ("joint", "translational", "rotational"),
    "spires": ("spring", "n_inactive"),
    "added_mass": ("points", "mass"),
    "bands": ("stiffness",),
    "damper": ("point", "value", "directions", "to"),
    "region_damping": ("region", "beta"),
    "rayleigh": ("alpha", "beta"),
}
_OPTIONAL = {"directions", "to"}


def effect_from_entry(entry: Mapping[str, Any], *, file: str | None = None, record: object = None) -> Any:
    """An effect from a campaign-file table (``type = "stiffness"``, ``region = …``, ``scale = …``)."""
    kind = entry.get("type")
    if kind not in EFFECT_TYPES:
        raise ModelError(f"unknown effect type {kind!r}; expected one of {', '.join(EFFECT_TYPES)}", file=file, record=record, field="type")
    allowed = set(_FIELDS[kind]) | {"type", "note"}
    extra = set(entry) - allowed
    if extra:
        raise ModelError(f"effect {kind!r} has no field(s) {sorted(extra)}; it takes {list(_FIELDS[kind])}", file=file, record=record, field=sorted(extra)[0])
    values = {}
    for name in _FIELDS[kind]:
        if name not in entry:
            if name in _OPTIONAL:
                continue
            raise ModelError(f"effect {kind!r} needs {name!r}", file=file, record=record, field=name)
        value = entry[name]
        if name in ("points", "directions"):
            value = tuple(value) if isinstance(value, (list, tuple)) else (value,)
        elif name not in ("region", "joint", "spring", "point", "to"):
            try:
                value = float(value)
            except (TypeError, ValueError):
                raise ModelError(f"effect {kind!r}: {name} must be a number; got {value!r}", file=file, record=record, field=name) from None
        values[name] = value
    return EFFECT_TYPES[kind](**values)
