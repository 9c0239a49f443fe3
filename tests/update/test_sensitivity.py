"""Sensitivity-based updating: analytic derivatives against finite differences, the fast parametrised
model against the effects library, recovery of known parameters, parameter files."""

from __future__ import annotations

import numpy as np
import pytest

from correlation.compare.geometry import map_dofs, reduce_modes
from correlation.fe.eigen import solve_modes
from correlation.fe.model import load_model
from correlation.update.parameters import Parameter, UpdateSettings, load_update_setup, parameter_effect
from correlation.update.parametrised import ParametrisedModel
from correlation.update.sensitivity import update_parameters
from ema.mac import macx_gradient
from correlation.update.spires import declared_spring_overrides as compact_spring_overrides
from correlation.virtual.campaign import load_campaign
from correlation.virtual.effects import MassScale, StiffnessScale, apply_effects
from correlation.compare.mac import macx
from ema.errors import InputError, ModelError


@pytest.fixture(scope="module")
def rollo():
    return load_model()


@pytest.fixture(scope="module")
def mapping(rollo):
    # the 46 hammer DOFs of the paper's test (Section 3.2)
    return map_dofs(load_campaign().hammer_dofs, rollo)


def _test_modes(nominal, effects, mapping, *, overrides=None, band=(0.4, 30.0)):
    """Synthetic test modes: the same model with known changes, through the effects library."""
    base = nominal if overrides is None else load_model(overrides=overrides)
    truth = apply_effects(base, effects)
    modes = solve_modes(truth.assembly, count=20, stiffness_scale=truth.stiffness_scale, mass_scale=truth.mass_scale)
    return reduce_modes(modes, mapping, damping=0.02, band_hz=band)


# ------------------------------------------------------------------ derivatives
def test_frequency_derivatives_are_exact_on_the_spring_test():
    # ∂λ/∂p = ϕᵀ(∂K/∂p − λ ∂M/∂p)ϕ (Fox and Kapoor 1968) against central differences, h = 1e-3;
    # the spring test (clamped, no rigid modes) solves to ~1e-9, so the difference is truncation O(h²).
    model = load_model(config="spring-test", overrides=compact_spring_overrides())
    dofs = [d for p in ("test_mid", "test_top") for d in model.point(p).dofs((1, 2, 3))]
    params = [
        Parameter("k", "stiffness", "test_spring", 1.1, 0.3, 3.0),
        Parameter("m", "mass", "test_attachments", 0.9, 0.3, 3.0),
        Parameter("a", "added_mass", ("test_top",), 0.01, 0.0, 1.0, typical=0.01),
    ]
    pm = ParametrisedModel(model, params, map_dofs(dofs, model), count=8)
    p0 = np.array([p.start for p in params])
    ev = pm.evaluate(p0)
    sens = pm.sensitivities(ev, range(8), shapes=False)
    h = 1e-3
    for j in range(3):
        up, down = p0.copy(), p0.copy()
        up[j] *= 1 + h
        down[j] *= 1 - h
        fd = (pm.evaluate(up).frequency - pm.evaluate(down).frequency) / (2 * h * p0[j])
        assert np.max(np.abs(sens.frequency[:, j] / fd - 1)) < 1e-5


def test_shape_derivatives_by_nelson_match_finite_differences(rollo, mapping):
    # Nelson (1976), bordered form, against central differences (h = 1e-3) on the Rollo model; the
    # comparison is limited by the eigensolver's ~1e-7 noise in the differences.
    params = [Parameter("k_left", "stiffness", "left_leg", 1.02, 0.3, 3.0), Parameter("m_feet", "mass", "feet", 1.0, 0.3, 3.0)]
    pm = ParametrisedModel(rollo, params, mapping, count=20)
    p0 = np.array([1.02, 1.0])
    ev = pm.evaluate(p0)
    flex = list(np.flatnonzero(~ev.rigid))
    sens = pm.sensitivities(ev, flex)
    h = 1e-3
    for j in range(2):
        up, down = p0.copy(), p0.copy()
        up[j] *= 1 + h
        down[j] *= 1 - h
        e1, e2 = pm.evaluate(up), pm.evaluate(down)
        for a, r in enumerate(flex):
            s1 = np.sign(e1.phi[:, r] @ (ev.M @ ev.phi[:, r]))
            s2 = np.sign(e2.phi[:, r] @ (ev.M @ ev.phi[:, r]))
            fd = (s1 * e1.psi[:, r] - s2 * e2.psi[:, r]) / (2 * h * p0[j])
            assert np.linalg.norm(sens.shapes[:, a, j] - fd) < 2e-2 * np.linalg.norm(fd)


