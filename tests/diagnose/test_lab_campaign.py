"""The default lab campaign (data/campaigns/rollo_lab.toml), simulated and diagnosed blind: the
diagnosis names the effects the campaign declares — the symmetric change of both lower modules as
one group effect, the left leg more flexible than the right, the two lossy left modules, the
suspension's losses at the head point — with no false sensor fault, and reports the shrinkage.

The campaign holds eight effects (both lower modules × 1.7, both upper × 1.17, the left leg
× 0.85, two lossy left modules, a damper at the head point; docs/virtual-test.md). Five
candidates express them up to a 0.55 % change of the left upper module (1.17 × 0.85 = 0.9945,
which the sixth step does not reach): lower_modules × 1.445, right_leg × 1.17 (the left
leg's 0.85 read as the right leg stiffer), the damper and the two lossy modules. The verdict,
measured, is "unexplained" on the frequencies alone (that 0.55 % is ≈ 10 standard deviations
on the first bending modes) — pinned below, so that a change of it is seen."""

from __future__ import annotations

import contextlib
import io
import json
import re

import pytest

from correlation.cli import main
from correlation.virtual.campaign import load_campaign
from correlation.virtual.simulate import simulate_campaign

from diag_helpers import show_result


@pytest.fixture(scope="module")
def lab_run(tmp_path_factory):
    # through the command line, as a lab would run it: `modalcorr diagnose TESTDIR --json`
    root = tmp_path_factory.mktemp("lab")
    folder = root / "rollo_lab"
    simulate_campaign(load_campaign(), folder, progress=False)
    out = root / "out"
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        code = main(["diagnose", str(folder), "--json", "--out", str(out)])
    assert code == 0
    result = json.loads(buf.getvalue())
    show_result("rollo_lab", result)
    return result, out


@pytest.fixture(scope="module")
def lab_diagnosis(lab_run):
    return lab_run[0]


def test_command_writes_summary_json_tables_and_figures(lab_run):
    result, out = lab_run
    assert {"where", "effects", "gap"} <= set(result)
    assert result["where"]["regions"] and result["where"]["modes"]
    for e in result["effects"]:
        assert {"type", "region", "value", "uncertainty", "score", "selected", "level", "meaning"} <= set(e)
        assert e["level"] in ("structure", "group", "region", "point", "test"), e
    # the JSON contract of issue 14: the test chain's faults and the unmodelled subsystems are
    # lists, present even when empty
    assert isinstance(result["test_faults"], list) and isinstance(result["subsystems"], list)
    assert all({"frequency_hz", "region", "point"} <= set(x) for x in result["subsystems"])
    assert json.loads((out / "diagnosis.json").read_text()) == result
    summary = (out / "summary.txt").read_text()
    # readable: sentences and tables — no Python dict or list reprs, no 16-digit floats
    assert summary.startswith("Verdict: ") and "The gap, nominal model → final model:" in summary
    assert not re.search(r"[\[{]'|': |\d\.\d{9,}", summary), re.findall(r".{30}(?:[\[{]'|': |\d\.\d{9,}).{30}", summary)[:3]
    for name in ("figures/gap_per_mode.png", "figures/gap_per_region.png", "tables/modes_before.csv", "tables/effects.csv"):
        assert (out / name).stat().st_size > 0, name


def _named(result):
    # the accepted steps' effects: selected when explained, "nearest" when unexplained
    return [e for e in result["effects"] if e["role"] != "candidate"]


def test_lab_campaign_names_the_left_leg_softer_than_the_right(lab_diagnosis):
    stiff = [e for e in _named(lab_diagnosis) if e["type"] == "stiffness"]
    legs = [e for e in stiff if "left" in e["region"] or "right" in e["region"]]
    assert legs, f"no stiffness effect on a leg among {[(e['type'], e['region']) for e in _named(lab_diagnosis)]}"
    first = legs[0]
    # the first leg effect makes the left side more flexible than the right: the right stiffer, or the left softer
    softer_left = ("right" in first["region"] and first["value"] > 1.0) or ("left" in first["region"] and first["value"] < 1.0)
    assert softer_left, first


