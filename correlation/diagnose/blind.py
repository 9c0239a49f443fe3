"""The blind suite's generator: campaigns with withheld truths, drawn from any structure's own
library, the truth sealed beside each test folder (the scorer, :mod:`.scoring`, is the only
module that opens it).

**Base campaign.** A suite is drawn for a base campaign file (default: the shipped lab campaign
of Rollo; any model with its campaign works): its nominal model, sensors, hammer points and
band. The candidates are the model's own library (:func:`.library.candidate_library`: declared
in the model file, or made from its parts), so that nothing here names a part of a structure.

**Kinds**, in blocks of 20 cases (case k depends on ``(seed, k)`` only):

- ``null`` (3): no effect — only a random distributed damping and noise;
- ``single`` (7): one structural effect of the library; 2 of the 7 at the level of a group or the
  whole structure (like parts changed alike: a material, a wire, a coating);
- ``double`` (3): two effects on different targets (half of the time one structural and one
  damping effect, as in the paper's lab test);
- ``test_fault`` (3): the structure is the nominal, the test chain is not — the hammer's
  calibration (every FRF × 0.71–0.95 or 1.05–1.4), one sensor's gain (the same), one sensor
  mounted reversed, or turned (it records another axis), or heavier than declared (+10–100 g);
- ``out_of_library`` (4): what no candidate is — ``dimension`` (a dimension of the model file
  changed by 2–20 %, from its ``[diagnosis.blind] dimensions``), ``resonator`` (a mass on a
  flexible stalk at a named point: an extra node), ``partial`` (the stiffness of half of one
  region's elements), ``material`` (the modulus of one material, wherever it is used; not a
  material that is all of one library target's elements — the springs' wire, the wheels'
  rubber —, whose modulus is that candidate's stiffness: a truth in the library).

**Sizes, from noticeable to large.** A structural effect's size is drawn as the gap it opens on
the most-affected model mode between three spectral lines and the band's top (a mode above the
band is seen by no FRF line): log-uniform 0.5–30 % (Table 1 of the
paper: Num./Exp. differ by up to 42 %), converted to a parameter value by bisection on a reduced
model; a damping effect changes the most-affected mode's damping ratio by 30–200 %, log-uniform
(at least 3 standard deviations of an identified damping ratio, a few % to 10 %), beyond what
the nominal's own Rayleigh damping reproduces: the diagnosis fits α, β in every model, so that
the gap is measured against the nominal at the α, β that fit the changed ratios best
(:func:`_unreproduced_damping`; a loss of parts that hold most of every mode's strain energy is
almost a larger β and cannot open that gap inside its prior, nor one past a mode overdamped out
of the band, nor a region's loss above a loss factor β ω of 1 at the band's top — a part that
strains little in the band's modes: it is redrawn); spires
change by ±½ or ±1 per end. The partial and material changes are sized the same way on a hidden
model (the region split, the material's elements a region of their own); a dimension's change
and a resonator's mass are drawn and kept when they open a gap of 0.5 % or more.

**Campaigns** (:func:`blind_campaign`): the base campaign lightened where the physics allows —
sampled at 12.8 × the band's top (at least 512 Hz), a 4 ms hammer pulse, 2 hits per DOF, the same
records and windows; noise drawn log-uniform (force 0.02–0.1 N rms, response 0.003–0.03 m/s² rms)
and the distributed damping drawn (α and β uniform over 1.9–4.8 and 0.76–1.67 × the base
campaign's: α 0.4–1.0 rad/s, β 5e-4–1.1e-3 s/rad for Rollo's lab campaign).

**Sealed truth.** :func:`simulate_case` writes the test folder (what the diagnosis may read), the
simulator's ``<folder>.truth.json`` beside it, and the case itself as ``<folder>.sealed.json``;
only the scorer (:func:`correlation.diagnose.scoring.score_case`) opens the sealed file.
"""

from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass, replace
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np

from ema.errors import InputError

__all__ = [
    "BlindCase",
    "KINDS",
    "OUT_OF_LIBRARY",
    "TEST_FAULTS",
    "Generator",
    "generator",
    "draw_case",
    "generate_cases",
    "blind_campaign",
    "simulate_case",
    "sealed_path_for",
    "read_sealed",
]

