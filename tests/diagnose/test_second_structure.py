"""The diagnosis on a structure that is not Rollo (issue 14): a portal frame (tests/diagnose/data/
frame.toml) that declares no library, so the diagnosis makes its default one from the frame's
regions, groups, joints and points; a small blind suite of eight cases drawn for it (suite seed
5, one or two of each kind), simulated, diagnosed from the test folder only and scored."""

from __future__ import annotations

from pathlib import Path

import pytest

from correlation.diagnose.blind import generator
from correlation.diagnose.scoring import BlindTask, run_suite, score_suite

FRAME = Path(__file__).parent / "data" / "frame_campaign.toml"
KINDS = ("null", "single", "single", "double", "test_fault", "test_fault", "out_of_library", "out_of_library")


def test_the_frame_has_a_default_library_from_its_own_parts():
    g = generator(FRAME)
    names = {c.name for c in g.candidates}
    assert "diagnosis" not in g.nominal.tables or not g.nominal.tables["diagnosis"].get("candidates")
    assert {"stiffness:columns", "stiffness:structure", "mass:feet", "joint:corner_left+corner_right", "added_mass:payload_point",
            "bands:suspension", "damper:payload_point", "region_damping:tie"} <= names
    assert not any(n.startswith("stiffness:payload") for n in names)  # a lumped mass has no stiffness


@pytest.fixture(scope="module")
def frame_suite(tmp_path_factory):
    work = tmp_path_factory.mktemp("frame")
    results = run_suite([BlindTask(5, k, str(work), kind=kind, campaign=str(FRAME)) for k, kind in enumerate(KINDS)])
    return [s for s, _ in results], score_suite([s for s, _ in results])


def test_a_small_blind_suite_on_the_frame(frame_suite):
    scores, total = frame_suite
    detail = [(s.kind, s.true_types, s.verdict, s.found) for s in scores]
    assert total.n_by_kind["single"] == 2 and total.n_by_kind["out_of_library"] == 2
    assert total.null_false_alarm == 0.0, detail
    # the group-level single (the whole frame's stiffness) found at its level
    assert total.group_level_right == 1.0, detail
    assert total.double_both == 1.0, detail
    assert total.test_fault_named == 1.0, detail
    assert total.out_of_library_flagged == 1.0, detail
    assert total.spurious_rate == 0.0, detail
    assert total.shrink_median is not None and total.shrink_median >= 0.8


def test_the_frame_singles_meet_the_top1_target(frame_suite):
    """Both singles found. The lossy left column (β 5.98e-5 s/rad, three times the frame's own
    2e-5) was "unexplained" while the default prior of a lossy region was Rollo's fixed
    1e-4–5e-2 s/rad: its fit ended at the bound, gain 0.25. With the prior a loss factor at the
    band's top (:data:`~correlation.diagnose.library.LOSS_FACTOR`, 1.33e-6–1.33e-3 s/rad at
    120 Hz) it is selected alone, measured 5.93e-5 (90 %: 5.78–6.08e-5), gain 94.2."""
    scores, total = frame_suite
    assert total.single_top1 == 1.0, [(s.kind, s.true_types, s.verdict, s.found) for s in scores]
    lossy = next(s for s in scores if s.true_types == ("region_damping",))
    assert lossy.found == (("region_damping", "column_left"),) and lossy.covered == (True,)
    assert lossy.size_errors[0] == pytest.approx(0.00803, abs=1e-4)  # 5.93e-5 against 5.98e-5


def test_a_lossy_regions_default_prior_is_a_loss_factor_at_the_bands_top():
    """β ω from 1e-3 to 1 at the top of the test's band; Rollo declares its own 1e-4–5e-2 s/rad."""
    from correlation.diagnose.library import LOSS_FACTOR, candidate_library
    import math

    g = generator(FRAME)
    lossy = [c for c in g.candidates if c.type == "region_damping"]
    assert lossy and g.band[1] == 120.0
    w = 2 * math.pi * 120.0
    assert LOSS_FACTOR == (1.0e-3, 1.0)
    assert all(c.lower == pytest.approx(1e-3 / w) and c.upper == pytest.approx(1.0 / w) for c in lossy)
    # without a band: the fixed range
    assert all((c.lower, c.upper) == (1e-4, 5e-2) for c in candidate_library(g.nominal, test_faults=False) if c.type == "region_damping")
    rollo = generator(None)
    assert all((c.lower, c.upper) == (1e-4, 5e-2) for c in rollo.candidates if c.type == "region_damping")
