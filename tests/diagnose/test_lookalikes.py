"""Look-alikes (docs/diagnosis.md, "Look-alikes"): two candidates that change the identified
modes alike within the test's uncertainty are reported as such, per effect, and the blind
scorer counts the truth found only when the test really cannot tell it from the effect
selected — computed from the two models' predictions at the truth, not from the names."""

from __future__ import annotations

import re
from dataclasses import replace
from types import SimpleNamespace

import pytest

from correlation.diagnose import diagnosis as D
from correlation.diagnose.fit import fit_effects
from correlation.diagnose.scoring import RESOLVED_SIGMA, lookalike_truths, truth_resolution

from diag_helpers import synthetic_test


@pytest.fixture(scope="module")
def legs_softer(lab):
    # both legs × 0.93: a leg's stiffness is its springs' (the legs' other parts are rigid
    # attachments), so "all springs × 0.93" predicts the same modes
    cands = [lab.candidate(n) for n in ("stiffness:springs", "stiffness:legs", "stiffness:top_beam")]
    test = synthetic_test(lab, [("stiffness:legs", 0.93)])
    return D.diagnose(test, lab.nominal, sensors=lab.sensors, candidates=cands, cache=D._CACHE, held_out=False)


def test_the_look_alike_is_part_of_the_selected_effect(legs_softer):
    r = legs_softer.to_dict()
    (sel,) = [e for e in r["effects"] if e["selected"]]
    assert sel["name"] in ("stiffness:springs", "stiffness:legs")
    other = ({"stiffness:springs", "stiffness:legs"} - {sel["name"]}).pop()
    alts = {a["name"]: a for a in sel["indistinguishable_from"]}
    assert other in alts and alts[other]["distance_sigma"] < 0.01 and abs(alts[other]["value"] - 0.93) < 1e-4, alts
    assert "stiffness:top_beam" not in alts
    assert "Cannot be told apart" in legs_softer.summary() and "the test cannot say which" in legs_softer.summary()


def test_the_scorer_accepts_a_look_alike_only_where_the_truths_predictions_agree(legs_softer):
    (c, v), = legs_softer.selection.final.effects
    other = "legs" if c.target == "springs" else "springs"
    # the truth at its value: the two models predict the modes within ~1e-4 σ → found
    got = lookalike_truths(legs_softer, SimpleNamespace(effects=[{"type": "stiffness", "target": other, "value": 0.93}]))
    assert list(got) == [("stiffness", c.target)] and got[("stiffness", c.target)]["truth"] == ("stiffness", other)
    assert got[("stiffness", c.target)]["distance"] < 1e-4
    # the same name at another value (× 0.90: the test would tell it from × 0.93) → not found
    assert lookalike_truths(legs_softer, SimpleNamespace(effects=[{"type": "stiffness", "target": other, "value": 0.90}])) == {}
    # a truth that is not among the reported look-alikes → not found, whatever it predicts
    assert lookalike_truths(legs_softer, SimpleNamespace(effects=[{"type": "stiffness", "target": "top_beam", "value": 0.93}])) == {}


def test_a_joint_fit_of_look_alikes_reports_the_combination_not_the_numbers(lab, legs_softer):
    springs, legs = lab.candidate("stiffness:springs"), lab.candidate("stiffness:legs")
    fit = fit_effects(legs_softer.engine, legs_softer.observations, [springs, legs], start=[0.96, 0.97], search=[0, 1])
    d = replace(legs_softer, selection=replace(legs_softer.selection, final=fit))
    (grp,) = d.not_identifiable()
    assert set(grp["effects"]) == {"stiffness:springs", "stiffness:legs"}
    # what the modes fix: springs × legs (weights 1 and ≈ 1) = 0.93, to ~1e-4
    assert all(abs(w - 1.0) < 0.02 for w in grp["weights"].values()), grp["weights"]
    lo, hi = grp["interval_90"]
    assert lo < 0.93 < hi and hi / lo < 1.001, (lo, hi)
    text = d.summary()
    assert "not identifiable separately" in text and "Not identifiable separately" in text
    assert re.search(r"stiffness:springs × stiffness:legs(\^[01]\.\d\d)? = 0\.93", text), text[:1500]
    assert not re.search(r"\d[eE][+-]\d", text.split("Where")[0]), text.split("Where")[0]
    chosen = legs_softer.selection.final.effects[0][0].name
    row = next(e for e in d.to_dict()["effects"] if e["name"] == chosen)
    assert row["identifiable"] is False


def test_the_scorer_measures_how_far_a_truth_moves_what_the_test_identified(legs_softer):
    """``truth_resolution``: the largest change a truth makes on an identified mode, in σ. Both
    legs × 0.93 moves the leg modes' frequencies 3.6 % (hundreds of σ); × 0.99999 moves them
    5e-6 — well below one σ of a frequency known to ~1e-4 — and is not resolved."""
    legs = lambda v: SimpleNamespace(effects=[{"type": "stiffness", "target": "legs", "value": v}])  # noqa: E731
    (big,) = truth_resolution(legs_softer, legs(0.93))
    (tiny,) = truth_resolution(legs_softer, legs(0.99999))
    # measured: 182.2 σ and 0.0256 σ
    assert big == pytest.approx(182.2, rel=0.05) and tiny == pytest.approx(0.0256, rel=0.05), (big, tiny)
    # linear in the size for a small change: ten times the size, ten times the change
    (ten,) = truth_resolution(legs_softer, legs(0.9999))
    assert ten / tiny == pytest.approx(10.0, rel=0.02), (ten, tiny)
    # each of two truths is measured beside the other; a truth outside the library: not computed
    both = truth_resolution(legs_softer, SimpleNamespace(effects=[{"type": "stiffness", "target": "legs", "value": 0.93},
                                                                  {"type": "stiffness", "target": "top_beam", "value": 0.99999}]))
    assert both[0] > 100.0 and both[1] < RESOLVED_SIGMA, both
    assert truth_resolution(legs_softer, SimpleNamespace(effects=[{"type": "stiffness", "target": "no_such_part", "value": 0.9}])) == ()
