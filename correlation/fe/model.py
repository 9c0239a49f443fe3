"""The validating loader of FE model files (``data/models/*.toml`` or ``.json``).

A model file is data: parameters (numbers or arithmetic expressions of earlier parameters),
materials, sections, nodes, beams, helical springs and their attachments, rigid links, lumped
masses, named points, region groups, named configurations (boundary conditions, suspension,
dampers) and, where the structure has one, what its vibration-absorber study needs (``[absorber]``:
:class:`AbsorberDeclaration`). Entries with ``sides = ["left", "right"]`` are templates: they are expanded once per side,
with ``{side}`` replaced in every string and the variables of ``[sides.<side>]`` available to the
expressions. See ``docs/model.md`` for the format and the Rollo model's assumptions.

:func:`load_model` returns an :class:`FEModel`: a frozen object with the :class:`Structure`, the
named points and springs, and the helpers the later stages use (:meth:`FEModel.assemble`,
:meth:`FEModel.with_inactive_spires`, :meth:`FEModel.modes`).
"""

from __future__ import annotations

import json
import math
import tomllib
from dataclasses import dataclass, field, replace
from pathlib import Path
from types import MappingProxyType
from typing import Any, Iterable, Mapping, Sequence

import numpy as np

from ema.dof import DOF
from ema.errors import InputError, ModelError
from ema.resources import data_path

from .assembly import Assembly, Beam, Damper, LumpedMass, RigidLink, Spring, Structure, assemble
from .eigen import Modes, solve_modes
from .elements import Material, Section, circular, hollow_circular, rectangular
from .expressions import evaluate
from .spring import Attachment, HelicalSpring, mesh_attachment, mesh_spring, spring_links

__all__ = [
    "FEModel",
    "Point",
    "SpringInfo",
    "AbsorberDeclaration",
    "load_model",
    "read_absorber_declaration",
    "read_overrides",
    "declared_file",
    "default_model_path",
    "declared_configuration",
]


def default_model_path() -> Path:
    """The shipped Rollo model file."""
    return data_path("models", "rollo.toml")


@dataclass(frozen=True)
class Point:
    """A named point: a node and its coordinates (m)."""

    name: str
    node: int
    coords: tuple[float, float, float]
    description: str = ""

    def dofs(self, directions: Iterable[int] = (1, 2, 3)) -> tuple[DOF, ...]:
        return tuple(DOF(self.node, d) for d in directions)


@dataclass(frozen=True)
class SpringInfo:
    """A meshed helical spring: its definition, its nodes and the two masters of its locked spires."""

    spring: HelicalSpring
    region: str
    node_ids: tuple[int, ...]
    base_master: int
    top_master: int

    def links(self, n_inactive: float | None = None) -> tuple[RigidLink, RigidLink]:
        spring = self.spring if n_inactive is None else self.spring.with_inactive(n_inactive)
        return spring_links(spring, np.asarray(self.node_ids), base_master=self.base_master, top_master=self.top_master, region=self.region)


@dataclass(frozen=True)
class AbsorberDeclaration:
    """What the vibration-absorber study (:mod:`correlation.absorber`) needs of a structure: the
    model file's ``[absorber]`` table.

    Attributes
    ----------
    configuration
        The configuration the structure is in service in (Rollo: ``walking``).
    target, target_direction
        The point whose vibration the absorber is to reduce and the direction (1–3: +X, +Y, +Z;
        the absorber sits there and acts along it).
    excitation, excitation_direction
        The points the service forces act at, by group (for a walking robot: by foot, the names
        its mission's steps use), and their direction (1–3).
    contact_region
        The damper region of ``configuration`` whose coefficient the study calibrates on the
        target mode's damping (every damper of the region has the same coefficient in the file).
    target_zeta
        The damping ratio of the target mode measured in service (the evidence the contact
        dampers are calibrated on); None: the file's contact coefficient is kept.
    reference_mass
        The mass (kg) an absorber's mass fraction refers to; None: the model's own mass.
    mission
        The service manoeuvre (for a walking robot: its steps), None if the file gives none:
        ``steps`` (a tuple of ``(group, length m)``) and optionally ``slot``, ``delay``, ``ramp``,
        ``hold`` (s), as :class:`correlation.absorber.walking.Mission` takes them.
    reference
        The published absorber the file cites (``[absorber.reference]``, as written; read by
        :func:`correlation.absorber.reference.read_reference`), None if it cites none.
    damping
        The structure's distributed (stiffness-proportional) damping in service: ``{ beta }``
        (s/rad), or the measured modes a Rayleigh fit gives it from (``{ table, weights, exclude
        }``: a damping table as ``modalcorr fit-rayleigh`` reads it, its path resolved against
        the model file, ``"none"``/``"relative"`` weights, the mode numbers left out;
        :func:`correlation.absorber.statespace.declared_rayleigh`), None: none declared.
    limits
        What a modification may do (``limits = { mass_fraction, cog_rise, stroke }``: the added
        mass over the reference mass, the centre of gravity's rise in m, the absorber's stroke in
        m; :func:`correlation.absorber.design.check_constraints`); a limit not given is not judged.
    """

    configuration: str
    target: str
    target_direction: int
    excitation: Mapping[str, tuple[str, ...]]
    excitation_direction: int
    contact_region: str
    target_zeta: float | None = None
    reference_mass: float | None = None
    mission: Mapping[str, Any] | None = None
    reference: Mapping[str, Any] | None = None
    damping: Mapping[str, Any] | None = None
    limits: Mapping[str, float] | None = None

    @property
    def excitation_points(self) -> tuple[str, ...]:
        """Every excitation point, group by group in the file's order."""
        return tuple(p for points in self.excitation.values() for p in points)


