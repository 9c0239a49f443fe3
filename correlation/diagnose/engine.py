"""The model side of the diagnosis: the nominal model prepared once, evaluated with any set of
candidate effects.

:class:`Engine` holds the nominal model with the sensors' masses (which a lab knows) and, at
zero value, every candidate's unit element (masses at the candidate points, dampers at the
candidate locations), its structural variants (joints made flexible, another number of locked
spires) and their Ritz spaces (:mod:`.reduced`), so that evaluating a model with any set of
effects is a dense eigenproblem of size ≈ 60–120. Faults of the test chain change what the
sensors record, not the structure: they act on the prediction's participation at the sensors.

A **resonator** (a mass ``m`` on a spring ``k = m ω_a²`` and a damper ``c = 2ζ_a√(km)`` at test
DOF ``d``, :func:`.subsystem.resonator_candidate`) adds one DOF ``x`` to the Ritz model: with
``t`` the DOF's row of the basis (``u_d = t q``), the reduced matrices are bordered,
``K ← [[K + k tᵀt, −k tᵀ], [−k t, k]]``, ``M ← diag(M, m)``, ``C ← [[C + c tᵀt, −c tᵀ], [−c t, c + α m]]``
(the model's Rayleigh ``αM + βK`` on the structure, its ``α`` on the resonator's mass too: every
mass of the model is damped alike; the resonator's spring by its own damper ``c``), and the test
DOFs and sensors see ``x`` not at all. An isotropic resonator (one mass on a spring as stiff every
way) borders three DOFs, one per translation of its node.
Its unit mass at the DOF's node (zero in the nominal; a part each variant is given when an engine
with the resonator uses it, named by the candidate and the node, so that the library's variants
and spaces are shared whatever a diagnosis's resonators) gives its Ritz spaces the static
response to a force there: the residual flexibility of the modes above the band at ``d``.

The prepared model, its variants and spaces are cached in a dictionary shared between engines
(``cache``), keyed on the model's content (:func:`model_fingerprint`), the sensors and the
candidates' elements — never on a file name: two models loaded from one file with different
parameters are two entries — and, within an entry, on everything a variant or space is made of
(its structural key and mode count; its directions as a set and its band), so that a cached
value is the one this engine would build: a diagnosis never depends on the ones before it.
"""

from __future__ import annotations

import hashlib
import math
from collections import OrderedDict
from dataclasses import replace
from typing import Any, Mapping, Sequence

import numpy as np

from ema import DOF
from ema.errors import InputError

