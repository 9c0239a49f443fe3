"""Universal File Format input/output through ``pyuff``.

pyuff parses and writes the records; this module maps them onto the toolkit's containers
and wraps pyuff's quirks (seen with pyuff 2.5.8):

- ``read_sets`` returns a dict for one set and a list otherwise: we always ask for a list
  of set indices and normalise the answer.
- ``write_sets(mode='overwrite')`` truncates the first header of a binary 58b set, and every
  ``write_sets`` call re-reads the whole file (quadratic time): each set is written with
  ``mode='add'`` into its own fresh temporary file, and the pieces are joined in order.
- ``UFF()`` reads the whole file to index it: the index is built here instead, in chunks
  (:mod:`ema.io.uff_index`), and each record's bytes go to pyuff's parser for that dataset.
- pyuff writes a complex 58b record's byte count as half its payload: the index computes
  the payload from the record's data form.
- A plain text file opens as a UFF with zero sets and no error: we refuse it.
- A header may declare more points than the record holds: we refuse the record (reads) or
  warn (:func:`ema.io.inspect.describe_file`).
- pyuff raises bare ``Exception`` on malformed records and prints while reading some
  unsupported sets (2467): we only read the set types we support, and re-raise its errors
  as :class:`~ema.errors.InputError` naming the file, the record and the field.
- The UFF 58 header holds the abscissa increment as ``E13.5`` (6 significant digits):
  a sampling rate read back as ``1/increment`` is rounded to the nearest integer Hz when it
  lies within 1e-5 of one.

Records are numbered from 0 in file order (all dataset types counted), as pyuff does.
"""

from __future__ import annotations

import contextlib
import functools
import os
import re
import shutil
import sys
import tempfile
import warnings
from collections import defaultdict
from dataclasses import dataclass, field
from datetime import datetime
from pathlib import Path
from typing import Any, Iterable, Iterator, Mapping, Sequence

import numpy as np

from .._validate import frozen_mapping
from ..dof import DOF
from ..errors import InputError, ModalcorrWarning
from ..frf import FRF, UNITS, Window
from ..geometry import Geometry
from ..modal import ModalModel, poles_from_frequency_damping
from ..records import RESPONSE_QUANTITY, Hit
from ..units import SIUnit, parse_frf_unit, parse_unit
from ._atomic import atomic_path
from .uff_index import IndexedUFF

__all__ = [
    "UFFFunction",
    "list_sets",
    "read_functions",
    "read_frf",
    "read_time",
    "read_shapes",
    "read_fe_modes",
    "read_geometry",
    "read_header",
    "write_frf",
    "write_time",
    "write_shapes",
    "write_geometry",
    "SUPPORTED_TYPES",
]

#: Dataset types this module reads and writes.
SUPPORTED_TYPES = (15, 55, 58, 82, 151, 164, 2411)

# UFF 58 function types and specific data types used here (UFF spec, dataset 58 record 6/8).
FUNC_TIME, FUNC_FRF, FUNC_COHERENCE = 1, 4, 6
SPEC_DISPLACEMENT, SPEC_VELOCITY, SPEC_ACCELERATION, SPEC_FORCE, SPEC_TIME, SPEC_FREQUENCY = 8, 11, 12, 13, 17, 18
_SPEC_SI = {SPEC_DISPLACEMENT: "m", SPEC_VELOCITY: "m/s", SPEC_ACCELERATION: "m/s^2", SPEC_FORCE: "N"}
_SI_SPEC = {v: k for k, v in _SPEC_SI.items()}
_SI_LENGTH_EXP = {"m": 1, "m/s": 1, "m/s^2": 1, "N": 0}
_QUANTITY_OF_UNIT = {f"{u}/N": q for u, q in RESPONSE_QUANTITY.items()}
_KEEP_FIELDS = ("id1", "id2", "id3", "func_id", "ver_num", "load_case_id", "rsp_ent_name", "ref_ent_name", "z_axis_value")


# ------------------------------------------------------------------------- low level
@dataclass(frozen=True, eq=False)
class UFFFunction:
    """One dataset 58 record with its values in SI.

    ``unit`` is the SI unit of ``data`` (``"m/s^2"``, ``"N"``, ``"m/s^2/N"`` …) or ``None``
    when the record does not state one; ``abscissa`` is in s or Hz (``abscissa_unit``).
    ``header`` keeps pyuff's header fields as read.
    """

    file: str
    record: int
    function_type: int
    response: DOF
    reference: DOF | None
    abscissa: np.ndarray
    data: np.ndarray
    unit: str | None
    abscissa_unit: str | None
    header: Mapping[str, Any] = field(default_factory=dict)

    @property
    def step(self) -> float:
        return float(self.abscissa[1] - self.abscissa[0]) if self.abscissa.size > 1 else 0.0


def _where(path: str | os.PathLike[str]) -> str:
    return str(path)


def _open(path: str | os.PathLike[str]) -> IndexedUFF:
    """The record index of ``path`` (:mod:`ema.io.uff_index`), or :class:`InputError` if it is
    not a UFF file. Records are parsed by pyuff one at a time, from their own bytes."""
    p = Path(path)
    if not p.is_file():
        raise InputError("file does not exist or is not a regular file", file=p)
    stat = p.stat()
    try:
        uff = _indexed(str(p.resolve()), stat.st_size, stat.st_mtime_ns)
    except InputError:
        raise
    except OSError as err:
        raise InputError(f"cannot be read: {err}", file=p) from err
    if uff.get_n_sets() == 0:
        raise InputError("not a UFF file: no dataset delimited by '    -1' lines", file=p)
    return uff


@functools.lru_cache(maxsize=16)
def _indexed(path: str, size: int, mtime_ns: int) -> IndexedUFF:
    """The index of a file, kept while the file's size and time stamp stay the same."""
    return IndexedUFF(path)


def list_sets(path: str | os.PathLike[str]) -> list[tuple[int, int, bool]]:
    """``(record, dataset type, binary)`` for every set in the file, in order."""
    uff = _open(path)
    types = uff.get_set_types().astype(int).tolist()
    formats = np.asarray(uff.get_set_formats()).astype(bool).tolist()
    return list(zip(range(len(types)), types, formats))


def _read_sets(uff: Any, path: str | os.PathLike[str], indices: Sequence[int], *, header_only: bool = False) -> list[dict]:
    """pyuff's ``read_sets`` for a list of indices, always as a list, one record at a time
    so that an error names its record."""
    out = []
    for index in indices:
        try:
            answer = uff.read_sets([int(index)], header_only=header_only)
        except Exception as err:
            raise InputError(f"pyuff cannot read the record: {err}", file=path, record=index, field="data") from err
        out.append(answer if isinstance(answer, dict) else answer[0])
    return out


def _units_system(uff: Any, path: str | os.PathLike[str]) -> dict | None:
    """The dataset 164 of the file (unit system), if any."""
    types = uff.get_set_types().astype(int).tolist()
    if 164 not in types:
        return None
    return _read_sets(uff, path, [types.index(164)])[0]


