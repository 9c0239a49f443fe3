"""The blind generator's out-of-library truths are out of the library: a material whose
elements are all of one library target's (the springs' wire is all springs, the wheels' rubber
both wheels) changes that candidate's stiffness — an in-library truth — and is not drawn as
out of the library (correlation/diagnose/blind.py, ``Generator._draw_material``)."""

from __future__ import annotations

import numpy as np
import pytest

from correlation.diagnose.blind import _material_name, generator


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
