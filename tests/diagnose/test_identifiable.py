"""What a joint fit identifies (correlation/diagnose/identifiable.py) and the model's own shape
error in a cluster of close modes (diagnosis.cluster_shape_error): constructed cases."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np

from correlation.diagnose.diagnosis import cluster_shape_error
from correlation.diagnose.identifiable import describe_combination, joint_identifiability
from correlation.diagnose.library import Candidate


def _fit(J: np.ndarray, values: list[float]):
    # two log-scale stiffness scales 0.3–3 and α, β (not part of the effects)
    cands = [Candidate("stiffness", "springs", 0.3, 3.0, "", 1.0, level="group"), Candidate("stiffness", "legs", 0.3, 3.0, "", 1.0, level="group")]
    return SimpleNamespace(effects=tuple(zip(cands, values)), fisher=J.T @ J, free=(0, 1, 2, 3))


def test_two_look_alikes_are_reported_by_the_combination_the_data_fix():
    # residuals of 40 modes moved alike by ln(springs) and ln(legs) (columns parallel to 1e-6),
    # 500 σ per unit of ln: the sum ln s + ln l is fixed to ~1e-4, the difference not at all
    rng = np.random.default_rng(0)
    g = rng.normal(size=40) * 500.0
    J = np.column_stack([g, g * (1 + 1e-6), rng.normal(size=40), rng.normal(size=40)])
    groups = joint_identifiability(_fit(J, [0.95, 0.97]))
    assert len(groups) == 1
    grp = groups[0]
    assert grp["effects"] == ["stiffness:springs", "stiffness:legs"] and grp["log_scale"]
    # the identified combination: springs × legs (weights 1, 1), = 0.95 × 0.97, tight
    assert all(abs(w - 1.0) < 1e-3 for w in grp["weights"].values()), grp["weights"]
    assert abs(grp["value"] - 0.95 * 0.97) < 1e-6  # the weights are 1 and 1 ± 1e-6 (the columns)
    lo, hi = grp["interval_90"]
    # ln(hi/lo) = 2 · 1.645 / ‖g‖ = 1.04e-3 with α, β held; marginalised over them a little wider
    assert lo < 0.9215 < hi and 1.001 < hi / lo < 1.002, (lo, hi)
    assert describe_combination(grp) == "stiffness:springs × stiffness:legs"


def test_distinct_effects_are_identified_separately():
    rng = np.random.default_rng(1)
    J = np.column_stack([rng.normal(size=40) * 50, rng.normal(size=40) * 50, rng.normal(size=40), rng.normal(size=40)])
    assert joint_identifiability(_fit(J, [0.95, 0.97])) == []


def test_cluster_shape_error_is_the_paired_modes_excess_over_their_sigma():
    # model modes e1, e2 (a cluster); test mode 0 is e1 rotated by 30° towards e2 (1 − MAC = ¼),
    # test mode 1 is e2 exactly; σ_s 0.1 each: the excess is (¼ − 0.01 + 0) / 2
    V = np.eye(4)[:, :2].astype(complex)
    t = math.radians(30)
    U = np.column_stack([math.cos(t) * V[:, 0] + math.sin(t) * V[:, 1], V[:, 1]])
    obs = SimpleNamespace(shapes=U, shape_sigma=np.array([0.1, 0.1]))
    pred = SimpleNamespace(shapes=V)
    err = cluster_shape_error(obs, pred, {0: 0, 1: 1}, np.array([0, 1]))
    assert abs(err - (0.25 - 0.01) / 2) < 1e-12
    # a mode paired outside the cluster does not count; none paired in it: no model error
    assert cluster_shape_error(obs, pred, {0: 0, 1: 1}, np.array([1])) == 0.0
    assert cluster_shape_error(obs, pred, {}, np.array([0, 1])) == 0.0