@dataclass(frozen=True)
class FEModel:
    """An FE model loaded from a file, in one configuration.

    Attributes
    ----------
    name, file, config
        Model name, source file, configuration (one of the file's ``[configurations]``).
    structure
        Nodes and elements, boundary conditions and suspension included.
    points
        Named points (head, accelerometers, hammer points, wheel centres …).
    springs
        Helical springs by name.
    parameters
        Every parameter's final value.
    description
        Settings of the mode describer (see :meth:`describe`).
    absorber
        What the absorber study needs (the file's ``[absorber]`` table), None if it declares none.
    tables
        The file's top-level tables the FE loader does not read, as written (the gap
        diagnosis' ``[diagnosis]`` library is one).
    """

    name: str
    file: str
    config: str
    structure: Structure
    points: Mapping[str, Point]
    springs: Mapping[str, SpringInfo]
    parameters: Mapping[str, float]
    description: Mapping[str, Any] = field(default_factory=dict)
    other_links: tuple[RigidLink, ...] = ()
    absorber: AbsorberDeclaration | None = None
    tables: Mapping[str, Any] = field(default_factory=dict)

    def assemble(self) -> Assembly:
        """Global matrices by region and the constraint transformation."""
        return assemble(self.structure)

    def with_inactive_spires(self, n_inactive: float, springs: Sequence[str] | None = None) -> "FEModel":
        """A copy with ``n_inactive`` locked spires per end in the named springs (default: all).

        Only the named springs' two rigid links change, in place among the structure's current
        links (``Assembly.with_structure`` then rebuilds ``T`` alone): every other link stays as
        it is — a joint already made flexible (its link re-pointed to a node of its own,
        :func:`correlation.virtual.effects.apply_effects`) stays flexible.
        """
        names = list(self.springs) if springs is None else list(springs)
        for name in names:
            if name not in self.springs:
                raise InputError(f"no spring {name!r}; known: {', '.join(self.springs)}", field="springs")
        new = {}
        replaced: dict[str, RigidLink] = {}
        for name, info in self.springs.items():
            if name in names:
                info = replace(info, spring=info.spring.with_inactive(n_inactive))
                replaced.update((link.name, link) for link in info.links())
            new[name] = info
        links = tuple(replaced.pop(link.name, link) for link in self.structure.rigid_links)
        if replaced:  # a spring whose links the structure does not hold (never, for a loaded model)
            raise InputError(f"the structure holds no rigid link {', '.join(sorted(replaced))!r} to replace", field="springs")
        return replace(self, structure=self.structure.with_rigid_links(links), springs=MappingProxyType(new))

    def with_elements(self, **elements) -> "FEModel":
        """A copy with lumped masses, springs, dampers or fixed DOFs added (see ``Structure.with_elements``)."""
        return replace(self, structure=self.structure.with_elements(**elements))

    def point(self, name: str) -> Point:
        try:
            return self.points[name]
        except KeyError:
            raise InputError(f"no point {name!r}; known: {', '.join(sorted(self.points))}", field="point") from None

    def describe(self, assembly: Assembly, shape: np.ndarray, frequency: float) -> str:
        """Describe a mode as the paper's tables do (``"1st legs torsion in phase"``)."""
        return _describe(self, assembly, shape)

    def modes(self, count: int = 20, *, assembly: Assembly | None = None, **options) -> Modes:
        """The ``count`` lowest modes, described (``options`` go to :func:`solve_modes`)."""
        assembly = assembly or self.assemble()
        return solve_modes(assembly, count=count, describe=self.describe, **options)


# ---------------------------------------------------------------------------------------------
# Loading


class _Context:
    def __init__(self, file: str) -> None:
        self.file = file

    def error(self, message: str, *, record: object = None, field: str | None = None) -> ModelError:
        return ModelError(message, file=self.file, record=record, field=field)


def _read(path: Path) -> dict[str, Any]:
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as err:
        raise InputError(f"cannot read model file: {err.strerror}", file=str(path)) from err
    try:
        if path.suffix.lower() == ".json":
            return json.loads(text)
        return tomllib.loads(text)
    except (tomllib.TOMLDecodeError, json.JSONDecodeError) as err:
        raise ModelError(f"not a valid {path.suffix.lstrip('.').upper()} file: {err}", file=str(path)) from err


def _substitute(value: Any, side: str) -> Any:
    if isinstance(value, str):
        return value.replace("{side}", side)
    if isinstance(value, list):
        return [_substitute(v, side) for v in value]
    if isinstance(value, dict):
        return {k: _substitute(v, side) for k, v in value.items()}
    return value


def _expand(entries: Any, table: str, sides: Mapping[str, Mapping[str, float]], ctx: _Context) -> list[tuple[dict, dict[str, float], str]]:
    """Entries of an array of tables, expanded per side: (entry, side variables, record label)."""
    if entries is None:
        return []
    if not isinstance(entries, list) or not all(isinstance(e, dict) for e in entries):
        raise ctx.error(f"[[{table}]] must be an array of tables", record=table)
    out = []
    for i, entry in enumerate(entries):
        label = f"{table}[{i}] {entry.get('name', '')!r}".rstrip(" ''")
        if "sides" in entry:
            wanted = entry["sides"]
            if not isinstance(wanted, list):
                raise ctx.error("sides must be a list of side names", record=label, field="sides")
            for side in wanted:
                if side not in sides:
                    raise ctx.error(f"unknown side {side!r}; known: {', '.join(sides)}", record=label, field="sides")
                body = _substitute({k: v for k, v in entry.items() if k != "sides"}, side)
                out.append((body, dict(sides[side]), f"{table}[{i}] {body.get('name', side)!r}"))
        else:
            out.append((entry, {}, f"{table}[{i}] {entry.get('name', '')!r}" if "name" in entry else f"{table}[{i}]"))
    return out


