"""Model modes closer than the test separates are compared as one subspace
(:mod:`correlation.diagnose.residuals`, :func:`ema.mac.subspace_correlation`): constructed
modes, no simulation. An identification returns any two combinations of a pair it cannot
separate; a rotation within the pair's span is no gap, while the same shapes against a pair the
test does separate are charged."""

from __future__ import annotations

import math

import numpy as np
import pytest

from correlation.diagnose.observations import NoiseModel, Observations
from correlation.diagnose.residuals import Prediction, mode_clusters, pair_prediction, paired_fit, residuals
from ema import DOF
from ema.mac import correlation_matrix, subspace_correlation

_N_DOFS = 8
_TWO_PI = 2 * math.pi


def _basis() -> np.ndarray:
    q, _ = np.linalg.qr(np.random.default_rng(4).normal(size=(_N_DOFS, 4)))
    return q


def _poles(f, z) -> np.ndarray:
    w = _TWO_PI * np.asarray(f, float)
    z = np.asarray(z, float)
    return w * (-z + 1j * np.sqrt(1 - z**2))


def _prediction(f, z, V) -> Prediction:
    # real modes at 8 test DOFs, the sensors at the first two of them (outputs = the shape there)
    return Prediction(poles=_poles(f, z), shapes=V.astype(complex), outputs=V[:2].astype(complex), undamped_frequency=np.asarray(f, float))


def _observations(f, z, Q, scale=0.7 - 0.2j, f_std=0.05) -> Observations:
    """Test modes whose shapes are the combinations ``Q`` (columns, ``qᵀq = 1``) of the model's
    modes, identified as ``r = c V q`` with participation ``V_s q / c``."""
    V = _basis()[:, : Q.shape[0]]
    raw = scale * (V @ Q)
    part = (V[:2] @ Q) / scale
    n = Q.shape[1]
    u = raw / np.linalg.norm(raw, axis=0)
    zero = np.zeros(n)
    return Observations(frequency=np.asarray(f, float), frequency_std=np.full(n, f_std), damping=np.asarray(z, float), damping_std=np.full(n, 1e-4),
                        shapes=u, raw_shapes=raw, shape_noise=np.full(n, 1e-4), dofs=tuple(DOF(k + 1, 3) for k in range(_N_DOFS)),
                        participation=part, participation_noise=np.full(n, 1e-4), references=(DOF(1, 3), DOF(2, 3)), window_damping=zero,
                        overlap=zero, mpc=np.ones(n), modes=np.arange(n), noise=NoiseModel())


def _rotation(deg: float) -> np.ndarray:
    t = math.radians(deg)
    return np.array([[math.cos(t), -math.sin(t)], [math.sin(t), math.cos(t)]])


def test_subspace_correlation_is_the_mac_with_the_best_combination():
    V = _basis()
    a = V[:, :2] @ np.array([0.6, 0.8j])
    # in the span: 1 whatever the combination; orthogonal to it: 0; one vector: the MAC
    assert abs(subspace_correlation(a, V[:, :2]) - 1.0) < 1e-12
    assert abs(subspace_correlation(a, V[:, 2:])) < 1e-12
    b = V[:, 0] + 0.5 * V[:, 3]
    assert abs(subspace_correlation(b, V[:, [0]]) - correlation_matrix(b[:, None], V[:, [0]])[0, 0]) < 1e-12
    # the squared cosine of the angle to the span: ‖P b‖²/‖b‖² = 1/(1 + 0.25)
    assert abs(subspace_correlation(np.column_stack([b, a]), V[:, :3])[0] - 1 / 1.25) < 1e-12
    assert subspace_correlation(b, np.zeros((_N_DOFS, 0))) == 0.0


def test_modes_closer_than_the_test_separates_are_one_cluster():
    V = _basis()[:, :3]
    obs = _observations([20.0, 20.03], [0.02, 0.02], _rotation(45))
    # 3 √2 × 0.05 Hz = 0.21 Hz: 0.1 Hz apart is one cluster, 0.3 Hz apart two modes
    assert mode_clusters(obs, _prediction([20.0, 20.1, 30.0], [0.02] * 3, V)) == ((0, 1),)
    assert mode_clusters(obs, _prediction([20.0, 20.3, 30.0], [0.02] * 3, V)) == ()
    # the continuation's widening of every σ does not merge the spectrum
    assert mode_clusters(obs.with_scale(25.0), _prediction([20.0, 20.3, 30.0], [0.02] * 3, V)) == ()


