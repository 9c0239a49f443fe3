"""A discrete parameter already chosen is searched again beside the next effect (issue 14's
doubles; seed 81's left upper module × 0.938 beside its spring's spires 2 → 1, "unexplained").
Both soften the left upper module; alone, the spires took 0.5 (absorbing the module's change), and
held there at the next step the module's own stiffness could not enter (it needed the spires at
1): the lower left module × 1.044 came second, "unexplained" (constructed on the lab campaign,
noise seed 1). The spires' grid is now searched again in each trial beside them: 1 and × 0.93797.
Test modes made from the model with known effects (:func:`diag_helpers.synthetic_test`)."""

from __future__ import annotations

from correlation.diagnose import diagnose

from diag_helpers import synthetic_test

CANDIDATES = ("spires:spring_upper_left", "stiffness:upper_module_left", "stiffness:lower_module_left", "stiffness:left_leg")


def test_spires_chosen_first_are_refitted_beside_the_modules_stiffness(lab):
    truth = [("spires:spring_upper_left", 1.0), ("stiffness:upper_module_left", 0.938)]
    d = diagnose(synthetic_test(lab, truth), lab.nominal, sensors=lab.sensors, candidates=[lab.candidate(n) for n in CANDIDATES],
                 cache=lab.engine._cache, held_out=False)
    first = d.selection.steps[0].chosen
    assert first.names == ("spires:spring_upper_left",), first.names
    assert d.verdict == "explained", (d.verdict, [(c.name, v) for c, v in d.selection.final.effects])
    got = {c.name: v for c, v in d.selected}
    assert set(got) == {"spires:spring_upper_left", "stiffness:upper_module_left"}, got
    assert got["spires:spring_upper_left"] == 1.0 and abs(got["stiffness:upper_module_left"] / 0.938 - 1) < 1e-3, got
