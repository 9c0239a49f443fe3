"""Updating parameters and settings, read from a TOML file (format in docs/updating.md).

Each ``[[parameters]]`` entry is one continuous parameter and says how it changes the model, in
the words of the effects library (:mod:`correlation.virtual.effects`):

=============  ==========================================  ==========================================
``type``       fields                                      the model at value ``p``
=============  ==========================================  ==========================================
``stiffness``  ``region`` (region or group)                ``StiffnessScale(region, p)``
``mass``       ``region``                                  ``MassScale(region, p)``
``added_mass`` ``points`` (named points)                   ``AddedMass(points, p)`` (kg at each)
``bands``      –                                           ``BandStiffness(p)`` (N/m per direction)
``joint``      ``joint``, ``component``                    ``JointFlexibility(joint, …)``: ``p`` is the
               (``translational``/``rotational``),          updated component (N/m or N·m/rad), the
               ``other`` (the other component's value)      other stays at ``other``
``model``      ``parameter`` (a model-file parameter)      ``load_model(..., overrides={parameter: p})``
=============  ==========================================  ==========================================

Common fields: ``name`` (unique), ``start`` (default: 1 for scales, the file's value for
``model``), ``bounds = [lower, upper]`` (default ``[start/10, 10·start]``), ``typical`` (the size
the step is normalised by, default ``|start|``), ``step`` (relative finite-difference step, for
``model`` parameters).

Settings in ``[update]``: ``config``, ``modes`` (FE modes solved), ``band_hz``, ``min_macx``,
``frequency_weight``, ``frequency_window`` (pairing; the window in percent, 0 for none), ``shape_weight`` (weight of the ``1 − MACX`` residuals),
``regularisation``, ``max_iterations``, ``tolerance``, ``weighting`` (``"uniform"`` or ``"std"``:
frequency residuals divided by the test's relative frequency standard deviation).
``[spires]``: ``search`` (bool), ``test`` (CSV, default the model file's ``[spires] test``; none
declared: the search is skipped, saying so), ``spring`` (``"declared"``: the model file's
``[spires] overrides``, or ``"own"``; ``"compact"``/``"robot"`` the earlier names), ``max_inactive``, ``range_rule``, ``springs`` (the model's springs the result is applied
to; default all). ``[damping]``: ``fit`` (bool), ``weights``, ``exclude`` (test mode numbers).
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, Literal, Mapping

from ema.errors import InputError, ModelError

from correlation.compare.pairing import DEFAULT_FREQUENCY_WINDOW, window_setting

__all__ = ["Parameter", "UpdateSettings", "SpiresSettings", "DampingSettings", "UpdateSetup", "load_update_setup", "parameter_effect", "check_target", "PARAMETER_TYPES"]

PARAMETER_TYPES: tuple[str, ...] = ("stiffness", "mass", "added_mass", "bands", "joint", "model")
_FIELDS: Mapping[str, set[str]] = {
    "stiffness": {"region"},
    "mass": {"region"},
    "added_mass": {"points"},
    "bands": set(),
    "joint": {"joint", "component", "other"},
    "model": {"parameter"},
}
_COMMON = {"name", "type", "start", "bounds", "typical", "step", "note"}


@dataclass(frozen=True)
class Parameter:
    """One continuous updating parameter (see the module notes for ``kind``).

    ``target`` is the region, the points, the joint or the model parameter; ``lower``/``upper`` the
    bounds; ``typical`` normalises the step (``x = p / typical``); ``step`` is the relative
    finite-difference step (``model`` parameters only).
    """

    name: str
    kind: Literal["stiffness", "mass", "added_mass", "bands", "joint", "model"]
    target: str | tuple[str, ...]
    start: float
    lower: float
    upper: float
    typical: float = 1.0
    component: str = ""
    other: float = 0.0
    step: float = 1e-3

    def __post_init__(self) -> None:
        where = f"parameter {self.name!r}"
        if self.kind not in PARAMETER_TYPES:
            raise ModelError(f"{where}: unknown type {self.kind!r}; expected one of {', '.join(PARAMETER_TYPES)}", field="type")
        for key in ("start", "lower", "upper", "typical", "step", "other"):
            v = float(getattr(self, key))
            if not math.isfinite(v):
                raise ModelError(f"{where}: {key} must be finite; got {v}", field=key)
            object.__setattr__(self, key, v)
        if not self.lower < self.upper:
            raise ModelError(f"{where}: bounds must have lower < upper; got [{self.lower:g}, {self.upper:g}]", field="bounds")
        if not self.lower <= self.start <= self.upper:
            raise ModelError(f"{where}: start {self.start:g} is outside the bounds [{self.lower:g}, {self.upper:g}]", field="start")
        if self.kind in ("stiffness", "mass", "bands", "joint") and self.lower <= 0:
            raise ModelError(f"{where}: a {self.kind} parameter must stay > 0; lower bound {self.lower:g}", field="bounds")
        if self.kind == "added_mass" and self.lower < 0:
            raise ModelError(f"{where}: an added mass must stay >= 0 kg; lower bound {self.lower:g}", field="bounds")
        if self.typical <= 0:
            raise ModelError(f"{where}: typical must be > 0; got {self.typical:g}", field="typical")
        if not 0 < self.step < 0.5:
            raise ModelError(f"{where}: step must be a relative step in (0, 0.5); got {self.step:g}", field="step")
        if self.kind == "joint" and self.component not in ("translational", "rotational"):
            raise ModelError(f"{where}: component must be 'translational' or 'rotational'; got {self.component!r}", field="component")

    @property
    def analytic(self) -> bool:
        """True when the derivative of K or M is exact and cheap (everything but ``model``)."""
        return self.kind != "model"


@dataclass(frozen=True)
class UpdateSettings:
    """Settings of the continuous update (see :func:`correlation.update.sensitivity.update_parameters`)."""

    config: str | None = None  # None: the model file's own (its [model] configuration, else its first)
    modes: int = 20
    band_hz: tuple[float, float] = (0.0, math.inf)
    min_macx: float = 0.5
    frequency_weight: float = 0.1
    frequency_window: float | None = DEFAULT_FREQUENCY_WINDOW
    shape_weight: float = 0.1
    regularisation: float = 0.0
    max_iterations: int = 30
    tolerance: float = 1e-6
    weighting: Literal["uniform", "std"] = "uniform"

    def __post_init__(self) -> None:
        if self.modes < 1:
            raise InputError(f"modes must be >= 1; got {self.modes}", field="modes")
        lo, hi = (float(v) for v in self.band_hz)
        if not (0 <= lo < hi):
            raise InputError(f"band_hz must be [lo, hi] with 0 <= lo < hi; got {list(self.band_hz)}", field="band_hz")
        object.__setattr__(self, "band_hz", (lo, hi))
        if not 0 <= self.min_macx <= 1:
            raise InputError(f"min_macx must lie in [0, 1]; got {self.min_macx}", field="min_macx")
        if self.frequency_window is not None:  # None: no window; 0 means the same (as a file writes it)
            object.__setattr__(self, "frequency_window", window_setting(self.frequency_window))
        for key in ("frequency_weight", "shape_weight", "regularisation"):
            v = float(getattr(self, key))
            if not (math.isfinite(v) and v >= 0):
                raise InputError(f"{key} must be finite and >= 0; got {v}", field=key)
        if self.max_iterations < 1:
            raise InputError(f"max_iterations must be >= 1; got {self.max_iterations}", field="max_iterations")
        if not self.tolerance > 0:
            raise InputError(f"tolerance must be > 0; got {self.tolerance}", field="tolerance")
        if self.weighting not in ("uniform", "std"):
            raise InputError(f"weighting must be 'uniform' or 'std'; got {self.weighting!r}", field="weighting")


#: ``[spires] spring``: the model file's declared overrides, or its own spring (and their earlier names).
SPRING_CHOICES = ("declared", "own", "compact", "robot")  # also the choices of `modalcorr spires --spring`


@dataclass(frozen=True)
class SpiresSettings:
    """The inactive-spires search run before the continuous update."""

    search: bool = False
    test: str | None = None
    spring: str = "declared"
    max_inactive: float = 4
    range_rule: str = "planes"
    springs: tuple[str, ...] | None = None


@dataclass(frozen=True)
class DampingSettings:
    """The Rayleigh fit after the update (on the paired test modes)."""

    fit: bool = True
    weights: str = "none"
    exclude: tuple[int, ...] = ()


@dataclass(frozen=True)
class UpdateSetup:
    """A parameter file: the parameters and the settings."""

    parameters: tuple[Parameter, ...]
    settings: UpdateSettings = field(default_factory=UpdateSettings)
    spires: SpiresSettings = field(default_factory=SpiresSettings)
    damping: DampingSettings = field(default_factory=DampingSettings)
    file: str = ""

    def __post_init__(self) -> None:
        names = [p.name for p in self.parameters]
        dup = sorted({n for n in names if names.count(n) > 1})
        if dup:
            raise ModelError(f"parameter name {dup[0]!r} is used twice", file=self.file or None, field="name")
        object.__setattr__(self, "parameters", tuple(self.parameters))


def parameter_effect(parameter: Parameter, value: float) -> Any:
    """The effect (:mod:`correlation.virtual.effects`) that sets ``parameter`` to ``value``
    (None for ``model`` parameters, which are model-file overrides)."""
    from correlation.virtual.effects import AddedMass, BandStiffness, JointFlexibility, MassScale, StiffnessScale

    kind = parameter.kind
    if kind == "stiffness":
        return StiffnessScale(str(parameter.target), float(value))
    if kind == "mass":
        return MassScale(str(parameter.target), float(value))
    if kind == "added_mass":
        return AddedMass(tuple(parameter.target), float(value))
    if kind == "bands":
        return BandStiffness(float(value))
    if kind == "joint":
        t, r = (value, parameter.other) if parameter.component == "translational" else (parameter.other, value)
        return JointFlexibility(str(parameter.target), float(t), float(r))
    return None


def check_target(kind: str, target: Any, model: Any, *, file: str, record: str) -> None:
    """Refuse names the model does not have (region, point, joint, model parameter), naming
    ``file``, ``record`` and the field."""
    s = model.structure
    if kind in ("stiffness", "mass"):
        known = set(s.regions) | set(s.groups)
        if target not in known:
            raise ModelError(f"no region or group {target!r} in the model; known: {', '.join(sorted(known))}", file=file, record=record, field="region")
    elif kind == "added_mass":
        for p in target:
            if p not in model.points:
                raise ModelError(f"no point {p!r} in the model; known: {', '.join(sorted(model.points))}", file=file, record=record, field="points")
    elif kind == "joint":
        joints = [l.name for l in s.rigid_links if l.name and len(l.slaves) == 1]  # a spring's locked spires are not joints
        if target not in joints:
            raise ModelError(f"no rigid joint {target!r} in the model; known: {', '.join(sorted(set(joints)))}", file=file, record=record, field="joint")
    elif kind == "bands":
        if not s.suspension:
            raise ModelError(f"the model has no suspension (no springs to ground in configuration {model.config!r})", file=file, record=record, field="type")
    elif kind == "model":
        if target not in model.parameters:
            raise ModelError(f"no model parameter {target!r} in {model.file}; known: {', '.join(model.parameters)}", file=file, record=record, field="parameter")


def _number(entry: Mapping[str, Any], key: str, *, file: str, record: str, default: Any = None) -> float:
    if key not in entry:
        if default is None:
            raise ModelError(f"missing {key!r}", file=file, record=record, field=key)
        return float(default)
    v = entry[key]
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise ModelError(f"{key} must be a number; got {v!r}", file=file, record=record, field=key)
    return float(v)


def _parameter(entry: Any, k: int, model: Any, file: str) -> Parameter:
    record = f"parameters[{k}]"
    if not isinstance(entry, dict):
        raise ModelError("each [[parameters]] entry must be a table", file=file, record=record)
    name = entry.get("name")
    if not isinstance(name, str) or not name:
        raise ModelError("missing 'name' (a non-empty string)", file=file, record=record, field="name")
    record = f"parameters[{k}] {name!r}"
    kind = entry.get("type")
    if kind not in PARAMETER_TYPES:
        raise ModelError(f"unknown type {kind!r}; expected one of {', '.join(PARAMETER_TYPES)}", file=file, record=record, field="type")
    extra = set(entry) - _COMMON - _FIELDS[kind]
    if extra:
        raise ModelError(f"a {kind!r} parameter has no field(s) {sorted(extra)}; it takes {sorted(_COMMON | _FIELDS[kind])}", file=file, record=record, field=sorted(extra)[0])
    target: Any = ""
    component, other = "", 0.0
    if kind in ("stiffness", "mass"):
        target = entry.get("region")
        if not isinstance(target, str):
            raise ModelError("missing 'region' (a region or group name)", file=file, record=record, field="region")
    elif kind == "added_mass":
        pts = entry.get("points")
        pts = [pts] if isinstance(pts, str) else pts
        if not isinstance(pts, list) or not pts or not all(isinstance(p, str) for p in pts):
            raise ModelError("missing 'points' (a list of named points)", file=file, record=record, field="points")
        target = tuple(pts)
    elif kind == "joint":
        target = entry.get("joint")
        if not isinstance(target, str):
            raise ModelError("missing 'joint' (a named rigid joint)", file=file, record=record, field="joint")
        component = entry.get("component", "rotational")
        other = _number(entry, "other", file=file, record=record)
    elif kind == "model":
        target = entry.get("parameter")
        if not isinstance(target, str):
            raise ModelError("missing 'parameter' (a model-file parameter)", file=file, record=record, field="parameter")
    elif kind == "bands":
        target = "bands"
    if model is not None:
        check_target(kind, target, model, file=file, record=record)
    if kind in ("stiffness", "mass"):
        default_start: Any = 1.0
    elif kind == "model" and model is not None:
        default_start = model.parameters[target]
    elif kind == "bands" and model is not None:
        default_start = model.structure.suspension_springs()[0].value
    else:
        default_start = None
    start = _number(entry, "start", file=file, record=record, default=default_start)
    if "bounds" in entry:
        b = entry["bounds"]
        if not (isinstance(b, list) and len(b) == 2 and all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in b)):
            raise ModelError(f"bounds must be [lower, upper]; got {b!r}", file=file, record=record, field="bounds")
        lower, upper = float(b[0]), float(b[1])
    else:
        if start <= 0:
            raise ModelError("give bounds for a parameter that starts at or below 0", file=file, record=record, field="bounds")
        lower, upper = start / 10.0, start * 10.0
    typical = _number(entry, "typical", file=file, record=record, default=abs(start) if start != 0 else (upper - lower))
    step = _number(entry, "step", file=file, record=record, default=1e-3)
    try:
        return Parameter(name, kind, target, start, lower, upper, typical, component, other, step)
    except ModelError as err:
        raise ModelError(err.message, file=file, record=record, field=err.field) from err


def _table(raw: Mapping[str, Any], key: str, file: str) -> dict[str, Any]:
    value = raw.get(key, {})
    if not isinstance(value, dict):
        raise ModelError(f"[{key}] must be a table", file=file, record=key)
    return value


def load_update_setup(path: str | Path, model: Any = None) -> UpdateSetup:
    """Read and validate a parameter file.

    Parameters
    ----------
    path
        The TOML file.
    model
        The FE model the parameters act on: region, point, joint and model-parameter names are
        checked against it.

    Raises
    ------
    ModelError
        Naming the file, the entry (``parameters[2] 'left_leg'``) and the field: an unknown type or
        field, a region / point / joint / parameter the model does not have, bounds that exclude
        the start, a duplicate name …
    """
    p = Path(path)
    file = str(p)
    try:
        raw = tomllib.loads(p.read_text(encoding="utf-8"))
    except OSError as err:
        raise InputError(f"cannot read the parameter file: {err.strerror}", file=file) from err
    except tomllib.TOMLDecodeError as err:
        raise ModelError(f"not a valid TOML file: {err}", file=file) from err
    unknown = set(raw) - {"update", "parameters", "spires", "damping"}
    if unknown:
        raise ModelError(f"unknown table(s) {sorted(unknown)}; expected [update], [[parameters]], [spires], [damping]", file=file, record=sorted(unknown)[0])
    entries = raw.get("parameters", [])
    if not isinstance(entries, list):
        raise ModelError("[[parameters]] must be an array of tables", file=file, record="parameters")
    params = tuple(_parameter(e, k, model, file) for k, e in enumerate(entries))
    up = _table(raw, "update", file)
    allowed = {"config", "modes", "band_hz", "min_macx", "frequency_weight", "frequency_window", "shape_weight", "regularisation", "max_iterations", "tolerance", "weighting"}
    extra = set(up) - allowed
    if extra:
        raise ModelError(f"unknown setting(s) {sorted(extra)}; allowed: {sorted(allowed)}", file=file, record="update", field=sorted(extra)[0])
    try:
        settings = UpdateSettings(**{k: (tuple(v) if k == "band_hz" else v) for k, v in up.items()})
        if settings.config is None and model is not None:
            settings = replace(settings, config=model.config)
    except (InputError, TypeError) as err:
        f = getattr(err, "field", None)
        raise ModelError(getattr(err, "message", str(err)), file=file, record="update", field=f) from err
    sp_raw = _table(raw, "spires", file)
    allowed_sp = {"search", "test", "spring", "max_inactive", "range_rule", "springs"}
    extra = set(sp_raw) - allowed_sp
    if extra:
        raise ModelError(f"unknown setting(s) {sorted(extra)}; allowed: {sorted(allowed_sp)}", file=file, record="spires", field=sorted(extra)[0])
    test = sp_raw.get("test")
    if test is not None:
        test = str((p.parent / test) if not Path(test).is_absolute() else test)
    if sp_raw.get("spring", "declared") not in SPRING_CHOICES:
        raise ModelError(f"spring must be one of {', '.join(SPRING_CHOICES)}; got {sp_raw.get('spring')!r}", file=file, record="spires", field="spring")
    springs = sp_raw.get("springs")
    if springs is not None and model is not None:
        for s in springs:
            if s not in model.springs:
                raise ModelError(f"no spring {s!r} in the model; known: {', '.join(model.springs)}", file=file, record="spires", field="springs")
    spires = SpiresSettings(
        bool(sp_raw.get("search", False)), test, str(sp_raw.get("spring", "declared")),
        float(sp_raw.get("max_inactive", 4)), str(sp_raw.get("range_rule", "planes")), None if springs is None else tuple(springs),
    )
    dm = _table(raw, "damping", file)
    extra = set(dm) - {"fit", "weights", "exclude"}
    if extra:
        raise ModelError(f"unknown setting(s) {sorted(extra)}; allowed: ['exclude', 'fit', 'weights']", file=file, record="damping", field=sorted(extra)[0])
    damping = DampingSettings(bool(dm.get("fit", True)), str(dm.get("weights", "none")), tuple(int(x) for x in dm.get("exclude", ())))
    return UpdateSetup(params, settings, spires, damping, file)
