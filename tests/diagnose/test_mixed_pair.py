"""A pair of model modes the test separates in frequency but not in shape (issue 14, seed 81's
miss: a sensor 90 g heavier on the top beam read as 48 g beside the top beam's mass × 1.273).
The heavy sensor moves Rollo's 28.2/28.28 Hz pair apart (0.095 Hz, 3.5 σ of the identified
frequencies: no cluster), and the identification returns two mixtures of it (constructed with the
lab noise seed 2: MAC 0.64 and 0.32 with the pair's modes, both nearer the lower). Paired one by
one, one test mode paired with neither and was charged as unpaired (4 × 62 of χ²): the sensor
mass fitted alone at its truth (88.9 g) was 22.9 below the nominal's log evidence, the top beam's
mass (36.1 above) entered first. A test mode left unpaired that lies in the span of the two model
modes nearest it (``residuals.MIXTURE_MAC``) makes them a cluster: 104.0 above, found alone.
Test modes made from the model with known effects (:func:`diag_helpers.synthetic_test`), the
pair's two shapes replaced by non-orthogonal mixtures as an identification returns them."""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from correlation.diagnose.fit import fit_effects
from correlation.diagnose.observations import observations_from_model
from correlation.diagnose.residuals import residuals

from diag_helpers import synthetic_test


def _mixed(lab, truth):
    test = synthetic_test(lab, truth)
    pred = lab.engine.predict([(lab.candidate(n), v) for n, v in truth], 0.6, 8e-4)
    f = test.frequency
    a, b = (int(np.argmin(np.abs(f - x))) for x in (28.18, 28.28))
    va, vb = (test.shapes[:, k] / np.linalg.norm(test.shapes[:, k]) for k in (a, b))
    shapes = np.array(test.shapes)
    # both identified modes mostly the lower model mode: MAC 0.64 with it, 0.36 with the other
    shapes[:, a], shapes[:, b] = 0.8 * va + 0.6 * vb, 0.8 * va - 0.6 * vb
    return replace(test, shapes=shapes), pred, (a, b)


def test_a_pair_separated_in_frequency_but_mixed_in_shape_is_compared_as_a_subspace(lab):
    truth = [("sensor_mass:acc_top_left", 0.09)]
    test, pred, (a, b) = _mixed(lab, truth)
    obs = observations_from_model(test)
    assert abs(test.frequency[b] - test.frequency[a]) > 0.09  # the pair 0.095 Hz apart
    res = residuals(obs, pred)
    assert a in res.pairs and b in res.pairs, res.pairs  # both mixtures paired, into the pair's span
    assert any(res.pairs[a] in c and res.pairs[b] in c for c in res.clusters), res.clusters
    fit = fit_effects(lab.engine, obs, [lab.candidate("sensor_mass:acc_top_left")], search=[0])
    assert abs(fit.effects[0][1] / 0.09 - 1.0) < 2e-3 and len(fit.residuals.pairs) == obs.n_modes, (fit.effects, len(fit.residuals.pairs))