def _label_unit(dset: dict, *, path: str, record: int) -> SIUnit | None:
    """SI unit of a 58 record from its labels, else from its specific data types and the
    file's unit system (dataset 164)."""
    func = int(dset.get("func_type", 0))
    num = str(dset.get("ordinate_axis_units_lab", "") or "")
    den = str(dset.get("orddenom_axis_units_lab", "") or "")
    try:
        if func in (FUNC_FRF, 5):
            unit = parse_frf_unit(num, den, field="ordinate_axis_units_lab")
        elif func == FUNC_COHERENCE:
            return SIUnit("1", 1.0)
        else:
            unit = parse_unit(num, field="ordinate_axis_units_lab")
    except InputError as err:
        if func in (FUNC_FRF, 5):
            raise err.located(file=path, record=record)
        return SIUnit(num.strip(), 1.0)  # not a unit we convert: kept as labelled
    return unit


def _spec_unit(dset: dict, units164: dict | None) -> SIUnit | None:
    """Fallback: the unit implied by the specific data types and dataset 164's factors."""
    if units164 is None:
        return None
    length = float(units164.get("length", 1.0)) or 1.0
    force = float(units164.get("force", 1.0)) or 1.0
    func = int(dset.get("func_type", 0))
    top = _SPEC_SI.get(int(dset.get("ordinate_spec_data_type", 0)))
    if top is None:
        return None
    factor = 1.0 / (length ** _SI_LENGTH_EXP[top]) if top != "N" else 1.0 / force
    if func in (FUNC_FRF, 5):
        bottom = _SPEC_SI.get(int(dset.get("orddenom_spec_data_type", 0)))
        if bottom != "N" or top == "N":
            return None
        return SIUnit(f"{top}/N", factor * force)
    return SIUnit(top, factor)


def _sampling_step(inc: float) -> float:
    """Abscissa increment with the E13.5 header rounding undone for integer sampling rates."""
    if inc > 0:
        rate = 1.0 / inc
        nearest = round(rate)
        if nearest > 0 and abs(rate - nearest) <= 1e-5 * rate:
            return 1.0 / nearest
    return inc


def read_functions(
    path: str | os.PathLike[str],
    *,
    records: Iterable[int] | None = None,
    function_types: Iterable[int] | None = None,
) -> tuple[UFFFunction, ...]:
    """Every dataset 58 record of the file (or the chosen ``records``), validated.

    Raises :class:`InputError` naming the file, the record and the field for a record that
    cannot be read, declares more points than it holds, has a zero abscissa increment,
    holds NaN/Inf, or names an impossible DOF.
    """
    return _functions(_open(path), _where(path), records=records, function_types=function_types)


def _functions(uff: Any, path: str, *, records: Iterable[int] | None = None, function_types: Iterable[int] | None = None) -> tuple[UFFFunction, ...]:
    types = uff.get_set_types().astype(int).tolist()
    if records is None:
        wanted = [i for i, t in enumerate(types) if t == 58]
    else:
        wanted = [int(i) for i in records]
        for i in wanted:
            if not 0 <= i < len(types):
                raise InputError(f"no record {i}; the file has {len(types)}", file=path, record=i)
            if types[i] != 58:
                raise InputError(f"record is dataset {types[i]}, not 58", file=path, record=i, field="type")
    units164 = _units_system(uff, path)
    allowed = None if function_types is None else set(function_types)
    if allowed is not None:
        headers = _read_sets(uff, path, wanted, header_only=True)
        wanted = [i for i, h in zip(wanted, headers) if int(h.get("func_type", -1)) in allowed]
    out = []
    for index, dset in zip(wanted, _read_sets(uff, path, wanted)):
        with _record_errors(path, index):
            out.append(_function_from_dset(dset, path=path, record=index, units164=units164))
    return tuple(out)


@contextlib.contextmanager
def _record_errors(path: str, record: int) -> Iterator[None]:
    """Turn what a malformed record makes pyuff hand back (missing keys, odd types) into
    an :class:`InputError` naming the record."""
    try:
        yield
    except InputError:
        raise
    except (KeyError, TypeError, ValueError, IndexError, AttributeError) as err:
        raise InputError(f"record is malformed ({type(err).__name__}: {err})", file=path, record=record, field="header") from err


def _function_from_dset(dset: dict, *, path: str, record: int, units164: dict | None) -> UFFFunction:
    def fail(message: str, field_name: str) -> InputError:
        return InputError(message, file=path, record=record, field=field_name)

    data = dset.get("data")
    x = dset.get("x")
    if data is None or x is None:
        raise fail("record holds no data values", "data")
    data = np.asarray(data)
    x = np.asarray(x, dtype=float)
    declared = int(dset.get("num_pts", data.size))
    if declared != data.size:
        raise fail(f"header declares {declared} points; the record holds {data.size}", "num_pts")
    if data.size == 0:
        raise fail("record holds no data values", "data")
    if int(dset.get("abscissa_spacing", 1)) == 1:
        inc = float(dset.get("abscissa_inc", 0.0))
        if not inc > 0:
            raise fail(f"abscissa increment must be > 0 for even spacing; got {inc}", "abscissa_inc")
        inc = _sampling_step(inc)
        x = float(dset.get("abscissa_min", 0.0)) + inc * np.arange(data.size)
    elif x.size > 1 and np.any(np.diff(x) <= 0):
        raise fail("uneven abscissa values do not increase", "x")
    if not np.all(np.isfinite(data)):
        raise fail(f"data holds NaN or Inf (first at index {int(np.flatnonzero(~np.isfinite(data))[0])})", "data")
    try:
        response = DOF(int(dset.get("rsp_node", 0)), int(dset.get("rsp_dir", 0)))
    except InputError as err:
        raise fail(err.message, "rsp_dir" if err.field == "direction" else "rsp_node") from None
    reference = None
    ref_node, ref_dir = int(dset.get("ref_node", 0)), int(dset.get("ref_dir", 0))
    if ref_node > 0 or ref_dir != 0:
        try:
            reference = DOF(ref_node, ref_dir)
        except InputError as err:
            raise fail(err.message, "ref_dir" if err.field == "direction" else "ref_node") from None
    unit = _label_unit(dset, path=path, record=record) or _spec_unit(dset, units164)
    if unit is not None and unit.factor != 1.0:
        data = data * unit.factor
    abscissa_unit = None
    try:
        parsed = parse_unit(str(dset.get("abscissa_axis_units_lab", "") or ""), field="abscissa_axis_units_lab")
        if parsed is not None and parsed.si in ("s", "Hz"):
            abscissa_unit = parsed.si
            x = x * parsed.factor
    except InputError:
        abscissa_unit = None
    if abscissa_unit is None:
        abscissa_unit = {SPEC_TIME: "s", SPEC_FREQUENCY: "Hz"}.get(int(dset.get("abscissa_spec_data_type", 0)))
    header = {k: v for k, v in dset.items() if k not in ("x", "data")}
    return UFFFunction(
        file=path,
        record=record,
        function_type=int(dset.get("func_type", 0)),
        response=response,
        reference=reference,
        abscissa=x,
        data=data,
        unit=None if unit is None else unit.si,
        abscissa_unit=abscissa_unit,
        header=frozen_mapping(header),
    )


