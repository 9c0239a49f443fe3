"""Campaign files: what a virtual hammer test declares (TOML in ``data/campaigns/``).

A campaign names the nominal model and configuration, the effects that make the "real"
structure (the truth), the damping, the sensors, the hammer points with the directions
reachable at each, the acquisition settings, optional faults and the random seed. See
``docs/virtual-test.md`` for every field; ``data/campaigns/rollo_lab.toml`` is the default.
"""

from __future__ import annotations

import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping, Sequence

from ema import DOF, ModelError
from ema.resources import data_path
from correlation.fe.model import FEModel, load_model

from .acquisition import Acquisition, AntiAlias
from .effects import effect_from_entry

__all__ = ["Campaign", "Sensor", "HammerPoint", "Excitation", "Fault", "ChainFault", "CHAIN_FAULTS", "chain_fault_from_entry", "load_campaign", "default_campaign_path"]


def default_campaign_path() -> Path:
    return data_path("campaigns", "rollo_lab.toml")


@dataclass(frozen=True)
class Sensor:
    """A tri-axial accelerometer at a named point; ``axis`` is the one in the 138-FRF set."""

    name: str
    point: str
    node: int
    directions: tuple[int, ...]
    axis: int
    mass: float

    @property
    def dofs(self) -> tuple[DOF, ...]:
        return tuple(DOF(self.node, d) for d in self.directions)


@dataclass(frozen=True)
class HammerPoint:
    point: str
    node: int
    directions: tuple[int, ...]

    @property
    def dofs(self) -> tuple[DOF, ...]:
        return tuple(DOF(self.node, d) for d in self.directions)


@dataclass(frozen=True)
class Excitation:
    """The hammer: hits per DOF, the half-sine pulse and its hit-to-hit variation."""

    hits: int = 5
    pulse_width: float = 0.0015
    pulse_width_spread: float = 0.1
    force: float = 150.0
    force_spread: float = 0.15


@dataclass(frozen=True)
class Fault:
    """A measurement fault: ``double_hit`` (a second impact ``delay`` s later, ``ratio`` of the
    first) or ``clip`` (one channel's input range set to ``ratio`` of its peak)."""

    type: str
    dof: DOF
    hit: int
    ratio: float
    delay: float = 0.0
    channel: str = ""


#: Faults of the measurement chain (``[[faults]]`` entries that act on every hit): what each
#: does to the recorded channels.
CHAIN_FAULTS: Mapping[str, str] = {
    "hammer_calibration": "the force channel recorded × factor (a wrong hammer sensitivity): every FRF × 1/factor",
    "sensor_gain": "one sensor's channel recorded × factor (a wrong accelerometer sensitivity)",
    "sensor_sign": "one sensor's channel recorded with the opposite sign (mounted reversed)",
    "sensor_axis": "one sensor's channel records the acceleration along another axis than declared (mounted turned)",
    "sensor_mass": "one sensor weighs mass kg, not what setup.json declares for it",
}


@dataclass(frozen=True)
class ChainFault:
    """A fault of the measurement chain, the same on every hit (:data:`CHAIN_FAULTS`):
    ``sensor`` is the index of the sensor in the campaign (None for the hammer); ``factor`` the
    gain, ``axis`` the axis actually recorded, ``mass`` the sensor's true mass (kg)."""

    type: str
    sensor: int | None = None
    factor: float = 1.0
    axis: int = 0
    mass: float = 0.0


@dataclass(frozen=True, eq=False)
class Campaign:
    name: str
    file: str
    description: str
    model_file: str
    config: str
    effects: tuple[Any, ...]
    rayleigh: tuple[float, float]
    sensors: tuple[Sensor, ...]
    hammer: tuple[HammerPoint, ...]
    acquisition: Acquisition
    excitation: Excitation
    channels: str
    force_window: float | None
    exp_window: float | None
    binary: bool
    faults: tuple[Fault, ...]
    seed: int
    basis: int
    band: tuple[float, float]
    lines: tuple[tuple[str, ...], ...]
    nominal: FEModel = field(repr=False)
    chain_faults: tuple[ChainFault, ...] = ()

    @property
    def hammer_dofs(self) -> tuple[DOF, ...]:
        return tuple(d for h in self.hammer for d in h.dofs)

    @property
    def output_dofs(self) -> tuple[DOF, ...]:
        """The recorded response channels: every sensor axis, or one per sensor (``channels``)."""
        if self.channels == "all":
            return tuple(d for s in self.sensors for d in s.dofs)
        return tuple(DOF(s.node, s.axis) for s in self.sensors)


