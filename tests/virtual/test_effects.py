"""Effects move the Rollo model's modes the way physics says, and come off cleanly."""

from __future__ import annotations

import numpy as np
import pytest

from ema import ModelError
from correlation.fe.eigen import solve_modes
from correlation.fe.model import load_model
from correlation.virtual.effects import (
    AddedMass, BandStiffness, InactiveSpires, JointFlexibility, LocalDamper, MassScale, Rayleigh, RegionDamping,
    StiffnessScale, apply_effects, effect_from_entry,
)
from ema.complexity import mpc
from correlation.virtual.truth import truth_modes


@pytest.fixture(scope="module")
def nominal():
    return load_model()


def _flexible(nominal, effects, count=16):
    t = apply_effects(nominal, effects)
    modes = solve_modes(t.assembly, count=count, stiffness_scale=t.stiffness_scale, mass_scale=t.mass_scale)
    return modes.frequency[~modes.rigid]


@pytest.fixture(scope="module")
def f0(nominal):
    return _flexible(nominal, [])


def test_no_effect_gives_the_nominal_matrices_back(nominal):
    a = nominal.assemble()
    t = apply_effects(nominal, [StiffnessScale("left_leg", 0.8)])
    back = apply_effects(nominal, [])  # the same list without the effect
    assert (back.stiffness() != a.stiffness()).nnz == 0 and (back.mass() != a.mass()).nnz == 0
    assert (t.stiffness() != a.stiffness()).nnz > 0
    assert back.damping().nnz == 0


def test_stiffness_scale_lowers_when_softer_and_raises_when_stiffer(nominal, f0):
    soft = _flexible(nominal, [StiffnessScale("legs", 0.8)])
    stiff = _flexible(nominal, [StiffnessScale("legs", 1.2)])
    assert np.all(soft < f0) and np.all(stiff > f0)
    # the legs carry almost all the strain energy of the leg modes: f ∝ √s for them
    assert np.allclose(soft[:4] / f0[:4], np.sqrt(0.8), rtol=0.05)


def test_added_mass_lowers_every_frequency(nominal, f0):
    heavy = _flexible(nominal, [AddedMass(("head_point", "foot_left"), 0.5)])
    assert np.all(heavy <= f0 * (1 + 1e-9)) and np.any(heavy < f0 * 0.99)
    assert np.allclose(_flexible(nominal, [MassScale("top_beam", 1.0)]), f0)


def test_stiffer_bands_move_only_the_lowest_modes(nominal):
    def all_modes(effects):
        t = apply_effects(nominal, effects)
        return solve_modes(t.assembly, count=16, stiffness_scale=t.stiffness_scale).frequency

    base = all_modes([])
    stiff = all_modes([BandStiffness(60.0)])  # nominal 20 N/m per direction
    low = (base > 0.05) & (base < 0.4)  # the translations on the bands
    high = base > 3.0
    # a suspension mode on a spring goes as √k: 3× stiffer bands, about 1.7× the frequency
    assert np.all(stiff[low] > 1.5 * base[low]) and np.all(np.abs(stiff[high] / base[high] - 1) < 0.01)


def test_more_inactive_spires_stiffen_the_spring(nominal, f0):
    more = _flexible(nominal, [InactiveSpires("spring_lower_left", 3)])
    assert np.all(more >= f0 * (1 - 1e-6)) and np.any(more > f0 * 1.01)


def test_flexible_joint_softens(nominal, f0):
    loose = _flexible(nominal, [JointFlexibility("hip_joint_left", 2e5, 200.0)])
    assert np.all(loose <= f0 * (1 + 1e-6)) and np.any(loose < 0.99 * f0)
    # a very stiff joint is the rigid one again
    rigid = _flexible(nominal, [JointFlexibility("hip_joint_left", 1e12, 1e9)])
    assert np.allclose(rigid, f0, rtol=2e-4)


