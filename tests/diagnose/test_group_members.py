"""Coarse to fine after the selection (issue 14, item 2): selected members that are together all
of a group are reported as the group unless the evidence says they differ, and a sensor's mass
is fitted even when the screen ranks it low (the first step fits the best few of every level).
Test modes made from the model with known effects (noise-free but for the stated standard
deviations, :func:`diag_helpers.synthetic_test`)."""

from __future__ import annotations

import pytest

from correlation.diagnose import diagnose
from correlation.diagnose import stepwise
from correlation.diagnose.stepwise import SelectionSettings, screened_pool

from diag_helpers import synthetic_test

#: Both ankles' joints, each alone, and rivals of other types and levels.
ANKLES = ("joint:ankles", "joint:ankle_left", "joint:ankle_right", "joint:knees", "stiffness:lower_modules", "added_mass:knee_right")
#: The joints only (no look-alike of another type to enter first).
JOINTS = ("joint:ankles", "joint:ankle_left", "joint:ankle_right", "joint:knees", "joint:knee_left", "joint:knee_right")


def _diagnose(lab, names, effects, **kw):
    cands = [lab.candidate(n) for n in names]
    return diagnose(synthetic_test(lab, effects), lab.nominal, sensors=lab.sensors, candidates=cands, cache=lab.engine._cache, held_out=False, **kw)


def _screen_last(monkeypatch, name):
    """A first-step screen that ranks candidate ``name`` last, and settings that fit all but the
    last two of :data:`JOINTS` at the first step."""
    real = stepwise._screened

    def screened(engine, obs, current, pool, modes):
        order = real(engine, obs, current, pool, modes)
        return [n for n in order if n != name] + [n for n in order if n == name]

    monkeypatch.setattr(stepwise, "_screened", screened)
    return SelectionSettings(first_screen=len(JOINTS) - 2, per_level=0)


@pytest.fixture
def screen_without_the_group(monkeypatch):
    """A first-step screen that ranks the group ``joint:ankles`` last (as a coarse grid can, when
    its points rotate a close pair of modes off their pairing), so that the forward steps take
    the two ankles one after the other and the group, sharing their joints, cannot enter."""
    return _screen_last(monkeypatch, "joint:ankles")


def test_members_that_do_not_differ_are_reported_as_their_group(lab, screen_without_the_group):
    # both ankles at 988 N·m/rad, the forward steps left to take them one by one
    d = _diagnose(lab, JOINTS, [("joint:ankles", 988.0)], settings=screen_without_the_group)
    steps = [st.chosen.names[-1] for st in d.selection.steps if st.accepted]
    assert sorted(steps) == ["joint:ankle_left", "joint:ankle_right"], steps
    assert d.verdict == "explained"
    (c, v), = d.selected
    assert c.name == "joint:ankles" and c.level == "group" and abs(v - 988.0) < 2e-3 * 988.0, (c.name, v)
    (m,) = d.selection.merged
    assert m.group == "joint:ankles" and {n for n, _ in m.members} == {"joint:ankle_left", "joint:ankle_right"}
    # fitted apart the members agree (noise-free data), and splitting buys less than it needs
    assert all(abs(x - 988.0) < 0.01 * 988.0 for _, x in m.members), m.members
    assert m.split_gain < m.needed and m.gain > 50.0, (m.split_gain, m.needed, m.gain)
    out = d.to_dict()
    (row,) = [e for e in out["effects"] if e["selected"]]
    assert row["name"] == "joint:ankles" and row["level"] == "group" and {x["name"] for x in row["merged_from"]} == {"joint:ankle_left", "joint:ankle_right"}
    assert all(e["role"].startswith("merged into joint:ankles") for e in out["effects"] if e["name"] in ("joint:ankle_left", "joint:ankle_right"))
    assert out["evidence"]["merged"][0]["group"] == "joint:ankles"
    assert "Found at the group level" in d.summary()


def test_members_that_differ_keep_their_split(lab):
    # one ankle at 500, the other at 2000 N·m/rad: splitting the group is what the data say
    d = _diagnose(lab, ANKLES, [("joint:ankle_left", 500.0), ("joint:ankle_right", 2000.0)])
    assert d.verdict == "explained"
    got = {c.name: v for c, v in d.selected}
    assert set(got) == {"joint:ankle_left", "joint:ankle_right"}, got
    assert abs(got["joint:ankle_left"] - 500.0) < 0.01 * 500.0 and abs(got["joint:ankle_right"] - 2000.0) < 0.01 * 2000.0, got
    assert d.selection.merged == ()


def test_the_screen_gives_every_level_its_share():
    from correlation.diagnose.library import Candidate

    pool = [Candidate("stiffness", f"r{k}", 0.3, 3.0, "", 1.0, level="region") for k in range(6)]
    pool += [Candidate("sensor_mass", f"s{k}", 0.002, 0.5, "kg", 0.0, level="test", points=(f"s{k}",)) for k in range(4)]
    order = [c.name for c in pool]  # the test level ranked last
    kept = [c.name for c in screened_pool(order, pool, 3, 2)]
    assert kept == ["stiffness:r0", "stiffness:r1", "stiffness:r2", "sensor_mass:s0", "sensor_mass:s1"]
    assert [c.name for c in screened_pool(order, pool, 3, 0)] == ["stiffness:r0", "stiffness:r1", "stiffness:r2"]