# ------------------------------------------------------------------------------- FRF
_WINDOW_KEYS = {"s": "start", "w": "width", "t": "taper", "tau": "tau"}
_CHANNEL_KEYS = {"f": "force", "r": "response", "b": "both"}


def _encode_windows(windows: Sequence[Window]) -> str:
    inverse = {v: k for k, v in _WINDOW_KEYS.items()}
    parts = []
    for w in windows:
        params = ",".join(f"{inverse[k]}={v:.6g}" for k, v in w.parameters.items())
        parts.append(f"{'force' if w.kind == 'force' else 'exp'}@{w.channels[0]}:{params}")
    text = "windows " + ";".join(parts)
    if len(text) > 80:
        raise InputError(f"window description does not fit the 80-character ID line: {text!r}", field="windows")
    return text


def _decode_windows(text: str) -> tuple[Window, ...]:
    text = text.strip()
    if not text.startswith("windows "):
        return ()
    out = []
    for part in text[len("windows ") :].split(";"):
        match = re.fullmatch(r"(force|exp)@([frb]):(.*)", part.strip())
        if match is None:
            raise InputError(f"cannot read the window description {part!r}", field="id5")
        params = {}
        for item in filter(None, match.group(3).split(",")):
            key, _, value = item.partition("=")
            try:
                params[_WINDOW_KEYS.get(key, key)] = float(value)
            except ValueError:
                raise InputError(f"window setting {item!r} is not key=number", field="id5") from None
        kind = "force" if match.group(1) == "force" else "exponential"
        out.append(Window(kind, params, _CHANNEL_KEYS[match.group(2)]))
    return tuple(out)


def _stated_quantity(header: Mapping[str, Any]) -> str | None:
    """The quantity an FRF record's id lines name (``Accelerance``, ``Mobility`` …), if any."""
    text = " ".join(str(header.get(k, "")) for k in ("id1", "id2", "id3", "id4", "id5")).lower()
    for word, quantity in _QUANTITY_WORDS:
        if word in text:
            return quantity
    return None


_QUANTITY_WORDS = (("accelerance", "inertance"), ("inertance", "inertance"), ("mobility", "mobility"),
                   ("receptance", "receptance"), ("compliance", "receptance"), ("dynamic flexibility", "receptance"))


def read_frf(path: str | os.PathLike[str], *, quantity: str | None = None) -> FRF:
    """The FRF set held in a file's dataset 58 records (function type 4), with coherence
    (function type 6) when the file holds it for every pair.

    Outputs are the records' response DOFs, inputs their reference DOFs. Every pair of the
    output × input grid must be present exactly once, all on one frequency axis in one
    quantity; values are converted to SI.

    Records that state no unit (labels ``NONE`` and no dataset 164), as some lab exports write
    them, are read with one warning: their quantity is ``quantity`` when given, else the one
    their id lines name (``Accelerance``, ``Mobility`` …), else inertance (a hammer test with
    accelerometers). Poles and shape directions do not depend on it; the absolute scale does,
    so ``FRF.metadata["unit_stated"]`` is False and, unless ``quantity`` was given (the caller
    then states that the values are SI in that quantity), ``metadata["unit_known"]`` too: the
    steps that need the scale refuse. A file that states the unit of some records and not of
    others is refused (which unit the others are in cannot be told).
    """
    from ..frf import QUANTITIES

    if quantity is not None and quantity not in QUANTITIES:
        raise InputError(f"quantity must be one of {', '.join(QUANTITIES)}; got {quantity!r}", file=str(path), field="quantity")
    path = _where(path)
    uff = _open(path)
    functions = _functions(uff, path, function_types=(FUNC_FRF, FUNC_COHERENCE))
    frfs = [f for f in functions if f.function_type == FUNC_FRF]
    if not frfs:
        kinds = sorted(set(uff.get_set_types().astype(int).tolist()))
        raise InputError(f"holds no FRF (dataset 58, function type 4); dataset types present: {kinds}", file=path, field="func_type")
    first = frfs[0]
    given, quantity = quantity, None
    unstated: list[int] = []
    source = "unit"
    stated_at = next((f for f in frfs if f.unit is not None), None)
    for f in frfs:
        if f.reference is None:
            raise InputError("FRF record has no reference DOF", file=path, record=f.record, field="ref_node")
        if f.unit is None and stated_at is not None:
            raise InputError(f"record states no unit while record {stated_at.record} states {stated_at.unit}: FRFs of mixed units",
                             file=path, record=f.record, field="ordinate_axis_units_lab")
        if f.unit is None:
            unstated.append(f.record)
            q = given or _stated_quantity(f.header)
            source = "--quantity" if given else ("id lines" if q else "assumed")
            q = q or "inertance"
        else:
            q = _QUANTITY_OF_UNIT.get(f.unit)
            if q is None:
                raise InputError(f"unit {f.unit} is not receptance, mobility or inertance", file=path, record=f.record, field="ordinate_axis_units_lab")
        quantity = quantity or q
        if q != quantity:
            raise InputError(f"record is {q}; record {first.record} is {quantity}", file=path, record=f.record, field="ordinate_axis_units_lab")
        if f.abscissa_unit == "s":
            raise InputError("FRF record has a time abscissa", file=path, record=f.record, field="abscissa_axis_units_lab")
        if f.abscissa.size != first.abscissa.size or not np.allclose(f.abscissa, first.abscissa, rtol=1e-6, atol=1e-9):
            raise InputError(
                f"frequency axis ({f.abscissa[0]:g}–{f.abscissa[-1]:g} Hz, {f.abscissa.size} lines) differs from "
                f"record {first.record} ({first.abscissa[0]:g}–{first.abscissa[-1]:g} Hz, {first.abscissa.size} lines)",
                file=path,
                record=f.record,
                field="abscissa_inc",
            )
    outputs = tuple(dict.fromkeys(f.response for f in frfs))
    inputs = tuple(dict.fromkeys(f.reference for f in frfs))  # type: ignore[misc]
    grid = _grid(frfs, outputs, inputs, path=path, what="FRF")
    data = np.empty((len(outputs), len(inputs), first.abscissa.size), dtype=complex)
    meta: dict[str, dict] = {}
    averages: dict[DOF, int] = {}
    windows: tuple[Window, ...] = ()
    for (o, i), f in grid.items():
        data[o, i] = f.data
        meta[f"{outputs[o]}|{inputs[i]}"] = {k: f.header.get(k) for k in _KEEP_FIELDS if k in f.header}
        id4 = str(f.header.get("id4", ""))
        match = re.search(r"averages=(\d+)", id4)
        if match:
            averages[inputs[i]] = int(match.group(1))
        try:
            windows = _decode_windows(str(f.header.get("id5", ""))) or windows
        except InputError as err:
            raise err.located(file=path, record=f.record) from None
    coherence = None
    cohs = [f for f in functions if f.function_type == FUNC_COHERENCE]
    if cohs:
        try:
            cgrid = _grid(cohs, outputs, inputs, path=path, what="coherence")
        except InputError:
            cgrid = {}
        if len(cgrid) == len(grid):
            coherence = np.empty(data.shape)
            for (o, i), f in cgrid.items():
                if f.data.size != first.abscissa.size:
                    raise InputError("coherence has another number of lines than the FRFs", file=path, record=f.record, field="num_pts")
                coherence[o, i] = np.real(f.data)
    n_avg = np.array([averages[d] for d in inputs]) if len(averages) == len(inputs) else None
    if unstated:
        how = {"--quantity": "as given", "id lines": "as the id lines say", "assumed": "assumed"}[source]
        scale = ("the values taken as SI" if given else
                 "the steps that need the absolute scale (the diagnosis) will not run: give the quantity (--quantity) to state it")
        warnings.warn(f"{path}: {len(unstated)} FRF record(s) state no unit (labels NONE, no dataset 164), first record {unstated[0]}: "
                      f"read as {quantity}, {how}; modes do not depend on it, the absolute scale does: {scale}", ModalcorrWarning, stacklevel=2)
    try:
        return FRF(
            first.abscissa,
            data,
            outputs,
            inputs,
            quantity,  # type: ignore[arg-type]
            coherence=coherence,
            n_averages=n_avg,
            windows=windows,
            metadata={"source": path, "uff_records": meta, "header": _header(uff, path), "unit_stated": not unstated,
                      "unit_known": not unstated or given is not None, "quantity_source": source},
        )
    except InputError as err:
        raise err.located(file=path) from None