from .library import JOINT_TRANSLATIONAL, Candidate
from .reduced import (
    CANDIDATE_PREFIX,
    Direction,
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
from .residuals import Prediction

__all__ = ["Engine", "model_fingerprint", "RITZ_TOLERANCE", "RESONATOR_TYPES", "resonators_of"]

_TWO_PI = 2.0 * math.pi
#: Below this (Hz) a mode of the sparse model is a free rigid-body mode (no spring holds it).
RIGID_HZ = 1e-3
#: The reference rotational stiffness (N·m/rad) at which a joint variant's modes are solved, and
#: the soft one whose exact modes are added to its Ritz spaces.
_JOINT_REFERENCE = 3.0e3
_JOINT_SOFT = 100.0
#: Largest relative frequency error of a Ritz model against the sparse solution before its space
#: is enriched with the exact modes: a tenth of the smallest frequency uncertainty (the floor
#: 2e-5, :class:`~correlation.diagnose.observations.NoiseModel`), so that two models' evidence
#: never differs by what their Ritz bases resolve rather than by what the data say.
RITZ_TOLERANCE = 3.0e-6
#: Predictions an engine remembers (:meth:`Engine.predict`).
_MEMO = 512


def model_fingerprint(model: Any) -> str:
    """A digest of what an FE model is — node coordinates and every element, link, constraint
    and the springs' definitions — so that a cache keyed on it tells apart models loaded from one
    file with different parameters (e.g. another number of locked spires)."""
    s = model.structure
    h = hashlib.sha256()
    h.update(np.ascontiguousarray(s.node_ids).tobytes())
    h.update(np.ascontiguousarray(np.asarray(s.coords, dtype=float)).tobytes())
    for items in (s.beams, s.masses, s.springs, s.dampers, s.rigid_links, s.fixed):
        h.update(repr(items).encode())
    h.update(repr(sorted(s.groups.items())).encode())
    h.update(repr([(k, v.spring) for k, v in model.springs.items()]).encode())
    h.update(str(getattr(model, "config", "")).encode())
    return h.hexdigest()


def _sensor_masses(model: Any, sensors: Sequence[tuple[str, float]]) -> list[Any]:
    from correlation.fe.assembly import LumpedMass

    return [LumpedMass(model.point(p).node, float(m), region="sensors", name=f"sensor:{p}") for p, m in sensors if m > 0]


def _prepared(nominal: Any, candidates: Sequence[Candidate], sensors: Sequence[tuple[str, float]]) -> Any:
    """The nominal model with the sensors' masses and every candidate's unit element (at zero)
    but a resonator's, whose unit mass each variant is given as a part of its own when an engine
    uses it (:meth:`Engine.variant`, :meth:`.reduced.Variant.add_unit_mass`): a resonator sits
    where a test locates it, and the variants and spaces of the library are shared whatever the
    resonators of one diagnosis."""
    from correlation.fe.assembly import Damper, LumpedMass

    masses = _sensor_masses(nominal, sensors)
    dampers = []
    for c in candidates:
        if c.type in ("added_mass", "sensor_mass"):
            masses += [LumpedMass(nominal.point(p).node, 1.0, region=c.part, name=f"{c.part}:{p}") for p in c.points]
        elif c.type == "damper":
            a = nominal.point(c.points[0]).node
            b = nominal.point(c.points[1]).node if len(c.points) > 1 else None
            dampers += [Damper(DOF(a, d), None if b is None else DOF(b, d), 1.0, region=c.part, name=f"{c.part}:{d}") for d in c.directions]
    return nominal.with_elements(masses=masses, dampers=dampers)


def _joint_part(joint: str, kind: str) -> str:
    return f"{CANDIDATE_PREFIX}joint:{joint}:{kind}"


def _with_joint(model: Any, joint: str) -> Any:
    """The model with ``joint`` replaced by unit springs in the regions ``cand:joint:<j>:t``/``:r``."""
    from correlation.virtual.effects import JointFlexibility, apply_effects

    truth = apply_effects(model, [JointFlexibility(joint, 1.0, 1.0)])
    structure = truth.model.structure
    springs = []
    for x in structure.springs:
        if x.region == f"joint:{joint}":
            x = replace(x, region=_joint_part(joint, "r" if x.a.axis >= 4 else "t"), value=1.0)
        springs.append(x)
    return replace(truth.model, structure=replace(structure, springs=tuple(springs)))


def _element_key(c: Candidate) -> tuple:
    return (c.type, c.target, c.points, c.directions) if c.type in ("added_mass", "sensor_mass", "damper") else ()


#: Types that attach a resonator (its mass, its tuning): no part multiplier, a bordered model.
RESONATOR_TYPES = ("resonator", "resonator_tuning", "resonator_damping")


def resonators_of(effects: Sequence[tuple[Candidate, float]]) -> list[tuple[Candidate, float, float, float]]:
    """The resonators among ``effects``: ``(candidate, mass kg, tuning Hz, damping ratio)``, each
    companion's value among the effects, else its start."""
    values = {c.name: float(v) for c, v in effects}
    out = []
    for c, v in effects:
        if c.type == "resonator":
            tune, damp = (next(x for x in c.companions if x.type == t) for t in ("resonator_tuning", "resonator_damping"))
            out.append((c, float(v), values.get(tune.name, tune.start()), values.get(damp.name, damp.start())))
    return out


class Engine:
    """The nominal model prepared for the diagnosis, its variants and Ritz spaces, and the test
    DOFs: evaluates the model with any set of candidate effects.

    Parameters
    ----------
    nominal
        The nominal FE model (:class:`~correlation.fe.model.FEModel`).
    candidates
        The library (:func:`~correlation.diagnose.library.candidate_library`).
    sensors
        ``(point, mass kg)`` of the accelerometers, added to the model as the lab knows them.
    mapping
        Test DOFs and sensor DOFs on the model (:class:`~correlation.compare.geometry.DOFMapping`
        of ``test_dofs + sensor_dofs``, and every axis of the sensors' nodes where a sensor
        could be turned).
    test_dofs, sensor_dofs
        The DOFs of the test shapes (hammer) and of the participation factors (sensors).
    band_hz
        The test band; model modes up to 1.3× its top are paired, up to 1.5× enter the damped basis
        (the complex modes of the default lab campaign's truth are reproduced to 1e-4 in ζ).
    cache
        The model-side cache shared between engines (keyed on content: :func:`model_fingerprint`).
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
        # every axis of each sensor's node (a sensor turned records another axis), where mapped
        axes = [DOF(d.node, a) for d in self.sensor_dofs for a in (1, 2, 3)]
        try:
            self.mapping_axes = mapping.select(axes) if axes else None
        except InputError:
            self.mapping_axes = None
        # model-side caches shared between engines: the prepared model depends on the model, the
        # sensors and the candidates' elements; a variant also on the number of modes solved
        # (``count``), a space also on its directions (a set: built in one order) and on the band
        # of its static corrections; every one a pure function of its key, so that what another
        # diagnosis built before is what this one would build (enrichment stays in the engine)
        self._cache = cache if cache is not None else {}
        # a resonator's unit mass sits at the FE node its test DOF maps to (this test's geometry)
        # (or, attached at a named point no test DOF measures, at that point's node)
        # (a part of each variant named by the candidate and that node, :meth:`_unit`)
        self._nodes = {c.name: self._resonator_node(nominal, c) for c in self.candidates if c.type == "resonator"}
        self._units = {self._unit(c): self._nodes[c.name] for c in self.candidates if c.type == "resonator"}
        key = ("prepared", model_fingerprint(nominal), self.sensors, tuple(k for k in (_element_key(c) for c in self.candidates) if k))
        if key not in self._cache:
            self._cache[key] = {"model": _prepared(nominal, self.candidates, self.sensors), "variants": {}, "spaces": {}}
        self._store = self._cache[key]
        self.prepared = self._store["model"]
        self._selections: dict[Any, Any] = {}
        self._undamped: dict[Any, Undamped] = {}
        self._local: dict[Any, Space] = {}
        self._extra: dict[Any, list] = {}
        self._directions: dict[int, tuple[Candidate, list[Direction]]] = {}
        self._predictions: OrderedDict[tuple, tuple[Prediction, tuple]] = OrderedDict()
        self._exact: OrderedDict[tuple, tuple[np.ndarray, np.ndarray]] = OrderedDict()
        self.n_evaluations = 0

    def _resonator_node(self, nominal: Any, c: Candidate) -> int:
        """The FE node a resonator is attached at: its test DOF's (this test's geometry), or the
        named point's node of one attached where no test DOF measures (isotropic only: its
        three DOFs are bordered from the unit mass there, :meth:`_attachment_rows`)."""
        if c.attachment in self.test_dofs:
            return int(self.mapping_test.fe_nodes[self.test_dofs.index(c.attachment)])
        if len(c.directions) != 3 or not c.points:
            raise InputError(f"resonator {c.name}: attached at {c.attachment}, no test DOF; only an isotropic resonator at a named point "
                             "can be attached where no test DOF measures", field="attachment")
        return int(nominal.point(c.points[0]).node)

    def _unit(self, c: Candidate) -> str:
        """The mass part of resonator ``c``'s unit mass: named by the candidate and its FE node
        (a candidate's label may sit on another node in another test's geometry)."""
        return f"{c.part}@{self._nodes[c.name]}"

    def _with_units(self, variant: Variant) -> Variant:
        """``variant`` holding this engine's resonators' unit masses (each added once)."""
        for name, node in self._units.items():
            variant.add_unit_mass(name, node)
        return variant

    # ---------------------------------------------------------------- variants
    def variant(self, key: tuple = ()) -> Variant:
        key = tuple(sorted(key))
        hit = self._store["variants"].get((key, self.count))
        if hit is not None:
            return self._with_units(hit)
        model = self.prepared
        defaults: dict[str, dict[str, float]] = {"K": {}}
        for item in key:
            if item[0] == "joint":
                model = _with_joint(model, item[1])
                defaults["K"][_joint_part(item[1], "t")] = JOINT_TRANSLATIONAL
                defaults["K"][_joint_part(item[1], "r")] = _JOINT_REFERENCE
            elif item[0] == "spires":
                model = model.with_inactive_spires(float(item[2]), springs=[item[1]])
            else:  # pragma: no cover - keys are made here
                raise InputError(f"unknown variant {item!r}", field="key")
        variant = build_variant(model, key, defaults=defaults, count=self.count)
        # a flexible joint changes the modes a lot over its range: its variant's spaces also hold
        # the exact modes near the soft end (a two-point Ritz basis)
        extra = []
        joints = [item[1] for item in key if item[0] == "joint"]
        if joints:
            _, phi = exact_modes(variant, {"K": {_joint_part(j, "r"): _JOINT_SOFT for j in joints}}, count=self.count)
            extra.append(phi)
        self._store["variants"][key, self.count] = variant
        self._store.setdefault("extra", {})[key, self.count] = extra
        return self._with_units(variant)

    def space(self, vkey: tuple, directions: Sequence[Direction]) -> Space:
        vkey = tuple(sorted(vkey))
        dkey = (vkey, tuple(sorted((d.matrix, d.parts) for d in directions)))
        local = self._local.get(dkey)
        if local is not None:
            return local
        band = max(1.15 * self.band_hz[1], 1.0)
        hit = self._store["spaces"].get((dkey, self.count, band))
        if hit is not None:
            self._with_units(hit.variant)
            return hit
        variant = self.variant(vkey)
        space = build_space(variant, directions, band_hz=band, extra=self._store.get("extra", {}).get((vkey, self.count), ()))
        self._store["spaces"][dkey, self.count, band] = space
        return space

    def enrich(self, effects: Sequence[tuple[Candidate, float]], *, tolerance: float = RITZ_TOLERANCE) -> float:
        """Check the Ritz model of ``effects`` against the sparse eigen-solution; if the band's
        frequencies differ by more than ``tolerance`` (relative), add the exact modes at these
        values to the state's Ritz space — for this engine only, so that a diagnosis never
        depends on what another diagnosis fitted — and return the error before enrichment."""
        err = self.exact_check(effects)
        if err <= tolerance:
            return err
        space = self.state_space(effects)
        mult, _ = self.multipliers(space, effects)
        _, phi = self._exact_modes(space.variant, mult)
        dirs = self._directions_of([c for c, _ in effects])
        dkey = (space.variant.key, tuple(sorted((d.matrix, d.parts) for d in dirs)))
        base = list(self._store.get("extra", {}).get((space.variant.key, self.count), ()))
        extra = base + list(self._extra.get(dkey, [])) + [phi]
        self._extra[dkey] = extra[len(base):]
        self._local[dkey] = build_space(space.variant, dirs, band_hz=max(1.15 * self.band_hz[1], 1.0), extra=extra)
        self._undamped.clear()
        self._predictions.clear()
        return err

    def _selection(self, variant: Variant, which: str) -> Any:
        return self._selection_keyed(variant, which)[0]

    def _selection_keyed(self, variant: Variant, which: str) -> tuple[Any, tuple]:
        """The reduced-DOF selection of the test DOFs (``"test"``), the sensors (``"out"``) or
        every axis of the sensors' nodes (``"axes"``), and a key of its content: the spaces are
        shared between engines, whose DOF labels may map onto other FE DOFs (another geometry)."""
        key = (variant.key, which)
        hit = self._selections.get(key)
        if hit is None:
            mapping = {"test": self.mapping_test, "out": self.mapping_out, "axes": self.mapping_axes}[which]
            S = variant.selection(mapping)
            h = hashlib.sha256(repr(S.shape).encode())
            for a in (S.indptr, S.indices, S.data):
                h.update(np.ascontiguousarray(a).tobytes())
            hit = (S, (which, h.hexdigest()))
            self._selections[key] = hit
        return hit

    def _rows(self, space: Space, which: str) -> np.ndarray:
        """``S V``: the selection ``which`` (:meth:`_selection_keyed`) in ``space``'s coordinates."""
        S, key = self._selection_keyed(space.variant, which)
        return space.at(key, S)

    # -------------------------------------------------------------- the model
    def leaves(self, region: str, parts: Mapping[str, Any]) -> list[str]:
        """The leaf regions of ``region`` (a region or group of the model) that ``parts`` holds."""
        return [l for l in self.prepared.structure.expand_region(region) if l in parts]

    def _member_leaves(self, c: Candidate, parts: Mapping[str, Any]) -> list[str]:
        out: list[str] = []
        for m in c.members:
            out += [l for l in self.leaves(m, parts) if l not in out]
        return out

    def directions(self, candidate: Candidate) -> list[Direction]:
        """The parameter directions of a candidate (``∂K``, ``∂M`` or ``∂C`` parts) for the Ritz basis
        (made once per candidate: they depend on the candidate and the prepared model only)."""
        hit = self._directions.get(id(candidate))
        if hit is None or hit[0] is not candidate:
            hit = (candidate, self._make_directions(candidate))  # the candidate held: its id stays its own
            self._directions[id(candidate)] = hit
        return hit[1]

    def _make_directions(self, candidate: Candidate) -> list[Direction]:
        t = candidate.type
        if candidate.changes_outputs_only:
            return []
        v = self.variant(self.variant_key([candidate]))
        if t in ("stiffness", "region_damping"):
            # region damping: the damping forces β K_r φ; their static response enriches the basis
            # of the complex shapes (the undamped modes do not change)
            return [Direction("K", tuple((l, 1.0) for l in self._member_leaves(candidate, v.K)))]
        if t == "mass":
            return [Direction("M", tuple((l, 1.0) for l in self._member_leaves(candidate, v.M)))]
        if t in ("added_mass", "sensor_mass"):
            return [Direction("M", ((candidate.part, 1.0),))]
        if t == "resonator":
            return [Direction("M", ((self._unit(candidate), 1.0),))]
        if t == "bands":
            return [Direction("K", tuple((m, 1.0) for m in candidate.members))]
        if t == "joint":
            return [Direction("K", tuple((_joint_part(j, "r"), 1.0) for j in candidate.members))]
        if t == "damper":
            return [Direction("C", ((candidate.part, 1.0),))]
        return []

    def _directions_of(self, cands: Sequence[Candidate]) -> list[Direction]:
        dirs: list[Direction] = []
        for c in cands:
            if c.type != "spires":
                dirs += self.directions(c)
        return dirs

    @staticmethod
    def variant_key(effects: Sequence[Candidate], values: Sequence[float] | None = None) -> tuple:
        key = []
        for k, c in enumerate(effects):
            if c.type == "joint":
                key += [("joint", j) for j in c.members]
            elif c.type == "spires":
                value = c.null if values is None else float(values[k])
                if abs(value - c.null) > 1e-12:
                    key += [("spires", x, round(value * 8) / 8) for x in c.members]
        return tuple(sorted(set(key)))

    def multipliers(self, space: Space, effects: Sequence[tuple[Candidate, float]]) -> tuple[dict[str, dict[str, float]], list[tuple[str, float]]]:
        """Part multipliers for the effects, and the lossy regions' ``(leaf, β)``."""
        v = space.variant
        mult: dict[str, dict[str, float]] = {"K": {}, "M": {}, "C": {}}
        lossy: list[tuple[str, float]] = []
        for c, value in effects:
            t = c.type
            if t == "stiffness":
                for l in self._member_leaves(c, v.K):
                    mult["K"][l] = mult["K"].get(l, v.defaults["K"].get(l, 1.0)) * value
            elif t == "mass":
                for l in self._member_leaves(c, v.M):
                    mult["M"][l] = mult["M"].get(l, v.defaults["M"].get(l, 1.0)) * value
            elif t in ("added_mass", "sensor_mass"):
                mult["M"][c.part] = mult["M"].get(c.part, 0.0) + value
            elif t == "bands":
                for m in c.members:
                    mult["K"][m] = mult["K"].get(m, 1.0) * value / c.null
            elif t == "joint":
                for j in c.members:
                    mult["K"][_joint_part(j, "r")] = value
            elif t == "damper":
                mult["C"][c.part] = mult["C"].get(c.part, 0.0) + value
            elif t == "region_damping":
                for l in self._member_leaves(c, v.K):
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
        return self.space(vkey, self._directions_of(directions_of if directions_of is not None else cands))

    def solve(self, effects: Sequence[tuple[Candidate, float]], alpha: float, beta: float, *, space: Space | None = None) -> tuple[Space, Undamped, np.ndarray, bool]:
        """Undamped Ritz modes of the model with ``effects``; returns the space, the modes, the
        damping matrix (space coordinates) and whether the damping is proportional."""
        structural = [(c, v) for c, v in effects if not c.changes_outputs_only]
        space = space or self.state_space(structural)
        mult, lossy = self.multipliers(space, structural)
        K, M, C = space.matrices(mult)
        D = self._damping_matrix(space, K, M, C, alpha, beta, lossy)
        res = resonators_of(structural)
        if res:
            K, M, D = self._bordered(space, K, M, D, res, alpha)
        # the undamped modes do not depend on the damping: a damping-only change re-uses them.
        # Keyed by the space itself (held, so never freed while cached): an id() key could be
        # reused by a new space allocated where an enriched-away one was freed
        key = (space, tuple(sorted(mult["K"].items())), tuple(sorted(mult["M"].items())), tuple((c.name, m, f) for c, m, f, _ in res))
        und = self._undamped.get(key)
        if und is None:
            und = undamped_modes(K, M)
            if len(self._undamped) > 64:
                self._undamped.clear()
            self._undamped[key] = und
        proportional = not mult["C"] and not lossy and not res
        self.n_evaluations += 1
        return space, und, D, proportional

    def _bordered(self, space: Space, K: np.ndarray, M: np.ndarray, D: np.ndarray,
                  res: Sequence[tuple[Candidate, float, float, float]], alpha: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The Ritz matrices with each resonator's DOF bordered on (see the module notes); its
        mass damped like every mass of the model (Rayleigh ``α m``), its spring by its own damper."""
        St = self._rows(space, "test")
        m0, n = K.shape[0], sum(3 if len(c.directions) == 3 else 1 for c, *_ in res)
        Kb, Mb, Db = (np.zeros((m0 + n, m0 + n)) for _ in range(3))
        Kb[:m0, :m0], Mb[:m0, :m0], Db[:m0, :m0] = K, M, D
        x = m0
        for c, mass, tuning, zeta in res:
            k = mass * (_TWO_PI * tuning) ** 2
            cd = 2.0 * zeta * math.sqrt(k * mass)
            for t in self._attachment_rows(space, c, St):
                for A, value in ((Kb, k), (Db, cd)):
                    A[:m0, :m0] += value * np.outer(t, t)
                    A[:m0, x] -= value * t
                    A[x, :m0] -= value * t
                    A[x, x] += value
                Mb[x, x] = mass
                Db[x, x] += alpha * mass
                x += 1
        return Kb, Mb, Db

    def _attachment_rows(self, space: Space, c: Candidate, St: np.ndarray) -> list[np.ndarray]:
        """The rows ``t`` of the basis a resonator couples to: its test DOF's, or for an
        isotropic one three orthogonal translations of its node — from the projected unit mass
        there, ``VᵀM_nV = Σ_a t_aᵀt_a`` (any orthonormal axes make the same isotropic resonator)."""
        if len(c.directions) != 3:
            return [St[self.test_dofs.index(c.attachment)]]
        w, U = np.linalg.eigh(space.part("M", self._unit(c)))
        top = np.argsort(w)[-3:]
        return [math.sqrt(max(float(w[i]), 0.0)) * U[:, i] for i in top]

    @staticmethod
    def _padded(rows: np.ndarray, size: int) -> np.ndarray:
        """``S V`` with zero columns for the resonators' DOFs (no test DOF or sensor sees them)."""
        extra = size - rows.shape[1]
        return rows if extra <= 0 else np.hstack([rows, np.zeros((rows.shape[0], extra))])

    def predict(self, effects: Sequence[tuple[Candidate, float]], alpha: float, beta: float, *, space: Space | None = None) -> Prediction:
        """The model's modes in the search band with the given effects and Rayleigh damping, as
        the test chain with the given faults would record them.

        A prediction is a pure function of the effects' values and α, β (in this engine's spaces):
        the last :data:`_MEMO` are kept and a repeated request (a fit's continuation and a screen
        re-visit points) is answered from them, counted as an evaluation all the same; enriching
        a space forgets them."""
        if space is not None:
            return self._predict(effects, alpha, beta, space=space)
        # the structure's modes are remembered without the test chain's faults, which only
        # change what the sensors record (a sensor's gain over its range: one structural solve)
        faults = [(c, v) for c, v in effects if c.changes_outputs_only]
        structural = [(c, v) for c, v in effects if not c.changes_outputs_only]
        axes = self.mapping_axes is not None and any(c.type == "sensor_axis" for c, _ in faults)
        key = (tuple((id(c), float(v)) for c, v in structural), float(alpha), float(beta), axes)
        hit = self._predictions.get(key)
        if hit is not None and all(a is c for a, (c, _) in zip(hit[1], structural)):
            self._predictions.move_to_end(key)
            self.n_evaluations += 1
            pred = hit[0]
        else:
            pred = self._predict(structural, alpha, beta, with_axes=axes)
            self._predictions[key] = (pred, tuple(c for c, _ in structural))  # the candidates held: their ids stay theirs
            if len(self._predictions) > _MEMO:
                self._predictions.popitem(last=False)
        if not faults:
            return pred
        return Prediction(pred.poles, pred.shapes, self._recorded(pred.outputs, pred.axes, faults), pred.undamped_frequency, pred.axes)

    def _predict(self, effects: Sequence[tuple[Candidate, float]], alpha: float, beta: float, *, space: Space | None = None,
                 with_axes: bool = False) -> Prediction:
        """:meth:`predict` solved afresh (``with_axes``: the sensors' other axes too, as a turned sensor needs them)."""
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
        size = und.Y.shape[0]
        St = self._padded(self._rows(space, "test"), size)
        shapes = St @ dm.shapes[:, keep]
        axes = None
        if self.mapping_out is not None:
            So = self._padded(self._rows(space, "out"), size)
            outs = So @ dm.shapes[:, keep]
            if self.mapping_axes is not None and (with_axes or any(c.type == "sensor_axis" for c, _ in effects)):
                Sa = self._padded(self._rows(space, "axes"), size)
                axes = (Sa @ dm.shapes[:, keep]).reshape(len(self.sensor_dofs), 3, keep.size)
        else:
            outs = np.zeros((0, keep.size), dtype=complex)
        outs = self._recorded(outs, axes, effects)
        return Prediction(dm.poles[keep], shapes, outs, np.abs(dm.poles[keep]) / _TWO_PI, axes)

    def _recorded(self, outs: np.ndarray, axes: np.ndarray | None, effects: Sequence[tuple[Candidate, float]]) -> np.ndarray:
        """The sensors' participation as a faulty test chain records it: the hammer's calibration
        scales every FRF, a sensor's gain or sign its own, a turned sensor records another axis."""
        faults = [(c, v) for c, v in effects if c.changes_outputs_only]
        if not faults or outs.shape[0] == 0:
            return outs
        outs = outs.copy()
        for c, v in faults:
            if c.type == "hammer_calibration":
                outs *= v
            elif c.type == "sensor_gain":
                outs[c.sensor] *= v
            elif c.type == "sensor_sign":
                outs[c.sensor] *= -1.0
            elif c.type == "sensor_axis":
                if axes is None:
                    raise InputError("the engine has no DOF mapping of the sensors' other axes", field="mapping")
                # the value is the signed axis the channel records (rows of ``axes``: +X, +Y, +Z);
                # where the sensor's channel along that axis is recorded too, the two swap: it
                # records the turned channel's declared axis, with the same sign (a swapped pair
                # of cables, or the sensor turned 180° about their bisector: the third axis's
                # sign, if it flips, is a sensor_sign of its own)
                a = int(round(v))
                k = c.sensor
                before = outs[k].copy()
                outs[k] = np.sign(a) * axes[k, abs(a) - 1]
                for j, d in enumerate(self.sensor_dofs):
                    if j != k and d.node == self.sensor_dofs[k].node and abs(d.axis) == abs(a):
                        outs[j] = np.sign(a) * before
        return outs

    def inertance(self, effects: Sequence[tuple[Candidate, float]], alpha: float, beta: float, frequency: np.ndarray, *, decay: float = 0.0) -> np.ndarray:
        """Model inertance at the sensors (outputs) × test DOFs (inputs), ``(n_out, n_in, n_f)``,
        at ``s = decay + iω`` (the exponential window's decay, 1/s, as the test FRFs were
        estimated), as the test chain with the given faults would record it."""
        if self.mapping_out is None:
            raise InputError("no sensor DOFs: the model FRFs need them", field="sensor_dofs")
        space, und, D, _ = self.solve(effects, alpha, beta)
        size = und.Y.shape[0]
        So = self._padded(self._rows(space, "out"), size)
        St = self._padded(self._rows(space, "test"), size)
        if any(c.type == "sensor_axis" for c, _ in effects) and self.mapping_axes is not None:
            Sa = self._padded(self._rows(space, "axes"), size).reshape(len(self.sensor_dofs), 3, -1)
            So = self._recorded(So, Sa, effects)
        else:
            So = self._recorded(So, None, [(c, v) for c, v in effects if c.type != "sensor_axis"])
        keep = np.flatnonzero(und.frequency <= max(4.0 * self.band_hz[1], 1.0))
        s = decay + 1j * _TWO_PI * np.asarray(frequency, dtype=float)
        return synthesize_inertance(und, D, So, St, s, keep)

    def _exact_modes(self, variant: Variant, mult: Mapping[str, Mapping[str, float]]) -> tuple[np.ndarray, np.ndarray]:
        """:func:`.reduced.exact_modes` of ``variant`` at ``mult``, the last few remembered — keyed
        by the variant itself (held) and the multipliers in their order (the order of a sparse
        sum): :meth:`enrich` solves again what :meth:`exact_check` solved just before."""
        key = (variant, tuple(mult.get("K", {}).items()), tuple(mult.get("M", {}).items()))
        hit = self._exact.get(key)
        if hit is None:
            hit = exact_modes(variant, mult, count=self.count)
            self._exact[key] = hit
            if len(self._exact) > 8:
                self._exact.popitem(last=False)
        return hit

    def exact_check(self, effects: Sequence[tuple[Candidate, float]]) -> float:
        """Largest relative difference of the band's undamped frequencies between the Ritz model
        and the sparse eigen-solution at the same parameters (a resonator, not in the sparse model,
        left out of both)."""
        structural = [(c, v) for c, v in effects if not c.changes_outputs_only and c.type not in RESONATOR_TYPES]
        space, und, _, _ = self.solve(structural, 0.0, 0.0)
        mult, _ = self.multipliers(space, structural)
        w2, _ = self._exact_modes(space.variant, mult)
        fe = np.sqrt(w2) / _TWO_PI
        fr = und.frequency[: fe.size]
        sel = (fe > 0.02) & (fe <= 1.3 * self.band_hz[1])
        return float(np.max(np.abs(fr[sel] - fe[sel]) / fe[sel])) if sel.any() else 0.0

    def left_out(self, d: int, f_max: float, f_ref: float) -> dict[str, np.ndarray]:
        """What a band's prediction leaves out of the nominal model's receptance for a unit force
        at test DOF ``d``: the residual flexibility of the modes above ``f_max`` (Hz) at the test
        DOFs and the sensors (``static_test``, ``static_out``) — the sparse model's undamped
        receptance ``(K₀ − ω²M₀)⁻¹`` at ``f_ref`` (Hz, between the modes) less the sum of its
        undamped modes up to ``f_max``, ``Σ ϕϕᵀ/(ω_r² − ω²)``: a constant in the band well below
        the modes it stands for — and the free rigid-body modes a prediction drops (ω_r = 0),
        whose receptance ``ϕϕᵀ/s²`` is not constant: their shapes at the test DOFs, the sensors
        and at ``d`` (``rigid_test``, ``rigid_out``, ``rigid_d``)."""
        import scipy.sparse.linalg as spla

        from ema.errors import NumericalError

        variant = self.variant(())
        test, out = self._selection(variant, "test"), self._selection(variant, "out")
        w2_ref = (_TWO_PI * float(f_ref)) ** 2
        x = spla.spsolve((variant.K0 - w2_ref * variant.M0).tocsc(), np.asarray(test[int(d)].todense()).ravel())
        w2 = np.asarray(variant.omega2, dtype=float)
        low = np.flatnonzero(w2 <= (_TWO_PI * float(f_max)) ** 2 * (1 + 1e-9))
        if low.size == w2.size:
            raise NumericalError(f"the variant's {w2.size} modes do not reach past {f_max:g} Hz: no residual flexibility above it")
        phi = np.asarray(variant.phi)
        ft, fo = np.asarray(test @ phi), np.asarray(out @ phi)
        weights = ft[int(d), low] / (w2[low] - w2_ref)
        rigid = np.flatnonzero(w2 < (_TWO_PI * RIGID_HZ) ** 2)
        return {"static_test": np.asarray(test @ x).ravel() - ft[:, low] @ weights, "static_out": np.asarray(out @ x).ravel() - fo[:, low] @ weights,
                "rigid_test": ft[:, rigid], "rigid_out": fo[:, rigid], "rigid_d": ft[int(d), rigid]}