_KNOWN_KEYS = {
    "nodes": {"name", "id", "at", "part"},
    "beams": {"name", "nodes", "section", "material", "orientation", "region", "elements", "mass", "part"},
    "attachments": {"name", "region", "face", "axis", "plate_a", "plate_b", "plate_t", "plug_d", "plug_length", "plug_d_inner", "material", "first_id", "plate_orientation", "part"},
    "springs": {"name", "region", "base", "top", "d", "D", "n_total", "n_inactive", "pitch", "material", "first_id", "phase", "elements_per_spire", "part"},
    "rigid": {"name", "master", "slaves", "region", "part"},
    "masses": {"name", "node", "mass", "inertia", "region", "part"},
    "points": {"name", "node", "description", "part"},
}


#: The top-level tables the FE loader reads; the others are kept as data (:attr:`FEModel.tables`).
_READ_TABLES = frozenset({"model", "parameters", "sides", "materials", "sections", "nodes", "attachments", "beams", "springs", "rigid", "masses",
                          "points", "groups", "description", "configurations", "absorber"})


def _check_keys(entry: Mapping[str, Any], table: str, label: str, ctx: _Context) -> None:
    unknown = set(entry) - _KNOWN_KEYS[table]
    if unknown:
        raise ctx.error(f"unknown key(s) {', '.join(sorted(unknown))}; allowed: {', '.join(sorted(_KNOWN_KEYS[table]))}", record=label, field=sorted(unknown)[0])


def _require(entry: Mapping[str, Any], key: str, label: str, ctx: _Context) -> Any:
    if key not in entry:
        raise ctx.error(f"missing {key!r}", record=label, field=key)
    return entry[key]


def _parameters(raw: Mapping[str, Any], overrides: Mapping[str, float], path: Path, ctx: _Context) -> dict[str, float]:
    """Every parameter's value, ``overrides`` replacing the file's before dependent ones are evaluated."""
    params: dict[str, float] = {}
    raw_params = raw.get("parameters", {})
    for key in overrides:
        if key not in raw_params:
            raise InputError(f"override of unknown parameter {key!r}", file=str(path), field=key)
    for key, value in raw_params.items():
        params[key] = float(overrides[key]) if key in overrides else evaluate(value, params, file=ctx.file, record=f"parameters.{key}", field=key)
    return params


_ABSORBER_KEYS = {"configuration", "target", "excitation", "contact_region", "reference_mass", "mission", "reference", "damping", "limits"}
_MISSION_TIMES = ("slot", "delay", "ramp", "hold")


def _absorber(raw: Mapping[str, Any], params: Mapping[str, float], ctx: _Context) -> AbsorberDeclaration | None:
    """The ``[absorber]`` table, its types and values checked (the names it uses are checked
    against the model built in its configuration, :func:`_check_absorber`)."""
    table = raw.get("absorber")
    if table is None:
        return None
    rec = "absorber"
    if not isinstance(table, dict):
        raise ctx.error("[absorber] must be a table", record=rec)
    unknown = set(table) - _ABSORBER_KEYS
    if unknown:
        raise ctx.error(f"unknown key(s) {', '.join(sorted(unknown))}; allowed: {', '.join(sorted(_ABSORBER_KEYS))}", record=rec, field=sorted(unknown)[0])

    def name(value: Any, where: str, key: str) -> str:
        if not isinstance(value, str) or not value:
            raise ctx.error(f"expected a name; got {value!r}", record=where, field=key)
        return value

    def direction(entry: Mapping[str, Any], where: str) -> int:
        d = entry.get("direction")
        if isinstance(d, bool) or not isinstance(d, int) or d not in (1, 2, 3):
            raise ctx.error(f"direction must be 1, 2 or 3 (+X, +Y, +Z); got {d!r}", record=where, field="direction")
        return d

    def subtable(key: str, allowed: set[str]) -> dict[str, Any]:
        sub = _require(table, key, rec, ctx)
        if not isinstance(sub, dict):
            raise ctx.error(f"{key} must be a table; got {sub!r}", record=rec, field=key)
        extra = set(sub) - allowed
        if extra:
            raise ctx.error(f"unknown key(s) {', '.join(sorted(extra))}; allowed: {', '.join(sorted(allowed))}", record=f"{rec}.{key}", field=sorted(extra)[0])
        return sub

    configs = raw.get("configurations", {})
    configuration = name(_require(table, "configuration", rec, ctx), rec, "configuration")
    if configuration not in configs:
        raise ctx.error(f"unknown configuration {configuration!r}; the file defines: {', '.join(configs) or 'none'}", record=rec, field="configuration")
    target = subtable("target", {"point", "direction", "zeta"})
    zeta = None
    if "zeta" in target:
        zeta = evaluate(target["zeta"], params, file=ctx.file, record=f"{rec}.target", field="zeta")
        if not 0 < zeta < 1:
            raise ctx.error(f"zeta must lie in (0, 1); got {zeta}", record=f"{rec}.target", field="zeta")
    excitation = subtable("excitation", {"points", "direction"})
    groups = _require(excitation, "points", f"{rec}.excitation", ctx)
    if not isinstance(groups, dict) or not groups:
        raise ctx.error(f"points must be a table of group = [point names]; got {groups!r}", record=f"{rec}.excitation", field="points")
    points: dict[str, tuple[str, ...]] = {}
    for group, names in groups.items():
        if not isinstance(names, list) or not names:
            raise ctx.error(f"expected a list of point names; got {names!r}", record=f"{rec}.excitation.points", field=group)
        points[group] = tuple(name(n, f"{rec}.excitation.points", group) for n in names)
    reference = None
    if "reference_mass" in table:
        reference = evaluate(table["reference_mass"], params, file=ctx.file, record=rec, field="reference_mass")
        if not reference > 0:
            raise ctx.error(f"reference_mass must be > 0 kg; got {reference}", record=rec, field="reference_mass")
    mission = None
    if "mission" in table:
        raw_mission = subtable("mission", {"steps", *_MISSION_TIMES})
        where = f"{rec}.mission"
        steps = _require(raw_mission, "steps", where, ctx)
        if not isinstance(steps, list) or not steps:
            raise ctx.error(f"steps must be a list of {{ foot = group, length = m }}; got {steps!r}", record=where, field="steps")
        parsed = []
        for i, step in enumerate(steps):
            label = f"{where}.steps[{i}]"
            if not isinstance(step, dict) or set(step) != {"foot", "length"}:
                raise ctx.error(f"a step is {{ foot = group, length = m }}; got {step!r}", record=label, field="steps")
            if step["foot"] not in points:
                raise ctx.error(f"foot {step['foot']!r} is not an excitation group; groups: {', '.join(points)}", record=label, field="foot")
            length = evaluate(step["length"], params, file=ctx.file, record=label, field="length")
            if not length > 0:
                raise ctx.error(f"length must be > 0 m; got {length}", record=label, field="length")
            parsed.append((str(step["foot"]), length))
        mission = {"steps": tuple(parsed)}
        for key in _MISSION_TIMES:
            if key in raw_mission:
                value = evaluate(raw_mission[key], params, file=ctx.file, record=where, field=key)
                if not value >= 0:
                    raise ctx.error(f"{key} must be >= 0 s; got {value}", record=where, field=key)
                mission[key] = value
        mission = MappingProxyType(mission)
    damping = _absorber_damping(subtable("damping", {"table", "weights", "exclude", "beta"}), params, ctx) if "damping" in table else None
    limits = None
    if "limits" in table:
        raw_limits = subtable("limits", {"mass_fraction", "cog_rise", "stroke"})
        limits = {}
        for key, value in raw_limits.items():
            limits[key] = evaluate(value, params, file=ctx.file, record=f"{rec}.limits", field=key)
            if not limits[key] > 0:
                raise ctx.error(f"{key} must be > 0; got {limits[key]}", record=f"{rec}.limits", field=key)
        limits = MappingProxyType(limits)
    cited = table.get("reference")
    if cited is not None and not isinstance(cited, dict):
        raise ctx.error(f"reference must be a table; got {cited!r}", record=rec, field="reference")
    return AbsorberDeclaration(
        configuration,
        name(_require(target, "point", f"{rec}.target", ctx), f"{rec}.target", "point"),
        direction(target, f"{rec}.target"),
        MappingProxyType(points),
        direction(excitation, f"{rec}.excitation"),
        name(_require(table, "contact_region", rec, ctx), rec, "contact_region"),
        zeta,
        reference,
        mission,
        None if cited is None else MappingProxyType(cited),
        damping,
        limits,
    )


