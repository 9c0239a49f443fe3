"""The diagnosis's fast paths against the slow closed forms they stand for: a remembered
prediction is the one solved afresh, the pairing kept through a proportional α/β re-fit is the
one found again, and an enriched space forgets what it predicted before."""

from __future__ import annotations

import numpy as np
from diag_helpers import lab_setup, synthetic_test

from correlation.diagnose.fit import profiled
from correlation.diagnose.observations import observations_from_model
from correlation.diagnose.residuals import residuals


def _same(a, b) -> bool:
    return all(np.array_equal(getattr(a, k), getattr(b, k)) for k in ("poles", "shapes", "outputs", "undamped_frequency"))


def test_a_remembered_prediction_is_the_one_solved_afresh(lab):
    eng = lab.engine
    c = lab.candidate("stiffness:left_leg")
    d = lab.candidate("damper:knee_left-hip_left")
    for effects in ([(c, 1.05)], [(c, 1.05), (d, 3.0)]):
        n0 = eng.n_evaluations
        first = eng.predict(effects, 0.5, 5e-4)
        again = eng.predict(effects, 0.5, 5e-4)
        assert again is first and eng.n_evaluations == n0 + 2  # remembered, and counted as an evaluation
        assert _same(first, eng._predict(effects, 0.5, 5e-4))
        # another value, α or β is another prediction
        for other in (([(c, 1.06)] + effects[1:], 0.5, 5e-4), (effects, 0.6, 5e-4), (effects, 0.5, 6e-4)):
            p = eng.predict(*other)
            assert p is not first and _same(p, eng._predict(*other))
            assert not np.array_equal(p.poles, first.poles)


def test_an_enriched_space_forgets_its_predictions():
    eng = lab_setup().engine  # an engine of its own: the enrichment must not reach the shared one's spaces
    c = next(x for x in eng.candidates if x.name == "stiffness:top_beam")
    effects = [(c, 1.6)]
    before = eng.predict(effects, 0.5, 5e-4)
    err = eng.enrich(effects, tolerance=0.0)  # enriched whatever the error
    assert err > 0.0
    after = eng.predict(effects, 0.5, 5e-4)
    assert after is not before and _same(after, eng._predict(effects, 0.5, 5e-4))
    assert not np.array_equal(after.poles, before.poles)  # the richer space's answer, not the remembered one


def test_a_proportional_refit_keeps_the_pairing_it_would_find(lab):
    eng = lab.engine
    c = lab.candidate("stiffness:left_leg")
    obs = observations_from_model(synthetic_test(lab, [("stiffness:left_leg", 1.04)], alpha=0.7, beta=9e-4)).with_scale(25.0)
    for effects in ([], [(c, 1.02)], [(c, 1.04)]):
        pred, res, a, b = profiled(eng, obs, effects, 0.2, 2e-4, None)
        assert (a, b) != (0.2, 2e-4)  # α, β re-fitted: the kept pairing was used
        fresh = residuals(obs, eng._predict(effects, a, b))  # paired again
        assert res.pairs == fresh.pairs
        assert np.allclose(res.vector, fresh.vector, rtol=1e-9, atol=1e-12)


def test_a_test_fault_is_the_remembered_structure_as_the_faulty_chain_records_it(lab):
    # the structure is solved once for every value of a fault of the test chain; each is the
    # fresh solve with the fault (its participation rows scaled, flipped or turned), the rest shared
    eng = lab.engine
    d = lab.candidate("damper:knee_left-hip_left")
    faults = [lab.candidate("hammer_calibration:hammer")] + [next(c for c in lab.candidates if c.type == t and c.sensor == 1)
                                                               for t in ("sensor_gain", "sensor_sign", "sensor_axis")]
    for base in ([], [(d, 2.0)]):
        plain = eng.predict(base, 0.5, 5e-4)
        for f in faults:
            values = (0.8, 1.3) if f.type in ("hammer_calibration", "sensor_gain") else [g for g in f.grid if g != f.null]
            assert values
            for v in values:
                effects = base + [(f, float(v))]
                got = eng.predict(effects, 0.5, 5e-4)
                fresh = eng._predict(effects, 0.5, 5e-4)
                assert np.array_equal(got.poles, fresh.poles) and np.array_equal(got.shapes, fresh.shapes)
                assert np.array_equal(got.outputs, fresh.outputs) and not np.allclose(got.outputs, plain.outputs)
                assert (got.axes is None) == (fresh.axes is None)
                assert np.array_equal(got.shapes, plain.shapes) and np.array_equal(got.outputs[0], plain.outputs[0] * (v if f.type == "hammer_calibration" else 1))