KINDS: tuple[str, ...] = ("null", "single", "double", "test_fault", "out_of_library")
#: Cases of each kind in a block of 20, and the group-level singles among them.
_BLOCK = {"null": 3, "single": 7, "double": 3, "test_fault": 3, "out_of_library": 4}
_GROUP_SINGLES = 2
#: Out-of-library truths.
OUT_OF_LIBRARY: Mapping[str, str] = {
    "dimension": "a dimension of the model file changed by 2–20 % (its [diagnosis.blind] dimensions)",
    "resonator": "a mass on a flexible stalk at a named point (an extra node)",
    "partial": "the stiffness of half of one region's elements",
    "material": "the modulus of one material, wherever it is used",
}
#: Faults of the test chain drawn, and the chain-fault type of the virtual test that makes each.
TEST_FAULTS: tuple[str, ...] = ("hammer_calibration", "sensor_gain", "sensor_sign", "sensor_axis", "sensor_mass")
#: Gap ranges of a library effect's size: most-affected mode's |Δf|/f, and Δζ/ζ.
STRUCTURAL_GAP = (0.005, 0.30)
DAMPING_GAP = (0.3, 2.0)
_DAMPING_TYPES = ("damper", "region_damping")
#: The distributed damping drawn, uniform, as multiples of the base campaign's α and β (the lab
#: campaign's localised losses are effects of its own; a blind case has them in α): Rollo's lab
#: campaign (α 0.21 rad/s, β 6.6e-4 s/rad) gives α 0.4–1.0 rad/s, β 5e-4–1.1e-3 s/rad.
_ALPHA = (0.4 / 0.21, 1.0 / 0.21)
_BETA = (5e-4 / 6.6e-4, 1.1e-3 / 6.6e-4)
#: A factor of the test chain: |log| log-uniform between these.
_FACTOR = (math.log(1.05), math.log(1.4))
#: UFF header date of re-written files (fixed, as the simulator's: same seed, same bytes).
_WRITTEN = __import__("datetime").datetime(2021, 3, 25, 12, 0, 0)


@dataclass(frozen=True)
class BlindCase:
    """One blind campaign, as drawn (the sealed truth).

    ``effects`` are the library effects as ``{"type", "target", "value", "level"}``; ``fault``
    a fault of the test chain (``{"type", "sensor", "value", ...}``; ``value`` is what the
    diagnosis' candidate of that type should find); ``ool`` the out-of-library truth
    (``{"type", "where": [regions], ...}``) or None.
    """

    suite_seed: int
    index: int
    kind: str
    effects: tuple[Mapping[str, Any], ...]
    ool: Mapping[str, Any] | None
    rayleigh: tuple[float, float]
    force_noise: float
    response_noise: float
    seed: int
    fault: Mapping[str, Any] | None = None
    base: str = ""

    @property
    def name(self) -> str:
        return f"blind_{self.suite_seed}_{self.index:03d}"

    def to_dict(self) -> dict[str, Any]:
        d = asdict(self)
        d["effects"] = [dict(e) for e in self.effects]
        d["ool"] = None if self.ool is None else dict(self.ool)
        d["fault"] = None if self.fault is None else dict(self.fault)
        return d


def _log_uniform(rng: np.random.Generator, lo: float, hi: float) -> float:
    return float(math.exp(rng.uniform(math.log(lo), math.log(hi))))


def _factor(rng: np.random.Generator) -> float:
    """A factor of the test chain: × 1.05–1.4 or its inverse."""
    f = math.exp(rng.uniform(*_FACTOR))
    return float(f if rng.uniform() < 0.5 else 1.0 / f)


