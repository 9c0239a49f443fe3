"""What the absorber study writes: the design table (CSV, Markdown), the figures (Figures 7–11
analogues) and the JSON summary. Used by ``modalcorr absorber`` and by ``modalcorr run``."""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path
from typing import Any

__all__ = ["write_absorber_outputs", "clean_json", "design_frame"]


def write_absorber_outputs(study: Any, out: Path, *, figures: bool = True, figure_dir: Path | None = None) -> dict[str, Any]:
    """Write ``design.csv``, ``design.md``, ``absorber.json`` into ``out`` (and the figures into
    ``figure_dir``, default ``out``); returns the JSON summary."""
    out.mkdir(parents=True, exist_ok=True)
    summary = clean_json(study.summary())
    _write_tables(study, out)
    (out / "absorber.json").write_text(json.dumps(summary, indent=1) + "\n", encoding="utf-8")
    if figures:
        target = figure_dir or out
        target.mkdir(parents=True, exist_ok=True)
        _write_figures(study, target)
    return summary


def clean_json(value: Any) -> Any:
    """JSON-safe: numpy scalars to Python, NaN/Inf to None."""
    import numpy as np

    if isinstance(value, dict):
        return {k: clean_json(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [clean_json(v) for v in value]
    if isinstance(value, (np.bool_, bool)):
        return bool(value)
    if isinstance(value, (np.integer, int)):
        return int(value)
    if isinstance(value, (np.floating, float)):
        v = float(value)
        return v if math.isfinite(v) else None
    return value


def design_frame(study: Any) -> Any:
    """The design table (:attr:`~correlation.absorber.study.AbsorberStudy.columns`: quantity, ours,
    the reference's column where the model file cites one, target) as a DataFrame of text (the
    store's ``absorber/design``, the report's table)."""
    import pandas as pd

    return pd.DataFrame([[str(v) for v in row] for row in study.table()], columns=list(study.columns))


def _write_tables(study, out: Path) -> None:
    rows = study.table()
    columns = list(study.columns)
    with open(out / "design.csv", "w", newline="", encoding="utf-8") as fh:
        writer = csv.writer(fh)
        writer.writerow(columns)
        writer.writerows(rows)
    lines = ["| " + " | ".join(columns) + " |", "|" + " --- |" * len(columns)]
    lines += ["| " + " | ".join(str(v) for v in row) + " |" for row in rows]
    (out / "design.md").write_text("\n".join(lines) + "\n", encoding="utf-8")


def _write_figures(study, out: Path) -> None:
    from matplotlib.figure import Figure

    from .plot import (
        plot_absorber_stroke,
        plot_head_acceleration,
        plot_head_inertance,
        plot_objective_map,
        plot_spectrogram,
        plot_wheel_difference,
        plot_wheel_displacements,
        plot_wheel_forces,
    )
    from .tmd import TARGET
    from .walking import spectrogram

    cmp = study.comparison
    figures = {
        "fig7a_wheel_displacements.png": lambda ax: plot_wheel_displacements(cmp.before, cmp.feet, ax=ax),
        "fig7b_wheel_forces.png": lambda ax: plot_wheel_forces(cmp.forces, cmp.feet, ax=ax, duration=float(cmp.before.time[-1])),
        "fig8a_head_acceleration.png": lambda ax: plot_head_acceleration(cmp.before, ax=ax),
        "fig8b_spectrogram.png": lambda ax: plot_spectrogram(spectrogram(cmp.before.get(TARGET, "acceleration"), cmp.before.dt), ax=ax),
        "fig9a_objective_map.png": lambda ax: plot_objective_map(study.design.map, ax=ax),
        "fig9b_head_inertance.png": lambda ax: plot_head_inertance(study.design, ax=ax, absorbers={"Den Hartog": study.design.den_hartog.absorber}),
        "fig10_head_acceleration_absorber.png": lambda ax: plot_head_acceleration(cmp.before, ax=ax, other=cmp.after),
        "fig11a_wheel_difference.png": lambda ax: plot_wheel_difference(cmp, ax=ax),
        "fig11b_absorber_stroke.png": lambda ax: plot_absorber_stroke(cmp, ax=ax),
    }
    if study.truth is not None:
        figures["truth_head_acceleration.png"] = lambda ax: plot_head_acceleration(
            study.truth.comparison.before, ax=ax, other=study.truth.comparison.after, labels=("truth, original", "truth, nominal design"))
    for name, draw in figures.items():
        fig = Figure(figsize=(7.0, 4.2) if "map" not in name else (6.4, 5.0), layout="constrained")
        draw(fig.subplots())
        fig.savefig(out / name, dpi=110)
