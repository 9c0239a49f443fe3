"""Duncan form, complex modes (A1–A8) and modal state spaces, against direct solutions."""

from __future__ import annotations

import numpy as np
import pytest
from absorber_helpers import direct_receptance, floor_chains

from correlation.absorber.reference import declared_reference
from correlation.absorber.statespace import (
    WalkingDamping,
    duncan_modes,
    duncan_modes_dense,
    modal_system,
)
from ema import DOF, InputError

FREQ = np.array([0.3, 1.0, 2.7, 4.1, 7.5, 13.0])


def _rel(a, b):
    return float(np.max(np.abs(a - b)) / np.max(np.abs(b)))


def test_dense_modes_reproduce_the_direct_receptance_with_two_damped_rigid_modes():
    # Closed form: H(iω) = (K + iωC − ω²M)⁻¹. The model has a double zero pole (two damped
    # rigid-body translations), whose eigenvectors an eigen-solver returns in any basis: the
    # cluster must be A-orthonormalised for the modal sum to be right.
    M, C, K, dofs = floor_chains()
    modes = duncan_modes_dense(M, C, K, dofs)
    assert np.sum(modes.poles == 0) == 2 and modes.free.shape[1] == 0
    assert modes.a_check < 1e-10 and modes.b_check < 1e-10  # A6: ψᵀAψ and ψᵀBψ diagonal
    H = modes.receptance(FREQ, dofs, dofs)
    assert _rel(H, direct_receptance(M, C, K, FREQ)) < 1e-10


def test_undamped_rigid_modes_are_kept_as_double_integrators():
    # Without damping the two rigid-body modes have defective zero poles (q̈ = f): they are
    # split off as free modes and contribute −ϕϕᵀ/ω².
    M, C, K, dofs = floor_chains(damped=False, beta=0.0)
    modes = duncan_modes_dense(M, C, K, dofs)
    assert modes.free.shape[1] == 2
    assert np.allclose(modes.free.T @ M @ modes.free, np.eye(2), atol=1e-12)
    H = modes.receptance(FREQ, dofs, dofs)
    assert _rel(H, direct_receptance(M, C, K, FREQ)) < 1e-10


def test_mobility_and_acceleration_outputs_follow_the_state_space():
    # With the complete set of modes Σφφᵀ = 0 and Σ sφφᵀ = M⁻¹ (Duncan: A⁻¹ blocks), so the
    # velocity output is iω·H and the acceleration output −ω²·H.
    M, C, K, dofs = floor_chains()
    modes = duncan_modes_dense(M, C, K, dofs)
    ins, out = [dofs[0], dofs[1]], dofs[4]
    system = modal_system(modes, ins, [(out, "displacement"), (out, "velocity"), (out, "acceleration")])
    G = system.frf(FREQ)
    w = 2 * np.pi * FREQ
    H = direct_receptance(M, C, K, FREQ)[4, :2]
    assert _rel(G[0], H) < 1e-10
    assert _rel(G[1], 1j * w * H) < 1e-9
    assert _rel(G[2], -(w**2) * H) < 1e-9


def test_real_realization_has_the_same_frf():
    M, C, K, dofs = floor_chains()
    system = modal_system(duncan_modes_dense(M, C, K, dofs), [dofs[0]], [(dofs[4], "acceleration")])
    real = system.real_realization()
    s = 2j * np.pi * FREQ
    G = np.array([real.C @ np.linalg.solve(si * np.eye(real.S.shape[0]) - real.S, real.B) + real.D for si in s])
    assert _rel(np.moveaxis(G, 0, -1), system.frf(FREQ)) < 1e-10


def test_reduced_duncan_modes_equal_the_dense_pencil_on_the_same_subspace(rollo_walking):
    # duncan_modes solves the state-matrix form in the undamped basis; the dense A4 pencil on the
    # same reduced matrices (M_r = I, K_r = Ω², C_r = ΦᵀCΦ) must give the same poles.
    walking, basis = rollo_walking
    damping = WalkingDamping(0.0, 7.9e-4, 7.0)
    modes = duncan_modes(walking, damping, count=30, basis=basis)
    Phi = basis.shapes
    Cr = Phi.T @ (walking.nonproportional(damping) @ Phi)
    Cr = 0.5 * (Cr + Cr.T) + np.diag(damping.beta * basis.omega**2)
    dense = duncan_modes_dense(np.eye(basis.count), Cr, np.diag(basis.omega**2), [DOF(i, 1) for i in range(basis.count)], count=30)
    assert np.allclose(np.sort_complex(modes.poles), np.sort_complex(dense.poles), rtol=1e-9, atol=1e-9)
    assert modes.a_check < 1e-9 and modes.b_check < 1e-9


