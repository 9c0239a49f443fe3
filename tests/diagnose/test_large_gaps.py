"""A gap of hundreds of standard deviations on every mode is found (issue 14, item 3): all springs
× 1.52 moves every mode of the band by ≈ 23 %, past the selection's pairing window (15 %), so that
the nominal pairs no test mode (every mode charged as unpaired, misfit per mode 248.6), and every
trial that pairs them was taken for a pairing artifact (:func:`correlation.diagnose.stepwise.pairing_only`:
with no mode paired by both models, "the others fit no better" held vacuously) — nothing selected,
"unexplained". Test modes made from the model with known effects
(:func:`diag_helpers.synthetic_test`)."""

from __future__ import annotations

import pytest

from correlation.diagnose import diagnose

from diag_helpers import synthetic_test

from test_pairing_artifact import _fit

#: All springs, their look-alike (both legs) and rivals of other levels.
SPRINGS = ("stiffness:springs", "stiffness:legs", "stiffness:structure", "mass:structure", "stiffness:lower_modules")


def test_a_change_that_pairs_more_modes_than_stay_paired_is_no_artifact():
    from correlation.diagnose.stepwise import pairing_only

    none = _fit({}, [[7.9, 7.9, 7.9, 7.9]] * 3)
    every = _fit({0: 0, 1: 1, 2: 2}, [[1, 1, 1, 1]] * 3)
    assert not pairing_only(none, every)
    # one mode of three kept, two newly paired, the kept one fitting worse: a gap, not an artifact
    one = _fit({0: 0}, [[1, 1, 1, 1], [7.9, 7.9, 7.9, 7.9], [7.9, 7.9, 7.9, 7.9]])
    assert not pairing_only(one, _fit({0: 0, 1: 1, 2: 2}, [[1.1, 1, 1, 1], [1, 1, 1, 1], [1, 1, 1, 1]]))


@pytest.mark.parametrize("scale", [1.52, 2.0])
def test_all_springs_far_stiffer_are_found(lab, scale):
    obs = synthetic_test(lab, [("stiffness:springs", scale)])
    d = diagnose(obs, lab.nominal, sensors=lab.sensors, candidates=[lab.candidate(n) for n in SPRINGS], cache=lab.engine._cache, held_out=False)
    assert d.selection.misfit_null > 240.0  # every mode unpaired at the nominal
    assert d.verdict == "explained", (d.verdict, d.selection.steps[0].reason)
    (c, v), = d.selected
    assert c.name in ("stiffness:springs", "stiffness:legs") and abs(v / scale - 1.0) < 1e-3, (c.name, v)
