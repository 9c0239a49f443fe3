"""Walking simulation: the analytic convolution (A9) against closed forms, solve_ivp and energy."""

from __future__ import annotations

import numpy as np
import pytest

from correlation.absorber.statespace import (
    WalkingDamping,
    duncan_modes,
    duncan_modes_dense,
    modal_system,
    reduced_equations,
)
from correlation.absorber.walking import (
    PiecewiseLinear,
    foot_position,
    mission_forces,
    rms,
    simulate,
    simulate_direct,
)
from correlation.fe.eigen import Modes
from ema import InputError


def _rel(a, b):
    return float(np.max(np.abs(a - b)) / np.max(np.abs(b)))


def test_piecewise_linear_interpolates_and_holds_its_ends():
    f = PiecewiseLinear([0.0, 1.0, 1.0, 2.0], [[0.0], [2.0], [-1.0], [0.0]], ("a",))
    assert f([0.5, 1.0, 1.5, 3.0, -1.0])[:, 0].tolist() == [1.0, -1.0, -0.5, 0.0, 0.0]
    with pytest.raises(InputError, match="non-decreasing"):
        PiecewiseLinear([1.0, 0.0], [[0.0], [1.0]], ("a",))


def test_ramp_response_of_one_mode_matches_the_closed_form():
    # SDOF m ẍ + c ẋ + k x = f, f = r t (a ramp): x = (r/k)(t − 2ζ/ω_n) + transient; the exact
    # solution from rest is obtained from Laplace: X = r/(s²(ms² + cs + k)).
    m, c, k, r = 2.0, 1.2, 800.0, 3.0
    M, C, K = np.array([[m]]), np.array([[c]]), np.array([[k]])
    from ema import DOF

    dof = [DOF(1, 1)]
    system = modal_system(duncan_modes_dense(M, C, K, dof), dof, [(dof[0], "displacement")])
    t = np.linspace(0.0, 3.0, 301)
    x = simulate(system, PiecewiseLinear([0.0, 10.0], [[0.0], [10.0 * r]], system.inputs), times=t).data[0]
    wn = np.sqrt(k / m)
    z = c / (2 * np.sqrt(k * m))
    wd = wn * np.sqrt(1 - z**2)
    # partial fractions of 1/(s² (s² + 2ζω s + ω²)) / m
    exact = (r / k) * (t - 2 * z / wn + np.exp(-z * wn * t) * ((2 * z / wn) * np.cos(wd * t) + ((2 * z**2 - 1) / wd) * np.sin(wd * t)))
    assert _rel(x, exact) < 1e-10


def test_analytic_convolution_equals_solve_ivp_on_the_robot(rollo_walking):
    # Short case: 12 undamped modes as the basis, all 24 complex modes kept (no truncation
    # between the two), the coupled equations q̈ + C_r q̇ + Ω² q = Φᵀf integrated by DOP853.
    walking, basis = rollo_walking
    small = Modes(basis.frequency[:12], basis.shapes[:, :12], basis.dofs, basis.rigid[:12], basis.descriptions[:12], basis.N, basis.n)
    damping = WalkingDamping(0.0, 7.9e-4, 7.4)
    head = walking.target_dof
    wheels = walking.excitation_dofs
    outputs = [(head, "displacement"), (head, "acceleration"), (wheels[0], "displacement")]
    modes = duncan_modes(walking, damping, count=None, basis=small)
    system = modal_system(modes, wheels, outputs)
    # right foot pushed (trapezoid), then the left: kinks inside the interval
    F = PiecewiseLinear(
        [0.0, 0.1, 0.35, 0.9, 1.15, 1.4, 1.6, 2.2, 2.3],
        [[0, 0, 0, 0], [0, 0, 0.5, 0.5], [0, 0, 0.5, 0.5], [0, 0, 0, 0], [0.3, 0.3, 0, 0], [0.3, 0.3, 0, 0], [-0.2, -0.2, 0, 0], [0, 0, 0, 0], [0, 0, 0, 0]],
        system.inputs,
    )
    t = np.linspace(0.0, 3.0, 601)
    fast = simulate(system, F, times=t)
    direct = reduced_equations(walking, damping, small, wheels, outputs)
    slow = simulate_direct(direct, PiecewiseLinear(F.time, F.values, direct.inputs), t, rtol=1e-11, atol=1e-16)
    for i in range(len(outputs)):
        assert _rel(fast.data[i], slow.data[i]) < 1e-6


