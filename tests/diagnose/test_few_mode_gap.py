"""The few-mode gap test (docs/diagnosis.md, "Unexplained"): a gap carried by a few modes' frequencies
— an extra body whose own modes the test does not see — is not averaged away by the robust misfit
per mode. The test's statistic is calibrated by its own distribution under the noise model
(Student-t, ν = 4, with the multiplicity of the modes and of the modes' count k tried), not on
campaigns (:func:`~correlation.diagnose.stepwise.frequency_tail`)."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from correlation.diagnose import diagnosis as D
from correlation.diagnose.blind import _with_resonator
from correlation.diagnose.stepwise import SelectionSettings, frequency_tail

from diag_helpers import truth_test

NU = 4.0


def _raw(z_f):
    z = np.zeros((len(z_f), 4))
    z[:, 0] = z_f
    return SimpleNamespace(raw=z)


def test_the_tail_test_holds_its_level_under_the_noise_model():
    # 2000 correct models of 20 paired modes each, their frequency residuals Student-t (ν = 4,
    # the robust likelihood's own model): the share called a gap at the default level 0.01 is
    # at most that (Bonferroni over the k tried is conservative) — measured 0.0075 (0.0345 at 0.05)
    rng = np.random.default_rng(0)
    alpha = SelectionSettings().few_modes_alpha
    p = np.array([frequency_tail(_raw(rng.standard_t(NU, size=20)), NU)["p"] for _ in range(2000)])
    rate = float(np.mean(p < alpha))
    assert alpha == 0.01 and rate <= alpha and rate == pytest.approx(0.0075, abs=1e-5), rate
    # an unpaired mode (NaN) takes no part; with fewer than two paired modes nothing is tested
    assert frequency_tail(_raw([np.nan, 1.0, -2.0]), NU)["n"] == 2
    assert frequency_tail(_raw([np.nan, 30.0]), NU) == {"p": 1.0, "k": 0, "n": 1, "z": []}


def test_one_mode_far_off_is_not_a_gap_and_two_or_three_are():
    # one mode off, however far, is what the robust likelihood discounts (a badly identified
    # pole: calibration seed 11's null case 22 has one 58 σ off, its next 1.8 σ): P 1
    assert frequency_tail(_raw([12.0] + [0.5] * 19), NU)["p"] == 1.0
    assert frequency_tail(_raw([-58.1, 1.8] + [0.5] * 16), NU)["p"] == 1.0
    # two modes 12 and 8 σ off among 20: P 1.3e-3 (k = 2); three at 12, 8 and 7 σ: 4.7e-5 (k = 3)
    two = frequency_tail(_raw([12.0, 8.0] + [0.5] * 18), NU)
    assert two["k"] == 2 and two["p"] == pytest.approx(1.311e-3, rel=0.01), two
    three = frequency_tail(_raw([12.0, -8.0, 7.0] + [0.5] * 17), NU)
    assert three["k"] == 3 and three["z"] == [12.0, 8.0, 7.0] and three["p"] == pytest.approx(4.67e-5, rel=0.01), three


# Measured on calibration seeds (``benchmarks/calibrate_unexplained.py``; the reading refitted
# from the diagnosis's final values): each paired mode's frequency residual z and modal overlap M
#: seed 21's case 6, its true model (the legs' mass × 0.970, the ankles' joints 256 N·m/rad):
#: its two worst modes the dense band's (28.7, 29.1 Hz, ζ 7.3 and 5.8 %, a model twin within
#: 1 % of their half-power band)
TRUE_21_6 = ([0.08, 0.45, 0.06, -0.43, 0.51, 0.32, -0.41, 0.22, -0.06, 0.03, 0.86, 0.42, 0.48, -0.19, -9.43, -9.04],
             [0.1, 0.98, 1.07, 0.58, 0.65, 0.87, 0.54, 0.22, 0.23, 0.09, 1.7, 2.37, 2.32, 1.85, 3.42, 2.83])
#: seed 21's case 9, its true model (the upper right spring's spires + 3)
TRUE_21_9 = ([-6.11, 0.02, 0.39, -0.24, 0.42, -0.65, -0.38, 0.2, -1.97, 1.3, 2.55, 2.15, 2.72, 2.77, -3.51, 3.23, -1.22],
             [0.08, 1.05, 0.94, 0.49, 0.58, 0.78, 0.47, 0.19, 0.19, 0.07, 1.51, 2.24, 2.3, 1.79, 3.05, 2.97, 2.96])
#: seed 11's case 8, out of library (half of the lower right spring × 1.068) read as the lower
#: right module × 1.033: 6.1 σ left on the isolated 12.5 Hz mode (M 0.06; −64 σ at the nominal)
READING_11_8 = ([1.43, -0.05, -0.24, -0.92, -1.42, 0.18, 2.22, 0.21, -6.15, -0.51, -1.57, -4.37, -4.97, -1.91, -0.04, -2.61],
                [0.94, 1.04, 0.5, 0.55, 0.74, 0.43, 0.17, 0.17, 0.06, 1.42, 2.15, 2.09, 1.44, 2.92, 2.77, 2.82])


def test_a_fitted_model_is_tested_on_its_resolved_modes():
    # on every mode, the true models of seed 21's cases 6 and 9 are a gap (P 3.3e-4, 0.0060) and
    # so is seed 11's out-of-library reading (0.0034); on the modes of overlap M < 2.5 — where
    # the true fitted models' residuals follow the Student-t (stepwise.SelectionSettings) —
    # the true models are not (P 1, 0.034) and the reading is (P 0.0018: 6.15, 4.97, 4.37 σ of 13)
    limit, alpha = SelectionSettings().few_modes_overlap, SelectionSettings().few_modes_alpha
    assert limit == 2.5
    p = {}
    for name, (z, m) in {"21/6": TRUE_21_6, "21/9": TRUE_21_9, "11/8": READING_11_8}.items():
        p[name] = (frequency_tail(_raw(z), NU)["p"], frequency_tail(_raw(z), NU, keep=np.array(m) < limit))
    assert [round(p[n][0], 4) for n in p] == [0.0003, 0.0060, 0.0034] and all(p[n][0] < alpha for n in p), p
    assert p["21/6"][1]["p"] == 1.0 and p["21/9"][1]["p"] == pytest.approx(0.0339, abs=5e-4), p
    reading = p["11/8"][1]
    assert reading["k"] == 3 and reading["n"] == 13 and reading["z"] == [6.15, 4.97, 4.37], reading
    assert reading["p"] == pytest.approx(1.8e-3, rel=0.05) and reading["p"] < alpha, reading


def _unseen_body(lab, mass, names):
    # ``mass`` kg on a 60 Hz stalk at the right foot, above the 40 Hz band: its own modes unseen,
    # it acts on the band's modes as a mass at the foot — on the suspension's two modes most
    # (0.89, 1.12 Hz), a little on the others; the library ``names`` (the top beam's) has no
    # effect at the foot
    truth = _with_resonator(lab.nominal, "foot_right", mass, 60.0)
    _, test = truth_test(lab, truth)
    return D.diagnose(test, lab.nominal, sensors=lab.sensors, candidates=[lab.candidate(n) for n in names], cache=D._CACHE, held_out=False)


def test_a_gap_on_a_few_modes_is_not_no_significant_gap(lab):
    d = _unseen_body(lab, 0.15, ["stiffness:top_beam"])
    sel = d.selection
    assert sel.final.effects == () and not any(st.accepted for st in sel.steps)
    check = sel.fit_check
    # the means do not see it: misfit per mode 4.66 (29.6 allowed), frequency 1.87 per mode (6.1)
    assert sel.misfit_final == pytest.approx(4.66, abs=0.01) and sel.misfit_final < sel.settings.unexplained_misfit
    assert check["misfit_per_kind"]["frequency"] < sel.settings.unexplained_kind[0]
    # the few-mode test does: 10.0 and 7.6 σ on two of 19 modes, P 0.0017 < 0.01 (before it,
    # this was "no significant gap")
    tail = check["frequency_tail"]
    assert tail["k"] == 2 and tail["n"] == 19 and tail["p"] == pytest.approx(1.735e-3, rel=0.01), tail
    assert [round(z, 1) for z in tail["z"]] == [10.0, 7.6]
    assert d.verdict == "unexplained" and len(check["failed"]) == 1 and "a gap carried by a few modes" in check["failed"][0], check["failed"]
    assert "a gap carried by a few modes" in " ".join(d.unexplained["why"])


def test_an_in_library_reading_that_leaves_a_few_modes_off_is_unexplained(lab):
    # 0.2 kg on the same stalk, the library the top beam's stiffness and mass: its mass enters
    # (× 1.0397: the structure's extra mass read as the beam's) and leaves 11.0 and 8.7 σ on the
    # suspension's two modes and 3.8, 3.7, 3.5 on three more, the means within their
    # thresholds. A fitted model is tested on its resolved modes (overlap M < 2.5: 15 of the
    # 19): P 9.5e-5 at k = 5 — "unexplained" (P 3.4e-4 on all 19 modes; from a8a519d to
    # 2026-12-22f, with the test the nominal's only, "explained")
    d = _unseen_body(lab, 0.2, ["stiffness:top_beam", "mass:top_beam"])
    (c, v), = d.selection.final.effects
    assert c.name == "mass:top_beam" and v == pytest.approx(1.0397, abs=1e-3), (c.name, v)
    check = d.selection.fit_check
    assert d.selection.misfit_final < d.selection.settings.unexplained_misfit
    tail = check["frequency_tail"]
    assert tail["k"] == 5 and tail["n"] == 15 and [round(z, 1) for z in tail["z"]] == [11.0, 8.7, 3.8, 3.7, 3.5], tail
    assert tail["p"] == pytest.approx(9.50e-5, rel=0.01), tail
    assert d.verdict == "unexplained" and len(check["failed"]) == 1, check["failed"]
    assert check["failed"][0].startswith("the frequencies of 5 of the 15 paired modes of modal overlap below 2.5 are off by 11.0, 8.7"), check["failed"]
