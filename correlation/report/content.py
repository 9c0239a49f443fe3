"""What the report says, built from the project store: sections of text, tables, figures and
interactive views.

:mod:`correlation.report.html` and :mod:`correlation.report.pdf` render the same sections, so
the two files cannot disagree: the HTML file shows the interactive views and the figures marked
for it, the PDF the static figures marked for it. Every number comes from the store (tables are
formatted by :mod:`correlation.report.format`, never retyped); the figures are those the stages
wrote under ``DIR/figures`` or drawn here from stored data. A stage that a run did not have gives
a section that says so and why.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from datetime import datetime, timezone
from pathlib import Path
from typing import Any, Callable, Literal, Sequence

import numpy as np

from ema.io.store import StageInfo, list_stages, read_stage

from .format import format_table, significant

__all__ = ["Section", "Picture", "build_sections", "SECTION_BUILDERS", "synthesized_as_measured"]

Where = Literal["both", "html", "pdf"]


@dataclass
class Picture:
    """A static figure: a PNG a stage wrote (``path``) or a figure drawn here (``draw`` returns a
    :class:`matplotlib.figure.Figure`); ``where`` says which of the two files shows it."""

    caption: str
    path: Path | None = None
    draw: Callable[[], Any] | None = None
    where: Where = "both"
    name: str = ""
    beside_view: bool = False  # in the HTML file, next to the section's last interactive view


@dataclass
class Section:
    key: str
    title: str
    paragraphs: list[str] = field(default_factory=list)
    tables: list[tuple[str, Any]] = field(default_factory=list)  # (caption, formatted DataFrame of strings)
    pictures: list[Picture] = field(default_factory=list)
    views: list[Callable[[], Any]] = field(default_factory=list)  # each makes an interactive.View (HTML only), on demand
    parameters: dict[str, Any] = field(default_factory=dict)
    skipped: str = ""  # why the section has no results in this run ("" when it has)


def _table(caption: str, frame: Any) -> tuple[str, Any]:
    return caption, format_table(frame)


def _png(out: Path, name: str, caption: str, where: Where = "both", folder: str = "figures") -> list[Picture]:
    path = out / folder / name
    return [Picture(caption, path=path, where=where, name=Path(name).stem)] if path.is_file() else []


def _skipped(key: str, title: str, stage: str, ran: dict[str, str], needs: str) -> Section:
    """The section of a stage the store has no results of, saying why."""
    if stage in ran and ran[stage].lower().startswith("skipped"):  # the stage said why it did not apply
        why = ran[stage].split(":", 1)[-1].strip() or f"the {stage} stage did not apply"
    elif stage in ran:
        why = f"the {stage} stage ran but stored nothing for the report: {ran[stage]}"
    elif ran:
        why = f"the {stage} stage was not run ({needs})"
    else:
        why = f"the store holds no {stage} results ({needs})"
    return Section(key, title, paragraphs=[f"Skipped: {why}."], skipped=why)


# ------------------------------------------------------------------------------------- FRFs
def synthesized_as_measured(frf: Any, model: Any) -> np.ndarray:
    """The FRFs of the identified ``model`` on the lines of ``frf``, shaped and oriented as
    ``frf.data``, at ``s = σ + iω`` with σ the exponential window's decay (so that they compare
    with the windowed measurement; :mod:`ema.identify.lsfd`)."""
    from ema.identify.lsfd import evaluate, laplace

    s, q = laplace(frf)
    if set(frf.inputs) <= set(model.dofs) and set(frf.outputs) <= set(model.references or ()):
        rows = [model.dofs.index(d) for d in frf.inputs]  # shapes at the hammer DOFs (roving hammer)
        cols = [model.references.index(r) for r in frf.outputs]
        transpose = True
    else:
        rows = [model.dofs.index(d) for d in frf.outputs]
        cols = [model.references.index(r) for r in frf.inputs]
        transpose = False
    LR = None if model.lower_residual is None else np.asarray(model.lower_residual)[np.ix_(rows, cols)].real
    UR = None if model.upper_residual is None else np.asarray(model.upper_residual)[np.ix_(rows, cols)].real
    with np.errstate(divide="ignore", invalid="ignore"):
        H = evaluate(s, model.poles, np.asarray(model.shapes)[rows], np.asarray(model.participation)[cols], LR, UR, q)
    return np.transpose(H, (1, 0, 2)) if transpose else H


def _same_dofs(frf: Any, model: Any) -> bool:
    pairs = ((frf.inputs, model.dofs), (frf.outputs, model.references)), ((frf.outputs, model.dofs), (frf.inputs, model.references))
    return any(all(set(a) <= set(b or ()) for a, b in case) for case in pairs)


def _frf_section(store: Path, out: Path, stages: dict[str, StageInfo], ran: dict[str, str]) -> Section:
    if "frf" not in stages:
        return _skipped("frf", "Test set-up and FRF quality", "frf", ran, "it needs time records")
    from .interactive import frf_view

    frf = read_stage(store, "frf")
    s = Section("frf", "Test set-up and FRF quality")
    windows = ", ".join(f"{w.kind} ({', '.join(f'{k} {v:g} s' for k, v in w.parameters.items())}) on {w.channels}" for w in frf.windows) or "none"
    s.paragraphs.append(
        f"{len(frf.outputs)} outputs (accelerometer channels) × {len(frf.inputs)} inputs (hammer DOFs) = "
        f"{len(frf.outputs) * len(frf.inputs)} FRFs ({frf.quantity}, {frf.unit}), {frf.frequency.size} lines, "
        f"{frf.frequency[0]:g}–{frf.frequency[-1]:g} Hz, "
        + (f"H1 averaged over {int(frf.n_averages.min())}–{int(frf.n_averages.max())} hits per input" if frf.n_averages is not None
           else f"imported as the files hold them ({', '.join(map(str, stages['frf'].parameters.get('files', [])))}; H1 not run)")
        + f". Windows: {windows}."
    )
    s.pictures += _png(out, "setup.png", "The test wireframe with the accelerometers (squares) and the hammer DOFs (arrows).")
    s.pictures += _png(out, "frf.png", "Mean |H| over all FRFs (top) and the coherence of every FRF with its median (bottom).")
    band = _identification_band(stages)
    model = read_stage(store, "modes/test") if "modes/test" in stages else None
    if model is not None and not _same_dofs(frf, model):
        s.paragraphs.append("The identified modes are not at the FRFs' DOFs: the FRF viewer shows no synthesis.")
        model = None
    s.views.append(lambda: frf_view(frf, None if model is None else synthesized_as_measured(frf, model), band_hz=band))
    if "tables/rejected_hits" in stages:
        s.tables.append(_table("Rejected hits", read_stage(store, "tables/rejected_hits")))
    s.parameters = {k: v for k, v in stages["frf"].parameters.items() if k != "files"}
    s.parameters["files"] = f"{len(stages['frf'].parameters.get('files', []))} files"
    return s


def _identification_band(stages: dict[str, StageInfo]) -> tuple[float, float] | None:
    band = stages["tables/modes"].parameters.get("band_hz") if "tables/modes" in stages else None
    return (float(band[0]), float(band[1])) if band else None


# ---------------------------------------------------------------------------------- modes
def _identify_section(store: Path, out: Path, stages: dict[str, StageInfo], ran: dict[str, str]) -> Section:
    if "tables/modes" not in stages:
        return _skipped("identify", "Identified modes", "identify", ran, "it needs the FRFs")
    from .interactive import stabilization_view

    s = Section("identify", "Identified modes")
    table = read_stage(store, "tables/modes")
    params = dict(stages["tables/modes"].parameters)
    low = int(table["low_confidence"].sum()) if "low_confidence" in table else 0
    s.paragraphs.append(
        f"PolyMAX (orders up to {params.get('max_order')}) with automatic pole selection, LSFD shapes and MLMM refinement "
        f"in {_band_text(params.get('band_hz'))}: {len(table)} modes, {low} of them low-confidence. Frequency is the undamped "
        "|λ|/2π; the standard deviations are MLMM's."
    )
    if "identify/stabilization" in stages:
        frf = read_stage(store, "frf") if "frf" in stages else None
        selection = read_stage(store, "identify/selection") if "identify/selection" in stages else None
        poles = read_stage(store, "identify/stabilization")
        s.views.append(lambda: stabilization_view(poles, selection, frf=frf, band_hz=_identification_band(stages)))
        s.pictures += _png(out, "stabilization.png", "Stabilization diagram over the mean |H|; vertical lines: the selected modes.", where="pdf")
    else:
        s.pictures += _png(out, "stabilization.png", "Stabilization diagram over the mean |H|; vertical lines: the selected modes.")
    s.tables.append(_table("Identified modes", table))
    s.parameters = params
    return s


def _band_text(band: Any) -> str:
    return f"{band[0]:g}–{band[1]:g} Hz" if band else "the whole band"


# ---------------------------------------------------------------------------- correlation
def _correlation_section(store: Path, out: Path, stages: dict[str, StageInfo], ran: dict[str, str]) -> Section:
    if "correlation/table" not in stages:
        return _skipped("correlate", "Correlation with the nominal FE model", "correlate", ran, "it needs the identified modes and an FE model")
    from .records import MACXMatrix

    s = Section("correlate", "Correlation with the nominal FE model")
    table = read_stage(store, "correlation/table")
    paired = table.dropna(subset=["test_mode", "mode"]) if {"test_mode", "mode"} <= set(table.columns) else table
    mean_df = float(np.mean(np.abs(paired["frequency_difference_pct"]))) if len(paired) else float("nan")
    s.paragraphs.append(
        f"{len(paired)} test modes paired with the nominal model's modes by MACX (Eq. 4 of the paper) on the test DOFs; mean |Δf| "
        f"{mean_df:.2f} %. MAC and the test mode's MPC beside MACX; Δf = (f_FE − f_test)/f_test."
    )
    params = dict(stages["correlation/table"].parameters)
    matrix = MACXMatrix.from_record(read_stage(store, "correlation/macx")) if "correlation/macx" in stages else None
    axes = stages["correlation/macx"].parameters.get("axes") if matrix is not None else None
    if matrix is not None and {"geometry", "modes/test"} <= set(stages):
        geometry = read_stage(store, "geometry")
        test = read_stage(store, "modes/test")
        fe = read_stage(store, "modes/fe") if "modes/fe" in stages else None
        s.views.append(lambda: _mode_view(geometry, test, fe, matrix, axes))

        def draw_pairs() -> Any:
            from correlation.plot import mode_pairs_figure

            return mode_pairs_figure(geometry, test, fe, matrix, columns=3, axes=axes, panel=(2.6, 2.7))

        s.pictures.append(Picture("Paired modes on the test wireframe: test (solid) and FE (dashed) at their most real phase.", draw=draw_pairs,
                                  where="pdf", name="mode_pairs"))
    elif "geometry" not in stages:
        s.paragraphs.append("No test geometry in the store (a geometry.uff beside the time records): no mode-shape views.")
    if matrix is not None:
        from .interactive import macx_view

        s.views.append(lambda: macx_view(matrix))

        def draw_frequency_spaced() -> Any:
            from matplotlib.figure import Figure

            from correlation.plot import plot_macx

            fig = Figure(figsize=(5.2, 5.0), layout="constrained")
            plot_macx(matrix, ax=fig.subplots())
            fig.axes[0].set_title("MACX by frequency (Figure 5 layout),\ncut to the paired range", fontsize=9, loc="left")
            return fig

        def draw_both() -> Any:
            from correlation.plot import macx_figure

            return macx_figure(matrix, figsize=(11.0, 5.6))

        s.pictures.append(Picture("MACX by frequency as in the paper's Figure 5, axes cut to the paired range; white frames: the pairs; "
                                  "dash-dot: f_FE = f_test.", draw=draw_frequency_spaced, where="html", name="macx_frequency",
                                  beside_view=True))
        s.pictures.append(Picture("MACX by mode index with its values (left) and by frequency, cut to the paired range (right).",
                                  draw=draw_both, where="pdf", name="macx"))
    else:
        s.pictures += _png(out, "macx.png", "MACX matrix.")
    s.tables.append(_table("Correlation table (the layout of Table 1)", table))
    s.parameters = params
    return s


def _mode_view(geometry: Any, test: Any, fe: Any, matrix: Any, axes: Any) -> Any:
    from .interactive import mode_shape_view

    numbers = np.asarray(matrix.test_numbers, dtype=int) - 1
    pairs = sorted(((int(numbers[i]), int(matrix.fe_numbers[j]) - 1) for i, j in zip(matrix.test_indices, matrix.fe_indices)))
    full_macx = None
    if fe is not None:
        full_macx = np.full((test.n_modes, fe.n_modes), np.nan)
        for r, t in enumerate(numbers):
            for c, f in enumerate(np.asarray(matrix.fe_numbers, dtype=int) - 1):
                if 0 <= t < test.n_modes and 0 <= f < fe.n_modes:
                    full_macx[t, f] = matrix.macx[r, c]
        fe = fe.select(dofs=test.dofs) if set(test.dofs) <= set(fe.dofs) else fe
    return mode_shape_view(geometry, test, fe, pairs=pairs if fe is not None else (), macx=full_macx, axes=axes)


# -------------------------------------------------------------------------------- updating
def _update_section(store: Path, out: Path, stages: dict[str, StageInfo], ran: dict[str, str]) -> Section:
    if "update/summary" not in stages:
        return _skipped("update", "Model updating", "update", ran, "it needs the identified modes and an FE model")
    s = Section("update", "Model updating")
    summary = read_stage(store, "update/summary")
    s.paragraphs.append(_update_text(summary))
    for name, caption in (("update/spires", "Inactive spires per end (spring test)"), ("update/parameters", "Updated parameters"),
                          ("update/damping", "Rayleigh damping fit"), ("update/correlation_after", "Correlation after updating")):
        if name in stages:
            s.tables.append(_table(caption, read_stage(store, name)))
    s.parameters = dict(stages["update/summary"].parameters)
    return s


def _update_text(summary: dict[str, Any]) -> str:
    parts = []
    if "spires" in summary:
        sp = summary["spires"]
        ends = ", ".join(f"{k} {int(v)}" for k, v in sp.get("n_inactive", {}).items())
        parts.append(f"Inactive spires per end: {ends} (rms error {significant(sp.get('best_rms_pct', float('nan')), 3)} % on the spring test"
                     + (", at a bound of the search" if sp.get("at_bound") else "") + ").")
    if "converged" in summary:
        parts.append(f"The sensitivity update {'converged' if summary['converged'] else 'did not converge'} after {summary.get('iterations', '?')} "
                     f"iterations ({summary.get('evaluations', '?')} model evaluations): {summary.get('message', '')}.")
    for p in summary.get("parameters", []):
        parts.append(f"{p['name']}: {significant(p['start'])} → {significant(p['final'])} ({p['change_pct']:+.2f} %, standard error "
                     f"{significant(p['standard_error'], 2)}{', at a bound' if p.get('at_bound') else ''}).")
    if summary.get("rayleigh"):
        r = summary["rayleigh"]
        parts.append(f"Rayleigh damping: α = {significant(r['alpha'], 3)} rad/s, β = {significant(r['beta'], 3)} s/rad.")
    return " ".join(parts)


# ------------------------------------------------------------------------------- diagnosis
def _diagnosis_section(store: Path, out: Path, stages: dict[str, StageInfo], ran: dict[str, str]) -> Section:
    title = "Sim-to-real gap diagnosis"
    if "diagnose/summary" not in stages:
        return _skipped("diagnose", title, "diagnose", ran, "it needs the lab's test folder and an FE model")
    summary = read_stage(store, "diagnose/summary")
    if summary.get("verdict") == "not run":
        why = str(summary.get("why", "no reason given"))
        return Section("diagnose", title, paragraphs=[f"Skipped: {why}."], skipped=why)
    s = Section("diagnose", title)
    gap = summary["gap"]
    b, a = gap["before"], gap["after"]
    s.paragraphs.append(
        f"Verdict: {summary['verdict']}. The test modes against the nominal model, every candidate effect of the library "
        f"(type × region) fitted and compared by its evidence, stepwise (docs/diagnosis.md). Gap before → after the selected "
        f"effects: mean |Δf| {b['mean_abs_df_pct']:.2f} % → {a['mean_abs_df_pct']:.2f} %, mean 1 − MACX "
        f"{b['mean_one_minus_macx']:.3f} → {a['mean_one_minus_macx']:.3f}."
        + (f" On the modes held out of the re-fit: mean |Δf| {gap['held_out']['before']['mean_abs_df_pct']:.2f} % → "
           f"{gap['held_out']['after']['mean_abs_df_pct']:.2f} %." if gap.get("held_out") else "")
    )
    s.paragraphs.extend(summary.get("notes", []))
    s.pictures += _png(out, "gap_per_mode.png", "The gap per test mode, nominal model (red) and with the selected effects (blue).", folder="diagnose/figures")
    s.pictures += _png(out, "gap_per_region.png", "Where: the regions coloured by their score, front view (x lateral; the robot's sides "
                       "written at the ends) and side view (z longitudinal).", folder="diagnose/figures")
    for name, caption in (("diagnose/effects", "Candidate effects, ranked"), ("diagnose/regions", "Where: regions ranked by their evidence"),
                          ("diagnose/modes_before", "Gap per mode, nominal model"), ("diagnose/modes_after", "Gap per mode, with the selected effects")):
        if name in stages:
            frame = read_stage(store, name)
            s.tables.append(_table(caption, frame.drop(columns=["name"], errors="ignore")))  # name = type:region
    s.parameters = dict(stages["diagnose/summary"].parameters)
    return s


# -------------------------------------------------------------------------------- absorber
_ABSORBER_FIGURES = [
    ("fig7a_wheel_displacements.png", "Figure 7a analogue: z displacement of the four driving-wheel centres during the walk."),
    ("fig7b_wheel_forces.png", "Figure 7b analogue: traction force on each foot."),
    ("fig8a_head_acceleration.png", "Figure 8a analogue: head z acceleration during the walk, no absorber."),
    ("fig8b_spectrogram.png", "Figure 8b analogue: spectrogram of the head acceleration."),
    ("fig9a_objective_map.png", "Figure 9a analogue: the objective over absorber stiffness × damping, the optimum marked."),
    ("fig9b_head_inertance.png", "Figure 9b analogue: summed wheel→head inertance before and after the absorber (and Den Hartog's)."),
    ("fig10_head_acceleration_absorber.png", "Figure 10 analogue: head acceleration with and without the absorber."),
    ("fig11a_wheel_difference.png", "Figure 11a analogue: wheel displacement with minus without the absorber."),
    ("fig11b_absorber_stroke.png", "Figure 11b analogue: the absorber's stroke during the walk."),
    ("truth_head_acceleration.png", "The proof on the campaign's truth model: head acceleration with the nominal design."),
]


def _absorber_section(store: Path, out: Path, stages: dict[str, StageInfo], ran: dict[str, str]) -> Section:
    if "absorber/summary" not in stages:
        return _skipped("absorber", "Head-vibration absorber", "absorber", ran, "it needs the FE model's walking configuration")
    import pandas as pd

    s = Section("absorber", "Head-vibration absorber")
    if "absorber/design" in stages:
        design = read_stage(store, "absorber/design")
        cited = "paper" in design.columns  # the model file cites a reference ([absorber.reference])
        s.tables.append(("Design and constraints, beside the paper's values" if cited else "Design and constraints", design))
    else:
        summary = read_stage(store, "absorber/summary")
        rows = [(k, v) for k, v in summary.items() if not isinstance(v, (dict, list))]
        s.tables.append(_table("Design and constraints (absorber.json)", pd.DataFrame(rows, columns=["quantity", "value"])))
    for name, caption in _ABSORBER_FIGURES:
        s.pictures += _png(out, name, caption)
    return s


#: Section builders in report order; each returns a section (one that says "skipped" and why
#: when the store has no results of its stage).
SECTION_BUILDERS: list[Callable[[Path, Path, dict[str, StageInfo], dict[str, str]], Section]] = [
    _frf_section,
    _identify_section,
    _correlation_section,
    _update_section,
    _diagnosis_section,
    _absorber_section,
]


def build_sections(store: Path, out: Path, *, missing: Sequence[str] = (),
                   ran: Sequence[tuple[str, str, float]] = ()) -> tuple[Section, list[Section]]:
    """The report's heading section (software, run summary) and its stage sections.

    ``ran`` is this run's stages so far (name, one-line summary, seconds); they update the
    store's record of earlier runs (``run``), so that the report says what ran and what did not.
    """
    import pandas as pd

    from ema import __version__

    stages = list_stages(store)
    head = Section("summary", "modalcorr correlation report")
    head.paragraphs.append(f"modalcorr {__version__}; written {datetime.now(timezone.utc).strftime('%Y-%m-%d %H:%M UTC')} from {store}.")
    rows = {name: (text, seconds) for name, text, seconds in (read_stage(store, "run").get("stages", []) if "run" in stages else [])}
    rows.update({name: (text, seconds) for name, text, seconds in ran})
    rows.pop("report", None)  # the stage writing this cannot say its own time; an earlier run's would be stale
    if rows:
        head.tables.append(("What the run did", pd.DataFrame([(n, f"{s:.1f}", text) for n, (text, s) in rows.items()],
                                                             columns=["stage", "time [s]", "result"])))
    if missing:
        head.paragraphs.append(f"Stages not built yet: {', '.join(missing)}.")
    sections = [b(store, out, stages, {name: text for name, (text, _) in rows.items()}) for b in SECTION_BUILDERS]
    skipped = [f"{sec.title} ({sec.skipped})" for sec in sections if sec.skipped]
    if skipped:
        head.paragraphs.append("Not in this report: " + "; ".join(skipped) + ".")
    return head, sections


def parameters_text(parameters: dict[str, Any]) -> str:
    return json.dumps(parameters, indent=1, default=str)[:4000]
