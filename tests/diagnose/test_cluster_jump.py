"""No effect is selected for what only the close-mode clusters changing buys, and an effect whose
90 % interval holds its null is not selected (issue 14, item 6; :func:`correlation.diagnose.stepwise.clustering_gain`,
:meth:`correlation.diagnose.fit.Fit.holds_null`, :func:`correlation.diagnose.stepwise.backward_check`).

Constructed on the lab campaign's modes (no simulation): the nominal's 29.40/29.43 Hz pair (the
legs' pair), identified as two 45° mixtures, with frequency standard deviations (2.2e-4 · f) that
leave its split 1.028 × the cluster threshold — just resolved, so each mixture is charged its shape
and participation against each mode. A leg's mass × 1.0002 (a frequency change of 0.3 σ) brings the
split under the threshold, and the pair is compared as one subspace: the charge is bought back,
χ² falls by ~200 — a jump no curvature of the mass sees. The null campaign of calibration seed 21,
case 0, with noise seed 101 did the same with the model's modes 16/17 (an added mass at a foot,
0.035 kg, selected at 11.2 of 7.3 needed), and evaluation seed 81's null case 48 a leg's mass
× 0.9998 whose own 90 % interval held 1."""

from __future__ import annotations

from dataclasses import replace
from types import SimpleNamespace

import numpy as np
import pytest

from correlation.diagnose.fit import Fit, fit_effects
from correlation.diagnose.observations import observations_from_model
from correlation.diagnose.residuals import CLUSTER_SIGMA
from correlation.diagnose.stepwise import SelectionSettings, backward_check, select_effects

from diag_helpers import synthetic_test

#: Relative frequency standard deviation that leaves the nominal's 29.40/29.43 Hz pair just resolved.
REL_STD = 2.2e-4
PAIR_HZ = 29.397


def _mixed_pair(lab, effects=()):
    """The model's modes with ``effects``, the close pair identified as two 45° mixtures."""
    m = synthetic_test(lab, effects, rel_std=REL_STD)
    j = int(np.argmin(np.abs(m.frequency - PAIR_HZ)))
    R = np.array([[1.0, -1.0], [1.0, 1.0]]) / np.sqrt(2.0)
    shapes, part = m.shapes.copy(), m.participation.copy()
    shapes[:, [j, j + 1]] = shapes[:, [j, j + 1]] @ R
    part[:, [j, j + 1]] = part[:, [j, j + 1]] @ R
    obs = observations_from_model(replace(m, shapes=shapes, participation=part))
    return obs, j


def _select(lab, obs, names):
    return select_effects(lab.engine, obs, [lab.candidate(n) for n in names], settings=SelectionSettings(first_screen=0))


@pytest.fixture(scope="module")
def null_pair(lab):
    obs, j = _mixed_pair(lab)
    s = obs.frequency_sigma
    ratio = (obs.frequency[j + 1] - obs.frequency[j]) / (CLUSTER_SIGMA * np.hypot(s[j], s[j + 1]))
    return obs, ratio


def test_a_change_that_only_clusters_a_close_pair_is_not_selected(lab, null_pair):
    obs, ratio = null_pair
    assert 1.0 < ratio < 1.05, ratio  # measured 1.028: resolved, just
    sel = _select(lab, obs, ("mass:left_leg", "mass:right_leg"))
    assert sel.verdict == "no significant gap" and sel.selected == (), [(c.name, v) for c, v in sel.selected]
    step = sel.steps[0]
    raw = {t.names[-1]: t.log_evidence - step.base.log_evidence for t in step.trials}
    # the trials' own gains are the jump (measured 96.6, 96.7 for 4.1 needed); what stays once
    # both models are compared under the joined clusters is below the entry (measured −9.1)
    assert min(raw.values()) > 50 and step.gain < step.needed, (raw, step.gain, step.needed)
    assert "close modes newly compared as one" in step.reason


def test_a_lone_effect_at_its_null_fails_the_backward_check(lab, null_pair):
    obs, _ = null_pair
    c = lab.candidate("mass:left_leg")
    fit = fit_effects(lab.engine, obs, [c], start=[1.0002])
    final, removed = backward_check(lab.engine, obs, fit, {c.name: 4.1})
    # the one effect is checked too: its removal costs only the jump, not counted
    assert final.effects == () and [r[0] for r in removed] == [c.name], removed


def test_a_small_real_effect_beside_the_jump_is_kept(lab):
    # a foot 0.15 % lighter: each leg's mass buys the jump (measured 102.7, 105.0 for 4.1 needed,
    # the better chosen by the code before), the foot its own 9.4
    obs, _ = _mixed_pair(lab, [("mass:right_foot", 0.9985)])
    sel = _select(lab, obs, ("mass:left_leg", "mass:right_leg", "mass:right_foot"))
    assert sel.verdict == "explained" and [c.name for c, _ in sel.selected] == ["mass:right_foot"], sel.selected
    (_, v), = sel.selected
    lo, hi = sel.final.interval[0]
    # measured 0.998481, 90 %: 0.998067–0.998895 — the truth inside, the null 1 outside
    assert abs(v - 0.9985) < 1e-4 and lo < 0.9985 < hi < 1.0 and not sel.final.holds_null(0), (v, lo, hi)


def _held(c, interval) -> bool:
    return Fit.holds_null(SimpleNamespace(effects=((c, 0.0),), interval=(interval,)), 0)


def test_each_type_has_its_null(lab):
    # a scale's 1; a joint's ∞ at the stiff bound; a damper's 0 at the lower bound; a spring's model spires
    scale, joint, damper = lab.candidate("mass:left_leg"), lab.candidate("joint:ankle_left"), lab.candidate("damper:knee_right-hip_right")
    assert _held(scale, (0.99952, 1.00007)) and not _held(scale, (1.00007, 1.00029))
    assert _held(joint, (7668.0, joint.upper)) and not _held(joint, (7668.0, 85830.0))
    assert _held(damper, (damper.lower, 0.9)) and not _held(damper, (1.2 * damper.lower, 0.9))
    spires = lab.candidate("spires:spring_upper_right")
    assert _held(spires, (min(spires.grid), spires.null)) and not _held(spires, (spires.null + 0.5, spires.null + 1.0))