def test_energy_balance_of_the_undamped_walking_robot(rollo_walking):
    # No damping at all: the work of the wheel forces equals kinetic + strain energy at every
    # instant, ∫ fᵀ v dt = ½ vᵀM_g v + ½ xᵀK_g x (the rigid-body mode, rolling along z, is free:
    # the robot keeps rolling after the push).
    walking, basis = rollo_walking
    small = Modes(basis.frequency[:20], basis.shapes[:, :20], basis.dofs, basis.rigid[:20], basis.descriptions[:20], basis.N, basis.n)
    modes = duncan_modes(walking, WalkingDamping(0.0, 0.0, 0.0), count=None, basis=small)
    assert modes.free.shape[1] == 1
    wheels = walking.excitation_dofs
    F = PiecewiseLinear([0.0, 0.2, 0.6, 0.8, 1.0, 1.3], [[0, 0, 0, 0], [0.4, 0.4, 0, 0], [0.4, 0.4, 0, 0], [0, 0, -0.3, -0.3], [0, 0, 0, 0], [0, 0, 0, 0]], tuple(wheels))
    # work: wheel velocities on a fine grid
    vel = modal_system(modes, wheels, [(w, "velocity") for w in wheels])
    t = np.linspace(0.0, 1.5, 15001)
    v = simulate(vel, F, times=t).data
    power = np.sum(F(t).T * v, axis=0)
    from scipy.integrate import cumulative_simpson

    work = cumulative_simpson(power, x=t, initial=0.0)
    # energy: the full displacement and velocity fields at a few instants
    dofs = list(modes.dofs)
    full = modal_system(modes, wheels, [(d, "displacement") for d in dofs] + [(d, "velocity") for d in dofs])
    idx = np.arange(1000, 15001, 1000)
    r = simulate(full, PiecewiseLinear(F.time, F.values, full.inputs), times=t[idx]).data
    x, xd = r[: len(dofs)], r[len(dofs):]
    Kg, Mg = walking.stiffness(), walking.mass()
    # strain energy of the deformation: the rigid-body (free) part of x is projected out, since
    # the FE rigid-body vectors carry a round-off Rayleigh quotient (< 1e-3 rad²/s², eigen.py)
    # that the robot's growing rigid displacement would turn into spurious strain energy
    R = modes.free
    x = x - R @ (R.T @ (Mg @ x))
    energy = 0.5 * np.einsum("it,it->t", xd, Mg @ xd) + 0.5 * np.einsum("it,it->t", x, Kg @ x)
    assert np.max(np.abs(energy - work[idx])) / np.max(work) < 1e-6


def test_mission_walks_40_cm_in_20_s_with_three_right_and_two_left_steps(rollo_study):
    mission = rollo_study.mission  # rollo.toml's [absorber] mission: the paper's (Section 4.1)
    steps = [s.foot for s in mission.steps]
    assert steps.count("right") == 3 and steps.count("left") == 2 and mission.duration == 20.0
    feet = rollo_study.feet
    F = mission_forces(rollo_study.system, mission, feet=feet)
    r = simulate(rollo_study.system, F, duration=20.0, dt=0.01)
    targets = mission.targets()
    for k, step in enumerate(mission.steps):
        i = int(round((k + 1) * mission.slot / 0.01))
        assert foot_position(r, feet[step.foot])[i] == pytest.approx(targets[step.foot][k], abs=1e-9)
        assert foot_position(r, feet[step.foot], "velocity")[i] == pytest.approx(0.0, abs=1e-9)
    # both feet end 40 cm ahead, at rest
    for foot in ("left", "right"):
        assert foot_position(r, feet[foot])[-1] == pytest.approx(0.40, abs=1e-9)


def test_simulation_needs_matching_inputs(rollo_study):
    with pytest.raises(InputError, match="do not match"):
        simulate(rollo_study.system, PiecewiseLinear([0.0, 1.0], [[0.0], [1.0]], ("x",)))


def test_rms_of_a_sine():
    # RMS of A sin: A/√2 over whole periods
    t = np.arange(0, 1.0, 1e-4)
    assert rms(3.0 * np.sin(2 * np.pi * 5 * t)) == pytest.approx(3.0 / np.sqrt(2), rel=1e-9)
