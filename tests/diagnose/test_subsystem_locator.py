"""Where an unmodelled subsystem is (docs/diagnosis.md, "Test modes without a counterpart"): a
mass on a flexible stalk at a point drives the structure through that point, so near its
frequency the structure moves as the model's receptance column of a force there — which need
not be where it moves most. A constructed case: the nominal model with a 0.3 kg resonator tuned
to 5 Hz at the left foot's motor (``hammer_11``), its modes taken as an exact identification."""

from __future__ import annotations

import numpy as np
import pytest

from correlation.compare.geometry import map_dofs
from correlation.diagnose.blind import _with_resonator
from correlation.diagnose.diagnosis import LONE_DF, lone_modes
from correlation.diagnose.engine import Engine
from correlation.diagnose.observations import observations_from_model
from correlation.diagnose.residuals import pair_prediction
from ema import ModalModel


@pytest.fixture(scope="module")
def resonator_modes(lab):
    truth = _with_resonator(lab.nominal, "hammer_11", 0.3, 5.0)
    mapping = map_dofs(list(dict.fromkeys(list(lab.test_dofs) + list(lab.sensor_dofs))), truth)
    eng = Engine(truth, (), sensors=lab.sensors, mapping=mapping, test_dofs=lab.test_dofs, sensor_dofs=lab.sensor_dofs, cache={})
    pred = eng.predict([], 0.6, 8e-4)
    keep = np.flatnonzero((pred.frequency >= 0.8) & (pred.frequency <= 40.0))
    f = pred.frequency[keep]
    test = ModalModel(pred.poles[keep], pred.shapes[:, keep], lab.test_dofs, pred.outputs[:, keep], lab.sensor_dofs,
                      frequency_std=2e-4 * f, damping_std=2e-3 * pred.damping[keep])
    obs = observations_from_model(test)
    pred0 = lab.engine.predict([], 0.6, 8e-4)
    pairs = pair_prediction(obs, pred0, max_df=LONE_DF)
    lone = [i for i in range(obs.n_modes) if i not in pairs]
    return lone_modes(lab.engine, obs, lone, lab.candidates, pred0, pairs)


def test_the_resonator_is_located_where_a_force_reproduces_its_mode(resonator_modes):
    assert resonator_modes, "the resonator's mode must have no counterpart in the nominal model"
    best = max(resonator_modes, key=lambda x: x["force_mac"])
    print({k: best[k] for k in ("frequency_hz", "dof", "force_mac", "moves_most_at", "point", "region")})
    assert 4.5 < best["frequency_hz"] < 5.6
    assert best["point"] == "hammer_11" and best["region"] == "left_foot", best
    assert best["force_mac"] > 0.9