def test_macx_gradient_is_the_derivative_of_macx():
    rng = np.random.default_rng(3)
    a = rng.normal(size=12) + 1j * rng.normal(size=12)
    b = rng.normal(size=12)
    value, grad = macx_gradient(a, b)
    assert value == pytest.approx(macx(a, b), rel=1e-12)
    d = rng.normal(size=12)
    h = 1e-6
    fd = (macx(a, b + h * d) - macx(a, b - h * d)) / (2 * h)
    assert grad @ d == pytest.approx(fd, rel=1e-7)


# ------------------------------------------------------------------ the fast path is the effects library
@pytest.mark.parametrize(
    "parameter, value",
    [
        (Parameter("k", "stiffness", "left_leg", 1.0, 0.1, 10.0), 0.8),
        (Parameter("m", "mass", "feet", 1.0, 0.1, 10.0), 1.15),
        (Parameter("a", "added_mass", ("head_point", "hammer_06"), 0.1, 0.0, 2.0), 0.35),
        (Parameter("b", "bands", "bands", 20.0, 1.0, 100.0), 45.0),
        (Parameter("j", "joint", "knee_left", 5e3, 10.0, 1e8, component="rotational", other=1e7), 2e3),
        (Parameter("jt", "joint", "hip_joint_right", 1e5, 10.0, 1e9, component="translational", other=1e9), 2e4),
    ],
    ids=lambda x: getattr(x, "kind", ""),
)
def test_the_parametrised_model_is_the_effects_library(rollo, mapping, parameter, value):
    pm = ParametrisedModel(rollo, [parameter], mapping, count=20)
    fast = pm.evaluate(np.array([value]))
    truth = apply_effects(rollo, [parameter_effect(parameter, value)])
    slow = solve_modes(truth.assembly, count=20, stiffness_scale=truth.stiffness_scale, mass_scale=truth.mass_scale)
    flex = ~slow.rigid
    assert np.array_equal(fast.rigid, slow.rigid)
    assert np.max(np.abs(fast.frequency[flex] / slow.frequency[flex] - 1)) < 1e-6


# ------------------------------------------------------------------ recovery
def test_updating_recovers_three_parameters_within_one_percent_from_a_20_percent_start(rollo, mapping):
    # Synthetic truth from the same model (the effects library, an independent path): the left leg
    # 15 % softer, the right leg 10 % stiffer, the feet 5 % lighter. Start 20 % off each.
    truth = {"k_left": 0.85, "k_right": 1.10, "m_feet": 0.95}
    test = _test_modes(rollo, [StiffnessScale("left_leg", 0.85), StiffnessScale("right_leg", 1.10), MassScale("feet", 0.95)], mapping)
    params = [
        Parameter("k_left", "stiffness", "left_leg", 0.85 * 1.2, 0.3, 3.0),
        Parameter("k_right", "stiffness", "right_leg", 1.10 * 0.8, 0.3, 3.0),
        Parameter("m_feet", "mass", "feet", 0.95 * 1.2, 0.3, 3.0),
    ]
    result = update_parameters(test, rollo, params, settings=UpdateSettings(modes=20), mapping=mapping)
    errors = {k: abs(v / truth[k] - 1) for k, v in result.values.items()}
    assert result.converged and max(errors.values()) < 0.01
    history = result.history
    assert history["cost"].iloc[0] > 1e3 * history["cost"].iloc[-1] and history["cost"].is_monotonic_decreasing
    # re-paired at every iteration: at the start some test modes have no partner (MACX < 0.5) or a
    # swapped one; at the end every test mode is paired with its own FE mode
    assert history["n_pairs"].iloc[0] < test.n_modes and history["n_pairs"].iloc[-1] == test.n_modes
    assert len(result.before.swaps) > 0 and result.after.swaps == ()
    assert result.after.n_pairs == test.n_modes and min(p.macx for p in result.after.pairs) > 0.999