def _get(table: Mapping[str, Any], key: str, kind: type | tuple[type, ...], *, file: str, record: str, default: Any = ...) -> Any:
    if key not in table:
        if default is ...:
            raise ModelError(f"missing {key!r}", file=file, record=record, field=key)
        return default
    value = table[key]
    if kind in (float, (int, float)) and isinstance(value, int) and not isinstance(value, bool):
        value = float(value)
    if not isinstance(value, kind) or isinstance(value, bool) and kind is not bool:
        raise ModelError(f"{key} must be {getattr(kind, '__name__', kind)}; got {value!r}", file=file, record=record, field=key)
    return value


def _nonneg(value: float, key: str, *, file: str, record: str, strict: bool = False) -> float:
    if value < 0 or (strict and value == 0):
        raise ModelError(f"{key} must be {'> 0' if strict else '>= 0'}; got {value}", file=file, record=record, field=key)
    return value


def load_campaign(path: str | Path | None = None) -> Campaign:
    """Read and validate a campaign file (the default campaign when ``path`` is None).

    Every error names the file, the entry and the field.
    """
    path = Path(path) if path is not None else default_campaign_path()
    file = str(path)
    try:
        doc = tomllib.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise ModelError("campaign file does not exist", file=file) from None
    except tomllib.TOMLDecodeError as err:
        raise ModelError(f"not valid TOML: {err}", file=file) from err
    doc = _with_base(doc, path, file)
    known = {"campaign", "damping", "effects", "sensors", "hammer", "acquisition", "excitation", "processing", "faults", "geometry"}
    for key in doc:
        if key not in known:
            raise ModelError(f"unknown section [{key}]; expected {sorted(known)}", file=file, record=key)
    head = _get(doc, "campaign", dict, file=file, record="campaign")
    name = _get(head, "name", str, file=file, record="campaign")
    model_ref = _get(head, "model", str, file=file, record="campaign", default="models/rollo.toml")
    model_path = Path(model_ref) if Path(model_ref).is_absolute() else (path.parent / model_ref)
    if not model_path.is_file():
        model_path = data_path(*Path(model_ref).parts)
    config = _get(head, "config", str, file=file, record="campaign", default=None)
    try:
        nominal = load_model(model_path, config=config)
    except ModelError:
        raise
    seed = _get(head, "seed", int, file=file, record="campaign")
    basis = _get(head, "modal_basis", int, file=file, record="campaign", default=80)
    band = tuple(float(x) for x in _get(head, "band_hz", list, file=file, record="campaign", default=[0.0, 40.0]))
    if len(band) != 2 or not 0 <= band[0] < band[1]:
        raise ModelError(f"band_hz must be [low, high] with 0 <= low < high; got {list(band)}", file=file, record="campaign", field="band_hz")

    damping = doc.get("damping", {})
    rayleigh = (
        _nonneg(_get(damping, "alpha", (int, float), file=file, record="damping", default=0.0), "alpha", file=file, record="damping"),
        _nonneg(_get(damping, "beta", (int, float), file=file, record="damping", default=0.0), "beta", file=file, record="damping"),
    )
    effects = []
    for k, entry in enumerate(doc.get("effects", [])):
        effects.append(effect_from_entry(entry, file=file, record=f"effects[{k}]"))
        _check_effect_names(effects[-1], nominal, file=file, record=f"effects[{k}]")

    sensors = []
    for k, entry in enumerate(_get(doc, "sensors", list, file=file, record="sensors")):
        rec = f"sensors[{k}]"
        point = _point(nominal, _get(entry, "point", str, file=file, record=rec), file=file, record=rec)
        directions = tuple(_get(entry, "directions", list, file=file, record=rec, default=[1, 2, 3]))
        axis = _get(entry, "axis", int, file=file, record=rec)
        if axis not in directions:
            raise ModelError(f"axis {axis} is not among the sensor's directions {list(directions)}", file=file, record=rec, field="axis")
        mass = _nonneg(_get(entry, "mass", (int, float), file=file, record=rec, default=0.0), "mass", file=file, record=rec)
        sensors.append(Sensor(_get(entry, "name", str, file=file, record=rec, default=point.name), point.name, point.node, directions, axis, mass))

    hammer = []
    seen: set[DOF] = set()
    for k, entry in enumerate(_get(doc, "hammer", list, file=file, record="hammer")):
        rec = f"hammer[{k}]"
        point = _point(nominal, _get(entry, "point", str, file=file, record=rec), file=file, record=rec)
        directions = tuple(_get(entry, "directions", list, file=file, record=rec))
        for d in directions:
            if not isinstance(d, int) or not 1 <= abs(d) <= 3:
                raise ModelError(f"hammer direction must be ±1, ±2 or ±3; got {d!r}", file=file, record=rec, field="directions")
            if DOF(point.node, abs(d)) in seen:
                raise ModelError(f"hammer DOF {DOF(point.node, d)} appears twice", file=file, record=rec, field="directions")
            seen.add(DOF(point.node, abs(d)))
        hammer.append(HammerPoint(point.name, point.node, directions))

    acq = doc.get("acquisition", {})
    rec = "acquisition"
    rate = _nonneg(_get(acq, "sampling_rate", (int, float), file=file, record=rec, default=4096.0), "sampling_rate", file=file, record=rec, strict=True)
    if rate < 2 * band[1]:
        raise ModelError(f"sampling rate {rate:g} Hz is below twice the band of interest ({band[1]:g} Hz)", file=file, record=rec, field="sampling_rate")
    try:
        acquisition = Acquisition(
            sampling_rate=rate,
            duration=_get(acq, "duration", (int, float), file=file, record=rec, default=4.0),
            pretrigger=_get(acq, "pretrigger", (int, float), file=file, record=rec, default=0.0625),
            quantity="m/s^2",
            force_noise=_nonneg(_get(acq, "force_noise", (int, float), file=file, record=rec, default=0.0), "force_noise", file=file, record=rec),
            response_noise=_nonneg(_get(acq, "response_noise", (int, float), file=file, record=rec, default=0.0), "response_noise", file=file, record=rec),
            anti_alias=AntiAlias(
                order=_get(acq, "anti_alias_order", int, file=file, record=rec, default=12),
                cutoff=_get(acq, "anti_alias_cutoff", (int, float), file=file, record=rec, default=0.45),
            ),
        )
    except ModelError:
        raise
    except Exception as err:  # Acquisition/AntiAlias validation (InputError)
        raise ModelError(str(getattr(err, "message", err)), file=file, record=rec, field=getattr(err, "field", None)) from err
    channels = _get(acq, "channels", str, file=file, record=rec, default="axis")
    if channels not in ("axis", "all"):
        raise ModelError(f"channels must be 'axis' (one per sensor) or 'all'; got {channels!r}", file=file, record=rec, field="channels")
    binary = _get(acq, "binary", bool, file=file, record=rec, default=True)

    exc = doc.get("excitation", {})
    rec = "excitation"
    excitation = Excitation(
        hits=_get(exc, "hits", int, file=file, record=rec, default=5),
        pulse_width=_nonneg(_get(exc, "pulse_width", (int, float), file=file, record=rec, default=0.0015), "pulse_width", file=file, record=rec, strict=True),
        pulse_width_spread=_nonneg(_get(exc, "pulse_width_spread", (int, float), file=file, record=rec, default=0.1), "pulse_width_spread", file=file, record=rec),
        force=_nonneg(_get(exc, "force", (int, float), file=file, record=rec, default=150.0), "force", file=file, record=rec, strict=True),
        force_spread=_nonneg(_get(exc, "force_spread", (int, float), file=file, record=rec, default=0.15), "force_spread", file=file, record=rec),
    )
    if excitation.hits < 1:
        raise ModelError(f"hits must be >= 1; got {excitation.hits}", file=file, record=rec, field="hits")

    proc = doc.get("processing", {})
    force_window = proc.get("force_window")
    exp_window = proc.get("exp_window")
    for key, value in (("force_window", force_window), ("exp_window", exp_window)):
        if value is not None and (not isinstance(value, (int, float)) or value <= 0):
            raise ModelError(f"{key} must be a time > 0 s; got {value!r}", file=file, record="processing", field=key)

    hammer_dofs = {d for h in hammer for d in h.dofs}
    faults = []
    chain = []
    for k, entry in enumerate(doc.get("faults", [])):
        rec = f"faults[{k}]"
        kind = _get(entry, "type", str, file=file, record=rec)
        if kind in CHAIN_FAULTS:
            chain.append(chain_fault_from_entry(entry, sensors, file=file, record=rec))
            continue
        if kind not in ("double_hit", "clip"):
            raise ModelError(f"unknown fault type {kind!r}; expected 'double_hit', 'clip' or one of {', '.join(CHAIN_FAULTS)}", file=file, record=rec, field="type")
        point = _point(nominal, _get(entry, "point", str, file=file, record=rec), file=file, record=rec)
        dof = DOF(point.node, _get(entry, "direction", int, file=file, record=rec))
        if DOF(dof.node, dof.axis) not in hammer_dofs:
            raise ModelError(f"fault at {dof}, which is not a hammer DOF", file=file, record=rec, field="direction")
        hit = _get(entry, "hit", int, file=file, record=rec)
        if not 1 <= hit <= excitation.hits:
            raise ModelError(f"hit must lie in 1…{excitation.hits}; got {hit}", file=file, record=rec, field="hit")
        faults.append(Fault(kind, dof, hit, float(_get(entry, "ratio", (int, float), file=file, record=rec)),
                            float(_get(entry, "delay", (int, float), file=file, record=rec, default=0.02)),
                            _get(entry, "channel", str, file=file, record=rec, default="")))
    lines = []
    for k, line in enumerate(doc.get("geometry", {}).get("lines", [])):
        for name_ in line:
            _point(nominal, name_, file=file, record=f"geometry.lines[{k}]")
        lines.append(tuple(line))
    return Campaign(
        name=name,
        file=file,
        description=_get(head, "description", str, file=file, record="campaign", default=""),
        model_file=str(model_path),
        config=nominal.config,
        effects=tuple(effects),
        rayleigh=rayleigh,
        sensors=tuple(sensors),
        hammer=tuple(hammer),
        acquisition=acquisition,
        excitation=excitation,
        channels=channels,
        force_window=force_window,
        exp_window=exp_window,
        binary=binary,
        faults=tuple(faults),
        seed=seed,
        basis=basis,
        band=band,  # type: ignore[arg-type]
        lines=tuple(lines),
        nominal=nominal,
        chain_faults=tuple(chain),
    )