def test_lab_campaign_names_localized_damping_at_the_suspension(lab_diagnosis):
    damping = [e for e in _named(lab_diagnosis) if e["type"] in ("damper", "region_damping")]
    assert damping, [(e["type"], e["region"]) for e in _named(lab_diagnosis)]
    head = [e for e in damping if e["region"] == "head_point"]
    # the campaign's damper at the head point is 18.6 N·s/m (rollo_lab.toml); measured 18.5:
    # within 10 %, and its 90 % interval holds the truth
    assert head and abs(head[0]["value"] - 18.6) < 1.86, damping
    assert head[0]["interval_90"][0] <= 18.6 * 1.02 and head[0]["interval_90"][1] >= 18.6 * 0.98
    # the lossy left modules (β 1.6e-3 and 2.3e-4 s/rad in the campaign): the lower within 10 %
    lossy = {e["region"]: e["value"] for e in damping if e["type"] == "region_damping"}
    assert "lower_module_left" in lossy and abs(lossy["lower_module_left"] - 1.6e-3) < 1.6e-4, lossy
    assert "upper_module_left" in lossy and 1.15e-4 < lossy["upper_module_left"] < 4.6e-4, lossy


def test_lab_campaign_finds_the_symmetric_module_change_as_a_group_and_no_false_sensor_fault(lab_diagnosis):
    named = _named(lab_diagnosis)
    groups = [e for e in named if e["level"] == "group" and e["type"] == "stiffness"]
    # both lower modules × 1.7 (and the left × 0.85 on top): one group effect between 1.445 and 1.7
    lower = [e for e in groups if e["region"] == "lower_modules"]
    assert lower and 1.40 < lower[0]["value"] < 1.75, [(e["type"], e["region"], e["value"]) for e in named]
    assert not [e for e in named if e["level"] == "test"], named
    assert lab_diagnosis["test_faults"] == []
    why = lab_diagnosis["unexplained"].get("why", [])
    assert not any("sensor" in w for w in why), why


def test_lab_campaign_reports_the_shrinkage(lab_diagnosis):
    gap = lab_diagnosis["gap"]
    for side in ("before", "after"):
        assert {"mean_abs_df_pct", "mean_one_minus_macx"} <= set(gap[side])
    assert gap["shrinkage"]["mean_abs_df_pct"] > 0.6 and gap["after"]["mean_one_minus_macx"] < gap["before"]["mean_one_minus_macx"]
    assert gap["held_out"]["after"]["mean_abs_df_pct"] < gap["held_out"]["before"]["mean_abs_df_pct"]
    # measured: |Δf| 8.24 % → 0.14 % (98 %), 1 − MACX 0.211 → 0.006, |Δζ| 24 % → 1.2 %
    assert gap["shrinkage"]["mean_abs_df_pct"] > 0.9 and gap["shrinkage"]["mean_abs_dzeta_pct"] > 0.8
    # one verdict, measured: "unexplained" by the frequencies (the left upper module's 0.55 % the
    # six effects leave); the remaining misfit is reported, not hidden — by the mean and by the
    # few-mode test on the final model's resolved modes (overlap M < 2.5, 12 of the 14 paired):
    # 10.6, 7.5, 5.9, 5.2 and 4.3 σ, P 1.2e-6 (on all 14, P 2.8e-6; from a8a519d to 2026-12-22f
    # the test was the nominal's only and this no reason)
    assert lab_diagnosis["verdict"] == "unexplained"
    why = lab_diagnosis["unexplained"]["why"]
    assert len(why) == 2 and why[0].split(" misfit")[0] == "frequency", why
    assert why[1].startswith("the frequencies of 5 of the 12 paired modes of modal overlap below 2.5 are off by 10.6, 7.5, 5.9, 5.2, 4.3 standard deviations") and "P = 1.2e-06" in why[1], why
    tail = lab_diagnosis["evidence"]["fit_check"]["frequency_tail"]
    assert tail["k"] == 5 and tail["n"] == 12 and [round(z, 1) for z in tail["z"]] == [10.6, 7.5, 5.9, 5.2, 4.3], tail
    assert tail["p"] == pytest.approx(1.2e-6, rel=0.05), tail