def _absorber_damping(entry: Mapping[str, Any], params: Mapping[str, float], ctx: _Context) -> Mapping[str, Any]:
    """``[absorber] damping``: ``{ beta }`` or ``{ table, weights, exclude }`` (:class:`AbsorberDeclaration`)."""
    where = "absorber.damping"
    if "beta" in entry:
        if set(entry) != {"beta"}:
            raise ctx.error("give beta alone or a table to fit (table, weights, exclude), not both", record=where, field="beta")
        beta = evaluate(entry["beta"], params, file=ctx.file, record=where, field="beta")
        if not beta >= 0:
            raise ctx.error(f"beta must be >= 0 s/rad; got {beta}", record=where, field="beta")
        return MappingProxyType({"beta": beta})
    file = _require(entry, "table", where, ctx)
    if not isinstance(file, str) or not file:
        raise ctx.error(f"table must be a file name; got {file!r}", record=where, field="table")
    path = Path(file) if Path(file).is_absolute() else Path(ctx.file).parent / file
    if not path.is_file() and not Path(file).is_absolute():
        shipped = data_path("models") / file  # a copy of a shipped model still finds the shipped table
        path = shipped if shipped.is_file() else path
    weights = entry.get("weights", "none")
    if weights not in ("none", "relative"):
        raise ctx.error(f"weights must be 'none' or 'relative'; got {weights!r}", record=where, field="weights")
    exclude = entry.get("exclude", [])
    if not isinstance(exclude, list) or not all(isinstance(m, int) and not isinstance(m, bool) for m in exclude):
        raise ctx.error(f"exclude must be a list of mode numbers; got {exclude!r}", record=where, field="exclude")
    # the table is read when the fit is needed (a missing one is refused then, naming this field)
    return MappingProxyType({"table": str(path), "weights": weights, "exclude": tuple(exclude), "file": ctx.file})


def _check_absorber(declaration: AbsorberDeclaration, points: Mapping[str, Any], dampers: Sequence[Damper], ctx: _Context) -> None:
    """The declaration's names exist in the model built in its configuration."""
    if declaration.target not in points:
        raise ctx.error(f"no point {declaration.target!r}; known: {', '.join(sorted(points))}", record="absorber.target", field="point")
    for group, names in declaration.excitation.items():
        for n in names:
            if n not in points:
                raise ctx.error(f"no point {n!r}; known: {', '.join(sorted(points))}", record="absorber.excitation.points", field=group)
    regions = sorted({d.region for d in dampers})
    if declaration.contact_region not in regions:
        raise ctx.error(
            f"configuration {declaration.configuration!r} has no damper region {declaration.contact_region!r}; its damper regions: {', '.join(regions) or 'none'}",
            record="absorber", field="contact_region",
        )


def read_absorber_declaration(path: str | Path | None = None) -> AbsorberDeclaration | None:
    """The ``[absorber]`` table of a model file (default the shipped Rollo model), None if it
    declares none: what the absorber study needs, read before the model is built in the
    declared configuration (:func:`load_model` checks the names it uses).

    Raises
    ------
    ModelError
        Naming the file, the entry and the field of a malformed table.
    """
    path = Path(path) if path is not None else default_model_path()
    ctx = _Context(str(path))
    raw = _read(path)
    return _absorber(raw, _parameters(raw, {}, path, ctx), ctx)


