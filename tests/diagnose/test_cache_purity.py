"""The model-side cache shared between diagnoses memoises and never changes a result: a diagnosis
is a pure function of its test and the nominal model, whatever the diagnoses before it built
(the blind suite's promise: a case is a pure function of (seed, index), ``run_blind_task``).

The bug these pin (2026-12-22): a Ritz space was cached under the *set* of its directions but
built in the order the first engine asked for them; the M-orthonormalisation keeps nearly
dependent static corrections, whose combinations round-off fixes only to ~ε/rtol, so that
another order gave Ritz frequencies 2.6e-7 apart (relative) and a second selection step's gain
3.5e-5 apart on the blind suite (seed 5 case 1 after seed 3 cases 0–3)."""

from __future__ import annotations

import math

import numpy as np

from correlation.compare.geometry import map_dofs
from correlation.diagnose import diagnose
from correlation.diagnose.engine import Engine
from correlation.diagnose.reduced import build_space
from ema import DOF

from diag_helpers import synthetic_test

#: Two group stiffnesses whose static corrections overlap (the springs are part of the structure),
#: and a rival: the smallest library in which two cases select the same pair in opposite orders.
NAMES = ("stiffness:structure", "stiffness:springs", "mass:top_beam")


def _engine(lab, cache: dict) -> Engine:
    axes = [DOF(d.node, a) for d in lab.sensor_dofs for a in (1, 2, 3)]
    mapping = map_dofs(list(dict.fromkeys(list(lab.test_dofs) + list(lab.sensor_dofs) + axes)), lab.nominal)
    return Engine(lab.nominal, lab.candidates, sensors=lab.sensors, mapping=mapping, test_dofs=lab.test_dofs, sensor_dofs=lab.sensor_dofs, cache=cache)


def test_a_space_is_a_function_of_its_set_of_directions(lab):
    # the same two directions in both orders: one basis, bit for bit
    eng = _engine(lab, {})
    x, y = (eng.directions(lab.candidate(n))[0] for n in NAMES[:2])
    v = eng.variant(())
    a, b = build_space(v, [x, y], band_hz=46.0), build_space(v, [y, x], band_hz=46.0)
    assert np.array_equal(a.V, b.V)


def test_a_prediction_does_not_depend_on_what_another_engine_cached(lab):
    # engine 1 caches the space of {structure, springs} asked in that order; engine 3 shares the
    # cache and asks the other order; engine 2 asks it with a cache of its own: 3 must be 2.
    # Before the fix the frequencies differed by 2.6e-7 (relative).
    x, y = (lab.candidate(n) for n in NAMES[:2])
    shared: dict = {}
    _engine(lab, shared).predict([(x, 1.1), (y, 0.9)], 0.6, 8e-4)
    alone = _engine(lab, {}).predict([(y, 0.9), (x, 1.1)], 0.6, 8e-4)
    after = _engine(lab, shared).predict([(y, 0.9), (x, 1.1)], 0.6, 8e-4)
    assert np.array_equal(alone.poles, after.poles) and np.array_equal(alone.shapes, after.shapes) and np.array_equal(alone.outputs, after.outputs)


def test_a_variant_or_space_of_another_mode_count_or_band_is_not_reused(lab):
    # a cached variant of 40 modes must not serve an engine that solves 30, nor a space of a
    # 40 Hz band (static corrections of the modes to 46 Hz) one of a 20 Hz band
    shared: dict = {}
    eng = _engine(lab, shared)
    eng.predict([], 0.6, 8e-4)
    few = Engine(lab.nominal, lab.candidates, sensors=lab.sensors, mapping=_mapping(lab), test_dofs=lab.test_dofs, sensor_dofs=lab.sensor_dofs,
                 count=30, band_hz=(0.0, 20.0), cache=shared)
    assert few.variant(()).omega2.size == 30 and eng.variant(()).omega2.size == 40
    x = few.directions(lab.candidate(NAMES[0]))
    s20, s40 = few.space((), x), eng.space((), eng.directions(lab.candidate(NAMES[0])))
    assert s20 is not s40 and s20.m < s40.m


def _mapping(lab):
    axes = [DOF(d.node, a) for d in lab.sensor_dofs for a in (1, 2, 3)]
    return map_dofs(list(dict.fromkeys(list(lab.test_dofs) + list(lab.sensor_dofs) + axes)), lab.nominal)