def chain_fault_from_entry(entry: Mapping[str, Any], sensors: Sequence[Sensor], *, file: str | None = None, record: str = "faults") -> ChainFault:
    """A ``[[faults]]`` entry of the measurement chain (:data:`CHAIN_FAULTS`), validated against
    the campaign's sensors; errors name the file, the entry and the field."""
    kind = entry.get("type")
    if kind not in CHAIN_FAULTS:
        raise ModelError(f"unknown chain fault {kind!r}; expected one of {', '.join(CHAIN_FAULTS)}", file=file, record=record, field="type")
    allowed = {"type", "note"} | {"hammer_calibration": {"factor"}, "sensor_gain": {"sensor", "factor"}, "sensor_sign": {"sensor"},
                                  "sensor_axis": {"sensor", "axis"}, "sensor_mass": {"sensor", "mass"}}[kind]
    extra = set(entry) - allowed
    if extra:
        raise ModelError(f"fault {kind!r} has no field(s) {sorted(extra)}; it takes {sorted(allowed - {'type', 'note'})}", file=file, record=record, field=sorted(extra)[0])
    sensor = None
    if kind != "hammer_calibration":
        name = _get(entry, "sensor", str, file=file, record=record)
        names = [s.name for s in sensors]
        if name not in names:
            raise ModelError(f"no sensor {name!r}; known: {', '.join(names)}", file=file, record=record, field="sensor")
        sensor = names.index(name)
    factor = 1.0
    if kind in ("hammer_calibration", "sensor_gain"):
        factor = _nonneg(_get(entry, "factor", (int, float), file=file, record=record), "factor", file=file, record=record, strict=True)
    axis = 0
    if kind == "sensor_axis":
        axis = _get(entry, "axis", int, file=file, record=record)
        s = sensors[sensor]  # type: ignore[index]
        if axis not in (1, 2, 3) or axis == s.axis:
            raise ModelError(f"axis must be 1, 2 or 3 and not the declared axis {s.axis}; got {axis}", file=file, record=record, field="axis")
    mass = 0.0
    if kind == "sensor_mass":
        mass = _nonneg(_get(entry, "mass", (int, float), file=file, record=record), "mass", file=file, record=record)
    return ChainFault(kind, sensor, float(factor), int(axis), float(mass))