def _grid(functions: Sequence[UFFFunction], outputs: Sequence[DOF], inputs: Sequence[DOF], *, path: str, what: str) -> dict:
    oi = {d: k for k, d in enumerate(outputs)}
    ii = {d: k for k, d in enumerate(inputs)}
    grid: dict[tuple[int, int], UFFFunction] = {}
    for f in functions:
        if f.response not in oi or f.reference not in ii:
            raise InputError(f"{what} at {f.response}/{f.reference} is outside the FRF grid", file=path, record=f.record, field="rsp_node")
        key = (oi[f.response], ii[f.reference])  # type: ignore[index]
        if key in grid:
            raise InputError(
                f"duplicate {what} for output {f.response}, input {f.reference} (also record {grid[key].record})",
                file=path,
                record=f.record,
                field="rsp_node",
            )
        grid[key] = f
    missing = [(outputs[o], inputs[i]) for o in range(len(outputs)) for i in range(len(inputs)) if (o, i) not in grid]
    if missing:
        o, i = missing[0]
        raise InputError(f"{what} grid is incomplete: {len(missing)} pair(s) missing, first output {o}, input {i}", file=path, field="rsp_node")
    return grid


# ------------------------------------------------------------------------ time data
def read_time(path: str | os.PathLike[str]) -> tuple[Hit, ...]:
    """The hits held in a file of time records (dataset 58, function type 1).

    The force channel is the record whose ordinate is a force (specific data type 13 or a
    force unit); the hammer DOF is that record's response DOF. One file per hit is the usual
    vendor layout; several hits in one file are told apart by the records' load-case number
    (or, failing that, the version/run number or function id). A negative abscissa minimum
    is the pre-trigger time.
    """
    path = _where(path)
    uff = _open(path)
    functions = _functions(uff, path, function_types=(FUNC_TIME,))
    if not functions:
        kinds = sorted(set(uff.get_set_types().astype(int).tolist()))
        raise InputError(f"holds no time record (dataset 58, function type 1); dataset types present: {kinds}", file=path, field="func_type")
    for f in functions:
        if f.unit is None:
            raise InputError("time record states no unit (labels NONE and no dataset 164)", file=path, record=f.record, field="ordinate_axis_units_lab")
        if f.unit not in ("N",) + tuple(RESPONSE_QUANTITY):
            raise InputError(f"unit {f.unit} is neither a force nor a motion", file=path, record=f.record, field="ordinate_axis_units_lab")
    groups = _hit_groups(functions, path)
    hits = []
    for key, members in groups:
        force = [f for f in members if f.unit == "N"]
        responses = [f for f in members if f.unit != "N"]
        if not responses:
            raise InputError("hit has a force channel but no response channel", file=path, record=force[0].record, field="func_type")
        units = {f.unit for f in responses}
        if len(units) > 1:
            raise InputError(f"responses of one hit mix units {sorted(units)}", file=path, record=responses[0].record, field="ordinate_axis_units_lab")
        f0 = force[0]
        for r in responses:
            if r.data.size != f0.data.size or abs(r.step - f0.step) > 1e-9 * f0.step:
                raise InputError("response sampling differs from the force channel's", file=path, record=r.record, field="abscissa_inc")
            if r.reference is not None and r.reference != f0.response:
                raise InputError(f"response names reference {r.reference}; the force channel is at {f0.response}", file=path, record=r.record, field="ref_node")
        try:
            hits.append(
                Hit(
                    sampling_rate=1.0 / f0.step,
                    input=f0.response,
                    force=np.real(f0.data),
                    outputs=tuple(r.response for r in responses),
                    response=np.array([np.real(r.data) for r in responses]),
                    response_unit=units.pop(),  # type: ignore[arg-type]
                    pretrigger=max(0.0, -float(f0.abscissa[0])),
                    source=f"{path}#{f0.record}",
                    metadata={"group": key, "records": [f.record for f in members]},
                )
            )
        except InputError as err:  # the hit names itself by its source; name the file and record instead
            raise InputError(err.message, file=path, record=f0.record, field=err.field) from None
    return tuple(hits)


def _hit_groups(functions: Sequence[UFFFunction], path: str) -> list[tuple[Any, list[UFFFunction]]]:
    n_force = sum(f.unit == "N" for f in functions)
    if n_force == 0:
        raise InputError("no force channel (ordinate type 13 / unit N) among the time records", file=path, field="ordinate_spec_data_type")
    if n_force == 1:
        return [(0, list(functions))]
    for key in ("load_case_id", "ver_num", "func_id"):
        groups: dict[Any, list[UFFFunction]] = defaultdict(list)
        for f in functions:
            groups[f.header.get(key)].append(f)
        if all(sum(f.unit == "N" for f in g) == 1 for g in groups.values()):
            return list(groups.items())
    raise InputError(
        f"{n_force} force channels that load case, version and function id do not tell apart into hits",
        file=path,
        field="load_case_id",
    )


# ---------------------------------------------------------------------- shapes (55)
def read_shapes(path: str | os.PathLike[str]) -> ModalModel:
    """Mode shapes from dataset 55 records (one record per mode).

    Normal modes (analysis type 2) give poles from frequency and viscous damping; complex
    modes (3, 7) their eigenvalue (rad/s). Components that are exactly zero in every mode
    are taken as unmeasured and dropped (UFF 55 stores all 3 or 6 per node).
    """
    path = _where(path)
    uff = _open(path)
    types = uff.get_set_types().astype(int).tolist()
    wanted = [i for i, t in enumerate(types) if t == 55]
    if not wanted:
        raise InputError(f"holds no mode shape (dataset 55); dataset types present: {sorted(set(types))}", file=path, field="type")
    poles, columns = [], []
    for index, dset in zip(wanted, _read_sets(uff, path, wanted)):
        with _record_errors(path, index):
            pole, column = _mode_from_dset(dset, path=path, record=index)
        poles.append(pole)
        columns.append(column)
    return _modal_model(poles, columns, path)