def _same(a, b, path="") -> list[str]:
    """Where two diagnoses' dictionaries differ (floats bit for bit, NaN equal to NaN)."""
    if isinstance(a, dict) and isinstance(b, dict):
        if a.keys() != b.keys():
            return [f"{path}: keys {sorted(a)} != {sorted(b)}"]
        return [d for k in a if k != "timings_s" for d in _same(a[k], b[k], f"{path}.{k}")]
    if isinstance(a, (list, tuple)) and isinstance(b, (list, tuple)):
        if len(a) != len(b):
            return [f"{path}: length {len(a)} != {len(b)}"]
        return [d for i, (x, y) in enumerate(zip(a, b)) for d in _same(x, y, f"{path}[{i}]")]
    if isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b):
        return []
    return [] if a == b else [f"{path}: {a!r} != {b!r}"]


def test_a_diagnosis_is_the_same_alone_and_after_another(lab):
    # case B (the springs first, then the structure) diagnosed with a fresh cache, and after case
    # A (the structure first, then the springs) with a cache shared by both: the same diagnosis
    cands = [lab.candidate(n) for n in NAMES]
    test_a = synthetic_test(lab, [("stiffness:structure", 1.06), ("stiffness:springs", 0.97)])
    test_b = synthetic_test(lab, [("stiffness:springs", 0.88), ("stiffness:structure", 1.015)])
    run = lambda test, cache: diagnose(test, lab.nominal, sensors=lab.sensors, candidates=cands, cache=cache, held_out=False)
    alone = run(test_b, {})
    shared: dict = {}
    first = run(test_a, shared)
    after = run(test_b, shared)
    # the cases select the pair in opposite orders (what made a shared space differ)
    assert [s["name"] for s in alone.to_dict()["effects"] if s["role"].startswith("selected")][:1] == ["stiffness:springs"]
    assert [s["name"] for s in first.to_dict()["effects"] if s["role"].startswith("selected")][:1] == ["stiffness:structure"]
    assert _same(alone.to_dict(), after.to_dict()) == []


def test_a_resonator_shares_the_library_variants_and_predicts_as_alone(lab):
    """A resonator's unit mass is a part each variant is given when an engine with it uses it
    (named by the candidate and its FE node), not an element of the prepared model: an engine
    whose library holds resonators (a diagnosis's lone modes make them) shares the library's
    prepared model, variants and spaces — before, each such engine assembled and solved every
    variant again (seed 21's case 17 after case 3, one process: 49 -> 3 variants built, 183 -> 99
    spaces) — and predicts what an engine of its own cache predicts, bit for bit (isotropic, at a
    point no test DOF is on, with a spires variant)."""
    from correlation.diagnose.subsystem import resonator_candidate

    eng0 = lab.engine
    cache = eng0._cache
    prepared = sum(1 for k in cache if k[0] == "prepared")
    start = {"mass_kg": 0.2, "frequency_hz": 6.0, "damping_ratio": 0.01}
    place = DOF(int(lab.nominal.points["wheel_out_left"].node), 1)
    c = resonator_candidate(place, start, total_mass=lab.nominal.structure.total_mass(), band_hz=(0.8, 40.0), point="wheel_out_left", isotropic=True)
    spires = next(x for x in lab.candidates if x.type == "spires")
    tune, damp = c.companions
    effects = [(spires, spires.grid[-1]), (tune, 9.0), (damp, 0.02), (c, 0.2)]
    eng0.predict(effects[:1], 0.6, 8e-4)  # the library's spires variant, built without the resonator
    shared = Engine(lab.nominal, tuple(lab.candidates) + (c,), sensors=lab.sensors, mapping=eng0.mapping_test, test_dofs=lab.test_dofs, cache=cache)
    assert shared.prepared is eng0.prepared and sum(1 for k in cache if k[0] == "prepared") == prepared
    assert shared.variant(Engine.variant_key([spires], [spires.grid[-1]])) is eng0.variant(Engine.variant_key([spires], [spires.grid[-1]]))
    alone = Engine(lab.nominal, tuple(lab.candidates) + (c,), sensors=lab.sensors, mapping=eng0.mapping_test, test_dofs=lab.test_dofs, cache={})
    a, b = shared.predict(effects, 0.6, 8e-4), alone.predict(effects, 0.6, 8e-4)
    assert np.array_equal(a.poles, b.poles) and np.array_equal(a.shapes, b.shapes)
    # the resonator is there: three more modes than the spires variant alone in the band
    assert a.poles.size == eng0.predict(effects[:1], 0.6, 8e-4).poles.size + 3
