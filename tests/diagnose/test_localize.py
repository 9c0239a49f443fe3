"""Where the gap lies (issue 16: localize against known answers): a change of one part ranks
that part first among the regions, a mass at a point ranks that point first among the points,
and one sensor's calibration error shows as that sensor's participation ratio in every mode."""

from __future__ import annotations

import numpy as np
import pytest

from correlation.diagnose.fit import fit_effects
from correlation.diagnose.localize import channel_gains, localize
from correlation.diagnose.observations import observations_from_model

from diag_helpers import synthetic_test


def _where(lab, effects, **kw):
    obs = observations_from_model(synthetic_test(lab, effects, **kw))
    null = fit_effects(lab.engine, obs, [])
    return localize(lab.engine, obs, null, lab.candidates), obs, null


@pytest.mark.parametrize("name, value, region", [
    ("stiffness:top_beam", 0.8, "top_beam"),
    ("stiffness:lower_module_right", 1.2, "lower_module_right"),
    ("mass:left_foot", 1.2, "left_foot"),
])
def test_a_change_of_one_part_ranks_that_part_first(lab, name, value, region):
    where, _, _ = _where(lab, [(name, value)])
    assert where.regions[0]["region"] == region, [(r["region"], round(r["score"], 1)) for r in where.regions[:4]]


@pytest.mark.parametrize("point", ["head_point", "foot_right"])
def test_a_mass_at_a_point_ranks_that_point_first(lab, point):
    where, _, _ = _where(lab, [(f"added_mass:{point}", 0.1)])
    assert where.points[0]["point"] == point, [(p["point"], round(p["score"], 1)) for p in where.points[:4]]


def test_a_sensor_gain_is_one_ratio_in_every_mode(lab):
    # sensor 1's participation × 1.25: its median ratio test/model is 1.25, the others' 1
    _, obs, null = _where(lab, [], gain=(1, 1.25))
    gains = {g["sensor"]: g["gain"] for g in channel_gains(obs, null)}
    ratios = [gains[str(d)] for d in lab.sensor_dofs]
    assert abs(ratios[1] - 1.25) < 0.01 and abs(ratios[0] - 1.0) < 0.01 and abs(ratios[2] - 1.0) < 0.01