def read_overrides(path: str | Path) -> dict[str, float]:
    """Parameter overrides from a TOML file's ``[overrides]`` table (name = number), for
    :func:`load_model`'s ``overrides`` (a calibration's proposal, a study's variant).

    Raises
    ------
    InputError
        The file cannot be read.
    ModelError
        Not TOML, no (or an empty) ``[overrides]`` table, or a value that is not a number.
    """
    p = Path(path)
    try:
        raw = tomllib.loads(p.read_text(encoding="utf-8"))
    except OSError as err:
        raise InputError(f"cannot read: {err.strerror}", file=str(p)) from err
    except tomllib.TOMLDecodeError as err:
        raise ModelError(f"not a valid TOML file: {err}", file=str(p)) from err
    table = raw.get("overrides")
    if not isinstance(table, dict) or not table:
        raise ModelError("expected a non-empty [overrides] table", file=str(p), field="overrides")
    out = {}
    for k, v in table.items():
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            raise ModelError(f"override must be a number; got {v!r}", file=str(p), record="overrides", field=k)
        out[k] = float(v)
    return out


def declared_file(path: str | Path | None, table: str, key: str) -> Path | None:
    """The file a model file names in ``[table] key`` (relative to the model file), or None when it
    names none (or ``path`` is not a readable model file: a model built in code has none).

    Raises
    ------
    ModelError
        Naming the file, the table and the key: the table is not a table, the value is not a
        non-empty string, or the file it names does not exist.
    """
    p = Path(path) if path is not None else default_model_path()
    if p.suffix.lower() not in (".toml", ".json") or not p.is_file():
        return None
    entry = _read(p).get(table, {})
    if not isinstance(entry, dict):
        raise ModelError(f"[{table}] must be a table", file=str(p), record=table)
    name = entry.get(key)
    if name is None:
        return None
    if not isinstance(name, str) or not name:
        raise ModelError(f"{key} must name a file (relative to the model file); got {name!r}", file=str(p), record=table, field=key)
    target = (p.parent / name).resolve()
    if not target.is_file():
        raise ModelError(f"the declared file {target} does not exist", file=str(p), record=table, field=key)
    return target


#: The keys of ``[model]`` that name a configuration: ``configuration``, the one a model is loaded
#: in when none is asked (the modal test's; default the file's first configuration), and
#: ``spring_test``, the fixed–free spring test of :mod:`correlation.update.spires`.
CONFIGURATION_KEYS = ("configuration", "spring_test")


def _declared(raw: Mapping[str, Any], path: Path, key: str) -> str:
    configs = raw.get("configurations", {})
    if not isinstance(configs, dict) or not configs:
        raise InputError("the model file declares no configuration ([configurations.<name>] tables)", file=str(path), record="configurations")
    header = raw.get("model", {})
    name = header.get(key) if isinstance(header, dict) else None
    if name is None:
        if key != "configuration":
            raise InputError(f"the model file names no {key.replace('_', ' ')} configuration ([model] {key} = \"<configuration>\")", file=str(path), record="model", field=key)
        return next(iter(configs))
    if not isinstance(name, str) or name not in configs:
        raise InputError(f"[model] {key} = {name!r} is not a configuration of the file; it declares: {', '.join(configs)}", file=str(path), record="model", field=key)
    return name


def declared_configuration(path: str | Path | None = None, key: str = "configuration") -> str:
    """The configuration a model file names in ``[model]`` under ``key`` (:data:`CONFIGURATION_KEYS`).

    ``configuration`` (the default): the one :func:`load_model` loads when none is asked, else the
    file's first configuration. Raises :class:`InputError` naming the file and field when the file
    names none (``spring_test``) or names one it does not declare.
    """
    if key not in CONFIGURATION_KEYS:
        raise InputError(f"key must be one of {CONFIGURATION_KEYS}; got {key!r}", field="key")
    path = Path(path) if path is not None else default_model_path()
    return _declared(_read(path), path, key)