def test_a_rotation_within_an_unresolved_pair_is_not_charged():
    V = _basis()[:, :2]
    obs = _observations([20.0, 20.05], [0.02, 0.021], _rotation(40))
    close = residuals(obs, _prediction([20.0, 20.05], [0.02, 0.021], V))
    assert close.clusters == ((0, 1),) and close.pairs == {0: 0, 1: 1}
    # shape and participation as the identification gives them: no residual beyond round-off
    # (which √(1 − MAC) lifts to ~1e-8, i.e. 1e-6 of the shape's σ of 0.01)
    assert np.all(np.abs(close.raw) < 1e-5), close.raw
    # the same shapes against a pair the test separates (1 Hz apart, the test's poles with it):
    # each is charged its MAC with its partner, cos² 40° = 0.59
    obs_far = _observations([20.0, 21.0], [0.02, 0.021], _rotation(40))
    far = residuals(obs_far, _prediction([20.0, 21.0], [0.02, 0.021], V))
    assert far.clusters == () and np.allclose(far.mac, math.cos(math.radians(40)) ** 2)
    # (measured: shape 63 σ each, participation 9.3 and 732 σ)
    assert np.all(far.raw[:, 2] > 60) and np.all(far.raw[:, 3] > 9), far.raw


def test_a_mixture_of_three_close_modes_pairs_with_their_cluster():
    # one test mode, the equal mixture of three model modes 0.05 Hz apart: MAC 1/3 with each
    # (below the pairing's 0.4), all of it in their span
    V = _basis()[:, :3]
    q = np.ones((3, 1)) / math.sqrt(3)
    obs = _observations([20.05], [0.02], q)
    pred = _prediction([20.0, 20.05, 20.1], [0.02] * 3, V)
    assert np.allclose(correlation_matrix(obs.shapes, pred.shapes), 1 / 3)
    assert pair_prediction(obs, pred) == {}
    res = residuals(obs, pred)
    assert res.clusters == ((0, 1, 2),) and res.pairs == {0: 1}
    # (round-off, lifted by √(1 − MAC) to ~1e-6 of the shape's σ)
    assert abs(res.raw[0, 2]) < 1e-5 and abs(res.raw[0, 3]) < 1e-6, res.raw


@pytest.mark.parametrize("swap", [False, True])
def test_a_clusters_poles_are_compared_as_a_set(swap):
    # the test's two poles (20.00 Hz ζ 2 %, 20.05 Hz ζ 3 %) with shapes that favour the other
    # assignment (each 60 % the other mode's): the cluster's poles are matched to the model's
    # by the assignment that fits them best, whichever way the shapes lean
    V = _basis()[:, :2]
    Q = _rotation(60.0 if swap else 20.0)
    obs = _observations([20.0, 20.05], [0.02, 0.03], Q)
    res = residuals(obs, _prediction([20.0, 20.05], [0.02, 0.03], V))
    assert res.pairs == {0: 0, 1: 1}
    assert np.all(np.abs(res.raw[:, :2]) < 1e-9)


@pytest.mark.parametrize("deg", [15.0, 75.0])
def test_a_model_change_that_rotates_a_cluster_buys_nothing(deg):
    # the mechanism of stepwise.pairing_only: a mixed test mode of an unresolved pair, MAC 0.31
    # and 0.69 with the model's two modes, could be bought back by any change that rotates the
    # pair's shapes past a threshold; against the pair's span every rotation of the model's
    # modes within it gives the same shape and participation residuals
    V = _basis()[:, :2]
    obs = _observations([20.02], [0.02], _rotation(56.0)[:, :1])
    base = residuals(obs, _prediction([20.0, 20.05], [0.02, 0.02], V))
    rotated = residuals(obs, _prediction([20.0, 20.05], [0.02, 0.02], V @ _rotation(deg)))
    assert base.clusters == rotated.clusters == ((0, 1),)
    assert np.allclose(base.raw[:, 2:], rotated.raw[:, 2:], atol=1e-9) and abs(base.raw[0, 2]) < 1e-6, (base.raw, rotated.raw)


def _per_mode_participation(pred: Prediction, members, raw: np.ndarray) -> np.ndarray:
    """The cluster's participation of 9e32820, mode by mode (reference only): each test shape's
    least-squares coefficients ``a`` on the cluster's modes (``r ≈ V a``) read as a rotation
    ``r = c V q`` of modes scaled ``ψᵀAψ = 1``, ``L = V_s q / c = V_s a / (aᵀa)``."""
    a = np.linalg.lstsq(pred.shapes[:, list(members)], raw, rcond=None)[0]
    return pred.outputs[:, list(members)] @ a / np.sum(a * a, axis=0)


def _z_participation(obs: Observations, L_hat: np.ndarray) -> np.ndarray:
    L = obs.participation
    return np.linalg.norm(L - L_hat, axis=0) / np.linalg.norm(L, axis=0) / obs.participation_sigma


