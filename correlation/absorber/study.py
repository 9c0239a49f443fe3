"""The whole absorber study as one call: design on the nominal model (and on an updated model
when there is one), constraints, springs, the literal-Rayleigh comparison and the proof on the
campaign's truth. ``modalcorr absorber`` is a thin shell around :func:`run_absorber_study`.

Hook for design (b): pass ``updated=`` any model in the walking configuration (an FEModel, a
TruthModel of identified effects from the updating stage, or a model file). The truth of the
campaign is only ever *evaluated* on; it never enters a design (the oracle design on the truth
is reported apart, as the bound no model can beat).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from correlation.fe.model import FEModel, load_model, read_absorber_declaration

from .design import (
    AbsorberDesign,
    Constraints,
    Evaluation,
    WalkComparison,
    check_constraints,
    design_absorber,
    evaluate,
    truth_study,
    walk,
    walking_study,
)
from .reference import declared_reference
from .spring_sizing import SpringCheck, SpringDesign, check_spring, size_springs, wire_for_rate
from .statespace import ModalSystem, WalkingDamping
from .tmd import TARGET, couple_absorber
from .walking import Mission, PiecewiseLinear, rms, simulate

__all__ = ["AbsorberStudy", "run_absorber_study", "load_declared", "nonoscillatory_part"]


def load_declared(path: str | Path | None = None, *, overrides: Any = None) -> FEModel:
    """A model file (default Rollo) loaded in the configuration its ``[absorber]`` table declares.

    Raises
    ------
    InputError
        If the file declares no ``[absorber]`` table.
    """
    from ema import InputError

    declared = read_absorber_declaration(path)
    if declared is None:
        raise InputError("the model file declares no [absorber] table: the absorber study needs its configuration, target, excitation and contact_region", file=str(path), field="absorber")
    return load_model(path, config=declared.configuration, overrides=overrides)


def nonoscillatory_part(system: ModalSystem, forces: Any, *, duration: float, dt: float) -> np.ndarray:
    """Head z acceleration from the real poles only (the rigid-body motion of the walk: what an
    absorber cannot remove), m/s².

    Works for the structure and for the structure with the absorber: in both the acceleration
    output is the derivative of the velocity output, so mode ``j``'s share of the feedthrough is
    ``w_j Re(C_acc,j B_j / λ_j)``."""
    real = system.poles.imag == 0
    ia = system.output_index(TARGET, "acceleration")
    D = np.zeros_like(system.D)
    w = system.weights
    nz = real & (system.poles != 0)
    D[ia] = np.real(np.einsum("p,pi->i", (w * system.C[ia] / np.where(nz, system.poles, 1.0))[nz], system.B[nz]))
    sub = ModalSystem(system.poles[real], system.B[real], system.C[:, real], D, system.free_B, system.free_Cq, system.free_Cv, system.inputs, system.outputs)
    return simulate(sub, forces, duration=duration, dt=dt).get(TARGET, "acceleration")


@dataclass(frozen=True, eq=False)
class AbsorberStudy:
    """Everything :func:`run_absorber_study` computed."""

    design: AbsorberDesign
    comparison: WalkComparison
    constraints: Constraints
    rigid_rms: float
    vibration_rms: tuple[float, float]
    springs: SpringDesign
    paper_spring: SpringCheck | None
    paper_spring_wire: float | None
    literal: Evaluation | None
    literal_design: AbsorberDesign | None
    truth: Evaluation | None
    truth_target: Any
    oracle: Evaluation | None
    updated_design: AbsorberDesign | None
    updated_truth: Evaluation | None
    timings: dict[str, float] = field(default_factory=dict)
    reference: Any = None  # the model file's [absorber.reference] (correlation.absorber.reference.Reference), None if it cites none

    def summary(self) -> dict[str, Any]:
        """The command-line contract's JSON object (SI units unless the key says otherwise)."""
        d, a, c = self.design, self.design.absorber, self.constraints
        st = d.study
        low, high = d.split
        tgt = st.target

        def pole(p: complex) -> dict[str, float]:
            return {"f_hz": abs(p) / (2 * math.pi), "zeta": -p.real / abs(p)}

        def evaluation(e: Evaluation | None) -> dict[str, Any] | None:
            if e is None:
                return None
            return {
                "k_a": e.absorber.stiffness, "c_a": e.absorber.damping, "peak_reduction": e.peak_reduction,
                "rms_before": e.rms_before, "rms_after": e.rms_after, "rms_reduction": 1 - e.rms_after / e.rms_before,
                "split": [pole(p) for p in e.split],
            }

        out: dict[str, Any] = {
            "head_mode_hz": tgt.frequency,
            "head_mode_zeta": tgt.zeta,
            "split_f_hz": [abs(p) / (2 * math.pi) for p in d.split],
            "split_zeta": [-p.real / abs(p) for p in d.split],
            "m_a": a.mass,
            "k_a": a.stiffness,
            "c_a": a.damping,
            "f_low_hz": abs(low) / (2 * math.pi),
            "zeta_low": -low.real / abs(low),
            "f_high_hz": abs(high) / (2 * math.pi),
            "zeta_high": -high.real / abs(high),
            "peak_reduction": d.peak_reduction,
            "rms_before": self.comparison.rms_before,
            "rms_after": self.comparison.rms_after,
            "rms_reduction": 1 - self.comparison.rms_after / self.comparison.rms_before,
            "rms_rigid_body": self.rigid_rms,
            "rms_vibration_before": self.vibration_rms[0],
            "rms_vibration_after": self.vibration_rms[1],
            "stroke_mm": 1e3 * c.stroke,
            "cog_rise_cm": 100 * c.cog_rise,
            "mass_fraction": c.mass_fraction,
            "truth_rms_before": None if self.truth is None else self.truth.rms_before,
            "truth_rms_after_nominal_design": None if self.truth is None else self.truth.rms_after,
            "truth_rms_after_updated_design": None if self.updated_truth is None else self.updated_truth.rms_after,
            "truth_peak_reduction_nominal_design": None if self.truth is None else self.truth.peak_reduction,
            "truth_peak_reduction_updated_design": None if self.updated_truth is None else self.updated_truth.peak_reduction,
            "model": {"file": st.walking.model.file, "total_mass": st.total_mass, "reference_mass": st.reference_mass, "label": st.label},
            "damping": {"alpha": st.damping.alpha, "beta": st.damping.beta, "wheel_c": st.damping.wheel_c, "name": st.damping.name},
            "target_mode": {"f_hz": tgt.frequency, "zeta": tgt.zeta, "modal_mass": tgt.modal_mass, "description": tgt.description},
            "band_hz": list(d.band),
            "peak_before": d.peak_before,
            "peak_after": d.peak_after,
            "den_hartog": {
                "mu": d.den_hartog.mu, "modal_mass": d.den_hartog.modal_mass, "k_a": d.den_hartog.absorber.stiffness,
                "c_a": d.den_hartog.absorber.damping, "zeta_a": d.den_hartog.zeta_a, "tuning": d.den_hartog.tuning,
                "peak_reduction": d.peak_before / float(np.abs(d.inertance(d.den_hartog.absorber)).max()),
            },
            "absorber_frequency_hz": a.frequency,
            "absorber_zeta": a.zeta,
            "constraints": {
                "mass_ok": c.mass_ok, "cog_height_before_cm": 100 * c.cog_height_before, "cog_height_after_cm": 100 * c.cog_height_after,
                "cog_ok": c.cog_ok, "stroke_ok": c.stroke_ok, "stroke_limit_mm": None if c.stroke_limit is None else 1e3 * c.stroke_limit,
                "locomotion_change_mm": 1e3 * c.locomotion_change, "locomotion_limit_mm": 1e3 * c.locomotion_limit,
                "locomotion_ok": c.locomotion_ok,
            },
            "springs": {
                "count": self.springs.count, "wire_mm": 1e3 * self.springs.d, "helix_mm": 1e3 * self.springs.D,
                "active_turns": self.springs.n_active, "rate_each": self.springs.rate, "total_rate": self.springs.total_rate,
                "free_length_mm": 1e3 * self.springs.free_length, "stress_mpa": self.springs.stress / 1e6,
                "allowable_mpa": self.springs.allowable / 1e6, "design_stroke_mm": 1e3 * self.springs.stroke,
            },
            "paper_spring": None if self.paper_spring is None else {
                "stated_rate": self.paper_spring.stated_rate, "computed_rate": self.paper_spring.computed_rate,
                "consistent": self.paper_spring.consistent, "wire_for_stated_rate_mm": 1e3 * self.paper_spring_wire,
            },
            "literal_rayleigh": None if self.literal is None else {
                "alpha": self.literal.study.damping.alpha, "beta": self.literal.study.damping.beta,
                "target_zeta": self.literal.study.target.zeta, "target_hz": self.literal.study.target.frequency,
                "nominal_design": evaluation(self.literal),
                "own_design": {"k_a": self.literal_design.absorber.stiffness, "c_a": self.literal_design.absorber.damping,
                               "peak_reduction": self.literal_design.peak_reduction},
            },
            "truth": {
                "target_mode": None if self.truth_target is None else {"f_hz": self.truth_target.frequency, "zeta": self.truth_target.zeta, "modal_mass": self.truth_target.modal_mass},
                "nominal_design": evaluation(self.truth),
                "updated_design": evaluation(self.updated_truth),
                "oracle_design_reference_only": evaluation(self.oracle),
            },
            "paper": None if self.reference is None else self.reference.to_dict(),
            "timings_s": self.timings,
        }
        return out

    @property
    def columns(self) -> tuple[str, ...]:
        """The design table's columns: a ``paper`` column only where the model file cites a reference."""
        return ("quantity", "ours", "paper", "target") if self.reference is not None else ("quantity", "ours", "target")

    def table(self) -> list[tuple[str, ...]]:
        """Rows of the design-and-constraints table, one entry per :attr:`columns`: the study's
        numbers, the reference's beside them and the verdicts against the reference's targets
        where the model file cites one (``[absorber.reference]``), the study's own constraints
        (mass, stroke, centre of gravity, locomotion) for every model."""
        s = self.summary()
        c = self.constraints
        ref = self.reference
        ok = lambda b: "met" if b else "NOT met"
        judged = lambda limit, text, b: "no limit declared" if limit is None else f"{text}: {ok(b)}"
        both = lambda *v: all(x is not None for x in v)
        tgt = s["target_mode"]
        # a ζ that the contact damping was solved for is true by construction: say so
        calibrated = self.design.study.damping.calibrated_zeta
        goal_zeta = ref.target_zeta if ref is not None and ref.target_zeta is not None else self.design.study.walking.declaration.target_zeta
        head = []
        if ref is not None and both(ref.target_hz, ref.target_within_hz):
            head.append(f"≈ {ref.target_hz:g} Hz: " + ok(abs(tgt["f_hz"] - ref.target_hz) < ref.target_within_hz))
        if calibrated is not None:
            head.append(f"ζ {100 * calibrated:g} %: calibrated (the contacts' damping is solved for ζ {100 * calibrated:.1f} %)")
        elif goal_zeta is not None:
            head.append(f"ζ {100 * goal_zeta:g} %: " + ok(abs(tgt["zeta"] - goal_zeta) < 1e-3))
        cited = {}  # quantity → the reference's value, as printed
        if ref is not None:
            r = ref
            cited = {
                "model head mode": f"{r.target_hz:g} Hz" + (f", ζ {100 * r.target_zeta:g} %" if r.target_zeta is not None else "") if r.target_hz is not None else "",
                "effective mass at the head (z)": f"≈ {r.modal_mass_kg[0]:g}–{r.modal_mass_kg[1]:g} kg (implied)" if r.modal_mass_kg else "",
                "objective band": f"{r.band_hz[0]:g}–{r.band_hz[1]:g} Hz" if r.band_hz else "",
                "m_a": (f"{r.m_a:g} kg" + (f" ({100 * r.mass_fraction:g} % of {r.m_a / r.mass_fraction:g} kg)" if r.mass_fraction else "")) if r.m_a else "",
                "μ = m_a / m_eff": f"≈ {r.mu[0]:g}–{r.mu[1]:g}" if r.mu else "",
                "optimised k_a": f"{r.k_a:g} N/m" if r.k_a else "",
                "optimised c_a": f"{r.c_a:g} N·s/m" if r.c_a else "",
                "split poles": f"{r.split_hz[0]:g} Hz / {100 * r.split_zeta[0]:g} %, {r.split_hz[1]:g} Hz / {100 * r.split_zeta[1]:g} %" if both(r.split_hz, r.split_zeta) else "",
                "FRF peak reduction (Σ wheel→head inertance)": f"≈ {r.peak_reduction:g}×" if r.peak_reduction else "",
                "head RMS (walk)": f"{r.rms_before:g} → {r.rms_after:g} m/s² (−{100 * (1 - r.rms_after / r.rms_before):.0f} %)" if both(r.rms_before, r.rms_after) else "",
                "absorber stroke": f"< {r.stroke_mm:g} mm" if r.stroke_mm else "",
                "centre of gravity": f"{r.cog_cm[0]:g} → {r.cog_cm[1]:g} cm" if r.cog_cm else "",
                "locomotion change (max |Δ wheel z|)": f"“{r.locomotion}”" if r.locomotion else "",
                "springs": (f"{r.spring.count} × ({1e3 * r.spring.d:g} mm wire, {1e3 * r.spring.D:g} mm helix, {r.spring.n_active:g} turns) "
                            f"stated {r.spring.rate:g} N/m") if r.spring else "",
            }
        zmin = None if ref is None else ref.split_zeta_min
        peak = None if ref is None else ref.peak_reduction
        rms_goal = None if ref is None else ref.rms_reduction
        rows = [
            ("model head mode", f"{tgt['f_hz']:.3f} Hz, ζ {100 * tgt['zeta']:.2f} %", "; ".join(head)),
            ("effective mass at the head (z)", f"{tgt['modal_mass']:.3f} kg", ""),
            ("objective band", f"{s['band_hz'][0]:.3f}–{s['band_hz'][1]:.3f} Hz", ""),
            ("m_a", f"{s['m_a']:.4f} kg ({100 * s['mass_fraction']:.2f} %)", judged(c.mass_limit, f"≤ {100 * (c.mass_limit or 0):g} %", c.mass_ok)),
            ("μ = m_a / m_eff", f"{s['den_hartog']['mu']:.4f}", ""),
            ("Den Hartog k_a, c_a", f"{s['den_hartog']['k_a']:.3f} N/m, {s['den_hartog']['c_a']:.4f} N·s/m", ""),
            ("optimised k_a", f"{s['k_a']:.3f} N/m", ""),
            ("optimised c_a", f"{s['c_a']:.4f} N·s/m", ""),
            ("split poles", f"{s['f_low_hz']:.3f} Hz / {100 * s['zeta_low']:.1f} %, {s['f_high_hz']:.3f} Hz / {100 * s['zeta_high']:.1f} %",
             "" if zmin is None else f"ζ > {100 * zmin:g} %: {ok(min(s['zeta_low'], s['zeta_high']) > zmin)}"),
            ("FRF peak reduction (Σ wheel→head inertance)", f"{s['peak_reduction']:.2f}×", "" if peak is None else f"≥ {peak:g}×: {ok(s['peak_reduction'] >= peak)}"),
            ("head RMS (walk)", f"{s['rms_before']:.4f} → {s['rms_after']:.4f} m/s² ({-100 * s['rms_reduction']:.1f} %)",
             "" if rms_goal is None else f"≥ {100 * rms_goal:g} %: {ok(s['rms_reduction'] >= rms_goal)}"),
            ("head RMS of the rigid-body motion alone", f"{s['rms_rigid_body']:.4f} m/s²", "what no absorber removes"),
            ("head RMS of the oscillatory part (head − rigid-body part)", f"{s['rms_vibration_before']:.4f} → {s['rms_vibration_after']:.4f} m/s² ({-100 * (1 - s['rms_vibration_after'] / s['rms_vibration_before']):.1f} %)", "not the target's measure"),
            ("absorber stroke", f"{s['stroke_mm']:.2f} mm", judged(c.stroke_limit, f"≤ {1e3 * (c.stroke_limit or 0):g} mm", c.stroke_ok)),
            ("centre of gravity", f"{100 * c.cog_height_before:.2f} → {100 * c.cog_height_after:.2f} cm (+{s['cog_rise_cm']:.2f} cm)", judged(c.cog_rise_limit, f"rise ≤ {100 * (c.cog_rise_limit or 0):g} cm", c.cog_ok)),
            ("locomotion change (max |Δ wheel z|)", f"{1e3 * c.locomotion_change:.3f} mm", f"≤ {1e3 * c.locomotion_limit:g} mm: {ok(c.locomotion_ok)}"),
            ("springs", self.springs.describe(), ""),
        ]
        if self.paper_spring is not None:
            rows.append(("paper's spring check", self.paper_spring.message(), f"wire for the stated rate: {1e3 * self.paper_spring_wire:.3f} mm"))
        if self.literal is not None:
            rows += [
                ("literal α/β: head mode", f"ζ {100 * s['literal_rayleigh']['target_zeta']:.2f} % at {s['literal_rayleigh']['target_hz']:.3f} Hz", ""),
                ("literal α/β: nominal design", f"peak ×{s['literal_rayleigh']['nominal_design']['peak_reduction']:.2f}, RMS {-100 * s['literal_rayleigh']['nominal_design']['rms_reduction']:.1f} %", ""),
            ]
        if self.truth is None:
            rows.append(("truth", "—", "no campaign of this model: nothing to prove the design on"))
        else:
            rows += [
                ("truth: head mode", f"{s['truth']['target_mode']['f_hz']:.3f} Hz, ζ {100 * s['truth']['target_mode']['zeta']:.2f} %", ""),
                ("truth: nominal design", f"peak ×{s['truth_peak_reduction_nominal_design']:.2f}, RMS {s['truth_rms_before']:.4f} → {s['truth_rms_after_nominal_design']:.4f} m/s²", ""),
                ("truth: updated design", "—" if self.updated_truth is None else f"peak ×{self.updated_truth.peak_reduction:.2f}, RMS {self.updated_truth.rms_before:.4f} → {self.updated_truth.rms_after:.4f} m/s²",
                 "needs --updated-model" if self.updated_truth is None else f"{100 * self.updated_truth.peak_reduction / self.oracle.peak_reduction:.1f} % of the oracle's peak reduction"),
                ("truth: oracle design (reference only)", f"peak ×{self.oracle.peak_reduction:.2f}, RMS → {self.oracle.rms_after:.4f} m/s²", ""),
            ]
        if ref is None:
            return rows
        return [(q, ours, cited.get(q, ""), verdict) for q, ours, verdict in rows]