def _with_base(doc: dict[str, Any], path: Path, file: str) -> dict[str, Any]:
    """A campaign may extend another (``[campaign] extends = "rollo_lab.toml"``): every section
    it declares replaces the base's, ``[campaign]`` key by key (the base's truth is kept unless
    the file declares its own ``[[effects]]``/``[damping]``)."""
    base_ref = doc.get("campaign", {}).get("extends")
    if base_ref is None:
        return doc
    base_path = path.parent / base_ref
    try:
        base = tomllib.loads(base_path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise ModelError(f"extends {base_ref!r}, which does not exist", file=file, record="campaign", field="extends") from None
    except tomllib.TOMLDecodeError as err:
        raise ModelError(f"the base campaign is not valid TOML: {err}", file=str(base_path)) from err
    if base.get("campaign", {}).get("extends"):
        raise ModelError("a base campaign cannot extend another", file=str(base_path), record="campaign", field="extends")
    merged = dict(base)
    for key, value in doc.items():
        merged[key] = {**base.get("campaign", {}), **value} if key == "campaign" else value
    merged["campaign"].pop("extends", None)
    if "model" in base.get("campaign", {}) and "model" not in doc.get("campaign", {}):
        merged["campaign"]["model"] = str((base_path.parent / base["campaign"]["model"]).resolve())
    return merged


def _point(model: FEModel, name: str, *, file: str, record: str) -> Any:
    if name not in model.points:
        raise ModelError(f"no point {name!r} in the model; known: {', '.join(sorted(model.points))}", file=file, record=record, field="point")
    return model.points[name]


def _check_effect_names(effect: Any, model: FEModel, *, file: str, record: str) -> None:
    s = model.structure
    known_regions = set(s.regions) | set(s.groups)
    region = getattr(effect, "region", None)
    kind = effect.type
    if kind in ("stiffness", "mass", "region_damping") and region not in known_regions:
        raise ModelError(f"unknown region {region!r}; known: {', '.join(sorted(known_regions))}", file=file, record=record, field="region")
    if kind == "joint" and effect.joint not in {l.name for l in s.rigid_links}:
        raise ModelError(f"unknown joint {effect.joint!r}; known: {', '.join(sorted(l.name for l in s.rigid_links if l.region == 'joints'))}", file=file, record=record, field="joint")
    if kind == "spires" and effect.spring not in model.springs:
        raise ModelError(f"unknown spring {effect.spring!r}; known: {', '.join(model.springs)}", file=file, record=record, field="spring")
    for p in getattr(effect, "points", ()) + tuple(x for x in (getattr(effect, "point", None), getattr(effect, "to", None)) if x):
        if p not in model.points:
            raise ModelError(f"unknown point {p!r}", file=file, record=record, field="points" if kind == "added_mass" else "point")
