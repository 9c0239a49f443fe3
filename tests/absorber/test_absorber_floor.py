"""Rollo on the floor: the contact model's physics and the head mode it gives (issue 17).

The contact model (data/models/rollo.toml, ``[configurations.walking]``; docs/absorber.md, "On the
floor"): every wheel supported and gripping sideways, the wheels rolling along z, the paper's C_np
as z dampers at the driving wheels. The head mode is where that physics puts it; the paper's 4.1 Hz
is a strict xfail with the measured number (docs/absorber.md explains the miss: the structure's
mass distribution and the coils' bending, not the contacts).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from ema import DOF
from correlation.absorber.design import find_head_mode
from correlation.absorber.reference import declared_reference
from correlation.absorber.statespace import WalkingDamping, duncan_modes, walking_model
from correlation.fe.eigen import solve_modes

#: Measured on the nominal model (docs/absorber.md, table of docs/floor_head_mode.py): the damped
#: head mode at the calibrated contacts, 1.71545 Hz, ζ = 2.2 % (python benchmarks/absorber.py: 1.7155).
MEASURED_HEAD_HZ = 1.71545


def _undamped_head(model):
    modes = solve_modes(model.assemble(), count=12, suspension=(), describe=lambda *_: "")
    phi = modes.shapes[modes.dofs.index(DOF(model.point("head_point").node, 3))]
    meff = np.where((modes.frequency > 0.2) & (np.abs(phi) > 1e-9), 1 / np.maximum(phi**2, 1e-300), np.inf)
    k = int(np.argmin(meff))
    return float(modes.frequency[k]), float(meff[k])


def _head_pole(walking, basis, wheel_c):
    dm = duncan_modes(walking, WalkingDamping(0.0, 0.0, wheel_c), basis=basis)
    return dm.poles[find_head_mode(dm, walking.point_dof("head_point", 3))]


def test_contact_dampers_span_free_rolling_and_wheels_held(rollo_walking):
    # A damper of zero strength leaves the wheels rolling freely (the undamped mode); one of
    # infinite strength is a constraint: the driving wheels held along z. The head pole must go
    # from the one limit to the other (no other physics in between: α = β = 0).
    walking, basis = rollo_walking
    f_free, _ = _undamped_head(walking.model)
    s = walking.model.structure
    driving = sorted({d.a.node for d in s.dampers})
    held = replace(walking.model, structure=replace(s, fixed=s.fixed + tuple(DOF(n, 3) for n in driving)))
    f_held, _ = _undamped_head(held)
    assert f_held < 0.95 * f_free  # the held feet no longer take part: the top swings alone
    weak = _head_pole(walking, basis, 1e-6)
    assert abs(weak) / (2 * np.pi) == pytest.approx(f_free, rel=1e-6) and -weak.real / abs(weak) < 1e-6
    strong = _head_pole(walking, basis, 1e6)
    # a constraint made of a damper converges slowly in the 60 free-rolling modes (measured +0.9 %)
    assert abs(strong) / (2 * np.pi) == pytest.approx(f_held, rel=0.015) and -strong.real / abs(strong) < 1e-3


def test_lateral_grip_leaves_the_fore_aft_head_mode_alone(rollo_walking):
    # The head mode is fore–aft: the paper's literal contacts (no lateral grip) give the same
    # undamped frequency and effective mass.
    from absorber_helpers import paper_literal_contacts

    walking, _ = rollo_walking
    f, m = _undamped_head(walking.model)
    f_lit, m_lit = _undamped_head(paper_literal_contacts(walking.model))
    # (the helices' handedness couples fore–aft and lateral motion a little: 1.6e-5 measured)
    assert f_lit == pytest.approx(f, rel=1e-4) and m_lit == pytest.approx(m, rel=1e-3)


def test_head_mode_stays_where_the_contact_physics_puts_it(rollo_study):
    # Regression pin of the measured miss (the target below is a strict xfail): a change of the
    # contact model or the structure that moves the head mode must update both.
    assert rollo_study.target.frequency == pytest.approx(MEASURED_HEAD_HZ, rel=0.001)


@pytest.mark.xfail(strict=True, reason=f"the on-floor head mode is at {MEASURED_HEAD_HZ} Hz (paper: 4.1 Hz): -58 %; "
                                        "the structure's top is too heavy and its coils too soft for it (docs/absorber.md)")
def test_head_mode_is_the_papers_4_1_hz(rollo_study):
    # Paper, Section 4.2: the on-floor head mode at 4.1 Hz (issue 17: ± 5 %).
    assert declared_reference().target_hz == 4.1
    assert rollo_study.target.frequency == pytest.approx(4.1, rel=0.05)


def test_walking_model_of_a_model_with_effects_keeps_the_contacts(rollo_walking):
    # The truth and the updated models are built on the same configuration: the same fixed DOFs
    # and contact dampers, whatever the effects.
    from correlation.virtual.campaign import load_campaign
    from correlation.virtual.effects import BandStiffness, apply_effects

    walking, _ = rollo_walking
    camp = load_campaign()
    truth = walking_model(apply_effects(walking.model, [e for e in camp.effects if not isinstance(e, BandStiffness)]))
    assert truth.model.structure.fixed == walking.model.structure.fixed
    assert (truth.contact_damping != walking.contact_damping).nnz == 0


# ---------------------------------------------------------------------------------------------
# The paper's absorber (Section 4.2) against the design on the nominal model: m_a = 0.3 kg (1 % of
# the model file's reference_mass, 30 kg), band 2–6 Hz scaled to the head mode. Measured
# (docs/absorber_results.md, python benchmarks/absorber.py): k_a 31.656 N/m, c_a 1.0489 N·s/m,
# split 1.5419 Hz / 9.71 % and 1.8292 Hz / 10.15 %. The misses follow from the head mode (1.72 Hz, m_eff 5.6 kg against the
# paper's 4.1 Hz, ≈ 2.5 kg): k_a ∝ m_a f², μ = m_a / m_eff.

MEASURED_DESIGN = {"k_a": 31.656, "c_a": 1.0489, "f": (1.5419, 1.8292), "zeta": (0.09706, 0.10150)}


def _split(design):
    return [abs(p) / (2 * np.pi) for p in design.split], [-p.real / abs(p) for p in design.split]


def test_nominal_design_stays_where_it_was_measured(rollo_design):
    # Regression pin of the measured design (the paper's targets below are strict xfails). The
    # tolerances catch the β of the walking damping rounded to 7.9e-4 (k_a +0.26 %, c_a -0.9 %,
    # ζ_low -1.5 %), which the earlier 2 % / 5 % / 1 % / 5 % let pass unnoticed.
    f, z = _split(rollo_design)
    assert rollo_design.absorber.mass == pytest.approx(0.3, rel=1e-12)
    assert rollo_design.absorber.stiffness == pytest.approx(MEASURED_DESIGN["k_a"], rel=0.002)
    assert rollo_design.absorber.damping == pytest.approx(MEASURED_DESIGN["c_a"], rel=0.005)
    assert f == pytest.approx(MEASURED_DESIGN["f"], rel=0.001) and z == pytest.approx(MEASURED_DESIGN["zeta"], rel=0.005)


@pytest.mark.xfail(strict=True, reason="k_a = 31.66 N/m against 158.2 N/m (-80 %), c_a = 1.049 against 3.2 N·s/m (-67 %)")
def test_design_is_the_papers_absorber(rollo_design):
    # Paper, Section 4.2: k_a = 158.2 N/m, c_a = 3.2 N·s/m (issue 17: within 15 %).
    assert rollo_design.absorber.stiffness == pytest.approx(158.2, rel=0.15)
    assert rollo_design.absorber.damping == pytest.approx(3.2, rel=0.15)


@pytest.mark.xfail(strict=True, reason="split 1.542 Hz / 9.7 % and 1.829 Hz / 10.1 % against 3.3 Hz / 12.7 % and 4.6 Hz / 14.6 %")
def test_split_modes_are_the_papers(rollo_design):
    # Paper, Section 4.2: f_3 = 3.3 Hz, ζ_3 = 12.7 %; f_4 = 4.6 Hz, ζ_4 = 14.6 % (issue 17: f within
    # 10 %, ζ within 20 %).
    f, z = _split(rollo_design)
    assert f == pytest.approx([3.3, 4.6], rel=0.10)
    assert z == pytest.approx([0.127, 0.146], rel=0.20)


def test_calibration_regression_the_proposal_gives_the_studys_numbers():
    # A calibration regression: data/models/rollo_proposed.toml (docs/calibrate_paper.py's
    # compromise) against the numbers docs/calibration_paper.md reports for it.
    import tomllib

    from correlation.fe.model import load_model
    from correlation.fe.reference import compare_table1, compare_table_a1
    from ema.resources import data_path

    overrides = tomllib.loads(data_path("models", "rollo_proposed.toml").read_text())["overrides"]
    t1 = compare_table1(load_model(config="free", overrides=overrides).modes(36))
    a1 = compare_table_a1(load_model(config="spring-test", overrides=overrides).modes(10))
    assert all(c.paired for c in t1) and sum(c.met for c in t1) == 1 and sum(c.met for c in a1) == 2
    f, m = _undamped_head(load_model(config="walking", overrides=overrides))
    assert f == pytest.approx(3.038, rel=0.005) and m == pytest.approx(3.32, rel=0.01)