def _identified(f, raw, part) -> Observations:
    """Test modes with the given raw shapes and participations (ζ 2 %, the helpers' noise)."""
    n = raw.shape[1]
    zero = np.zeros(n)
    return Observations(frequency=np.asarray(f, float), frequency_std=np.full(n, 0.05), damping=np.full(n, 0.02), damping_std=np.full(n, 1e-4),
                        shapes=raw / np.linalg.norm(raw, axis=0), raw_shapes=raw, shape_noise=np.full(n, 1e-4),
                        dofs=tuple(DOF(k + 1, 3) for k in range(_N_DOFS)), participation=part, participation_noise=np.full(n, 1e-4),
                        references=(DOF(1, 3), DOF(2, 3)), window_damping=zero, overlap=zero, mpc=np.ones(n), modes=np.arange(n), noise=NoiseModel())


def test_a_clusters_participation_is_its_residue_shared_out_among_its_test_modes():
    # seed 21 case 31's mechanism: the identification returns two combinations of an unresolved
    # pair that are not a rotation (not orthogonal, scales apart; the pair orthonormal at the
    # test DOFs), R = V A; their residues sum to the model's, Σ r_i L_iᵀ = V_t V_sᵀ, so their
    # participations are the dual V_s A⁻ᵀ
    V = _basis()[:, :2]
    pred = _prediction([20.0, 20.05], [0.02, 0.021], V)
    A = np.column_stack([(0.7 - 0.2j) * np.array([math.cos(0.3), math.sin(0.3)]), (0.25 + 0.1j) * np.array([math.cos(1.1), math.sin(1.1)])])
    obs = _identified([20.0, 20.05], V @ A, V[:2] @ np.linalg.inv(A).T)
    res = residuals(obs, pred)
    assert res.clusters == ((0, 1),) and res.pairs == {0: 0, 1: 1}
    # no residual beyond round-off (measured ≤ 5e-14 σ)
    assert np.all(np.abs(res.raw[:, 3]) < 1e-9), res.raw
    # mode by mode, as a rotation each: 47.6 and 98.0 σ (measured)
    old = _z_participation(obs, _per_mode_participation(pred, [0, 1], obs.raw_shapes))
    assert old == pytest.approx([47.61, 98.03], abs=0.01)


@pytest.mark.parametrize("eta, old_z", [(0.0, 22.87), (0.003, 15.14)])
def test_a_pair_parallel_at_the_test_dofs_predicts_the_merged_residue(eta, old_z):
    # two modes 0.03 Hz apart, nearly parallel at the test DOFs (MAC 0.9999, ε = 0.01) and
    # distinct at the sensors: the test sees one mode, the rank-1 part of the pair's residue
    # V_t V_sᵀ (identified shape r, participation (V_t V_sᵀ)ᵀ r̄/‖r‖²), plus shape noise η ‖r‖
    # partly inside the span. The residue's participation is the test's (η = 0: round-off),
    # the noise moving it by ~η; the combination fitted to the shape (r ≈ V a, ill-conditioned:
    # the noise along the pair's difference moves a by η/ε) is tens of σ off either way
    B = _basis()
    Vt = np.column_stack([B[:, 0], B[:, 0] + 0.01 * B[:, 1]]).astype(complex)
    Vs = 0.5 * np.array([[1.0, 0.2], [0.3, -0.8]], dtype=complex)
    pred = Prediction(poles=_poles([20.0, 20.03], [0.02] * 2), shapes=Vt, outputs=Vs, undamped_frequency=np.array([20.0, 20.03]))
    U, S, Wh = np.linalg.svd(Vt @ Vs.T)
    c = 0.7 - 0.2j
    raw = c * U[:, :1] + eta * abs(c) * (0.6 * B[:, [1]] + 0.8 * B[:, [2]])
    obs = _identified([20.02], raw, S[0] * Wh[:1].conj().T / c)
    res = residuals(obs, pred)
    assert res.clusters == ((0, 1),) and res.pairs == {0: 1}
    # measured: 2.5e-14 and 1.33e-3 σ (σ 0.0102); the per-mode reading 22.87 and 15.14 σ
    assert abs(res.raw[0, 3]) < (1e-9 if eta == 0 else 2e-3), res.raw
    assert _z_participation(obs, _per_mode_participation(pred, [0, 1], raw))[0] == pytest.approx(old_z, abs=0.01)


def test_a_rotation_of_a_resolved_pair_reads_alike_by_residue_and_by_rotation():
    # a rotation of an orthonormal pair with one scale (the identification's exact case): the
    # residue's participation is the rotation's V_s q / c (measured 1.1e-16 apart)
    V = _basis()[:, :2]
    obs = _observations([20.0, 20.05], [0.02, 0.021], _rotation(40))
    pred = _prediction([20.0, 20.05], [0.02, 0.021], V)
    _, L_hat = paired_fit(obs, pred, [0, 1], [0, 1])
    assert np.abs(L_hat - _per_mode_participation(pred, [0, 1], obs.raw_shapes)).max() < 1e-12
    assert np.abs(L_hat - obs.participation).max() < 1e-12


