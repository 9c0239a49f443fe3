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


def test_an_in_library_reading_that_leaves_a_few_modes_off_reports_its_tail(lab):
    # 0.2 kg on the same stalk, the library the top beam's stiffness and mass: its mass enters
    # (× 1.0397: the structure's extra mass read as the beam's) and leaves 11.0 and 8.7 σ on the
    # suspension's two modes and 3.8, 3.7, 3.5 on three more (P 3.4e-4 at k = 5), the means
    # within their thresholds. The few-mode test is the nominal's only: correct fitted models
    # leave such tails too (calibration seed 21, cases 6 and 9: P 1.5e-6 and 0.0059), so that it
    # stays "explained", the tail reported — a known limit (docs/diagnosis.md)
    d = _unseen_body(lab, 0.2, ["stiffness:top_beam", "mass:top_beam"])
    (c, v), = d.selection.final.effects
    assert c.name == "mass:top_beam" and v == pytest.approx(1.0397, abs=1e-3), (c.name, v)
    check = d.selection.fit_check
    assert d.selection.misfit_final < d.selection.settings.unexplained_misfit
    tail = check["frequency_tail"]
    assert tail["k"] == 5 and [round(z, 1) for z in tail["z"]] == [11.0, 8.7, 3.8, 3.7, 3.5] and tail["p"] == pytest.approx(3.384e-4, rel=0.01), tail
    assert d.verdict == "explained" and check["failed"] == [], check["failed"]
