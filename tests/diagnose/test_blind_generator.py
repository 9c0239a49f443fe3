"""The blind generator's out-of-library truths are out of the library: a material whose
elements are all of one library target's (the springs' wire is all springs, the wheels' rubber
both wheels) changes that candidate's stiffness — an in-library truth — and is not drawn as
out of the library (correlation/diagnose/blind.py, ``Generator._draw_material``)."""

from __future__ import annotations

import numpy as np
import pytest

from types import SimpleNamespace

from correlation.diagnose.blind import _largest_gap, _material_name, generator


class _Choosing:
    """A generator of random numbers whose ``choice`` picks a given item (the rest NumPy's)."""

    def __init__(self, pick: str, seed: int = 0) -> None:
        self.pick, self.rng = pick, np.random.default_rng(seed)

    def choice(self, items):
        assert self.pick in list(items)
        return self.pick

    def __getattr__(self, name):
        return getattr(self.rng, name)


@pytest.fixture(scope="module")
def gen():
    return generator()


def _where(gen, name):
    return sorted({b.region for b in gen.nominal.structure.beams if _material_name(b.material) == name})


@pytest.mark.parametrize("material", ["spring_steel", "rubber"])
def test_a_material_that_is_a_library_target_is_not_drawn_as_out_of_the_library(gen, material):
    assert gen._in_library(_where(gen, material))
    assert gen._draw_material(_Choosing(material), 0.5, 5e-4) is None


def test_a_material_across_parts_no_candidate_holds_is_out_of_the_library(gen):
    where = _where(gen, "aluminium")
    assert where == ["head", "top_beam"] and not gen._in_library(where)
    # a draw whose gap the modulus cannot open inside its range is None (another is drawn)
    draws = [gen._draw_material(_Choosing("aluminium", seed=k), 0.5, 5e-4) for k in range(6)]
    drawn = [d for d in draws if d is not None]
    assert drawn, draws
    assert all(d["type"] == "material" and d["where"] == where and d["gap"] >= 0.005 for d in drawn)


def test_the_gap_is_measured_on_the_modes_the_test_measures_only():
    """Three spectral lines to the band's top: a mode below (a suspension mode) or above the band
    (computed by the reduced model, seen by no FRF line) does not size an effect."""
    base = SimpleNamespace(frequency=np.array([0.3, 5.0, 20.0, 45.0]), damping=np.array([0.2, 0.02, 0.03, 0.05]))
    pred = SimpleNamespace(frequency=np.array([0.45, 5.05, 20.0, 50.0]), damping=np.array([0.2, 0.03, 0.03, 0.05]))
    assert _largest_gap(base, pred, (0.75, 40.0), False) == pytest.approx(0.01, rel=1e-12)
    assert _largest_gap(base, pred, (0.75, 40.0), True) == pytest.approx(0.5, rel=1e-12)
    # the span's ends count: the 45 Hz mode's 11 % once the band reaches it
    assert _largest_gap(base, pred, (0.75, 45.0), False) == pytest.approx(5.0 / 45.0, rel=1e-12)