class Generator:
    """The generator of a base campaign: its nominal model, library and reduced-model engines
    (the generator's own; the diagnosis never sees them)."""

    def __init__(self, campaign_path: str | Path | None = None) -> None:
        from correlation.compare.geometry import map_dofs
        from correlation.virtual.campaign import default_campaign_path, load_campaign

        from .engine import Engine
        from .library import candidate_library

        self.path = str(Path(campaign_path) if campaign_path is not None else default_campaign_path())
        self.campaign = load_campaign(self.path)
        c = self.campaign
        self.nominal = c.nominal
        self.sensors = [(s.point, s.mass) for s in c.sensors]
        self.band = (0.0, float(c.band[1]))
        self.candidates = candidate_library(self.nominal, test_faults=False, band_hz=self.band)
        self.gap_from_hz = 3.0 / float(c.acquisition.duration)
        self._map = lambda model: map_dofs(list(dict.fromkeys(list(c.hammer_dofs) + list(c.output_dofs))), model)
        self._engine_cls = Engine
        self.engine = Engine(self.nominal, self.candidates, sensors=self.sensors, mapping=self._map(self.nominal), test_dofs=c.hammer_dofs,
                             sensor_dofs=c.output_dofs, band_hz=self.band, cache={})

    def candidate(self, type_: str, target: str) -> Any:
        for c in self.candidates:
            if c.type == type_ and c.target == target:
                return c
        raise InputError(f"no candidate {type_}:{target}", field="effects")

    def hidden_engine(self, model: Any, candidates: Sequence[Any]) -> Any:
        c = self.campaign
        return self._engine_cls(model, candidates, sensors=self.sensors, mapping=self._map(model), test_dofs=c.hammer_dofs, sensor_dofs=c.output_dofs,
                                band_hz=self.band, cache={})

    # ------------------------------------------------------------------ sizes
    def gap(self, engine: Any, effects: Sequence[tuple[Any, float]], alpha: float, beta: float, damping: bool) -> float:
        """The gap ``effects`` open against the nominal model (both at α, β): the largest
        relative frequency change of a mode the test measures (:func:`_largest_gap`; |λ| does
        not depend on α, β under Rayleigh damping), or with ``damping`` the largest relative
        damping-ratio change that no Rayleigh α, β of the nominal reproduces
        (:func:`_unreproduced_damping`): the diagnosis fits α, β in every model, so that only
        that part of a damping effect is a gap it can resolve."""
        base = engine.predict([], alpha, beta)
        pred = engine.predict(list(effects), alpha, beta)
        span = (self.gap_from_hz, self.band[1])
        return _unreproduced_damping(base, pred, span) if damping else _largest_gap(base, pred, span, False)

    def value_for_gap(self, engine: Any, cand: Any, target: float, sign: int, alpha: float, beta: float) -> float | None:
        """Bisection in the candidate's log parameter for the value whose gap equals ``target``;
        None when the target is out of reach well inside the prior range (90 % of its log width)
        — for a damping effect also when it is reached only past a mode overdamped out of the
        span (:func:`_unreproduced_damping`: the bisection ends at that limit, below the
        target), and for a region's loss only below a loss factor β ω of 1 at the band's top."""
        damping = cand.type in _DAMPING_TYPES
        if cand.type in ("stiffness", "mass", "bands"):
            u0 = math.log(cand.null)
            u_end = math.log(cand.upper) if sign > 0 else math.log(cand.lower)
        elif cand.type == "joint":
            u0, u_end = math.log(cand.upper * 30), math.log(cand.lower)
        else:  # added mass, dampers, lossy regions: from almost nothing upwards
            u0, u_end = math.log(cand.lower * 1e-3), math.log(cand.upper)
        inner = 0.1 * (math.log(cand.upper) - math.log(cand.lower))
        u_far = u_end - inner if u_end > u0 else u_end + inner
        if self.gap(engine, [(cand, math.exp(u_far))], alpha, beta, damping) < target:
            return None
        lo, hi = u0, u_far
        for _ in range(40):
            mid = 0.5 * (lo + hi)
            if self.gap(engine, [(cand, math.exp(mid))], alpha, beta, damping) < target:
                lo = mid
            else:
                hi = mid
            if abs(hi - lo) < 1e-4:
                break
        value = math.exp(0.5 * (lo + hi))
        if damping and not abs(self.gap(engine, [(cand, value)], alpha, beta, damping) / target - 1.0) < 0.01:
            return None
        if cand.type == "region_damping" and value * 2.0 * math.pi * self.band[1] > 1.0:
            # a loss factor β ω above 1 at the band's top is no material's (the region's damping
            # force would exceed its elastic force; elastomers reach ≈ 1, metals ≈ 1e-3–1e-2)
            return None
        return value

    # ---------------------------------------------------------------- drawing
    def draw_effect(self, rng: np.random.Generator, alpha: float, beta: float, *, types: Sequence[str] | None = None, levels: Sequence[str] | None = None,
                    avoid: Sequence[str] = ()) -> dict[str, Any]:
        """A random library effect whose gap is drawn in the noticeable-to-large range (a
        candidate that cannot open the drawn gap inside its prior range is replaced by another
        draw)."""
        pool0 = [c for c in self.candidates if c.name not in avoid and (levels is None or c.level in levels)]
        kinds = sorted({c.type for c in pool0 if types is None or c.type in types})
        for _ in range(200):
            kind = str(rng.choice(kinds))
            pool = [c for c in pool0 if c.type == kind]
            cand = pool[int(rng.integers(len(pool)))]
            if cand.type == "spires":
                value = cand.null + float(rng.choice([-1.0, -0.5, 0.5, 1.0]))
                if value in cand.grid:
                    return {"type": cand.type, "target": cand.target, "value": value, "level": cand.level}
                continue
            sign = 1 if rng.uniform() < 0.5 else -1
            if cand.type in ("joint", "added_mass") or cand.type in _DAMPING_TYPES:
                sign = 1
            target = _log_uniform(rng, *(DAMPING_GAP if cand.type in _DAMPING_TYPES else STRUCTURAL_GAP))
            value = self.value_for_gap(self.engine, cand, target, sign, alpha, beta)
            if value is not None:
                return {"type": cand.type, "target": cand.target, "value": float(value), "gap": float(target), "level": cand.level}
        raise InputError("could not draw an effect of noticeable size", field="effects")  # pragma: no cover

    def draw_fault(self, rng: np.random.Generator) -> dict[str, Any]:
        """A fault of the test chain; ``value`` is what the diagnosis' candidate should find."""
        kind = str(rng.choice(TEST_FAULTS))
        n = len(self.campaign.sensors)
        k = int(rng.integers(n))
        if kind == "hammer_calibration":
            f = _factor(rng)  # every FRF × f: the force recorded × 1/f
            return {"type": kind, "sensor": None, "value": f, "chain": {"type": kind, "factor": 1.0 / f}}
        name = self.campaign.sensors[k].name
        if kind == "sensor_gain":
            f = _factor(rng)
            return {"type": kind, "sensor": k, "value": f, "chain": {"type": kind, "sensor": name, "factor": f}}
        if kind == "sensor_sign":
            return {"type": kind, "sensor": k, "value": -1.0, "chain": {"type": kind, "sensor": name}}
        if kind == "sensor_axis":
            declared = abs(self.campaign.sensors[k].axis)  # the sensor's own axis (a campaign may record all three)
            axis = int(rng.choice([a for a in (1, 2, 3) if a != declared]))
            return {"type": kind, "sensor": k, "value": float(axis), "chain": {"type": kind, "sensor": name, "axis": axis}}
        extra = _log_uniform(rng, 0.01, 0.1)
        s = self.campaign.sensors[k]
        return {"type": kind, "sensor": k, "point": s.point, "value": extra, "chain": {"type": kind, "sensor": name, "mass": s.mass + extra}}

    def draw_ool(self, rng: np.random.Generator, alpha: float, beta: float) -> dict[str, Any]:
        """An out-of-library truth (see the module notes), with the regions it acts on (``where``)."""
        kinds = [k for k in OUT_OF_LIBRARY if k != "dimension" or self.dimensions()]
        for _ in range(20):
            kind = str(rng.choice(kinds))
            out = getattr(self, f"_draw_{kind}")(rng, alpha, beta)
            if out is not None:
                return out
        raise InputError("could not draw an out-of-library truth of noticeable size", field="ool")  # pragma: no cover

    def dimensions(self) -> tuple[str, ...]:
        table = getattr(self.nominal, "tables", {}).get("diagnosis", {}).get("blind", {})
        return tuple(str(x) for x in table.get("dimensions", ()))

    def _draw_dimension(self, rng: np.random.Generator, alpha: float, beta: float) -> dict[str, Any] | None:
        name = str(rng.choice(self.dimensions()))
        rel = _log_uniform(rng, 0.02, 0.2) * (1 if rng.uniform() < 0.5 else -1)
        value = float(self.nominal.parameters[name]) * (1.0 + rel)
        model = _with_overrides(self.nominal, {name: value})
        where = _changed_regions(self.nominal, model)
        if not where:
            return None
        g = _model_gap(self, model, alpha, beta)
        if g < STRUCTURAL_GAP[0]:
            return None
        return {"type": "dimension", "parameter": name, "value": value, "relative": rel, "where": where, "gap": g}

    def _draw_resonator(self, rng: np.random.Generator, alpha: float, beta: float) -> dict[str, Any] | None:
        points = sorted(self.nominal.points)
        point = str(rng.choice(points))
        total = _structure_mass(self.nominal)
        mass = _log_uniform(rng, 0.005, 0.03) * total
        lo = max(2.0 * self.gap_from_hz, 0.05 * self.band[1])
        f = _log_uniform(rng, lo, 0.9 * self.band[1])
        model = _with_resonator(self.nominal, point, mass, f)
        g = _model_gap(self, model, alpha, beta)
        if g < STRUCTURAL_GAP[0]:
            return None
        return {"type": "resonator", "point": point, "mass": mass, "frequency_hz": f, "where": _regions_at(self.nominal, point), "gap": g}

    def _draw_partial(self, rng: np.random.Generator, alpha: float, beta: float) -> dict[str, Any] | None:
        s = self.nominal.structure
        counts = {r: sum(1 for b in s.beams if b.region == r) for r in {b.region for b in s.beams}}
        regions = sorted(r for r, n in counts.items() if n >= 4)
        if not regions:
            return None
        region = str(rng.choice(regions))
        half = int(rng.integers(2))
        model = _split_region(self.nominal, region, half)
        return self._sized_region(rng, model, "partial", alpha, beta, {"region": region, "half": half, "where": [region]})

    def _draw_material(self, rng: np.random.Generator, alpha: float, beta: float) -> dict[str, Any] | None:
        mats = sorted({_material_name(b.material) for b in self.nominal.structure.beams})
        name = str(rng.choice(mats))
        beams = self.nominal.structure.beams
        where = sorted({b.region for b in beams if _material_name(b.material) == name})
        if self._in_library(where) and all(_material_name(b.material) == name for b in beams if b.region in where):
            # the material is all of some library target's elements (the springs' wire is all
            # springs): its modulus is that candidate's stiffness, a truth in the library
            return None
        model = _material_region(self.nominal, name)
        return self._sized_region(rng, model, "material", alpha, beta, {"material": name, "where": where})

    def _in_library(self, regions: Sequence[str]) -> bool:
        """Whether a stiffness candidate of the library acts on exactly these (leaf) regions."""
        s = self.nominal.structure
        leaves = set(regions)
        return any(c.type == "stiffness" and set(s.expand_region(c.target)) == leaves for c in self.candidates)

    def _sized_region(self, rng: np.random.Generator, model: Any, kind: str, alpha: float, beta: float, info: dict[str, Any]) -> dict[str, Any] | None:
        cand = _ool_part_candidate()
        engine = self.hidden_engine(model, [cand])
        sign = 1 if rng.uniform() < 0.5 else -1
        target = _log_uniform(rng, *STRUCTURAL_GAP)
        value = self.value_for_gap(engine, cand, target, sign, alpha, beta)
        if value is None:
            return None
        return {"type": kind, "scale": float(value), "gap": float(target), **info}

    def ool_model(self, ool: Mapping[str, Any]) -> tuple[Any, list[Any]]:
        """The nominal model changed by an out-of-library truth, and effects to apply on top."""
        from correlation.virtual.effects import StiffnessScale

        kind = ool["type"]
        if kind == "dimension":
            return _with_overrides(self.nominal, {ool["parameter"]: float(ool["value"])}), []
        if kind == "resonator":
            return _with_resonator(self.nominal, ool["point"], float(ool["mass"]), float(ool["frequency_hz"])), []
        if kind == "partial":
            return _split_region(self.nominal, ool["region"], int(ool["half"])), [StiffnessScale(_OOL_REGION, float(ool["scale"]))]
        return _material_region(self.nominal, ool["material"]), [StiffnessScale(_OOL_REGION, float(ool["scale"]))]

    def ool_truth(self, ool: Mapping[str, Any]) -> tuple[Any, list[tuple[Any, float]]]:
        """The out-of-library truth as a reduced-model engine evaluates it: the changed model
        (:meth:`ool_model`) and, for a part's stiffness (a half region, a material), the
        stiffness candidate of that part at its value — the same route as the one that sized it
        (:meth:`_sized_region`), for the scorer to predict the truth's own modes."""
        model, extra = self.ool_model(ool)
        return model, ([(_ool_part_candidate(), float(ool["scale"]))] if extra else [])

    def draw_case(self, seed: int, index: int, kind: str | None = None) -> BlindCase:
        """Case ``index`` of suite ``seed`` (a pure function of both and the base campaign);
        ``kind`` forces the kind (otherwise it follows a shuffled block of 20 of :data:`KINDS`)."""
        rng = np.random.default_rng([int(seed), int(index), 7])
        block = [k for k in KINDS for _ in range(_BLOCK[k])]
        order = np.random.default_rng([int(seed), int(index // 20), 11]).permutation(len(block))
        drawn = block[int(order[index % 20])]
        group_single = drawn == "single" and sum(1 for j in order[: index % 20 + 1] if block[int(j)] == "single") <= _GROUP_SINGLES
        if kind is None:
            kind = drawn
        elif kind not in KINDS:
            raise InputError(f"kind must be one of {', '.join(KINDS)}; got {kind!r}", field="kind")
        a0, b0 = self.campaign.rayleigh
        alpha = float(rng.uniform(_ALPHA[0] * a0, _ALPHA[1] * a0))
        beta = float(rng.uniform(_BETA[0] * b0, _BETA[1] * b0))
        effects: list[dict[str, Any]] = []
        ool = fault = None
        if kind == "single":
            levels = ("group", "structure") if group_single else ("region", "point")
            effects.append(self.draw_effect(rng, alpha, beta, levels=levels))
        elif kind == "double":
            first = self.draw_effect(rng, alpha, beta, types=["stiffness", "mass", "joint", "spires", "added_mass", "bands"])
            second_types = list(_DAMPING_TYPES) if rng.uniform() < 0.5 else None
            avoid = [f"{first['type']}:{first['target']}"]
            second = self.draw_effect(rng, alpha, beta, types=second_types, avoid=avoid)
            while second["target"] == first["target"]:
                second = self.draw_effect(rng, alpha, beta, types=second_types, avoid=avoid)
            effects += [first, second]
        elif kind == "test_fault":
            fault = self.draw_fault(rng)
        elif kind == "out_of_library":
            ool = self.draw_ool(rng, alpha, beta)
        return BlindCase(int(seed), int(index), kind, tuple(effects), ool, (alpha, beta), _log_uniform(rng, 0.02, 0.1), _log_uniform(rng, 0.003, 0.03),
                         int(rng.integers(1, 2**31 - 1)), fault, self.path)

    def campaign_of(self, case: BlindCase) -> Any:
        """The :class:`~correlation.virtual.campaign.Campaign` of a case (the base campaign,
        lightened, with the case's truth)."""
        from correlation.virtual.campaign import chain_fault_from_entry

        base = self.campaign
        effects = []
        for e in case.effects:
            effects += self.candidate(e["type"], e["target"]).effects(float(e["value"]))
        nominal = base.nominal
        if case.ool is not None:
            nominal, extra = self.ool_model(case.ool)
            effects += extra
        chain = ()
        if case.fault is not None:
            chain = (chain_fault_from_entry(case.fault["chain"], base.sensors, file=base.file, record="blind fault"),)
        rate = max(512.0, 12.8 * float(base.band[1]))
        acq = replace(base.acquisition, sampling_rate=rate, force_noise=case.force_noise, response_noise=case.response_noise)
        return replace(
            base, name=case.name, description=f"blind case {case.index} of suite {case.suite_seed}", effects=tuple(effects), rayleigh=tuple(case.rayleigh),
            acquisition=acq, excitation=replace(base.excitation, hits=2, pulse_width=0.004), faults=(), seed=int(case.seed), nominal=nominal,
            chain_faults=chain,
        )


#: The region name of an out-of-library part (a half region, a material's elements).
_OOL_REGION = "ool:part"
_GENERATORS: dict[str, Generator] = {}


def _ool_part_candidate() -> Any:
    """The stiffness of the out-of-library part (:data:`_OOL_REGION`) as a candidate: how the
    generator sizes a part's change and the scorer predicts it."""
    from .library import Candidate

    return Candidate("stiffness", _OOL_REGION, 0.3, 3.0, "", 1.0, level="region")


def generator(campaign_path: str | Path | None = None) -> Generator:
    """The (cached) generator of a base campaign file (default: the shipped lab campaign)."""
    from correlation.virtual.campaign import default_campaign_path

    key = str(Path(campaign_path) if campaign_path is not None else default_campaign_path())
    if key not in _GENERATORS:
        _GENERATORS[key] = Generator(key)
    return _GENERATORS[key]


def _largest_gap(base: Any, pred: Any, span_hz: tuple[float, float], damping: bool) -> float:
    """The largest relative change (frequency, or damping ratio) of a nominal mode inside the
    span the test measures — from three spectral lines to the band's top: a mode above the band
    is computed by the reduced model but no FRF line sees it — against its nearest changed mode."""
    f0, z0 = base.frequency, base.damping
    f, z = pred.frequency, pred.damping
    out = 0.0
    if f.size == 0:
        return out
    for i in np.flatnonzero((f0 >= span_hz[0]) & (f0 <= span_hz[1])):
        j = int(np.argmin(np.abs(f - f0[i]) / f0[i]))
        out = max(out, abs(z[j] - z0[i]) / z0[i] if damping else abs(f[j] - f0[i]) / f0[i])
    return out


def _unreproduced_damping(base: Any, pred: Any, span_hz: tuple[float, float]) -> float:
    """The largest relative damping-ratio change of a nominal mode inside the span the test
    measures (:func:`_largest_gap`'s modes, each against its nearest changed mode) that the
    nominal's own Rayleigh damping cannot reproduce: ``|ζ − ζ_R|/ζ_R`` with ``ζ_R = α/(2ω) + βω/2``
    (ω the nominal's undamped frequencies, rad/s: exact for Rayleigh damping) for the α, β ≥ 0
    that fit the changed ratios ζ best in relative least squares over the span's modes — the
    diagnosis' own α, β fit (:func:`~.fit.rayleigh_solve`), with the identified damping's
    uncertainty, a fraction of ζ, as the weight, and without the fits' prior bounds (a gap that
    only the bound of β opened would measure the prior, not the structure). A stiffness-proportional damping of the whole
    structure is a change of β, no gap; one of a region raises the modes that strain it
    against the others. Infinite when the changed model has fewer modes in the span (one
    overdamped out of it). With fewer than two modes in the span, the change at the same α, β."""
    from .fit import rayleigh_design, rayleigh_solve

    f0 = base.frequency
    idx = np.flatnonzero((f0 >= span_hz[0]) & (f0 <= span_hz[1]))
    if idx.size < 2 or pred.frequency.size == 0:
        return _largest_gap(base, pred, span_hz, True)
    j = np.array([int(np.argmin(np.abs(pred.frequency - f0[i]) / f0[i])) for i in idx])
    f = pred.frequency
    if np.count_nonzero((f >= span_hz[0]) & (f <= span_hz[1])) < idx.size:
        # a mode the test measures overdamped out of the changed model (ζ ≥ 1): no gap of a
        # size the test identifies — too large (the generator's bisection stops below it)
        return math.inf
    zeta = np.asarray(pred.damping)[j]
    omega = 2.0 * math.pi * np.asarray(base.undamped_frequency)[idx]
    alpha, beta = rayleigh_solve(rayleigh_design(omega, zeta), np.ones(idx.size), bounded=False)
    z_r = alpha / (2.0 * omega) + beta * omega / 2.0
    return float(np.max(np.abs(zeta - z_r) / z_r))


def _model_gap(gen: Generator, model: Any, alpha: float, beta: float) -> float:
    """The largest relative frequency change of a changed model's modes against the nominal's
    (each nominal mode the test measures against its nearest, :func:`_largest_gap`)."""
    from .library import Candidate

    engine = gen.hidden_engine(model, [Candidate("stiffness", "structure", 0.3, 3.0, "", 1.0, members=tuple(sorted({b.region for b in model.structure.beams})))])
    return _largest_gap(gen.engine.predict([], alpha, beta), engine.predict([], alpha, beta), (gen.gap_from_hz, gen.band[1]), False)


def _structure_mass(model: Any) -> float:
    M = model.assemble().mass()
    # the rigid translation along x of every node: uᵀ M u (kg)
    u = np.zeros(M.shape[0])
    u[0::6] = 1.0
    return float(u @ (M @ u))


def _with_overrides(model: Any, overrides: Mapping[str, float]) -> Any:
    from correlation.fe.model import load_model

    return load_model(model.file, config=model.config, overrides=dict(overrides))


def _changed_regions(a: Any, b: Any) -> list[str]:
    """Regions whose elements (sections, materials, coordinates of their nodes) differ."""
    sa, sb = a.structure, b.structure
    out = set()
    for ba, bb in zip(sa.beams, sb.beams):
        ca = sa.coords[[sa.index[n] for n in ba.nodes]]
        cb = sb.coords[[sb.index[n] for n in bb.nodes]] if all(n in sb.index for n in bb.nodes) else None
        if ba.section != bb.section or ba.material != bb.material or cb is None or not np.allclose(ca, cb, atol=1e-9):
            out.add(ba.region)
    if len(sa.beams) != len(sb.beams):
        out |= {x.region for x in sb.beams[len(sa.beams):]}
    return sorted(out)


def _regions_at(model: Any, point: str) -> list[str]:
    node = int(model.points[point].node)
    s = model.structure
    return sorted({b.region for b in s.beams if node in b.nodes} | {m.region for m in s.masses if m.node == node})


def _with_resonator(model: Any, point: str, mass: float, frequency: float, axes: tuple[int, ...] = (1, 2, 3)) -> Any:
    """``model`` with a mass on a flexible stalk at ``point``: a new node at the point, the mass
    on it (with the rotary inertia of a 1 cm-radius body, so that the mass matrix stays
    positive definite), translational springs to the point tuned to ``frequency`` (Hz) on a
    rigid base along ``axes`` (default all three; the others left free), the rotations held by
    stiff springs."""
    from correlation.fe.assembly import LumpedMass, Spring

    from ema import DOF

    s = model.structure
    node = int(model.points[point].node)
    new = int(s.node_ids.max()) + 1
    coords = np.vstack([s.coords, s.coords[s.index[node]]])
    k = mass * (2 * math.pi * frequency) ** 2
    springs = tuple(Spring(DOF(new, d), DOF(node, d), k, region="ool:resonator", name=f"resonator:{d}") for d in axes)
    # the translations not on ``axes`` left free (a spring 10⁻⁴ as stiff: below every band)
    springs += tuple(Spring(DOF(new, d), DOF(node, d), 1e-4 * k, region="ool:resonator", name=f"resonator:{d}") for d in (1, 2, 3) if d not in axes)
    # the rotations of the new node held by stiff springs to the point (a point mass has no inertia)
    springs += tuple(Spring(DOF(new, d), DOF(node, d), 1e6, region="ool:resonator", name=f"resonator:{d}") for d in (4, 5, 6))
    structure = replace(s, node_ids=np.append(s.node_ids, new), coords=coords, springs=s.springs + springs,
                        masses=s.masses + (LumpedMass(new, mass, (mass * 1e-4,) * 3, region="ool:resonator", name="resonator"),))
    return replace(model, structure=structure)


def _split_region(model: Any, region: str, half: int) -> Any:
    """``model`` with one half of ``region``'s beam elements (split at the median along the
    region's longest extent) a part of its own (:func:`_with_part`)."""
    s = model.structure
    idx = [k for k, b in enumerate(s.beams) if b.region == region]
    mids = np.array([s.coords[[s.index[n] for n in s.beams[k].nodes]].mean(axis=0) for k in idx])
    axis = int(np.argmax(mids.max(axis=0) - mids.min(axis=0)))
    cut = float(np.median(mids[:, axis]))
    return _with_part(model, {k for k, m in zip(idx, mids) if (m[axis] > cut) == bool(half)})


def _material_name(material: Any) -> str:
    return str(material.name).split(" (")[0]


def _material_region(model: Any, name: str) -> Any:
    """``model`` with every beam of material ``name`` a part of its own (:func:`_with_part`)."""
    return _with_part(model, {k for k, b in enumerate(model.structure.beams) if _material_name(b.material) == name})


def _with_part(model: Any, chosen: set[int]) -> Any:
    """``model`` with the beams ``chosen`` (indices) moved out of their regions: each region r
    they came from becomes a group of ``r:rest`` and ``r:part`` (so that the library's effects on
    r, and on every group holding r, act as before), and the group :data:`_OOL_REGION` holds
    every ``r:part`` (the hidden change acts on it)."""
    s = model.structure
    moved = {s.beams[k].region for k in chosen}
    beams = []
    for k, b in enumerate(s.beams):
        if b.region in moved:
            b = replace(b, region=f"{b.region}:{'part' if k in chosen else 'rest'}")
        beams.append(b)
    present = {b.region for b in beams}
    groups = dict(s.groups)
    for r in moved:
        groups[r] = tuple(x for x in (f"{r}:rest", f"{r}:part") if x in present)
    groups[_OOL_REGION] = tuple(f"{r}:part" for r in sorted(moved))
    return replace(model, structure=replace(s, beams=tuple(beams), groups=groups))


def draw_case(seed: int, index: int, kind: str | None = None, *, campaign: str | Path | None = None) -> BlindCase:
    """Case ``index`` of suite ``seed`` of a base campaign (default: the shipped lab campaign)."""
    return generator(campaign).draw_case(seed, index, kind)


def generate_cases(n: int, seed: int = 0, *, campaign: str | Path | None = None) -> list[BlindCase]:
    """``n`` blind cases of suite ``seed``; case k depends on ``(seed, k)`` only."""
    if n < 1:
        raise InputError(f"n must be >= 1; got {n}", field="n")
    return [draw_case(seed, k, campaign=campaign) for k in range(n)]


def blind_campaign(case: BlindCase) -> Any:
    """The campaign of a case (its base campaign, lightened, with the case's truth)."""
    return generator(case.base or None).campaign_of(case)


def sealed_path_for(folder: str | Path) -> Path:
    folder = Path(folder)
    return folder.parent / f"{folder.name}.sealed.json"


def simulate_case(case: BlindCase, folder: str | Path) -> Path:
    """Simulate a case into ``folder`` (test files only) and seal its truth beside it."""
    from correlation.virtual.simulate import simulate_campaign

    folder = Path(folder)
    simulate_campaign(blind_campaign(case), folder, progress=False)
    sealed_path_for(folder).write_text(json.dumps(case.to_dict(), indent=1, sort_keys=True) + "\n")
    return folder


def read_sealed(folder: str | Path) -> BlindCase:
    """The sealed truth of a simulated case (for the scorer only)."""
    d = json.loads(sealed_path_for(folder).read_text())
    return BlindCase(int(d["suite_seed"]), int(d["index"]), str(d["kind"]), tuple(d["effects"]), d["ool"], tuple(d["rayleigh"]),
                     float(d["force_noise"]), float(d["response_noise"]), int(d["seed"]), d.get("fault"), str(d.get("base", "")))