def _modal_model(poles: Sequence[complex], columns: Sequence[Mapping[tuple[int, int], complex]], path: str) -> ModalModel:
    """A modal model from one pole and one ``(node, direction) → value`` column per mode;
    components zero in every mode are taken as absent (files store all 3 or 6 per node)."""
    keys = sorted({k for col in columns for k in col})
    shapes = np.array([[col.get(k, 0.0) for col in columns] for k in keys], dtype=complex)
    keep = np.any(shapes != 0, axis=1)
    dofs = tuple(DOF(n, d) for (n, d), k in zip(keys, keep) if k)
    try:
        return ModalModel(np.array(poles), shapes[keep], dofs, metadata={"source": path})
    except InputError as err:
        raise err.located(file=path) from None


def _mode_from_dset(dset: dict, *, path: str, record: int) -> tuple[complex, dict[tuple[int, int], complex]]:
    """The pole (rad/s) and the shape components by (node, direction) of one 55 record."""
    analysis = int(dset.get("analysis_type", 0))
    if analysis == 2:
        f_hz = float(dset.get("freq", 0.0))
        zeta = float(dset.get("modal_damp_vis", 0.0))
        if not (f_hz >= 0 and 0 <= zeta < 1):
            raise InputError(f"normal mode with frequency {f_hz} Hz and damping {zeta}", file=path, record=record, field="freq")
        pole = complex(poles_from_frequency_damping(f_hz, zeta).item())
    elif analysis in (3, 7):
        eig = complex(dset.get("eig", 0))
        pole = complex(eig.real, abs(eig.imag))
    else:
        raise InputError(f"analysis type {analysis} is not a mode (2 normal, 3/7 complex)", file=path, record=record, field="analysis_type")
    n_per = int(dset.get("n_data_per_node", 3))
    nodes = np.asarray(dset.get("node_nums", []), dtype=int)
    comps = np.array([np.asarray(dset[f"r{k}"]) for k in range(1, n_per + 1)])  # (direction, node)
    if comps.shape != (n_per, nodes.size):
        raise InputError(f"shape has {comps.shape[-1]} values per component for {nodes.size} nodes", file=path, record=record, field="r1")
    if not np.all(np.isfinite(comps)):
        raise InputError("shape holds NaN or Inf", file=path, record=record, field="r1")
    return pole, {(int(n), d + 1): complex(comps[d, j]) for j, n in enumerate(nodes) for d in range(n_per)}


def read_fe_modes(path: str | os.PathLike[str]) -> ModalModel:
    """The modes an FE program exports (Nastran, Abaqus, Ansys, NX …): dataset 55 records
    (:func:`read_shapes`: real normal modes or complex modes), else dataset 2414 analysis data
    of a normal-mode analysis (analysis type 2, displacement results).

    From 2414: the frequency is record 12 field 2 (Hz) and the modal viscous damping field 5;
    each node's translations are the first three values of its data (complex or real; the
    rotations of 6-DOF data are dropped, as in :func:`read_shapes`). Components zero in every
    mode are taken as absent. Node coordinates: :func:`read_geometry` on the same file.
    """
    path = _where(path)
    uff = _open(path)
    types = uff.get_set_types().astype(int).tolist()
    if 55 in types:
        return read_shapes(path)
    wanted = [i for i, t in enumerate(types) if t == 2414]
    if not wanted:
        raise InputError(f"holds no FE modes (dataset 55 or 2414); dataset types present: {sorted(set(types))}", file=path, field="type")
    poles, columns = [], []
    for index, dset in zip(wanted, _read_sets(uff, path, wanted)):
        with _record_errors(path, index):
            if int(dset.get("analysis_type", 0)) != 2 or int(dset.get("result_type", 0)) != 8:
                continue  # not a normal mode's displacements (stresses, strains, other analyses)
            f_hz = float(dset.get("record12_field2", float("nan")))
            zeta = float(dset.get("record12_field5", 0.0) or 0.0)
            if not (np.isfinite(f_hz) and f_hz >= 0 and 0 <= zeta < 1):
                raise InputError(f"normal mode with frequency {f_hz} Hz and damping {zeta}", file=path, record=index, field="record12_field2")
            values = [np.asarray(v) for v in dset.get("data_at_node", [])]
            nodes = np.asarray(dset.get("node_nums", []), dtype=int).reshape(-1)
            if len(values) != nodes.size:
                raise InputError(f"{len(values)} node values for {nodes.size} nodes", file=path, record=index, field="data_at_node")
            complex_data = int(dset.get("data_type", 2)) in (5, 6)
            column = {}
            for n, v in zip(nodes, values):
                c = v[0::2] + 1j * v[1::2] if complex_data else v.astype(complex)
                if c.size < 3 or not np.all(np.isfinite(c)):
                    raise InputError(f"node {int(n)} holds {c.size} finite values; 3 translations expected", file=path, record=index, field="data_at_node")
                column.update({(int(n), d + 1): complex(c[d]) for d in range(3)})
            poles.append(complex(poles_from_frequency_damping(f_hz, zeta).item()))
            columns.append(column)
    if not columns:
        raise InputError("holds no normal-mode displacements (dataset 2414, analysis type 2, result type 8)", file=path, field="analysis_type")
    return _modal_model(poles, columns, path)


# ------------------------------------------------------------------- geometry (15/82)
def read_geometry(path: str | os.PathLike[str]) -> Geometry:
    """Nodes from dataset 15 or 2411 and trace lines from dataset 82 (coordinates in m,
    converted with dataset 164's length factor when present)."""
    path = _where(path)
    uff = _open(path)
    types = uff.get_set_types().astype(int).tolist()
    node_sets = [i for i, t in enumerate(types) if t in (15, 2411)]
    if not node_sets:
        raise InputError(f"holds no nodes (dataset 15 or 2411); dataset types present: {sorted(set(types))}", file=path, field="type")
    units164 = _units_system(uff, path)
    scale = 1.0 / float(units164.get("length", 1.0) or 1.0) if units164 else 1.0
    systems = _coordinate_systems(uff, path, types)
    ids, coords = [], []
    for index, dset in zip(node_sets, _read_sets(uff, path, node_sets)):
        with _record_errors(path, index):
            ids.append(np.asarray(dset["node_nums"], dtype=int))
            coords.append(np.column_stack([dset["x"], dset["y"], dset["z"]]).astype(float) * scale)
            _check_systems(dset, systems, path=path, record=index)
    lines: list[tuple[int, ...]] = []
    line_sets = [i for i, t in enumerate(types) if t == 82]
    for index, dset in zip(line_sets, _read_sets(uff, path, line_sets)):
        with _record_errors(path, index):
            nodes = np.asarray(dset.get("nodes", []), dtype=int).tolist()
        # node 0 is "pen up" in a trace line: split there
        current: list[int] = []
        for n in nodes + [0]:
            if n == 0:
                if len(current) > 1:
                    lines.append(tuple(current))
                current = []
            else:
                current.append(n)
    try:
        return Geometry(np.concatenate(ids), np.vstack(coords), tuple(lines), metadata={"source": path})
    except InputError as err:
        raise err.located(file=path) from None