@pytest.mark.parametrize("truth, expect", [
    # both hips' joints at 5542 N·m/rad (seed 21's case 40 as drawn at a9ed609): one hip alone at ≈ 2700 explains most
    # of it, the group in its place more → the group
    ([("joint:hip_joints", 5542.0)], "joint:hip_joints"),
    # the left hip alone at 2719: the group in its place explains less → the member stays
    ([("joint:hip_joint_left", 2719.0)], "joint:hip_joint_left"),
])
def test_one_member_gives_way_to_its_group_only_where_the_group_explains_more(lab, truth, expect):
    from correlation.diagnose.fit import fit_effects
    from correlation.diagnose.observations import observations_from_model
    from correlation.diagnose.stepwise import merge_members, prior_log_odds

    obs = observations_from_model(synthetic_test(lab, truth))
    cands = [lab.candidate(n) for n in ("joint:hip_joints", "joint:hip_joint_left", "joint:hip_joint_right", "joint:knees", "joint:ankles")]
    needed = {n: SelectionSettings().entry(lo) for n, lo in prior_log_odds(cands).items()}
    member = fit_effects(lab.engine, obs, [lab.candidate("joint:hip_joint_left")], search=[0])
    final, merges = merge_members(lab.engine, obs, member, cands, needed)
    assert final.names == (expect,)
    if expect == "joint:hip_joints":
        (m,) = merges
        assert m.members[0][0] == "joint:hip_joint_left" and m.split_gain < m.needed
        assert abs(final.effects[0][1] - 5542.0) < 2e-3 * 5542.0, final.effects
    else:
        assert merges == ()


def test_a_group_in_one_members_place_lists_the_member_as_its_look_alike_when_the_test_cannot_tell_them_apart(lab):
    # the whole structure × 1.015 at σ_f = 2e-3 f, the forward steps ended on all springs: the
    # structure in their place gains 2.70 of log evidence (splitting would need 2.08), and the two
    # models predict the modes 0.281 σ² per mode apart (< distinct, 1): the springs are the
    # structure's look-alike, as a step's alternatives are (seed 21's case 52: all springs × 1.0327
    # beside a damper read as the structure × 1.0325, 0.19 apart, and listed with no look-alike,
    # so that the scorer could not map it onto its truth)
    from correlation.diagnose.diagnosis import _member_alternatives
    from correlation.diagnose.fit import fit_effects
    from correlation.diagnose.observations import observations_from_model
    from correlation.diagnose.stepwise import Selection, Step, merge_members, prior_log_odds

    obs = observations_from_model(synthetic_test(lab, [("stiffness:structure", 1.015)], rel_std=2e-3))
    cands = [lab.candidate(n) for n in ("stiffness:springs", "stiffness:structure", "stiffness:legs", "mass:structure")]
    needed = {n: SelectionSettings().entry(lo) for n, lo in prior_log_odds(lab.candidates).items()}
    null = fit_effects(lab.engine, obs, [])
    member = fit_effects(lab.engine, obs, [lab.candidate("stiffness:springs")], search=[0])
    final, (m,) = merge_members(lab.engine, obs, member, cands, needed)
    assert final.names == ("stiffness:structure",) and m.members[0][0] == "stiffness:springs"
    assert m.split_gain == pytest.approx(-2.70, abs=0.02) and m.needed == pytest.approx(2.079, abs=1e-3)
    assert m.distance == pytest.approx(0.281, abs=0.005)
    step = Step(null, (member,), 0, member.log_evidence - null.log_evidence, True, "")
    sel = Selection(null, (step,), final, "explained", 0.0, 0.0, 0.0, merged=(m,))
    (alt,) = _member_alternatives(sel, m)
    assert alt["name"] == "stiffness:springs" and alt["distance_sigma"] == pytest.approx(0.281 ** 0.5, abs=0.005)
    # a distance above distinct lists nothing
    assert _member_alternatives(sel, type(m)(**{**m.__dict__, "distance": 1.5})) == []


@pytest.fixture
def screen_without_the_member(monkeypatch):
    """A first-step screen that ranks the right ankle's joint last (as the screen can rank a
    point's candidate below the first 24 and its level's best 3), so that the group of both
    ankles enters first and the member, sharing its joint, cannot enter beside it."""
    return _screen_last(monkeypatch, "joint:ankle_right")


def test_a_group_that_entered_first_is_split_into_the_member_that_differs(lab, screen_without_the_member):
    # the right ankle's joint at 646 N·m/rad, the left rigid (seed 81's miss, constructed): both
    # ankles' joint enters first, at about twice the stiffness; splitting it into the right ankle
    # alone is what the data say
    d = _diagnose(lab, JOINTS, [("joint:ankle_right", 646.0)], settings=screen_without_the_member)
    steps = [st.chosen.names[-1] for st in d.selection.steps if st.accepted]
    assert steps[0] == "joint:ankles", steps
    assert d.verdict == "explained", (d.verdict, d.unexplained)
    (c, v), = d.selected
    assert c.name == "joint:ankle_right" and c.level == "point" and abs(v - 646.0) < 1e-3 * 646.0, (c.name, v)
    (x,) = d.selection.split
    assert x.group == "joint:ankles" and x.gain > x.needed, x
    out = d.to_dict()
    (row,) = [e for e in out["effects"] if e["selected"]]
    assert row["name"] == "joint:ankle_right" and row["split_from"] == "joint:ankles"
    assert [e["role"] for e in out["effects"] if e["name"] == "joint:ankles"][0].startswith("split into joint:ankle_right")
    assert out["evidence"]["split"][0]["group"] == "joint:ankles"