def test_a_flexible_joint_stays_flexible_when_the_spires_change(nominal, f0):
    # Changing a spring's locked spires re-makes that spring's two rigid links only; it used to
    # rebuild every link from the nominal's, so a joint made flexible before (its link re-pointed
    # to a node of its own) was rigid again: joint-then-spires gave the spires alone, 2.06 % off
    # spires-then-joint on the 8.95 Hz mode (measured on main 759209d). Both orders now agree.
    joint, spires = JointFlexibility("hip_joint_left", 2e5, 200.0), InactiveSpires("spring_upper_left", 3)
    alone = _flexible(nominal, [spires])
    both = _flexible(nominal, [joint, spires])
    assert np.allclose(both, _flexible(nominal, [spires, joint]), rtol=1e-9)
    # the joint still softens beside the stiffer spring: measured 0.02-2.0 % on the ten flexible modes
    assert np.all(both <= alone * (1 + 1e-9)) and (both / alone - 1).min() == pytest.approx(-0.0202, abs=5e-4)
    s = apply_effects(nominal, [joint, spires]).model.structure
    link = next(l for l in s.rigid_links if l.name == "hip_joint_left")
    assert link.slaves[0] not in nominal.structure.node_ids  # the joint's own node, not the rigid slave


def test_localized_damper_makes_the_modes_complex_and_hardly_moves_frequencies(nominal):
    prop = truth_modes(apply_effects(nominal, [Rayleigh(0.5, 5e-4)]), basis=40)
    local = truth_modes(apply_effects(nominal, [Rayleigh(0.5, 5e-4), LocalDamper("knee_left", 20.0, (1, 3), to="hip_left")]), basis=40)
    dofs = [p.dofs()[0] for p in (nominal.point(f"hammer_{k:02d}") for k in range(1, 17))]
    band = (prop.modes.frequency > 0.4) & (prop.modes.frequency < 30)
    mpc_prop = np.atleast_1d(mpc(prop.modes.at(dofs)))[band]
    mpc_local = np.atleast_1d(mpc(local.modes.at(dofs)))[band]
    assert np.all(mpc_prop > 0.9999)  # proportional damping: real modes
    assert mpc_local.min() < 0.95  # a localized damper: visibly complex
    assert np.allclose(local.modes.frequency[band], prop.modes.frequency[band], rtol=0.05)
    assert np.any(local.modes.damping[band] > prop.modes.damping[band] * 1.2)


def test_region_damping_adds_damping_where_the_region_strains(nominal):
    base = truth_modes(apply_effects(nominal, [Rayleigh(0.5, 5e-4)]), basis=40).modes
    lossy = truth_modes(apply_effects(nominal, [Rayleigh(0.5, 5e-4), RegionDamping("left_leg", 0.01)]), basis=40).modes
    band = np.flatnonzero((base.frequency > 0.4) & (base.frequency < 30) & (base.damping < 0.5))
    match = [int(np.argmin(np.abs(lossy.poles - base.poles[i]))) for i in band]
    zb, zl = base.damping[band], lossy.damping[match]
    assert np.all(zl >= zb - 1e-9) and np.any(zl > 2 * zb)


def test_unknown_names_are_model_errors(nominal):
    with pytest.raises(ModelError, match="no region or group 'left_arm'"):
        apply_effects(nominal, [StiffnessScale("left_arm", 0.9)])
    with pytest.raises(ModelError, match="no rigid joint 'elbow'"):
        apply_effects(nominal, [JointFlexibility("elbow", 1e5, 10.0)])
    with pytest.raises(ModelError, match="no spring"):
        apply_effects(nominal, [InactiveSpires("spring_x", 2)])
    with pytest.raises(ModelError, match="scale must be > 0"):
        apply_effects(nominal, [StiffnessScale("left_leg", -1.0)])
    with pytest.raises(ModelError, match="unknown effect type 'twist'") as info:
        effect_from_entry({"type": "twist"}, file="c.toml", record="effects[3]")
    assert info.value.file == "c.toml" and info.value.record == "effects[3]" and info.value.field == "type"
    with pytest.raises(ModelError, match="has no field"):
        effect_from_entry({"type": "stiffness", "region": "left_leg", "scale": 0.9, "factor": 2})
