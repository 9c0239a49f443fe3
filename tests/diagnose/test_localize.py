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


def _split(test, groups, A):
    """``test`` with the modes of each group (test-mode indices) recombined by ``A`` as an
    identification may split the residue of modes it does not separate: shapes ``R A``,
    participation ``L A⁻ᵀ`` (the residue ``R Lᵀ`` unchanged)."""
    from ema import ModalModel

    shapes, part = np.array(test.shapes), np.array(test.participation)
    for k in groups:
        shapes[:, k] = shapes[:, k] @ A
        part[:, k] = part[:, k] @ np.linalg.inv(A).T
    return ModalModel(test.poles, shapes, test.dofs, part, test.references, frequency_std=test.frequency_std, damping_std=test.damping_std)


@pytest.mark.parametrize("gain", [None, (1, 1.08)])
def test_a_cluster_of_close_modes_votes_for_a_sensor_gain_once_by_its_residue(lab, gain):
    # 20-40 Hz at σ_f = 2e-3 f: three close model pairs (16-17, 19-20, 21-22) are clusters, and
    # their test modes are split by a shear A = [[1, 1], [0, 1]] (the residue unchanged). Voting
    # per test mode (main 759209d) this read as calibration errors on every sensor: 2013+X
    # × 1.973, 1110+Z × 1.219, 3030+Y × 0.794 with no gain error (A = [[1, -2], [0, 1]]: × 5.14,
    # too few votes, × 3.03); by the clusters' residues the gains are exact: 1, and 1.08 where
    # there is one.
    test = synthetic_test(lab, [], rel_std=2e-3, band=(20.0, 40.0), gain=gain)
    null0 = fit_effects(lab.engine, observations_from_model(test), [])
    groups = [sorted(i for i, j in null0.residuals.pairs.items() if j in c) for c in null0.residuals.clusters]
    assert [len(c) for c in null0.residuals.clusters] == [2, 2, 2] and [len(g) for g in groups] == [2, 2, 2]
    obs = observations_from_model(_split(test, groups, np.array([[1.0, 1.0], [0.0, 1.0]])))
    null = fit_effects(lab.engine, obs, [])
    assert null.residuals.clusters == null0.residuals.clusters
    gains = channel_gains(obs, null)
    # votes: 4, 3, 1 (main: 7, 4, 3 — each test mode of a cluster one)
    assert [g["n_modes"] for g in gains] == [4, 3, 1]
    expected = [1.0, 1.0 if gain is None else 1.08]
    assert np.allclose([g["gain"] for g in gains[:2]], expected, rtol=1e-6, atol=0) and gains[2]["gain"] is None