def test_updating_a_model_file_parameter_by_finite_differences(rollo, mapping):
    # motor_l (the motor length, a model-file dimension: the foot's yaw inertia) has no analytic
    # derivative; it is updated with a region scale from 20 % off.
    test = _test_modes(rollo, [StiffnessScale("legs", 0.9)], mapping, overrides={"motor_l": 0.09})
    params = [
        Parameter("motor_l", "model", "motor_l", 0.09 * 0.8, 0.03, 0.2, typical=0.09),
        Parameter("k_legs", "stiffness", "legs", 0.9 * 1.2, 0.3, 3.0),
    ]
    result = update_parameters(test, rollo, params, settings=UpdateSettings(modes=20), mapping=mapping)
    assert result.converged
    assert abs(result.values["motor_l"] / 0.09 - 1) < 0.01 and abs(result.values["k_legs"] / 0.9 - 1) < 0.01


def test_a_bound_holds_a_parameter_and_is_reported(rollo, mapping):
    test = _test_modes(rollo, [StiffnessScale("left_leg", 0.7)], mapping)
    params = [Parameter("k_left", "stiffness", "left_leg", 1.0, 0.8, 1.5)]
    result = update_parameters(test, rollo, params, settings=UpdateSettings(modes=20), mapping=mapping)
    frame = result.parameters_frame()
    assert result.values["k_left"] == 0.8 and bool(frame["at_bound"].iloc[0])


# ------------------------------------------------------------------ parameter files
def _write(tmp_path, text):
    path = tmp_path / "params.toml"
    path.write_text(text)
    return path


def test_parameter_file_round_trip(tmp_path, rollo):
    path = _write(tmp_path, """
[update]
band_hz = [0.5, 25.0]
min_macx = 0.6
[spires]
search = true
test = "spring.csv"
[[parameters]]
name = "k"
type = "stiffness"
region = "left_leg"
bounds = [0.5, 2.0]
[[parameters]]
name = "E"
type = "model"
parameter = "spring_E"
[[parameters]]
name = "head"
type = "added_mass"
points = ["head_point"]
start = 0.0
bounds = [0.0, 0.5]
""")
    setup = load_update_setup(path, rollo)
    k, E, head = setup.parameters
    assert (k.start, k.lower, k.upper) == (1.0, 0.5, 2.0)
    assert E.start == 206e9 and (E.lower, E.upper) == (20.6e9, 2060e9) and not E.analytic
    assert head.typical == 0.5 and head.target == ("head_point",)
    assert setup.settings.band_hz == (0.5, 25.0) and setup.settings.min_macx == 0.6
    assert setup.spires.search and setup.spires.test == str(tmp_path / "spring.csv")


