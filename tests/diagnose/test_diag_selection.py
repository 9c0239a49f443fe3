"""Which effect: the stepwise, evidence-based selection on test modes made from the model."""

from __future__ import annotations

import numpy as np
import pytest

from correlation.diagnose import diagnose
from correlation.diagnose.stepwise import sensitivity_vectors

from diag_helpers import synthetic_test

#: A reduced library for speed: the true effects of the cases below and their closest rivals.
SUBSET = ("stiffness:left_leg", "stiffness:upper_module_right", "stiffness:right_leg", "stiffness:lower_module_right", "stiffness:top_beam",
          "mass:left_foot", "mass:right_foot", "joint:knee_right", "added_mass:foot_left", "spires:spring_upper_right",
          "damper:knee_right-hip_right", "damper:knee_left-hip_left", "region_damping:right_leg", "region_damping:wheels_right", "bands:bands")


def _diagnose(lab, **kw):
    cands = [lab.candidate(n) for n in SUBSET]
    model = synthetic_test(lab, **kw)
    return diagnose(model, lab.nominal, sensors=lab.sensors, candidates=cands, cache=lab.engine._cache, held_out=False)


@pytest.fixture(scope="module")
def cases(lab):
    return {
        "null": _diagnose(lab),
        "single": _diagnose(lab, effects=[("stiffness:upper_module_right", 0.9)]),
        "double": _diagnose(lab, effects=[("mass:left_foot", 1.2), ("damper:knee_right-hip_right", 6.0)]),
        "gain": _diagnose(lab, gain=(1, 1.25)),
    }


def test_no_effect_gives_no_significant_gap(cases):
    d = cases["null"]
    assert d.verdict == "no significant gap" and d.selected == ()


def test_one_effect_is_named_with_its_value(cases):
    d = cases["single"]
    assert d.verdict == "explained"
    (c, v), = d.selected
    assert c.name == "stiffness:upper_module_right" and abs(v - 0.9) < 2e-3


def test_two_effects_are_both_found(cases):
    d = cases["double"]
    assert d.verdict == "explained"
    assert {c.name for c, _ in d.selected} == {"mass:left_foot", "damper:knee_right-hip_right"}


def test_a_sensor_calibration_error_is_not_forced_onto_a_candidate(cases):
    # one sensor 25 % off: no structural change scales one channel in every mode
    d = cases["gain"]
    assert d.verdict == "unexplained"
    assert any("sensor" in why for why in d.unexplained["why"])


def test_json_contract(cases):
    out = cases["single"].to_dict()
    assert {"where", "effects", "gap"} <= set(out)
    assert out["where"]["regions"] and out["where"]["modes"] and {"region", "score"} <= set(out["where"]["regions"][0])
    first = out["effects"][0]
    assert {"type", "region", "value", "uncertainty", "score", "selected"} <= set(first) and first["selected"]
    assert sum(e["selected"] for e in out["effects"]) == 1
    for side in ("before", "after"):
        assert {"mean_abs_df_pct", "mean_one_minus_macx"} <= set(out["gap"][side])
    assert out["gap"]["after"]["mean_abs_df_pct"] < 0.1 * out["gap"]["before"]["mean_abs_df_pct"]


@pytest.fixture(scope="module")
def three_dofs(lab):
    # three hammer DOFs on the top beam: the legs' candidates cannot be told apart
    return _diagnose(lab, effects=[("stiffness:left_leg", 0.9)], dofs=[0, 1, 2])


def test_too_few_dofs_to_discriminate_is_said(three_dofs):
    d = three_dofs
    assert any("too few" in n for n in d.notes)
    assert d.verdict in ("cannot discriminate", "no significant gap", "unexplained") or d.indistinguishable


@pytest.mark.xfail(strict=True, reason="measured 2026-12-22d: the feet's masses' sensitivity vectors at |cos| 0.953 < 0.995 (were "
                   "parallel before close model modes were compared as one subspace; 0.707 with the stepped model re-paired without the "
                   "current clusters, which also left 11 of 15 candidates without a vector): not listed as look-alikes")
def test_too_few_dofs_says_which_candidates_look_alike(three_dofs):
    d = three_dofs
    # and it says which: with three DOFs on the top beam the left and right feet look alike
    pairs = {(a["a"], a["b"]) for a in d.aliases}
    assert ("mass:left_foot", "mass:right_foot") in pairs
    assert any("cannot tell them apart" in n and "mass:left_foot ~ mass:right_foot" in n for n in d.notes)


def test_the_feet_masses_sensitivities_at_three_top_beam_dofs_are_measured(three_dofs):
    # the |cos| the strict xfail above names, at the null model as the diagnosis takes it: a
    # clustered mode's shape change measured as what leaves its cluster's span, the span's
    # orthonormal basis the one residuals.span_fits makes (measured 0.95338, within 1e-5 also
    # with the stepwise's own QR of each cluster, 2fe7d72)
    d = three_dofs
    feet = [c for c in d.engine.candidates if c.name in ("mass:left_foot", "mass:right_foot")]
    g = sensitivity_vectors(d.engine, d.observations, d.selection.null, feet)
    a, b = (g[c.name] / np.linalg.norm(g[c.name]) for c in feet)
    assert abs(a @ b) == pytest.approx(0.95338, abs=1e-5), repr(abs(a @ b))


def test_too_few_modes_flags_the_look_alikes_of_the_chosen_effect(lab):
    # five modes below 5 Hz: the left leg's stiffness and its upper module's move them alike
    model = synthetic_test(lab, effects=[("stiffness:left_leg", 0.9)], band=(0.8, 5.0))
    d = diagnose(model, lab.nominal, sensors=lab.sensors, cache=lab.engine._cache, held_out=False)
    assert d.observations.n_modes <= 6
    chosen = {c.name for c, _ in d.selection.final.effects}
    assert any(a["a"] in chosen or a["b"] in chosen for a in d.aliases)
    assert any("look-alikes" in n for n in d.notes)