def run_absorber_study(
    nominal: FEModel | str | Path | None = None,
    *,
    updated: Any = None,
    campaign: Any = None,
    mass_fraction: float = 0.01,
    band: tuple[float, float] | None = None,
    mission: Mission | None = None,
    dt: float = 0.002,
    damping: WalkingDamping | str = "calibrated",
    count: int = 20,
    basis: int = 60,
    stroke_safety: float = 2.0,
) -> AbsorberStudy:
    """Design on the nominal model (and on ``updated``), check, and prove on the truth.

    Parameters
    ----------
    nominal
        The nominal model (FEModel in the service configuration its file's ``[absorber]`` table
        declares, or a model file; default Rollo).
    updated
        Design (b): an updated model (FEModel/TruthModel in that configuration, or a model
        file). ``None`` until the updating stage provides one.
    campaign
        The campaign whose truth is the "real robot" (default campaign when None); its truth is
        evaluated on only when the campaign is a test of the nominal's model file (else the
        study has no truth: :attr:`AbsorberStudy.truth` None).
    mission
        Default the one the model file declares (:attr:`~correlation.absorber.design.WalkingStudy.mission`).
    damping
        The nominal's walking damping (default: calibrated contacts, see :func:`calibrate_contact_damping`).
    stroke_safety
        Design stroke of the springs = this × the largest simulated stroke.
    """
    timings: dict[str, float] = {}
    t0 = time.perf_counter()

    def lap(name: str) -> None:
        nonlocal t0
        t1 = time.perf_counter()
        timings[name] = round(t1 - t0, 3)
        t0 = t1

    model = nominal if isinstance(nominal, FEModel) else load_declared(nominal)
    reference = declared_reference(model)
    study = walking_study(model, damping, count=count, basis=basis, label="nominal")
    lap("nominal_study")
    design = design_absorber(study, mass_fraction=mass_fraction, band=band)
    lap("design")
    mission = study.mission if mission is None else mission
    comparison = walk(study, design.absorber, mission=mission, dt=dt)
    rigid_before = nonoscillatory_part(study.system, comparison.forces, duration=mission.duration, dt=dt)
    coupled = couple_absorber(study.system, design.absorber)
    rigid_after = nonoscillatory_part(coupled, PiecewiseLinear(comparison.forces.time, comparison.forces.values, coupled.inputs), duration=mission.duration, dt=dt)
    rigid = rms(rigid_before)
    vibration = (
        rms(comparison.before.get(TARGET, "acceleration") - rigid_before),
        rms(comparison.after.get(TARGET, "acceleration") - rigid_after),
    )
    constraints = check_constraints(design, comparison, mission=mission)
    lap("walk")
    springs = size_springs(design.absorber.stiffness, max(stroke_safety * comparison.stroke_max, 1e-3))
    paper_spring = paper_wire = None
    if reference is not None and reference.spring is not None:
        ps = reference.spring
        paper_spring = check_spring(ps.d, ps.D, ps.n_active, ps.rate)
        paper_wire = wire_for_rate(ps.rate, ps.D, ps.n_active)
    lap("springs")
    wheel_c = study.damping.wheel_c
    literal = literal_design = None
    if reference is not None and reference.rayleigh is not None:
        lit_study = walking_study(model, WalkingDamping(*reference.rayleigh, wheel_c, name="paper's α, β"), count=count, basis=basis, label="literal α/β")
        literal = evaluate(lit_study, design.absorber, band=design.band, forces=comparison.forces, dt=dt, mission=mission)
        literal_design = design_absorber(lit_study, mass_fraction=mass_fraction, band=design.band)
        lap("literal")
    camp = _campaign_of(campaign, model)
    truth = truth_eval = oracle = None
    if camp is not None:
        truth = truth_study(camp, wheel_c=wheel_c, count=count, basis=basis)
        truth_eval = evaluate(truth, design.absorber, band=design.band, forces=comparison.forces, dt=dt, mission=mission)
        oracle_design = design_absorber(truth, mass_fraction=mass_fraction, band=design.band)
        oracle = evaluate(truth, oracle_design.absorber, band=design.band, forces=comparison.forces, dt=dt, mission=mission)
        lap("truth")
    updated_design = updated_truth = None
    if updated is not None:
        up_model = updated if not isinstance(updated, (str, Path)) else load_declared(updated)
        up_study = walking_study(up_model, "calibrated", count=count, basis=basis, label="updated")
        updated_design = design_absorber(up_study, mass_fraction=mass_fraction, band=band)
        if truth is not None:
            updated_truth = evaluate(truth, updated_design.absorber, band=design.band, forces=comparison.forces, dt=dt, mission=mission)
        lap("updated")
    return AbsorberStudy(
        design, comparison, constraints, rigid, vibration, springs, paper_spring, paper_wire, literal, literal_design,
        truth_eval, None if truth is None else truth.target, oracle, updated_design, updated_truth, timings, reference,
    )


def _campaign_of(campaign: Any, model: FEModel) -> Any:
    """The campaign (default: the shipped default campaign) if it is a test of ``model``'s file, else None."""
    from correlation.virtual.campaign import load_campaign

    camp = load_campaign(campaign) if campaign is None or not hasattr(campaign, "effects") else campaign
    return camp if Path(camp.model_file).resolve() == Path(model.file).resolve() else None