def _coordinate_systems(uff: Any, path: str, types: Sequence[int]) -> dict[int, tuple[bool, int]]:
    """The coordinate systems the file defines (datasets 18 and 2420): label → (is the global
    system itself, the defining record)."""
    out: dict[int, tuple[bool, int]] = {}
    indices = [i for i, t in enumerate(types) if t in (18, 2420)]
    for index, dset in zip(indices, _read_sets(uff, path, indices)):
        with _record_errors(path, index):
            if int(dset.get("type", 0)) == 2420:
                for label, kind, matrix in zip(dset["CS_sys_labels"], dset["CS_types"], dset["CS_matrices"]):
                    m = np.asarray(matrix, dtype=float)
                    out[int(label)] = (int(kind) == 0 and np.allclose(m[:3], np.eye(3), atol=1e-9) and np.allclose(m[3], 0.0, atol=1e-12), index)
            else:
                for k in range(len(np.atleast_1d(dset["cs_num"]))):
                    o = np.asarray(dset["ref_o"], dtype=float).reshape(-1, 3)[k]
                    ex = np.asarray(dset["x_point"], dtype=float).reshape(-1, 3)[k] - o
                    exz = np.asarray(dset["xz_point"], dtype=float).reshape(-1, 3)[k] - o
                    glob = (int(np.atleast_1d(dset["cs_type"])[k]) == 0 and int(np.atleast_1d(dset["ref_cs_num"])[k]) == 0
                            and np.allclose(o, 0.0, atol=1e-12) and np.allclose(ex / np.linalg.norm(ex), [1, 0, 0], atol=1e-9)
                            and abs(exz[1]) <= 1e-9 * np.linalg.norm(exz) and exz[2] > 0)
                    out[int(np.atleast_1d(dset["cs_num"])[k])] = (bool(glob), index)
    return out


def _check_systems(dset: Mapping[str, Any], systems: Mapping[int, tuple[bool, int]], *, path: str, record: int) -> None:
    """Nodes' definition (coordinates) and displacement (directions) coordinate systems.

    0 is the global system. A system the file does not define: read as global with a warning when
    the file defines none at all (nothing else can be meant), refused when it defines others (which
    one was meant cannot be told). Coordinates given in a defined system that is not the global one
    are refused (this reader does not transform local coordinates); directions measured in one are
    kept as they are, with a warning (the DOFs at those nodes are along the local axes)."""
    nodes = np.asarray(dset["node_nums"], dtype=int)
    for field_name, what in (("def_cs", "coordinates"), ("disp_cs", "directions")):
        labels = np.asarray(dset.get(field_name, np.zeros(nodes.size)), dtype=float).astype(int)
        used = sorted(set(labels.tolist()) - {0})
        undefined = [k for k in used if k not in systems]
        if undefined:
            k = undefined[0]
            node = int(nodes[np.flatnonzero(labels == k)[0]])
            if systems:
                raise InputError(f"node {node} refers to coordinate system {k} for its {what}, which the file does not define "
                                 f"(it defines {', '.join(map(str, sorted(systems)))}): which system was meant cannot be told",
                                 file=path, record=record, field=field_name)
            shown = ", ".join(map(str, undefined[:6])) + (" …" if len(undefined) > 6 else "")
            warnings.warn(f"{path}: record {record}: nodes refer to coordinate system(s) {shown} for their {what}, "
                          "which the file does not define (no dataset 18 or 2420): read as the global system", ModalcorrWarning, stacklevel=3)
        local = [k for k in used if k in systems and not systems[k][0]]
        if local:
            k = local[0]
            node = int(nodes[np.flatnonzero(labels == k)[0]])
            if field_name == "def_cs":
                raise InputError(f"node {node} has its coordinates in coordinate system {k} (record {systems[k][1]}), which is not the "
                                 "global one: local coordinates are not transformed by this reader", file=path, record=record, field=field_name)
            warnings.warn(f"{path}: record {record}: {int(np.isin(labels, local).sum())} node(s) measure along local axes "
                          f"(displacement coordinate systems {', '.join(map(str, local[:6]))}{' …' if len(local) > 6 else ''}): "
                          "the DOFs at those nodes are along those axes, not the global ones", ModalcorrWarning, stacklevel=3)


def read_header(path: str | os.PathLike[str]) -> dict[str, Any]:
    """Dataset 151 (header) and 164 (units) of the file as plain dicts (empty if absent)."""
    return _header(_open(path), _where(path))


def _header(uff: Any, path: str) -> dict[str, Any]:
    types = uff.get_set_types().astype(int).tolist()
    out: dict[str, Any] = {}
    for kind in (151, 164):
        if kind in types:
            dset = _read_sets(uff, path, [types.index(kind)])[0]
            out[str(kind)] = {k: (v.item() if hasattr(v, "item") else v) for k, v in dset.items()}
    return out


# --------------------------------------------------------------------------- writers
def _header_sets(description: str, created: datetime | None) -> list[dict]:
    """Dataset 151 (who wrote the file, when) and 164 (SI units) that open every file we write.

    ``created`` fixes the time stamp (byte-identical files for the same input); default now.
    """
    from .. import __version__

    when = created or datetime.now()
    date, clock = when.strftime("%d-%b-%y"), when.strftime("%H:%M:%S")
    header = {
        "type": 151,
        "model_name": "modalcorr",
        "description": description[:80],
        "db_app": "modalcorr",
        "date_db_created": date,
        "time_db_created": clock,
        "version_db1": 0,
        "version_db2": 0,
        "file_type": 0,
        "date_db_saved": date,
        "time_db_saved": clock,
        "program": f"modalcorr {__version__}",
        "date_file_written": date,
        "time_file_written": clock,
    }
    units = {
        "type": 164,
        "units_code": 1,
        "units_description": "SI: Meter (newton)",
        "temp_mode": 2,
        "length": 1.0,
        "force": 1.0,
        "temp": 1.0,
        "temp_offset": 273.15,
    }
    return [header, units]


def _write_uff(target: str | os.PathLike[str], sets: Sequence[dict]) -> None:
    """Write ``sets`` to ``target`` completely or not at all (see the module notes)."""
    import pyuff

    target = Path(target)
    with atomic_path(target) as tmp, tempfile.TemporaryDirectory(dir=target.parent) as scratch:
        with open(tmp, "wb") as out:
            for k, dset in enumerate(sets):
                if _plain_58b(dset):  # pyuff packs a binary record value by value: the same bytes at once
                    out.write(_bytes_58b(dset))
                    continue
                piece = Path(scratch) / f"{k}.uff"
                try:
                    pyuff.UFF(str(piece)).write_sets([dset], mode="add")
                except Exception as err:
                    raise InputError(f"pyuff cannot write dataset {dset.get('type')}: {err}", file=target, record=k) from err
                with open(piece, "rb") as src:
                    shutil.copyfileobj(src, out)
                # pyuff writes a binary 58b set's closing '    -1' through a file handle it
                # leaves to the garbage collector: where a frame outlives the call (a sampling
                # profiler such as a Dask worker's holds them), the line is not flushed yet
                if not _ends_with_delimiter(piece):
                    out.write(b"    -1\n")
                piece.unlink()


