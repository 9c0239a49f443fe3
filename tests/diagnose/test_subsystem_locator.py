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


def _lone_modes(lab, axes=(1, 2, 3)):
    truth = _with_resonator(lab.nominal, "hammer_11", 0.3, 5.0, axes)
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


@pytest.fixture(scope="module")
def resonator_modes(lab):
    return _lone_modes(lab)


@pytest.fixture(scope="module")
def directional_resonator_modes(lab):
    """The same mass tuned to 5 Hz along x only (held in y and z): one DOF, as the fit assumes."""
    return _lone_modes(lab, axes=(1,))


def test_the_resonator_is_located_where_a_force_reproduces_its_mode(resonator_modes):
    assert resonator_modes, "the resonator's mode must have no counterpart in the nominal model"
    best = max(resonator_modes, key=lambda x: x["force_mac"])
    print({k: best[k] for k in ("frequency_hz", "dof", "force_mac", "moves_most_at", "point", "region")})
    assert 4.5 < best["frequency_hz"] < 5.6
    assert best["point"] == "hammer_11" and best["region"] == "left_foot", best
    assert best["force_mac"] > 0.9


def test_the_resonator_is_sized_from_its_pole_and_residues(directional_resonator_modes, resonator_modes):
    """The mass on a spring that makes the lone mode (correlation/diagnose/subsystem.py): from
    the identified pole and the residues' scale on the nominal model's receptance at the DOF a
    force reproduces it from (its modes, the residual flexibility of those above the band and
    the free rigid-body modes). The truth: 0.3 kg tuned to 5 Hz on a rigid base, damped by the
    model's Rayleigh α = 0.6 rad/s, β = 8e-4 s/rad (ζ_a = α/2ω + βω/2 = 2.21 %)."""
    zeta_true = 0.6 / (2 * 2 * np.pi * 5.0) + 8e-4 * 2 * np.pi * 5.0 / 2
    best = max(directional_resonator_modes, key=lambda x: x["force_mac"])
    r = best["resonator"]
    print({k: best[k] for k in ("frequency_hz", "dof", "force_mac", "point")}, r)
    assert best["point"] == "hammer_11" and r is not None
    # measured 2026-12-22: 0.2941 kg, 5.0038 Hz, ζ 2.03 %, residue fit 0.9997
    assert r["mass_kg"] == pytest.approx(0.3, rel=0.03) and r["mass_kg"] == pytest.approx(0.2941, rel=0.01)
    assert r["frequency_hz"] == pytest.approx(5.0, rel=0.002)
    assert r["damping_ratio"] == pytest.approx(zeta_true, rel=0.1)
    assert r["residue_fit"] > 0.999
    assert best["fit"].startswith("0.294 kg on a spring tuned to 5 Hz")
    # the model's α damps the mass's absolute velocity, a resonator's damper the relative one:
    # the relative damper that makes the pole is a little lighter (measured ζ 2.03 %)
    assert r["damping_ratio"] == pytest.approx(0.02032, rel=0.01)
    # the isotropic resonator (5 Hz along x, y and z): its mode along the force's axis is the
    # same single-DOF resonator (measured 2026-12-22: 0.2952 kg, 5.0052 Hz, residue fit 0.970)
    iso = max(resonator_modes, key=lambda x: x["force_mac"])["resonator"]
    print("isotropic:", iso)
    assert iso["mass_kg"] == pytest.approx(0.3, rel=0.03) and iso["frequency_hz"] == pytest.approx(5.0, rel=0.002)
    assert iso["residue_fit"] > 0.95


def test_no_resonator_where_none_makes_the_pole():
    """A pole the structure's receptance cannot couple a mass on a spring to (a resonator needs
    ω_a² > 0, ζ_a ≥ 0 for some mass in range): none is reported. Closed form on a single-DOF
    structure: any coupled pole of structure + resonator is recovered exactly, a pole with
    negative damping is no resonator's."""
    from types import SimpleNamespace

    import scipy.linalg as sl

    from correlation.diagnose.subsystem import fit_resonator

    def modes(M, C, K):
        n = M.shape[0]
        A = np.block([[C, M], [M, np.zeros((n, n))]])
        B = np.block([[K, np.zeros((n, n))], [np.zeros((n, n)), -M]])
        lam, V = sl.eig(-B, A)
        keep = lam.imag > 0
        lam, V = lam[keep], V[:, keep]
        V = V / np.sqrt(np.einsum("ij,ik,kj->j", V, A, V))[None, :]
        return lam, V[:n]

    M, K = 10.0, 10.0 * (2 * np.pi * 8) ** 2
    m, k = 0.3, 0.3 * (2 * np.pi * 5) ** 2
    cs, ca = 2 * 0.01 * np.sqrt(K * M), 2 * 0.02 * np.sqrt(k * m)
    lam0, psi0 = modes(np.array([[M]]), np.array([[cs]]), np.array([[K]]))
    structure = SimpleNamespace(poles=lam0, shapes=psi0, outputs=psi0)
    lam, psi = modes(np.diag([M, m]), np.array([[cs + ca, -ca], [-ca, ca]]), np.array([[K + k, -k], [-k, k]]))
    for j in range(2):
        r = fit_resonator(structure, 0, lam[j], psi[:1, j], psi[:1, j], total_mass=M)
        assert r["mass_kg"] == pytest.approx(m, rel=1e-8) and r["frequency_hz"] == pytest.approx(5.0, rel=1e-8)
        assert r["damping_ratio"] == pytest.approx(0.02, rel=1e-6) and r["residue_fit"] == pytest.approx(1.0, abs=1e-12)
    unstable = complex(abs(lam[0]) * 0.01, lam[0].imag)  # growing: no passive resonator makes it
    assert fit_resonator(structure, 0, unstable, psi[:1, 0], psi[:1, 0], total_mass=M) is None
    assert fit_resonator(structure, 0, lam[0], psi[:1, 0], None, total_mass=M) is None  # no scale


def test_without_the_modes_past_the_band_the_subsystem_is_located_but_not_sized(lab, monkeypatch):
    """A sparse model whose computed modes stop inside the band leaves no residual flexibility to
    add (``Engine.left_out`` raises): the subsystem is still located, its resonator not fitted,
    and the diagnosis goes on."""
    from ema.errors import NumericalError

    def short(*_args, **_kw):
        raise NumericalError("the variant's modes do not reach past the band")

    monkeypatch.setattr(lab.engine, "left_out", short)
    found = _lone_modes(lab, axes=(1,))
    best = max(found, key=lambda x: x["force_mac"])
    assert best["point"] == "hammer_11" and best["resonator"] is None and best["fit"] is None
