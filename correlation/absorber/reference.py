"""The published absorber a model file cites (its ``[absorber.reference]`` table): the numbers the
study's table prints beside its own, and the targets it is judged against.

Everything here is the file's data. A model without the table gets no reference column and no
verdict against another structure's numbers (the study's own constraints, mass, stroke, centre of
gravity and locomotion, are judged for every model). Rollo's file holds the paper's numbers
(Lisitano et al. 2021, Section 4 and Appendix B) with their source.

Keys (all but ``source`` optional; SI units unless the key says otherwise):

``source``
    Where the numbers come from (printed with them).
``target_hz``, ``target_within_hz``, ``target_zeta``
    The reference's target mode and how near the model's must be to count as met.
``modal_mass_kg``, ``mu``
    ``[low, high]`` ranges (e.g. implied by the reference's absorber).
``band_hz``
    The objective band around ``target_hz``; the study's default band is this band scaled to the
    model's target mode (:func:`correlation.absorber.design.default_band`).
``m_a``, ``mass_fraction``, ``k_a``, ``c_a``
    The reference absorber (kg, fraction of the reference mass, N/m, N·s/m).
``split_hz``, ``split_zeta``, ``split_zeta_min``
    The split modes ``[low, high]`` and the damping ratio both must exceed to count as met.
``peak_reduction``, ``rms_before``, ``rms_after``, ``rms_reduction``
    The FRF peak reduction (×; also the target), the walk's RMS before/after (m/s²) and the
    stated RMS reduction (the target, a fraction).
``stroke_mm``, ``cog_cm``, ``locomotion``
    The stroke bound, the centre of gravity ``[before, after]`` and the words on locomotion.
``spring``
    ``{ d, D, n_active, rate, count }`` (m, m, turns, N/m each, springs): checked by
    :func:`correlation.absorber.spring_sizing.check_spring`.
``rayleigh``
    ``[alpha, beta]`` (rad/s, s/rad): the reference's damping, evaluated as the "literal" variant.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Any, Mapping

from ema.errors import ModelError

__all__ = ["Reference", "SpringReference", "read_reference", "declared_reference"]

_NUMBERS = ("target_hz", "target_within_hz", "target_zeta", "m_a", "mass_fraction", "k_a", "c_a", "split_zeta_min",
            "peak_reduction", "rms_before", "rms_after", "rms_reduction", "stroke_mm")
_PAIRS = ("modal_mass_kg", "mu", "band_hz", "split_hz", "split_zeta", "cog_cm", "rayleigh")
_SPRING = ("d", "D", "n_active", "rate", "count")


@dataclass(frozen=True)
class SpringReference:
    """The reference absorber's springs: wire and helix diameter (m), active turns, stated rate
    of each (N/m), how many."""

    d: float
    D: float
    n_active: float
    rate: float
    count: int


@dataclass(frozen=True)
class Reference:
    """A model file's ``[absorber.reference]`` (module notes); None fields: not given."""

    source: str
    target_hz: float | None = None
    target_within_hz: float | None = None
    target_zeta: float | None = None
    modal_mass_kg: tuple[float, float] | None = None
    mu: tuple[float, float] | None = None
    band_hz: tuple[float, float] | None = None
    m_a: float | None = None
    mass_fraction: float | None = None
    k_a: float | None = None
    c_a: float | None = None
    split_hz: tuple[float, float] | None = None
    split_zeta: tuple[float, float] | None = None
    split_zeta_min: float | None = None
    peak_reduction: float | None = None
    rms_before: float | None = None
    rms_after: float | None = None
    rms_reduction: float | None = None
    stroke_mm: float | None = None
    cog_cm: tuple[float, float] | None = None
    locomotion: str | None = None
    spring: SpringReference | None = None
    rayleigh: tuple[float, float] | None = None

    def to_dict(self) -> dict[str, Any]:
        """The given entries (JSON-ready)."""
        return {k: (list(v) if isinstance(v, tuple) else v) for k, v in asdict(self).items() if v is not None}


def declared_reference(source: Any = None) -> Reference | None:
    """The reference a model file cites: ``source`` an FEModel (its file's ``[absorber]``) or a
    model file (None: the shipped Rollo model); None if it cites none."""
    from correlation.fe.model import FEModel, default_model_path, read_absorber_declaration

    if isinstance(source, FEModel):
        declaration, file = source.absorber, source.file
    else:
        file = str(source if source is not None else default_model_path())
        declaration = read_absorber_declaration(file)
    return read_reference(None if declaration is None else declaration.reference, file=file)


def read_reference(table: Any, *, file: str | None) -> Reference | None:
    """Validate an ``[absorber.reference]`` table (None: the file gives none).

    Raises
    ------
    ModelError
        Naming the file, ``absorber.reference`` and the field: an unknown key, a missing
        ``source``, a value that is not a finite positive number (or pair of them).
    """
    if table is None:
        return None
    rec = "absorber.reference"
    if not isinstance(table, Mapping):
        raise ModelError("[absorber.reference] must be a table", file=file, record=rec)
    allowed = {"source", "locomotion", "spring", *_NUMBERS, *_PAIRS}
    unknown = set(table) - allowed
    if unknown:
        raise ModelError(f"unknown key(s) {', '.join(sorted(unknown))}; allowed: {', '.join(sorted(allowed))}", file=file, record=rec, field=sorted(unknown)[0])

    def number(value: Any, key: str, where: str = rec) -> float:
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not (math.isfinite(value) and value > 0):
            raise ModelError(f"{key} must be a finite number > 0; got {value!r}", file=file, record=where, field=key)
        return float(value)

    source = table.get("source")
    if not isinstance(source, str) or not source.strip():
        raise ModelError("a reference states its source (source = \"…\")", file=file, record=rec, field="source")
    out: dict[str, Any] = {"source": source}
    for key in _NUMBERS:
        if key in table:
            out[key] = number(table[key], key)
    for key in _PAIRS:
        if key in table:
            pair = table[key]
            if not isinstance(pair, list) or len(pair) != 2:
                raise ModelError(f"{key} must be [low, high] (two numbers); got {pair!r}", file=file, record=rec, field=key)
            out[key] = (number(pair[0], key), number(pair[1], key))
    if "locomotion" in table:
        if not isinstance(table["locomotion"], str):
            raise ModelError(f"locomotion must be text; got {table['locomotion']!r}", file=file, record=rec, field="locomotion")
        out["locomotion"] = table["locomotion"]
    if "spring" in table:
        sp = table["spring"]
        where = f"{rec}.spring"
        if not isinstance(sp, Mapping) or set(sp) != set(_SPRING):
            raise ModelError(f"spring must be {{ {', '.join(_SPRING)} }}; got {sp!r}", file=file, record=where, field="spring")
        values = {k: number(sp[k], k, where) for k in _SPRING}
        if values["count"] != int(values["count"]):
            raise ModelError(f"count must be a whole number; got {sp['count']!r}", file=file, record=where, field="count")
        out["spring"] = SpringReference(values["d"], values["D"], values["n_active"], values["rate"], int(values["count"]))
    if "target_within_hz" in out and "target_hz" not in out:
        raise ModelError("target_within_hz needs target_hz", file=file, record=rec, field="target_within_hz")
    return Reference(**out)