@pytest.mark.parametrize(
    ("body", "record", "field", "message"),
    [
        ('[[parameters]]\nname = "k"\ntype = "stiffness"\nregion = "left_arm"\n', "parameters[0] 'k'", "region", "no region or group 'left_arm' in the model"),
        ('[[parameters]]\nname = "k"\ntype = "stiffnes"\nregion = "left_leg"\n', "parameters[0] 'k'", "type", "unknown type 'stiffnes'"),
        ('[[parameters]]\nname = "k"\ntype = "stiffness"\nregion = "left_leg"\nscale = 2\n', "parameters[0] 'k'", "scale", "has no field(s) ['scale']"),
        ('[[parameters]]\nname = "k"\ntype = "stiffness"\nregion = "left_leg"\nstart = 3.0\nbounds = [0.5, 2.0]\n', "parameters[0] 'k'", "start", "outside the bounds"),
        ('[[parameters]]\nname = "m"\ntype = "added_mass"\npoints = ["nose"]\nstart = 0.1\n', "parameters[0] 'm'", "points", "no point 'nose'"),
        ('[[parameters]]\nname = "j"\ntype = "joint"\njoint = "elbow"\nother = 1e6\nstart = 1e4\n', "parameters[0] 'j'", "joint", "no rigid joint 'elbow'"),
        ('[[parameters]]\nname = "E"\ntype = "model"\nparameter = "spring_G"\n', "parameters[0] 'E'", "parameter", "no model parameter 'spring_G'"),
        ('[update]\nband = [0, 10]\n', "update", "band", "unknown setting(s) ['band']"),
    ],
)
def test_bad_parameter_files_name_file_entry_and_field(tmp_path, rollo, body, record, field, message):
    path = _write(tmp_path, body)
    with pytest.raises(ModelError, match=message.replace("(", r"\(").replace(")", r"\)").replace("[", r"\[").replace("]", r"\]")) as info:
        load_update_setup(path, rollo)
    assert info.value.file == str(path) and info.value.record == record and info.value.field == field


def test_duplicate_parameter_names_are_refused(tmp_path, rollo):
    path = _write(tmp_path, '[[parameters]]\nname = "k"\ntype = "stiffness"\nregion = "left_leg"\n' * 2)
    with pytest.raises(ModelError, match="parameter name 'k' is used twice") as info:
        load_update_setup(path, rollo)
    assert info.value.file == str(path)


def test_the_shipped_parameter_file_is_valid(rollo):
    from ema.resources import data_path

    setup = load_update_setup(data_path("updating", "rollo.toml"), rollo)
    assert [p.name for p in setup.parameters] == ["left_leg_stiffness", "right_leg_stiffness", "feet_mass", "top_beam_stiffness"]
    assert setup.spires.search and setup.damping.fit


def test_regularisation_pulls_towards_the_start_and_std_weighting_needs_stds(rollo, mapping):
    # Tikhonov: with a large weight the parameter stays near its start; with none it reaches the truth.
    test = _test_modes(rollo, [StiffnessScale("left_leg", 0.8)], mapping)
    params = [Parameter("k_left", "stiffness", "left_leg", 1.0, 0.3, 3.0)]
    free = update_parameters(test, rollo, params, settings=UpdateSettings(modes=20), mapping=mapping)
    held = update_parameters(test, rollo, params, settings=UpdateSettings(modes=20, regularisation=1e3), mapping=mapping)
    assert abs(free.values["k_left"] - 0.8) < 1e-4 and abs(held.values["k_left"] - 1.0) < 0.01
    with pytest.raises(InputError, match="weighting 'std' needs the test's frequency standard deviations"):
        update_parameters(test, rollo, params, settings=UpdateSettings(modes=20, weighting="std"), mapping=mapping)


def test_the_table_numbers_test_modes_as_given(rollo, mapping):
    test = _test_modes(rollo, [StiffnessScale("left_leg", 0.9)], mapping, band=(0.4, 10.0))
    params = [Parameter("k_left", "stiffness", "left_leg", 1.0, 0.3, 3.0)]
    result = update_parameters(test, rollo, params, settings=UpdateSettings(modes=20, band_hz=(4.0, 10.0)), mapping=mapping)
    first_used = int(np.flatnonzero(test.frequency >= 4.0)[0])
    table = result.table()
    paired = table.dropna(subset=["macx"])
    assert result.test_modes[0] == first_used and paired["test_mode"].min() == first_used + 1
    assert paired["exp_frequency_hz"].min() == pytest.approx(test.frequency[first_used], rel=1e-12)