def load_model(
    path: str | Path | None = None,
    *,
    config: str | None = None,
    overrides: Mapping[str, float] | None = None,
) -> FEModel:
    """Load and validate a model file.

    Parameters
    ----------
    path
        A ``.toml`` or ``.json`` model file; default the shipped Rollo model.
    config
        A configuration defined in the file; None: the one its ``[model]`` table names under
        ``configuration``, else its first (:func:`declared_configuration`).
    overrides
        Parameter name → value, replacing the file's value before dependent parameters are
        evaluated (calibration and sensitivity studies).

    Raises
    ------
    ModelError
        Naming the file, the entry and the field: unknown material or section, missing node,
        zero-length element, negative size, a spring with fewer spires than locked …
    """
    path = Path(path) if path is not None else default_model_path()
    ctx = _Context(str(path))
    raw = _read(path)
    header = raw.get("model", {})
    name = str(header.get("name", path.stem))
    params = _parameters(raw, dict(overrides or {}), path, ctx)
    absorber = _absorber(raw, params, ctx)
    sides: dict[str, dict[str, float]] = {}
    for side, variables in raw.get("sides", {}).items():
        sides[side] = {k: evaluate(v, params, file=ctx.file, record=f"sides.{side}", field=k) for k, v in variables.items()}

    def num(entry, key, names, label, default=None):
        if key not in entry:
            if default is not None:
                return float(default)
            raise ctx.error(f"missing {key!r}", record=label, field=key)
        return evaluate(entry[key], names, file=ctx.file, record=label, field=key)

    def vec(entry, key, names, label, default=None):
        if key not in entry:
            if default is not None:
                return np.asarray(default, dtype=float)
            raise ctx.error(f"missing {key!r}", record=label, field=key)
        value = entry[key]
        if not isinstance(value, list) or len(value) != 3:
            raise ctx.error(f"{key} must be a list of 3 numbers or expressions; got {value!r}", record=label, field=key)
        return np.array([evaluate(v, names, file=ctx.file, record=label, field=key) for v in value])

    # Configuration.
    configs = raw.get("configurations", {})
    if config is None:
        config = _declared(raw, path, "configuration")
    elif config not in configs:
        raise InputError(f"unknown configuration {config!r}; the file declares: {', '.join(configs) or 'none'} ([configurations.<name>])", file=str(path), field="config")
    conf = configs[config]
    parts = set(conf.get("parts", ["robot"]))

    def in_parts(entry):
        return entry.get("part", "robot") in parts

    # Materials and sections.
    materials: dict[str, Material] = {}
    for key, entry in raw.get("materials", {}).items():
        label = f"materials.{key}"
        try:
            materials[key] = Material(key, num(entry, "E", params, label), num(entry, "nu", params, label), num(entry, "rho", params, label))
        except ModelError:
            raise
        except InputError as err:
            raise ctx.error(err.message, record=label, field=err.field) from err

    def material(entry, label):
        key = _require(entry, "material", label, ctx)
        if key not in materials:
            raise ctx.error(f"unknown material {key!r}; known: {', '.join(materials)}", record=label, field="material")
        return materials[key]

    sections: dict[str, Section] = {}
    for key, entry in raw.get("sections", {}).items():
        label = f"sections.{key}"
        shape = entry.get("shape")
        nu = materials[entry["material"]].nu if entry.get("material") in materials else 0.3
        try:
            if shape == "rectangular":
                sections[key] = rectangular(num(entry, "b", params, label), num(entry, "h", params, label), nu=nu, name=key)
            elif shape == "circular":
                sections[key] = circular(num(entry, "d", params, label), nu=nu, name=key)
            elif shape == "hollow_circular":
                sections[key] = hollow_circular(num(entry, "d_outer", params, label), num(entry, "d_inner", params, label), nu=nu, name=key)
            else:
                raise ctx.error(f"unknown shape {shape!r}; expected rectangular, circular or hollow_circular", record=label, field="shape")
        except ModelError:
            raise
        except InputError as err:
            raise ctx.error(err.message, record=label, field=err.field) from err

    # Nodes.
    node_id: dict[str, int] = {}
    coords: dict[int, np.ndarray] = {}
    owner: dict[int, str] = {}

    def add_node(nname: str | None, nid: int, xyz: np.ndarray, label: str) -> int:
        if nid in coords:
            raise ctx.error(f"node id {nid} already used by {owner[nid]}", record=label, field="id")
        if nname is not None:
            if nname in node_id:
                raise ctx.error(f"node name {nname!r} already defined", record=label, field="name")
            node_id[nname] = nid
        coords[nid] = np.asarray(xyz, dtype=float)
        owner[nid] = label
        return nid

    def node_ref(value, label, key="nodes") -> int:
        if isinstance(value, str) and value in node_id:
            return node_id[value]
        raise ctx.error(f"missing node {value!r}", record=label, field=key)

    for entry, names, label in _expand(raw.get("nodes"), "nodes", sides, ctx):
        _check_keys(entry, "nodes", label, ctx)
        if not in_parts(entry):
            continue
        ns = {**params, **names}
        nid = num(entry, "id", ns, label)
        if nid != int(nid) or nid < 0:
            raise ctx.error(f"node id must be a whole number >= 0; got {nid}", record=label, field="id")
        add_node(_require(entry, "name", label, ctx), int(nid), vec(entry, "at", ns, label), label)

    beams: list[Beam] = []
    links: list[RigidLink] = []
    spring_infos: dict[str, SpringInfo] = {}
    auto_id = int(header.get("auto_id", 90000))

    for entry, names, label in _expand(raw.get("attachments"), "attachments", sides, ctx):
        _check_keys(entry, "attachments", label, ctx)
        if not in_parts(entry):
            continue
        ns = {**params, **names}
        aname = _require(entry, "name", label, ctx)
        try:
            att = Attachment(
                num(entry, "plate_a", ns, label), num(entry, "plate_b", ns, label), num(entry, "plate_t", ns, label),
                num(entry, "plug_d", ns, label), num(entry, "plug_length", ns, label), material(entry, label),
                plug_d_inner=num(entry, "plug_d_inner", ns, label, default=0.0), name=aname,
            )
            first = int(num(entry, "first_id", ns, label))
            mesh, face, back = mesh_attachment(
                att, face=vec(entry, "face", ns, label), axis=vec(entry, "axis", ns, label), first_id=first,
                region=_require(entry, "region", label, ctx),
                plate_orientation=vec(entry, "plate_orientation", ns, label, default=(0.0, 0.0, 1.0)),
            )
        except ModelError as err:
            raise ctx.error(err.message, record=label, field=err.field) from err
        for suffix, nid, xyz in zip(("back", "face", "tip"), mesh.node_ids, mesh.coords):
            add_node(f"{aname}.{suffix}", int(nid), xyz, label)
        beams.extend(mesh.beams)

    for entry, names, label in _expand(raw.get("beams"), "beams", sides, ctx):
        _check_keys(entry, "beams", label, ctx)
        if not in_parts(entry):
            continue
        ns = {**params, **names}
        ends = _require(entry, "nodes", label, ctx)
        if not isinstance(ends, list) or len(ends) < 2:
            raise ctx.error("nodes must list at least two node names", record=label, field="nodes")
        chain = [node_ref(n, label) for n in ends]
        skey = _require(entry, "section", label, ctx)
        if skey not in sections:
            raise ctx.error(f"unknown section {skey!r}; known: {', '.join(sections)}", record=label, field="section")
        sec = sections[skey]
        mat = material(entry, label)
        region = _require(entry, "region", label, ctx)
        n_el = int(num(entry, "elements", ns, label, default=1))
        if n_el < 1:
            raise ctx.error(f"elements must be >= 1; got {n_el}", record=label, field="elements")
        pts = [coords[i] for i in chain]
        seg_len = [float(np.linalg.norm(b - a)) for a, b in zip(pts[:-1], pts[1:])]
        for k, length in enumerate(seg_len):
            if length <= 1e-9:
                raise ctx.error(f"zero-length element between nodes {ends[k]!r} and {ends[k + 1]!r}", record=label, field="nodes")
        if "mass" in entry:
            target = num(entry, "mass", ns, label)
            if target <= 0:
                raise ctx.error(f"mass must be > 0 kg; got {target}", record=label, field="mass")
            mat = mat.with_density(target / (sec.A * sum(seg_len)), name=f"{mat.name} (equivalent density, {entry.get('name', '')})")
        default_orient = None
        for a, b in zip(pts[:-1], pts[1:]):
            axis = (b - a) / np.linalg.norm(b - a)
            guess = np.array([0.0, 0.0, 1.0]) if abs(axis[2]) < 0.9 else np.array([1.0, 0.0, 0.0])
            default_orient = guess if default_orient is None else default_orient
        orient = vec(entry, "orientation", ns, label, default=default_orient)
        bname = entry.get("name", label)
        for k, (ia, ib) in enumerate(zip(chain[:-1], chain[1:])):
            a, b = coords[ia], coords[ib]
            axis = (b - a) / np.linalg.norm(b - a)
            if np.linalg.norm(np.cross(axis, orient)) < 1e-6 * np.linalg.norm(orient):
                raise ctx.error("orientation is parallel to the element axis", record=label, field="orientation")
            ids = [ia]
            for j in range(1, n_el):
                while auto_id in coords:
                    auto_id += 1
                ids.append(add_node(None, auto_id, a + (b - a) * j / n_el, label))
            ids.append(ib)
            for j in range(n_el):
                beams.append(Beam((ids[j], ids[j + 1]), sec, mat, tuple(orient), region, name=f"{bname}#{k}.{j}"))

    for entry, names, label in _expand(raw.get("springs"), "springs", sides, ctx):
        _check_keys(entry, "springs", label, ctx)
        if not in_parts(entry):
            continue
        ns = {**params, **names}
        sname = _require(entry, "name", label, ctx)
        base = node_ref(_require(entry, "base", label, ctx), label, "base")
        top = node_ref(_require(entry, "top", label, ctx), label, "top")
        axis = coords[top] - coords[base]
        length = float(np.linalg.norm(axis))
        if length <= 1e-9:
            raise ctx.error("zero-length spring: base and top coincide", record=label, field="top")
        n_total = num(entry, "n_total", ns, label)
        try:
            spring = HelicalSpring(
                num(entry, "d", ns, label), num(entry, "D", ns, label), n_total,
                num(entry, "n_inactive", ns, label), material(entry, label),
                pitch=num(entry, "pitch", ns, label) if "pitch" in entry else None,
                free_length=None if "pitch" in entry else length,
                elements_per_spire=int(num(entry, "elements_per_spire", ns, label, default=8)), name=sname,
            )
        except ModelError as err:
            raise ctx.error(err.message, record=label, field=err.field) from err
        region = _require(entry, "region", label, ctx)
        first = int(num(entry, "first_id", ns, label))
        mesh = mesh_spring(
            spring, base=coords[base], axis=axis, base_master=base, top_master=top, first_id=first,
            region=region, phase=num(entry, "phase", ns, label, default=0.0),
        )
        for nid, xyz in zip(mesh.node_ids, mesh.coords):
            add_node(None, int(nid), xyz, label)
        beams.extend(mesh.beams)
        spring_infos[sname] = SpringInfo(spring, region, tuple(int(i) for i in mesh.node_ids), base, top)
        node_id[f"{sname}.mid"] = int(mesh.node_ids[len(mesh.node_ids) // 2])

    for entry, names, label in _expand(raw.get("rigid"), "rigid", sides, ctx):
        _check_keys(entry, "rigid", label, ctx)
        if not in_parts(entry):
            continue
        master = node_ref(_require(entry, "master", label, ctx), label, "master")
        slaves = tuple(node_ref(s, label, "slaves") for s in _require(entry, "slaves", label, ctx))
        try:
            links.append(RigidLink(master, slaves, entry.get("region", "rigid"), name=entry.get("name", label)))
        except InputError as err:
            raise ctx.error(err.message, record=label, field=err.field) from err

    masses: list[LumpedMass] = []
    for entry, names, label in _expand(raw.get("masses"), "masses", sides, ctx):
        _check_keys(entry, "masses", label, ctx)
        if not in_parts(entry):
            continue
        ns = {**params, **names}
        node = node_ref(_require(entry, "node", label, ctx), label, "node")
        m = num(entry, "mass", ns, label)
        if m < 0:
            raise ctx.error(f"mass must be >= 0 kg; got {m}", record=label, field="mass")
        inertia = vec(entry, "inertia", ns, label, default=(0.0, 0.0, 0.0))
        try:
            masses.append(LumpedMass(node, m, tuple(inertia), _require(entry, "region", label, ctx), name=entry.get("name", label)))
        except InputError as err:
            raise ctx.error(err.message, record=label, field=err.field) from err

    points: dict[str, Point] = {}
    for entry, names, label in _expand(raw.get("points"), "points", sides, ctx):
        _check_keys(entry, "points", label, ctx)
        if not in_parts(entry):
            continue
        pname = _require(entry, "name", label, ctx)
        nid = node_ref(_require(entry, "node", label, ctx), label, "node")
        points[pname] = Point(pname, nid, tuple(float(c) for c in coords[nid]), str(entry.get("description", "")))

    # Configuration: suspension springs, dampers, fixed DOFs.
    lumped_springs: list[Spring] = []
    dampers: list[Damper] = []
    fixed: list[DOF] = []
    clabel = f"configurations.{config}"
    for kind, store in (("springs", lumped_springs), ("dampers", dampers)):
        for entry, names, label in _expand(conf.get(kind), f"{clabel}.{kind}", sides, ctx):
            ns = {**params, **names}
            node = node_ref(_require(entry, "node", label, ctx), label, "node")
            value = num(entry, "k" if kind == "springs" else "c", ns, label)
            if value < 0:
                raise ctx.error(f"{'k' if kind == 'springs' else 'c'} must be >= 0; got {value}", record=label, field="k" if kind == "springs" else "c")
            cls = Spring if kind == "springs" else Damper
            for d in _require(entry, "directions", label, ctx):
                store.append(cls(DOF(node, int(d)), None, value, _require(entry, "region", label, ctx), name=f"{entry.get('name', label)}:{d}"))
    for entry, names, label in _expand(conf.get("fixed"), f"{clabel}.fixed", sides, ctx):
        node = node_ref(_require(entry, "node", label, ctx), label, "node")
        fixed.extend(DOF(node, int(d)) for d in _require(entry, "directions", label, ctx))

    groups = {k: tuple(v) for k, v in raw.get("groups", {}).items()}
    spring_links_all = tuple(l for info in spring_infos.values() for l in info.links())
    ids = np.array(sorted(coords), dtype=np.int64)
    try:
        structure = Structure(
            ids, np.array([coords[i] for i in ids]), beams=tuple(beams), masses=tuple(masses),
            springs=tuple(lumped_springs), dampers=tuple(dampers), rigid_links=tuple(links) + spring_links_all,
            fixed=tuple(fixed), points={k: p.node for k, p in points.items()}, groups=groups,
            suspension=tuple(dict.fromkeys(s.region for s in lumped_springs)),
        )
    except ModelError:
        raise
    except InputError as err:
        raise ctx.error(err.message, record=err.record, field=err.field) from err
    description = {**raw.get("description", {}), **conf.get("description", {})}
    tables = {k: v for k, v in raw.items() if k not in _READ_TABLES}
    if absorber is not None and absorber.configuration == config:
        _check_absorber(absorber, points, dampers, ctx)
    return FEModel(
        name, str(path), config, structure, MappingProxyType(points), MappingProxyType(spring_infos),
        MappingProxyType(params), MappingProxyType(description), tuple(links), absorber, MappingProxyType(tables),
    )


# ---------------------------------------------------------------------------------------------
# Mode description


_ORDINAL = {1: "1st", 2: "2nd", 3: "3rd"}


def _ordinal(k: int) -> str:
    return _ORDINAL.get(k, f"{k}th")


def _relative(shape: np.ndarray, structure: Structure, top: int, node: int) -> np.ndarray:
    """Motion of ``node`` relative to the rigid motion of ``top`` (6 components)."""
    i_t, i_n = structure.index[top], structure.index[node]
    ut, rt = shape[6 * i_t : 6 * i_t + 3], shape[6 * i_t + 3 : 6 * i_t + 6]
    un, rn = shape[6 * i_n : 6 * i_n + 3], shape[6 * i_n + 3 : 6 * i_n + 6]
    r = structure.coords[i_n] - structure.coords[i_t]
    return np.concatenate([un - (ut + np.cross(rt, r)), rn - rt])


def _translation(shape: np.ndarray, structure: Structure, node: int) -> np.ndarray:
    i = structure.index[node]
    return shape[6 * i : 6 * i + 3]


def _describe(model: FEModel, assembly: Assembly, shape: np.ndarray) -> str:
    desc = model.description
    style = desc.get("style")
    if style not in ("legs", "single"):
        from .eigen import describe_generic

        return describe_generic(assembly, shape, 0.0)
    s = model.structure
    side_names = list(desc.get("sides", [""]))
    radius = float(desc.get("torsion_radius", 0.05))
    rel_amps: dict[str, dict[str, np.ndarray]] = {}
    abs_amps: dict[str, np.ndarray] = {}
    for side in side_names:
        top = model.point(desc["top"].replace("{side}", side)).node
        stations = [model.point(p.replace("{side}", side)).node for p in desc["stations"]]
        body = model.point(desc["body"].replace("{side}", side)).node
        # Translations relative to the top station (no rotation removed: the top beam's slope at
        # the hip would otherwise turn an axial mode into apparent lateral bending).
        rel = np.array([_translation(shape, s, n) - _translation(shape, s, top) for n in stations])
        rel_amps[side] = {
            "x": rel[:, 0], "y": rel[:, 1], "z": rel[:, 2],
            "t": np.array([radius * _relative(shape, s, top, body)[4]]),
        }
        # Absolute translations along the leg, top station first (what a mode-shape picture shows).
        abs_amps[side] = np.array([shape[6 * s.index[n] : 6 * s.index[n] + 3] for n in [top, *stations]])
    energy = {c: sum(float(np.sum(np.square(rel_amps[side][c]))) for side in side_names) for c in ("x", "y", "z", "t")}
    kind = max(energy, key=energy.get)
    main = max(side_names, key=lambda sd: float(np.sum(np.square(rel_amps[sd][kind]))))
    # Order: sign changes of the absolute displacement along the stations (bending and axial);
    # torsion has one body, its order is 1.
    order = 1
    if kind != "t":
        # Bending: absolute displacement (a node where the top and the foot move apart); axial:
        # stretching relative to the top (the whole leg moving against the beam is the 1st).
        values = abs_amps[main][:, "xyz".index(kind)] if kind != "y" else rel_amps[main]["y"]
        big = values[np.abs(values) > 0.1 * np.max(np.abs(values))]
        order = 1 + int(np.sum(np.sign(big[1:]) != np.sign(big[:-1]))) if big.size else 1
    if style == "single":
        word = {"x": "bending", "z": "bending", "y": "axial", "t": "torsional"}[kind]
        return f"{_ordinal(order)} {word}"
    word = {"x": "bending", "z": "bending", "y": "axial", "t": "torsion"}[kind]
    # Phase: sign of the largest component on each side.
    left, right = side_names[0], side_names[-1]
    k = int(np.argmax(np.abs(rel_amps[main][kind])))
    a, b = rel_amps[left][kind][k], rel_amps[right][kind][k]
    phase = "in phase" if a * b >= 0 else "out of phase"
    direction = {"x": " lateral direction", "z": " motion direction"}.get(kind, "")
    return f"{_ordinal(order)} legs {word} {phase}{direction}"