@pytest.mark.parametrize("delta", [1e-3, 0.3])
def test_test_modes_parallel_within_the_span_share_its_residue(delta):
    # two test modes whose shapes in the pair's span are parallel to within δ (a combination
    # identified twice, the second with a part outside the span): below the shapes' σ (0.0102)
    # the test does not resolve their difference and the residue along it is not charged —
    # the two share the one mode's residue, Σ s_i L̂_i = s_1 L̂(r_1 alone) with P r_i = s_i ŵ
    # (least norm in unit shapes: L̂_i ∝ s̄_i/‖r_i‖²); above it (δ = 0.3) they are two resolved combinations, the exact dual
    V = _basis()[:, :2]
    pred = _prediction([20.0, 20.05], [0.02, 0.021], V)
    q1 = np.array([math.cos(0.4), math.sin(0.4)])
    q2 = np.array([-math.sin(0.4), math.cos(0.4)])
    out = _basis()[:, 3]
    raw = np.column_stack([(0.7 - 0.2j) * V @ q1, (0.3 + 0.1j) * (V @ (q1 + delta * q2) + 0.5 * out)])
    obs = _identified([20.0, 20.05], raw, np.ones((2, 2), complex))
    _, L_hat = paired_fit(obs, pred, [0, 1], [0, 1])
    if delta < 0.01:
        s = (V @ q1).conj() @ raw
        _, one = paired_fit(obs, pred, [0], [0, 1])
        # to O(δ): measured 4.5e-5 of |L̂| ≈ 0.8
        assert np.abs(L_hat @ s - s[0] * one[:, 0]).max() < 1e-4
        # bounded: measured |L̂| 0.453 and 0.834 (the untruncated dual: 194 and 449, ~1/δ)
        assert np.linalg.norm(L_hat, axis=0) == pytest.approx([0.453, 0.834], abs=1e-3)
    else:
        A = np.linalg.lstsq(V, raw, rcond=None)[0]
        assert np.abs(L_hat - V[:2] @ np.linalg.inv(A).T).max() < 1e-12


def test_residuals_carry_the_participation_they_charge():
    # the participation r_l charges, per test mode — a cluster's shared out from its residue
    # (paired_fit), a lone mode's ψ_s/c — is the one mode_table reports, and mode_table
    # projects a clustered test shape on the cluster's orthonormal basis (span_fits'), the
    # least-squares combination of its modes (measured 0 and 1e-16 apart)
    from dataclasses import replace
    from types import SimpleNamespace

    from correlation.compare.mac import macx
    from correlation.diagnose.localize import mode_table

    Q = np.eye(3)
    Q[:2, :2] = _rotation(40)
    V = _basis()[:, :3]
    obs = _observations([20.0, 20.05, 30.0], [0.02, 0.021, 0.02], Q)
    obs = replace(obs, participation=obs.participation * np.array([1.0, 0.9, 1.1]))
    pred = _prediction([20.0, 20.05, 30.0], [0.02, 0.021, 0.02], V)
    res = residuals(obs, pred)
    assert res.clusters == ((0, 1),) and res.pairs == {0: 0, 1: 1, 2: 2}
    _, pair = paired_fit(obs, pred, [0, 1], [0, 1])
    _, lone = paired_fit(obs, pred, [2], [2])
    assert np.abs(res.participation - np.column_stack([pair, lone])).max() < 1e-14
    err = np.linalg.norm(obs.participation - res.participation, axis=0) / np.linalg.norm(obs.participation, axis=0)
    # the rotation's exact dual, scaled 1, 0.9 and 1.1 in the test: errors 0, 1/9, 1/11
    assert err == pytest.approx([0.0, 1 / 9, 1 / 11], abs=1e-12)
    assert res.raw[:, 3] == pytest.approx(err / obs.participation_sigma, rel=1e-12, abs=1e-12)
    rows = mode_table(obs, SimpleNamespace(prediction=pred, residuals=res))
    assert [r["participation_error_pct"] for r in rows] == pytest.approx(100 * err, abs=1e-10)
    Vc = pred.shapes[:, :2]
    for i in (0, 1):
        u = obs.raw_shapes[:, i]
        assert rows[i]["cluster"] == [1, 2]
        assert rows[i]["one_minus_macx"] == pytest.approx(1.0 - macx(u, Vc @ np.linalg.lstsq(Vc, u, rcond=None)[0]), abs=1e-12)