#: pyuff's defaults of the dataset 58 fields this module does not set (its ``_write58``).
_58_DEFAULTS: dict[str, Any] = {
    "id1": "NONE", "id2": "NONE", "id3": "NONE", "id4": "NONE", "id5": "NONE", "func_id": 0, "ver_num": 0, "load_case_id": 0,
    "rsp_ent_name": "NONE", "ref_ent_name": "NONE", "abscissa_axis_lab": "NONE", "abscissa_axis_units_lab": "NONE",
    "abscissa_len_unit_exp": 0, "abscissa_force_unit_exp": 0, "abscissa_temp_unit_exp": 0, "ordinate_len_unit_exp": 0,
    "ordinate_force_unit_exp": 0, "ordinate_temp_unit_exp": 0, "ordinate_axis_lab": "NONE", "ordinate_axis_units_lab": "NONE",
    "orddenom_len_unit_exp": 0, "orddenom_force_unit_exp": 0, "orddenom_temp_unit_exp": 0, "orddenom_axis_lab": "NONE",
    "orddenom_axis_units_lab": "NONE", "z_axis_len_unit_exp": 0, "z_axis_force_unit_exp": 0, "z_axis_temp_unit_exp": 0,
    "z_axis_axis_lab": "NONE", "z_axis_axis_units_lab": "NONE", "z_axis_value": 0, "abscissa_spec_data_type": 0,
    "ordinate_spec_data_type": 0, "z_axis_spec_data_type": 0, "orddenom_spec_data_type": 0,
}


def _plain_58b(dset: Mapping[str, Any]) -> bool:
    """Whether :func:`_bytes_58b` writes ``dset``: a binary dataset 58 of real, evenly spaced data."""
    return (dset.get("type") == 58 and bool(dset.get("binary")) and bool(dset.get("abscissa_spacing")) and dset.get("func_type") in (0, 1, 2, 3, 4, 6, 9)
            and not np.iscomplexobj(dset["data"]) and len(dset["data"]) >= 2 and len(dset["x"]) >= 2)


def _bytes_58b(dset: Mapping[str, Any]) -> bytes:
    """A binary dataset 58 of real, evenly spaced data (:func:`_plain_58b`) byte for byte as
    pyuff's writer makes it (double precision, this machine's byte order), the data packed at
    once instead of value by value (``tests/io/test_uff_fast.py`` compares the two)."""
    d = {**_58_DEFAULTS, **dset}
    data = np.nan_to_num(np.asarray(d["data"]))
    n = data.size
    x = d["x"]
    little = sys.byteorder == "little"
    head = ["%6i\n%6i" % (-1, 58), "b%6i%6i%12i%12i%6i%6i%12i%12i\n" % (1 if little else 2, 2, 11, 8 * n, 0, 0, 0, 0)]
    head += ["%-80s\n" % d[k] for k in ("id1", "id2", "id3", "id4", "id5")]
    head.append("%5i%10i%5i%10i %10s%10i%4i %10s%10i%4i\n" % (d["func_type"], d["func_id"], d["ver_num"], d["load_case_id"], d["rsp_ent_name"],
                                                            d["rsp_node"], d["rsp_dir"], d["ref_ent_name"], d["ref_node"], d["ref_dir"]))
    head.append("%10i%10i%10i%13.5e%13.5e%13.5e\n" % (4, n, 1, x[0], x[1] - x[0], d["z_axis_value"]))
    for axis in ("abscissa", "ordinate", "orddenom", "z_axis"):
        head.append("%10i%5i%5i%5i %-20s %-20s\n" % (d[f"{axis}_spec_data_type"], d[f"{axis}_len_unit_exp"], d[f"{axis}_force_unit_exp"],
                                                   d[f"{axis}_temp_unit_exp"], d[f"{axis}_axis_lab"], d[f"{axis}_axis_units_lab"]))
    body = np.asarray(data, dtype="<f8" if little else ">f8").tobytes()
    return "".join(head).encode("utf-8") + body + ("%6i\n" % -1).encode("utf-8")


def _ends_with_delimiter(path: Path) -> bool:
    with open(path, "rb") as fh:
        fh.seek(0, os.SEEK_END)
        size = fh.tell()
        fh.seek(max(0, size - 8))
        tail = fh.read()
        return tail.endswith(b"    -1\n") or tail.endswith(b"    -1\r\n")


def _dset58(
    *,
    func_type: int,
    response: DOF,
    reference: DOF | None,
    x0: float,
    dx: float,
    data: np.ndarray,
    ordinate_si: str,
    abscissa_si: str,
    binary: bool,
    ids: Mapping[str, Any],
) -> dict:
    is_frf = "/N" in ordinate_si
    top = ordinate_si[:-2] if is_frf else ordinate_si
    spec = _SI_SPEC.get(top, 0) if ordinate_si != "1" else 0
    dset = {
        "type": 58,
        "binary": int(binary),
        "func_type": func_type,
        "func_id": int(ids.get("func_id", 0) or 0),
        "ver_num": int(ids.get("ver_num", 0) or 0),
        "load_case_id": int(ids.get("load_case_id", 0) or 0),
        "rsp_ent_name": str(ids.get("rsp_ent_name", "NONE") or "NONE")[:10],
        "rsp_node": response.node,
        "rsp_dir": response.direction,
        "ref_ent_name": str(ids.get("ref_ent_name", "NONE") or "NONE")[:10],
        "ref_node": 0 if reference is None else reference.node,
        "ref_dir": 0 if reference is None else reference.direction,
        "abscissa_spacing": 1,
        "abscissa_min": x0,
        "abscissa_inc": dx,
        "z_axis_value": float(ids.get("z_axis_value", 0.0) or 0.0),
        "abscissa_spec_data_type": SPEC_TIME if abscissa_si == "s" else SPEC_FREQUENCY,
        "abscissa_axis_lab": "Time" if abscissa_si == "s" else "Frequency",
        "abscissa_axis_units_lab": abscissa_si,
        "ordinate_spec_data_type": spec,
        "ordinate_len_unit_exp": _SI_LENGTH_EXP.get(top, 0),
        "ordinate_force_unit_exp": 1 if top == "N" else 0,
        "ordinate_axis_lab": {"m": "Displacement", "m/s": "Velocity", "m/s^2": "Acceleration", "N": "Force"}.get(top, "Coherence"),
        "ordinate_axis_units_lab": top if ordinate_si != "1" else "NONE",
        "orddenom_spec_data_type": SPEC_FORCE if is_frf else 0,
        "orddenom_force_unit_exp": 1 if is_frf else 0,
        "orddenom_axis_lab": "Force" if is_frf else "NONE",
        "orddenom_axis_units_lab": "N" if is_frf else "NONE",
        "x": x0 + dx * np.arange(data.size),
        "data": data,
    }
    for key in ("id1", "id2", "id3", "id4", "id5"):
        dset[key] = str(ids.get(key, "NONE") or "NONE")[:80]
    return dset


