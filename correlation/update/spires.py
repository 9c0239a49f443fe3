"""Inactive spires: a discrete search against the fixed–free spring test (Lisitano et al. 2021, App. A).

The spires at each end of a helical spring that sit on the attachment's plug (an interference fit)
do not deform; the model locks them by rigid links to the attachment. How many are locked cannot
be measured, so the paper tuned it on a hammer test of one spring with its two attachments, lower
end clamped (Table A1): "two spires for each extremity". :func:`search_inactive_spires` repeats
that search: every combination of ``0 … max_inactive`` locked spires at the base (clamped) end and
at the top (free) end, the model's modes paired with the measured ones by description, and the
candidate with the smallest sum of squared relative frequency errors wins. Only the rigid links
change between candidates, so the matrices are assembled once and only ``T`` is rebuilt.

Ranges. Table A1 gives the first and second bending as ranges (29.6–35.0 Hz, 187.47–210.32 Hz):
the two bending planes of the spring. With ``range_rule="planes"`` (default) the lower value is
paired with the model's lower mode of that description and the upper with the upper one, as both
columns of Table A1 list them; ``"interval"`` takes the range as an interval that any model value
inside matches exactly (zero residual), and a value outside is compared with the nearer end.

Which spring, against what. The model file declares its spring test (paths relative to the model
file)::

    [spires]
    test = "../tables/table_a1.csv"       # the measured spring test (read_spring_test)
    overrides = "spring_test_a1.toml"     # [overrides] of the spring-test configuration's parameters

``overrides="declared"`` (default) runs the search on the spring-test configuration with the
declared overrides, or on the model's own spring when the file declares none; ``"own"`` always on
the model's own spring. A model that declares no test needs one given (``target``). Rollo's file
declares Table A1 and the compact spring fitted to it: its module spring cannot reach Table A1
(docs/model.md: its axial mode is at 16 Hz against 95 Hz); docs/updating.md gives what the search
finds on each.
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any, Literal, Mapping, Sequence

import numpy as np

from ema.errors import InputError

__all__ = [
    "SpringTest",
    "SpiresCandidate",
    "SpiresSearch",
    "read_spring_test",
    "declared_spring_test",
    "declared_spring_overrides",
    "with_inactive_spires_per_end",
    "evaluate_spires",
    "search_inactive_spires",
]

RangeRule = Literal["planes", "interval"]
RANGE_RULES: tuple[str, ...] = ("planes", "interval")


@dataclass(frozen=True, eq=False)
class SpringTest:
    """Measured natural frequencies of the spring test, grouped by mode description.

    Attributes
    ----------
    descriptions
        One per measured value (``"1st bending"`` …, as the model describes its modes).
    frequency
        Measured natural frequencies (Hz), ``(n,)``; values of the same description are the
        planes of one mode family, sorted ascending.
    lines
        Line of the file each value came from (for error messages).
    source
        The file read.
    """

    descriptions: tuple[str, ...]
    frequency: np.ndarray
    lines: tuple[int, ...] = ()
    source: str = ""

    def __post_init__(self) -> None:
        f = np.array(self.frequency, dtype=float).reshape(-1)
        if f.size != len(self.descriptions) or f.size == 0:
            raise InputError(f"{f.size} frequencies for {len(self.descriptions)} descriptions; give one description per value", file=self.source or None, field="frequency")
        if not np.all(np.isfinite(f) & (f > 0)):
            raise InputError("spring-test frequencies must be finite and > 0 Hz", file=self.source or None, field="frequency")
        f.setflags(write=False)
        object.__setattr__(self, "frequency", f)
        object.__setattr__(self, "descriptions", tuple(str(d).strip() for d in self.descriptions))

    @property
    def groups(self) -> dict[str, np.ndarray]:
        """Description → its measured values, ascending (first appearance order)."""
        out: dict[str, list[float]] = {}
        for d, f in zip(self.descriptions, self.frequency):
            out.setdefault(d, []).append(float(f))
        return {d: np.sort(np.array(v)) for d, v in out.items()}


def read_spring_test(path: str | Path) -> SpringTest:
    """Read a spring-test table (e.g. the one a model file declares, :func:`declared_spring_test`).

    Two layouts, detected from the header (lines starting with ``#`` are comments):

    - Table A1: ``description``, ``exp_low_hz``, ``exp_high_hz`` (a single value has low = high;
      a range gives two values, the two planes); other columns are ignored;
    - measured: ``description``, ``frequency_hz``, one row per identified mode (rows sharing a
      description are the planes of one mode family).

    Raises
    ------
    InputError
        Naming the file, the line and the column: a missing column, an empty or non-numeric cell,
        a frequency that is not > 0, low above high.
    """
    p = Path(path)
    where = str(p)
    try:
        text = p.read_text(encoding="utf-8")
    except OSError as err:
        raise InputError(f"cannot read the spring-test table: {err.strerror}", file=where) from err
    numbered = [(k + 1, line) for k, line in enumerate(text.splitlines()) if line.strip() and not line.lstrip().startswith("#")]
    if not numbered:
        raise InputError("the spring-test table is empty", file=where)
    reader = csv.reader([line for _, line in numbered])
    header = [h.strip() for h in next(reader)]
    head_line = numbered[0][0]
    if "description" not in header:
        raise InputError(f"expected a 'description' column; the header has {header}", file=where, record=head_line, field="description")
    if {"exp_low_hz", "exp_high_hz"} <= set(header):
        value_columns = ("exp_low_hz", "exp_high_hz")
    elif "frequency_hz" in header:
        value_columns = ("frequency_hz",)
    else:
        raise InputError(
            f"expected columns exp_low_hz and exp_high_hz (Table A1) or frequency_hz (measured); the header has {header}",
            file=where, record=head_line, field="frequency_hz",
        )
    descriptions: list[str] = []
    values: list[float] = []
    lines: list[int] = []
    for (line_no, _), row in zip(numbered[1:], reader):
        cells = dict(zip(header, (c.strip() for c in row)))
        desc = cells.get("description", "")
        if not desc:
            raise InputError("description is empty", file=where, record=line_no, field="description")
        nums = []
        for col in value_columns:
            raw = cells.get(col, "")
            if raw == "":
                raise InputError("cell is empty", file=where, record=line_no, field=col)
            try:
                v = float(raw)
            except ValueError:
                raise InputError(f"expected a number; got {raw!r}", file=where, record=line_no, field=col) from None
            if not (math.isfinite(v) and v > 0):
                raise InputError(f"frequency must be finite and > 0 Hz; got {raw}", file=where, record=line_no, field=col)
            nums.append(v)
        if len(nums) == 2:
            if nums[0] > nums[1]:
                raise InputError(f"exp_low_hz {nums[0]} is above exp_high_hz {nums[1]}", file=where, record=line_no, field="exp_low_hz")
            if nums[0] == nums[1]:
                nums = nums[:1]
        for v in nums:
            descriptions.append(desc)
            values.append(v)
            lines.append(line_no)
    if not values:
        raise InputError("the spring-test table has a header but no rows", file=where, record=head_line)
    return SpringTest(tuple(descriptions), np.array(values), tuple(lines), where)


def declared_spring_test(model_path: str | Path | None = None) -> Path | None:
    """The spring-test table the model file declares in ``[spires] test`` (default model: the
    shipped one), or None."""
    from correlation.fe.model import declared_file

    return declared_file(model_path, "spires", "test")


def declared_spring_overrides(model_path: str | Path | None = None) -> dict[str, float]:
    """The overrides of the spring-test configuration the model file declares in ``[spires]
    overrides`` (a file with an ``[overrides]`` table, :func:`~correlation.fe.model.read_overrides`),
    empty when it declares none (the model's own spring)."""
    from correlation.fe.model import declared_file, read_overrides

    path = declared_file(model_path, "spires", "overrides")
    return {} if path is None else read_overrides(path)


def _locked_steps(n: float, e: int, *, spring: str, end: str) -> int:
    steps = n * e
    if not (math.isfinite(n) and n >= 0) or abs(steps - round(steps)) > 1e-9:
        raise InputError(f"spring {spring!r}: {end} inactive spires must be >= 0 and a multiple of 1/{e}; got {n}", field=f"n_inactive_{end}")
    return int(round(steps))


def with_inactive_spires_per_end(model: Any, base: float, top: float, *, springs: Sequence[str] | None = None) -> Any:
    """A copy of an FE model with ``base`` and ``top`` locked spires at the two ends of its springs.

    ``base`` is the end at the spring's base attachment (the clamped end in the spring test, the
    lower end in the robot), ``top`` the other. Only the two rigid links of each spring change, so
    ``Assembly.with_structure`` rebuilds ``T`` alone. (``FEModel.with_inactive_spires`` sets the
    same number at both ends; ``model.springs`` keeps the file's symmetric count.)

    Raises
    ------
    InputError
        An unknown spring, a count that is not a multiple of ``1 / elements_per_spire``, or counts
        that leave no active spire.
    """
    names = list(model.springs) if springs is None else list(springs)
    for name in names:
        if name not in model.springs:
            raise InputError(f"no spring {name!r}; known: {', '.join(model.springs)}", field="springs")
    from correlation.fe.assembly import RigidLink

    replaced: dict[str, RigidLink] = {}
    for name in names:
        info = model.springs[name]
        e = info.spring.elements_per_spire
        ids = info.node_ids
        steps = len(ids) - 1
        lb = _locked_steps(float(base), e, spring=name, end="base")
        lt = _locked_steps(float(top), e, spring=name, end="top")
        if lb + lt >= steps:
            raise InputError(
                f"spring {name!r}: {base:g} + {top:g} locked spires leave no active spire out of {info.spring.n_total:g}",
                field="n_inactive",
            )
        replaced[f"{info.region} lower spires"] = RigidLink(info.base_master, tuple(ids[: lb + 1]), info.region, name=f"{info.region} lower spires")
        replaced[f"{info.region} upper spires"] = RigidLink(info.top_master, tuple(ids[steps - lt :]), info.region, name=f"{info.region} upper spires")
    links = tuple(replaced.get(link.name, link) for link in model.structure.rigid_links)
    return replace(model, structure=model.structure.with_rigid_links(links))


@dataclass(frozen=True, eq=False)
class SpiresCandidate:
    """One candidate of the search and its fit.

    ``frequency[k]`` is the model frequency (Hz) paired with measured value ``k``; ``residual[k]``
    its relative error ``(f_model − f_test)/f_test`` under the search's range rule (0 inside a
    range with ``"interval"``); ``by_frequency[k]`` is True when no model mode had the description
    and the nearest unused mode was taken instead; ``cost`` is ``Σ residual²``.
    """

    base: float
    top: float
    frequency: np.ndarray
    residual: np.ndarray
    by_frequency: np.ndarray
    descriptions: tuple[str, ...]

    @property
    def cost(self) -> float:
        return float(np.sum(np.square(self.residual)))

    @property
    def rms(self) -> float:
        """Root-mean-square relative error."""
        return float(np.sqrt(np.mean(np.square(self.residual))))

    @property
    def max_error(self) -> float:
        return float(np.max(np.abs(self.residual)))


@dataclass(frozen=True, eq=False)
class SpiresSearch:
    """Result of :func:`search_inactive_spires`.

    Attributes
    ----------
    candidates
        Every candidate tried, in search order (base outer, top inner).
    target
        The measured spring test.
    spring
        Name of the spring searched and its total spires.
    range_rule
        How ranges were compared (``"planes"`` or ``"interval"``).
    overrides
        The model overrides used (empty: the model file's own spring).
    """

    candidates: tuple[SpiresCandidate, ...]
    target: SpringTest
    spring: str
    n_total: float
    range_rule: str
    overrides: Mapping[str, float]
    model_file: str = ""

    @property
    def best(self) -> SpiresCandidate:
        return min(self.candidates, key=lambda c: (c.cost, c.base + c.top))

    @property
    def n_inactive(self) -> dict[str, float]:
        """The best number of locked spires per end: ``{"base": …, "top": …}``."""
        b = self.best
        return {"base": b.base, "top": b.top}

    @property
    def at_bound(self) -> bool:
        """True when the best candidate lies on the edge of the searched grid (the optimum may be outside)."""
        hi = max(max(c.base for c in self.candidates), max(c.top for c in self.candidates))
        b = self.best
        return b.base in (0.0, hi) or b.top in (0.0, hi)

    def to_frame(self) -> "Any":
        """One row per candidate: ``base``, ``top``, ``cost``, ``rms_pct``, ``max_error_pct``, then
        the model frequency and residual (percent) for every measured value."""
        import pandas as pd

        rows = []
        for c in self.candidates:
            row: dict[str, Any] = {"base": c.base, "top": c.top, "cost": c.cost, "rms_pct": 100 * c.rms, "max_error_pct": 100 * c.max_error}
            for k, (d, f, r) in enumerate(zip(self.target.descriptions, c.frequency, c.residual)):
                row[f"f{k + 1}_hz"] = float(f)
                row[f"r{k + 1}_pct"] = 100 * float(r)
            rows.append(row)
        return pd.DataFrame(rows)

    def to_dict(self) -> dict[str, Any]:
        """A JSON-able summary: ``n_inactive`` (per end), the target and every candidate's residuals."""
        b = self.best
        return {
            "n_inactive": self.n_inactive,
            "spring": self.spring,
            "n_total": self.n_total,
            "range_rule": self.range_rule,
            "overrides": dict(self.overrides),
            "model": self.model_file,
            "at_bound": self.at_bound,
            "best": {"cost": b.cost, "rms_pct": 100 * b.rms, "max_error_pct": 100 * b.max_error},
            "target": {"source": self.target.source, "descriptions": list(self.target.descriptions), "frequency_hz": self.target.frequency.tolist()},
            "candidates": [
                {
                    "base": c.base, "top": c.top, "cost": c.cost, "rms_pct": 100 * c.rms, "max_error_pct": 100 * c.max_error,
                    "frequency_hz": c.frequency.tolist(), "residual": c.residual.tolist(),
                    "paired_by_frequency": c.by_frequency.tolist(), "model_descriptions": list(c.descriptions),
                }
                for c in self.candidates
            ],
        }

    def __repr__(self) -> str:
        b = self.best
        return (f"SpiresSearch({len(self.candidates)} candidates on {self.spring!r}: best base {b.base:g}, top {b.top:g}, "
                f"rms {100 * b.rms:.2f} %, rule {self.range_rule!r})")


def _residuals(target: SpringTest, frequency: np.ndarray, descriptions: Sequence[str], rule: str) -> tuple[np.ndarray, np.ndarray, np.ndarray, tuple[str, ...]]:
    """Pair measured values with model modes by description; relative residuals under ``rule``."""
    used: set[int] = set()
    n = target.frequency.size
    f_model = np.full(n, np.nan)
    res = np.zeros(n)
    by_freq = np.zeros(n, dtype=bool)
    model_desc = [""] * n
    order = np.argsort(frequency, kind="stable")
    positions: dict[str, list[int]] = {}
    for k, d in enumerate(target.descriptions):
        positions.setdefault(d, []).append(k)
    for desc, ks in positions.items():
        ks = sorted(ks, key=lambda k: target.frequency[k])
        picks = [int(j) for j in order if int(j) not in used and descriptions[int(j)].startswith(desc)][: len(ks)]
        used.update(picks)
        flags = [False] * len(picks)
        while len(picks) < len(ks):  # the model has no (more) mode of this description: nearest unused
            want = target.frequency[ks[len(picks)]]
            free = [int(j) for j in order if int(j) not in used]
            if not free:
                raise InputError(f"the model has fewer modes than the spring test has values; ask for more modes", field="count")
            j = min(free, key=lambda j: abs(math.log(frequency[j] / want)))
            picks.append(j)
            flags.append(True)
            used.add(j)
        pairs = sorted(zip(picks, flags), key=lambda pf: frequency[pf[0]])
        values = target.frequency[ks]
        lo, hi = float(values.min()), float(values.max())
        for k, (j, flag), v in zip(ks, pairs, values):
            fm = float(frequency[j])
            f_model[k] = fm
            by_freq[k] = flag
            model_desc[k] = descriptions[j]
            if rule == "interval" and len(ks) > 1:
                res[k] = fm / lo - 1.0 if fm < lo else fm / hi - 1.0 if fm > hi else 0.0
            else:
                res[k] = fm / v - 1.0
    return f_model, res, by_freq, tuple(model_desc)


def evaluate_spires(model: Any, base: float, top: float, target: SpringTest, *, assembly: Any = None, spring: str | None = None,
                    range_rule: RangeRule = "planes", count: int = 10) -> SpiresCandidate:
    """Fit of one candidate: the spring-test model with ``base``/``top`` locked spires against ``target``."""
    if range_rule not in RANGE_RULES:
        raise InputError(f"range_rule must be one of {RANGE_RULES}; got {range_rule!r}", field="range_rule")
    names = None if spring is None else [spring]
    variant = with_inactive_spires_per_end(model, base, top, springs=names)
    a = (assembly or model.assemble()).with_structure(variant.structure)
    modes = variant.modes(count, assembly=a, method="lanczos")
    flex = ~np.asarray(modes.rigid)
    f = np.asarray(modes.frequency)[flex]
    desc = [d for d, keep in zip(modes.descriptions, flex) if keep]
    fm, res, byf, md = _residuals(target, f, desc, range_rule)
    return SpiresCandidate(float(base), float(top), fm, res, byf, md)


def search_inactive_spires(
    target: SpringTest | str | Path | None = None,
    *,
    model_path: str | Path | None = None,
    overrides: Mapping[str, float] | Literal["declared", "own", "compact", "robot"] = "declared",
    spring: str | None = None,
    max_inactive: float = 4,
    step: float = 1.0,
    range_rule: RangeRule = "planes",
    count: int = 10,
) -> SpiresSearch:
    """Search the number of inactive (locked) spires per end against a spring test.

    Parameters
    ----------
    target
        The measured spring test, or the path of its CSV table (see :func:`read_spring_test`);
        default the table the model file declares (``[spires] test``).
    model_path
        Model file whose ``[model]`` table names its spring-test configuration (``spring_test``);
        default the shipped Rollo model.
    overrides
        ``"declared"`` (default): the overrides the model file declares (``[spires] overrides``,
        :func:`declared_spring_overrides`; none: the model's own spring); ``"own"``: the model's
        own spring; or a mapping of parameter overrides. ``"compact"`` and ``"robot"`` are the
        earlier names of ``"declared"`` and ``"own"``.
    spring
        The spring searched (default: the configuration's only spring).
    max_inactive, step
        Candidates ``0, step, …, max_inactive`` locked spires at each end (``step`` a multiple of
        ``1 / elements_per_spire``); every (base, top) combination is tried.
    range_rule
        ``"planes"`` or ``"interval"`` (module notes).
    count
        Modes solved per candidate.

    Returns
    -------
    SpiresSearch
        Every candidate's residuals and the best one (``.n_inactive``).
    """
    from correlation.fe.model import declared_configuration, default_model_path, load_model

    if range_rule not in RANGE_RULES:
        raise InputError(f"range_rule must be one of {RANGE_RULES}; got {range_rule!r}", field="range_rule")
    config = declared_configuration(model_path, "spring_test")
    if target is None:
        target = declared_spring_test(model_path)
        if target is None:
            raise InputError("no spring test given and the model file declares none ([spires] test = \"<table.csv>\")",
                             file=str(model_path or default_model_path()), record="spires", field="test")
    if not isinstance(target, SpringTest):
        target = read_spring_test(target)
    if isinstance(overrides, str):
        if overrides in ("declared", "compact"):
            ov = declared_spring_overrides(model_path)
        elif overrides in ("own", "robot"):
            ov = {}
        else:
            raise InputError(f"overrides must be 'declared', 'own' or a mapping; got {overrides!r}", field="overrides")
    else:
        ov = {k: float(v) for k, v in overrides.items()}
    if not (math.isfinite(step) and step > 0) or not (math.isfinite(max_inactive) and max_inactive >= 0):
        raise InputError(f"need step > 0 and max_inactive >= 0; got step {step}, max_inactive {max_inactive}", field="step")
    model = load_model(model_path, config=config, overrides=ov)
    if spring is None:
        if len(model.springs) != 1:
            raise InputError(f"the spring-test configuration {model.config!r} has {len(model.springs)} springs; name one ({', '.join(model.springs)})", file=model.file, field="spring")
        spring = next(iter(model.springs))
    elif spring not in model.springs:
        raise InputError(f"no spring {spring!r}; known: {', '.join(model.springs)}", file=model.file, field="spring")
    grid = np.round(np.arange(0.0, max_inactive + 0.5 * step, step), 9)
    n_total = model.springs[spring].spring.n_total
    assembly = model.assemble()
    candidates = []
    for base in grid:
        for top in grid:
            if base + top >= n_total:
                continue
            candidates.append(evaluate_spires(model, float(base), float(top), target, assembly=assembly, spring=spring, range_rule=range_rule, count=count))
    if not candidates:
        raise InputError(f"no candidate leaves an active spire out of {n_total:g}", field="max_inactive")
    return SpiresSearch(tuple(candidates), target, spring, float(n_total), range_rule, ov, model.file)