def test_floor_model_has_one_zero_pole_per_rigid_motion_and_no_free_mode_with_contact_dampers(rollo_walking):
    # On the floor (lateral grip) Rollo can only roll along z; with the paper's literal contacts
    # (vertical support only) it also slides along x and yaws. With the wheel-contact dampers each
    # rigid-body mode has a pole at 0 (position) and a real pole −c/m; the literal model's three zero
    # poles share one eigenspace (the repeated-pole A-orthonormalisation on the robot).
    from absorber_helpers import paper_literal_contacts
    from correlation.absorber.statespace import walking_model

    walking, basis = rollo_walking
    literal = walking_model(paper_literal_contacts(walking.model))
    for model, rigid, modes_u in ((walking, 1, basis), (literal, 3, 60)):
        modes = duncan_modes(model, WalkingDamping(0.0, 7.9e-4, 7.0), basis=modes_u)
        assert np.sum(modes.poles == 0) == rigid and modes.free.shape[1] == 0
        assert modes.a_check < 1e-9 and modes.b_check < 1e-9
        undamped = duncan_modes(model, WalkingDamping(0.0, 0.0, 0.0), basis=modes_u)
        assert undamped.free.shape[1] == rigid and np.sum(undamped.poles == 0) == 0


def test_literal_rayleigh_damping_has_no_mode_below_sqrt_alpha_beta(rollo_walking):
    # ζ = ½(α/ω + βω) ≥ √(αβ) for Rayleigh damping (AM–GM); the contact dampers only add damping
    # (here they are off, so the bound holds mode by mode up to the reduction's round-off).
    walking, basis = rollo_walking
    alpha, beta = declared_reference().rayleigh  # the paper's, Appendix B: 3.31 rad/s, 0.0005 s/rad
    assert (alpha, beta) == (3.31, 5.0e-4)
    modes = duncan_modes(walking, WalkingDamping(alpha, beta, 0.0), basis=basis)
    flexible = modes.poles.imag > 0
    assert np.min(modes.damping[flexible]) >= np.sqrt(alpha * beta) * (1 - 1e-9)


def test_damping_rejects_negative_values():
    with pytest.raises(InputError, match="wheel_c must be"):
        WalkingDamping(wheel_c=-1.0)
    with pytest.raises(InputError, match="alpha must be"):
        WalkingDamping(alpha=float("nan"))


def test_the_relative_rayleigh_fit_is_computed_from_table1(capsys, rollo_study):
    # Rollo's walking β comes from the fit its model file names (Table 1, modes 2–10, relative
    # weights: [absorber] damping), the same numbers as `modalcorr fit-rayleigh`; it used to be
    # the hard-coded rounding (0.65, 7.9e-4), then a fit of Table 1 for every model.
    import json

    from correlation.absorber.statespace import declared_rayleigh
    from correlation.cli import main
    from correlation.fe.model import read_absorber_declaration
    from ema.resources import data_path

    alpha, beta = declared_rayleigh(read_absorber_declaration())
    assert main(["fit-rayleigh", str(data_path("tables", "table1.csv")), "--weights", "relative", "--exclude", "1", "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert alpha == pytest.approx(report["alpha"], rel=1e-12) and beta == pytest.approx(report["beta"], rel=1e-12)
    assert rollo_study.damping.beta == beta and abs(beta - 7.9e-4) < 0.05e-4


def test_the_walking_beta_is_the_model_files_own(tmp_path):
    # the toy walker states its β ([absorber] damping = { beta }); without the entry it has none
    # (no Rollo β for it); a bad entry is refused naming the file, the record and the field
    from pathlib import Path

    from correlation.absorber.design import default_beta
    from correlation.absorber.statespace import declared_rayleigh, walking_model
    from correlation.fe.model import load_model, read_absorber_declaration
    from ema import ModelError

    toy = Path(__file__).resolve().parents[1] / "data" / "toy_walker.toml"
    text = toy.read_text(encoding="utf-8")
    declared = "damping = { beta = 8e-4 }"
    assert declared in text and declared_rayleigh(read_absorber_declaration(toy)) is None
    assert default_beta(walking_model(load_model(toy, config="standing"))) == 8e-4
    bare = tmp_path / "bare.toml"
    bare.write_text(text.replace(declared, ""), encoding="utf-8")
    assert default_beta(walking_model(load_model(bare, config="standing"))) == 0.0
    missing = tmp_path / "missing.toml"
    missing.write_text(text.replace(declared, 'damping = { table = "nowhere.csv" }'), encoding="utf-8")
    with pytest.raises(InputError) as err:  # read when the fit is needed
        default_beta(walking_model(load_model(missing, config="standing")))
    assert (err.value.file, err.value.record, err.value.field) == (str(missing), "absorber.damping", "table") and "nowhere.csv" in str(err.value)
    for entry, field in ((f'damping = {{ table = "{toy}", weights = "log" }}', "weights"),
                         (f'damping = {{ table = "{toy}", exclude = "1" }}', "exclude"), ('damping = { beta = -1.0 }', "beta"),
                         (f'damping = {{ beta = 1e-3, table = "{toy}" }}', "beta")):
        bad = tmp_path / "bad.toml"
        bad.write_text(text.replace(declared, entry), encoding="utf-8")
        with pytest.raises(ModelError) as err:
            read_absorber_declaration(bad)
        assert (err.value.file, err.value.record, err.value.field) == (str(bad), "absorber.damping", field)