def write_frf(path: str | os.PathLike[str], frf: FRF, *, binary: bool = False, created: datetime | None = None) -> None:
    """Write an FRF set as dataset 58 records (one per output/input pair; coherence as
    function type 6), after a 151 header and a 164 SI unit set. Windows and averages go
    in ID lines 4–5 (``docs/formats.md``). The file is written completely or not at all."""
    f = frf.frequency
    if f.size > 1 and not np.allclose(np.diff(f), f[1] - f[0], rtol=1e-9, atol=0):
        raise InputError("UFF 58 as written here needs an evenly spaced frequency axis", file=path, field="frequency")
    dx = float(f[1] - f[0]) if f.size > 1 else 1.0
    windows = _encode_windows(frf.windows) if frf.windows else "NONE"
    kept = frf.metadata.get("uff_records", {})
    sets = _header_sets("FRFs", created)
    unit = UNITS[frf.quantity]
    for o, out in enumerate(frf.outputs):
        for i, inp in enumerate(frf.inputs):
            ids = dict(kept.get(f"{out}|{inp}", {}))
            ids.setdefault("id1", f"FRF {out} / {inp}")
            ids["id4"] = f"averages={int(frf.n_averages[i])}" if frf.n_averages is not None else "NONE"
            ids["id5"] = windows
            sets.append(
                _dset58(func_type=FUNC_FRF, response=out, reference=inp, x0=float(f[0]), dx=dx, data=frf.data[o, i],
                        ordinate_si=unit, abscissa_si="Hz", binary=binary, ids=ids)
            )
            if frf.coherence is not None:
                cids = dict(ids, id1=f"Coherence {out} / {inp}")
                sets.append(
                    _dset58(func_type=FUNC_COHERENCE, response=out, reference=inp, x0=float(f[0]), dx=dx,
                            data=frf.coherence[o, i].astype(float), ordinate_si="1", abscissa_si="Hz", binary=binary, ids=cids)
                )
    _write_uff(path, sets)


def write_time(path: str | os.PathLike[str], hits: Sequence[Hit], *, binary: bool = False, created: datetime | None = None) -> None:
    """Write hits as dataset 58 time records: per hit the force channel (response DOF = the
    hammer DOF, unit N) and one record per response channel (reference = the hammer DOF).
    Hits in one file are numbered by load case 1, 2, …; the abscissa starts at −pretrigger."""
    if not hits:
        raise InputError("nothing to write: no hits", file=path, field="hits")
    sets = _header_sets("time records", created)
    for k, hit in enumerate(hits, start=1):
        dt = 1.0 / hit.sampling_rate
        x0 = -hit.pretrigger
        base = {"load_case_id": k, "id3": hit.metadata.get("date", "NONE") if hit.metadata else "NONE"}
        sets.append(
            _dset58(func_type=FUNC_TIME, response=hit.input, reference=None, x0=x0, dx=dt, data=hit.force,
                    ordinate_si="N", abscissa_si="s", binary=binary, ids=dict(base, id1=f"Force {hit.input} hit {k}"))
        )
        for out, series in zip(hit.outputs, hit.response):
            sets.append(
                _dset58(func_type=FUNC_TIME, response=out, reference=hit.input, x0=x0, dx=dt, data=series,
                        ordinate_si=hit.response_unit, abscissa_si="s", binary=binary,
                        ids=dict(base, id1=f"Response {out} hit {k} at {hit.input}"))
            )
    _write_uff(path, sets)


def write_shapes(path: str | os.PathLike[str], model: ModalModel, *, geometry: Geometry | None = None, created: datetime | None = None) -> None:
    """Write mode shapes as dataset 55 records (complex modes, analysis type 3, with the
    pole as eigenvalue in rad/s). Values are stored with 6 significant digits (E13.5).
    Rotational DOFs are not written (UFF 55 complex data holds 3 components per node).

    With ``geometry`` the file starts with its nodes (dataset 15) and trace lines (82), as
    Testlab or ME'scope export a modal model, so that the shapes can be animated there."""
    rotations = [d for d in model.dofs if d.is_rotation]
    if rotations:
        raise InputError(f"UFF 55 complex shapes hold translations only; got {rotations[0]}", file=path, field="dofs")
    if any(d.direction == 0 for d in model.dofs):
        raise InputError("scalar DOFs cannot be written to UFF 55", file=path, field="dofs")
    nodes = sorted({d.node for d in model.dofs})
    row = {d: k for k, d in enumerate(model.dofs)}
    sets = _header_sets("mode shapes", created)
    if geometry is not None:
        missing = sorted(set(nodes) - set(int(n) for n in geometry.nodes))
        if missing:
            raise InputError(f"the geometry lacks {len(missing)} node(s) of the shapes, first {missing[0]}", file=path, field="geometry")
        sets += _geometry_sets(geometry)
    for r in range(model.n_modes):
        comps = np.zeros((3, len(nodes)), dtype=complex)
        for j, n in enumerate(nodes):
            for a in (1, 2, 3):
                for sign in (1, -1):
                    d = DOF(n, sign * a)
                    if d in row:
                        comps[a - 1, j] = sign * model.shapes[row[d], r]
        sets.append(
            {
                "type": 55,
                "id1": f"Mode {r + 1}",
                "id2": f"f = {model.frequency[r]:.6g} Hz, zeta = {model.damping[r]:.6g}",
                "id3": "NONE",
                "id4": "NONE",
                "id5": "NONE",
                "model_type": 1,
                "analysis_type": 3,
                "data_ch": 2,
                "spec_data_type": 8,
                "load_case": 1,
                "mode_n": r + 1,
                "eig": complex(model.poles[r]),
                "modal_a": 0j,
                "modal_b": 0j,
                "node_nums": np.array(nodes),
                "r1": comps[0],
                "r2": comps[1],
                "r3": comps[2],
            }
        )
    _write_uff(path, sets)


def write_geometry(path: str | os.PathLike[str], geometry: Geometry, *, created: datetime | None = None) -> None:
    """Write nodes as dataset 15 and each trace line as a dataset 82 record (coordinates in m)."""
    _write_uff(path, _header_sets("geometry", created) + _geometry_sets(geometry))


def _geometry_sets(geometry: Geometry) -> list[dict]:
    n = geometry.nodes.size
    sets: list[dict] = []
    sets.append(
        {
            "type": 15,
            "node_nums": geometry.nodes,
            "def_cs": np.zeros(n, dtype=int),
            "disp_cs": np.zeros(n, dtype=int),
            "color": np.ones(n, dtype=int),
            "x": geometry.coordinates[:, 0],
            "y": geometry.coordinates[:, 1],
            "z": geometry.coordinates[:, 2],
        }
    )
    for k, line in enumerate(geometry.lines, start=1):
        sets.append({"type": 82, "trace_num": k, "n_nodes": len(line), "color": 1, "id": f"line {k}", "nodes": np.array(line)})
    return sets
