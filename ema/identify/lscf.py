"""Poly-reference least-squares complex frequency-domain estimation (pLSCF, "PolyMAX").

Model (Guillaume et al. 2003; Peeters et al. 2004, Shock Vib. 11, 395–409, §2): for each
shape DOF ``o`` the row of FRFs to the ``m`` references is a right matrix fraction in the
z-domain,

    H_o(ω) = N_o(ω) D(ω)⁻¹,   N_o = Σ_r Ω_r β_or (1 × m),   D = Σ_r Ω_r α_r (m × m),

with real coefficients and ``Ω_r(ω) = exp(−iωΔt r)``, ``Δt = 1/(2 f_hi)``. The linearised
error ``W_o (N_o − H_o D)`` leads to normal equations with blocks

    R_o = Re(X_oᴴX_o),  S_o = Re(X_oᴴY_o),  T_o = Re(Y_oᴴY_o),

which are Toeplitz in the polynomial index and are built here from one matrix product of
the data with ``exp(iθn)`` (a non-uniform DFT, so any line spacing is allowed). The
numerators are eliminated, ``M = Σ_o (T_o − S_oᵀ R_o⁻¹ S_o)``, and with ``α_p = I`` the
denominator follows from one small block solve per order.

Every order comes from one set of normal equations, assembled once: with the Cholesky factor
``R = L Lᵀ`` of the largest order, the factor of a lower order is the leading block of ``L``,
so ``S_pᵀ R_p⁻¹ S_p = Σ_{r≤p} g_rᵀ g_r`` with ``g_r`` the rows of ``L⁻¹S``: a running sum over
``r`` gives every order's reduced matrix exactly. Outputs are processed in chunks, so memory
does not grow with outputs × references × lines × order. What is left per order is a
Cholesky solve of size ``p·m`` and the companion eigenproblem of size ``p·m``, which dominates
(LAPACK's QR iterations, ~10 (pm)³ flops); the orders are independent and run on ``workers``
threads (each with one BLAS thread), in order of the results.

Poles are the roots of ``det D``: the eigenvalues ``x`` of the block companion matrix of
``Dᵀ`` give ``λ = −ln(x)/Δt``. Participation factors are the left null vectors of
``D(x)`` (the residue of ``N D⁻¹`` at a pole is ``N v wᵀ`` with ``wᵀD = 0``, which is
``ψ lᵀ``); they are computed for the physical poles only, from an ``m × m`` SVD.

Sign convention: ``exp(+iωt)``; the FRF of a pole ``λ`` is ``A/(iω − λ)``.
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np
import scipy.linalg as sla

from ..errors import InputError, NumericalError
from ..frf import FRF
from ..threads import serial_blas
from ._common import ReferenceAxis, Weighting, band_of, band_weights, orient, physical_mask
from .stabilization import StabilityCriteria, Stabilization, classify_poles

__all__ = ["estimate_poles"]


def estimate_poles(
    frf: FRF,
    *,
    max_order: int = 40,
    min_order: int = 1,
    band: tuple[float, float] | None = None,
    weighting: Weighting = "none",
    reference: ReferenceAxis = "auto",
    criteria: StabilityCriteria | None = None,
    chunk_size: int = 64,
    workers: int | None = None,
    progress: bool = False,
) -> Stabilization:
    """Poles of every model order from ``min_order`` to ``max_order`` by pLSCF (PolyMAX).

    Parameters
    ----------
    frf
        The FRF set, any quantity (the rational model absorbs the ``(iω)^k`` factor).
    max_order, min_order
        Polynomial orders ``p`` to compute. Order ``p`` has ``p × n_references`` poles.
    band
        ``(lo, hi)`` in Hz; default the whole frequency axis. ``Δt = 1/(2·hi)``.
    weighting
        ``"none"`` (unit weights), ``"coherence"`` (inverse standard deviation of an H1
        estimate from the coherence and the number of averages) or an array of weights
        (1/σ) broadcastable to ``frf.data``. The model has one scalar weight per DOF and
        line, the RMS over references.
    reference
        Which FRF axis holds the references: ``"outputs"`` (roving hammer: fixed
        accelerometers), ``"inputs"`` (fixed shakers) or ``"auto"`` (the shorter axis,
        ``"outputs"`` on a tie).
    criteria
        Stability thresholds (default :class:`StabilityCriteria`: 1 %, 5 %, MAC 0.98).
    chunk_size
        Number of shape DOFs processed together while assembling the normal equations.
    workers
        Threads that solve the orders' companion eigenproblems (default: one per CPU, at most
        4); 1 solves them in this thread. The result does not depend on it.
    progress
        Show a progress bar over the orders (tqdm, on a terminal only).

    Returns
    -------
    Stabilization
        Physical poles of every order with the window decay removed, their participation
        vectors and stability flags.

    Raises
    ------
    InputError
        Orders out of range, too few spectral lines for ``max_order``, all-zero FRFs.
    NumericalError
        The normal equations are singular at every order.
    """
    with serial_blas():
        return _estimate_poles(frf, max_order, min_order, band, weighting, reference, criteria, chunk_size, workers, progress)


def _estimate_poles(
    frf: FRF,
    max_order: int,
    min_order: int,
    band: tuple[float, float] | None,
    weighting: Weighting,
    reference: ReferenceAxis,
    criteria: StabilityCriteria | None,
    chunk_size: int,
    workers: int | None,
    progress: bool,
) -> Stabilization:
    t0 = time.perf_counter()
    criteria = StabilityCriteria() if criteria is None else criteria
    max_order, min_order = int(max_order), int(min_order)
    if min_order < 1 or max_order < min_order:
        raise InputError(f"need 1 <= min_order <= max_order; got min_order={min_order}, max_order={max_order}", field="max_order")
    sub = band_of(frf, band)
    data = orient(sub, reference, band_weights(frf, sub, weighting))
    freq = data.frequency
    n_d, m, n_f = data.H.shape
    P = max_order + 1
    if n_f < P:
        raise InputError(
            f"the band holds {n_f} spectral lines; max_order={max_order} needs at least {P} "
            "(lower max_order or widen the band)",
            field="max_order",
        )
    lo, hi = float(freq[0]), float(freq[-1])
    if not hi > 0:
        raise InputError("the band's upper frequency must be > 0 Hz", field="band")
    dt = 1.0 / (2.0 * hi)
    theta = 2 * np.pi * freq * dt

    # Weight per DOF and line (RMS over references); data scaled to unit RMS, chunk by chunk
    # below (no scaled copy of the whole set).
    H = data.H
    step = max(1, int(chunk_size))
    scale = float(np.sqrt(sum(_sum_squares(H[a : a + step]) for a in range(0, n_d, step)) / H.size))
    if data.weight is None:
        w2 = None
    else:
        w2 = np.mean(data.weight**2, axis=1) * scale**2  # (n_d, n_f)
        w2 = w2 / np.mean(w2)
        if not np.all(np.isfinite(w2)):
            raise InputError("weights give non-finite values", field="weighting")

    lags = np.arange(-(P - 1), P)
    E = np.exp(1j * np.outer(theta, lags))  # (n_f, 2P-1)
    idx = np.arange(P)
    diff = idx[:, None] - idx[None, :] + (P - 1)  # r - s shifted
    # HH[f, i, j] = Σ_o w² conj(H_oi) H_oj, summed over the chunks below
    HH = np.zeros((n_f, m, m), dtype=complex)

    # R (shared when unweighted) and its Cholesky factor.
    def cholesky(c: np.ndarray) -> np.ndarray:
        R = sla.toeplitz(c)
        try:
            return np.linalg.cholesky(R)
        except np.linalg.LinAlgError:
            R = R + np.eye(P) * (1e-12 * R[0, 0])
            try:
                return np.linalg.cholesky(R)
            except np.linalg.LinAlgError as err:
                raise NumericalError(
                    f"the numerator normal matrix is singular at order {max_order} with {n_f} lines; lower max_order"
                ) from err

    E_pos = E[:, P - 1 :]  # n = 0 … P-1
    L_shared = None if w2 is not None else cholesky(np.real(np.sum(E_pos, axis=0)))

    # Running sums Q_p = Σ_{r<=p} Σ_o g_orᵀ g_or, kept only as each order's leading block.
    leading = [np.zeros(((p + 1) * m, (p + 1) * m)) for p in range(P)]
    for start in range(0, n_d, max(1, int(chunk_size))):
        sl = slice(start, min(n_d, start + int(chunk_size)))
        Hc = H[sl] / scale
        nc = Hc.shape[0]
        if w2 is None:
            HH += np.einsum("oif,ojf->fij", Hc.conj(), Hc)
            s_lag = -np.real(Hc @ E)  # (nc, m, 2P-1)
        else:
            HH += np.einsum("of,oif,ojf->fij", w2[sl], Hc.conj(), Hc)
            s_lag = -np.real((Hc * w2[sl][:, None, :]) @ E)
        S = s_lag[:, :, diff]  # (nc, m, P[r], P[s])
        S = S.transpose(0, 2, 3, 1).reshape(nc, P, P * m)  # [o, r, (s, j)]
        if L_shared is not None:
            G = sla.solve_triangular(L_shared, S.transpose(1, 0, 2).reshape(P, nc * P * m), lower=True, check_finite=False)
            G = G.reshape(P, nc, P * m)  # [r, o, c]
        else:
            G = np.empty((P, nc, P * m))
            r_lag = np.real(w2[sl] @ E_pos)  # (nc, P)
            for o in range(nc):
                Lo = cholesky(r_lag[o])
                G[:, o, :] = sla.solve_triangular(Lo, S[o], lower=True, check_finite=False)
        Q = np.zeros((P * m, P * m))
        for r in range(P):
            g = G[r]
            Q += g.T @ g
            k = (r + 1) * m
            leading[r] += Q[:k, :k]
    # t_n[i, j] = Re Σ_k e^{iθn} HH[k, i, j]
    t_lag = np.real(np.einsum("fij,fn->nij", HH, E))  # (2P-1, m, m)
    T = t_lag[diff]  # (P, P, m, m) [r, s, i, j]
    T = T.transpose(0, 2, 1, 3).reshape(P * m, P * m)
    t_assembly = time.perf_counter() - t0

    orders_out: list[int] = []
    order_list: list[np.ndarray] = []
    pole_list: list[np.ndarray] = []
    part_list: list[np.ndarray] = []
    decay = sub.exponential_decay
    failures = 0
    results = _each_order(lambda p: _poles_of_order(T, leading[p], p, m, dt, lo, hi, decay), range(min_order, max_order + 1), workers, progress)
    for p, res in zip(range(min_order, max_order + 1), results):
        if res is None:
            failures += 1
            continue
        lam, part = res
        orders_out.append(p)
        order_list.append(np.full(lam.size, p))
        pole_list.append(lam)
        part_list.append(part)
    if not orders_out:
        raise NumericalError(
            f"the reduced normal equations are singular at every order {min_order}…{max_order}; "
            "the FRFs may be identical up to scale or far too smooth"
        )
    order_arr = np.concatenate(order_list).astype(int)
    poles = np.concatenate(pole_list)
    part = np.concatenate(part_list, axis=0) if part_list else np.zeros((0, m), dtype=complex)
    sf, sd, sv = classify_poles(order_arr, poles, part, criteria)
    return Stabilization(
        orders=np.array(orders_out),
        order=order_arr,
        poles=poles,
        participation=part,
        stable_frequency=sf,
        stable_damping=sd,
        stable_vector=sv,
        references=data.references,
        dofs=data.dofs,
        band=(lo, hi),
        criteria=criteria,
        decay=decay,
        metadata={
            "method": "pLSCF",
            "reference_axis": data.reference_axis,
            "weighting": weighting if isinstance(weighting, str) else "user",
            "sampling_time_s": dt,
            "n_lines": n_f,
            "singular_orders": failures,
            "assembly_s": t_assembly,
            "total_s": time.perf_counter() - t0,
        },
    )


def _each_order(solve: Any, orders: range, workers: int | None, progress: bool) -> list[Any]:
    """``solve(p)`` for every order, on a thread pool (LAPACK releases the GIL), in order.

    Largest orders first into the pool (they cost the most), results handed back by order."""
    import os

    from tqdm.auto import tqdm

    n = len(orders)
    workers = min(4, os.cpu_count() or 1) if workers is None else max(1, int(workers))
    bar = tqdm(total=n, desc="PolyMAX orders", unit="order", leave=False, disable=None if progress else True)
    try:
        if workers == 1 or n < 8:
            out = []
            for p in orders:
                out.append(solve(p))
                bar.update(1)
            return out
        from concurrent.futures import ThreadPoolExecutor, as_completed

        with ThreadPoolExecutor(max_workers=workers) as pool:
            futures = {pool.submit(solve, p): p for p in reversed(orders)}
            done: dict[int, Any] = {}
            for fut in as_completed(futures):
                done[futures[fut]] = fut.result()
                bar.update(1)
        return [done[p] for p in orders]
    finally:
        bar.close()


def _sum_squares(x: np.ndarray) -> float:
    """``Σ |x|²`` without a full-size temporary (a chunk's contiguous copy at most)."""
    x = np.ascontiguousarray(x)
    return float(np.vdot(x, x).real)


def _poles_of_order(
    T: np.ndarray, Q: np.ndarray, p: int, m: int, dt: float, lo: float, hi: float, decay: float
) -> tuple[np.ndarray, np.ndarray] | None:
    """Physical poles (window decay removed) and participation vectors of order ``p``."""
    k = (p + 1) * m
    Mp = T[:k, :k] - Q
    alpha = _solve_symmetric(Mp[: p * m, : p * m], -Mp[: p * m, p * m : k])
    if alpha is None:
        return None
    x = _companion_eigvals(alpha, m)
    with np.errstate(divide="ignore", invalid="ignore"):
        lam = -np.log(x.astype(complex)) / dt
    keep = physical_mask(lam, lo, hi) & (np.abs(x) > 1.0)
    lam, x = lam[keep], x[keep]
    if lam.size == 0:
        return lam, np.zeros((0, m), dtype=complex)
    part = _left_null_vectors(alpha, x, m)
    lam = lam + decay
    ok = physical_mask(lam, 0.0, np.inf)
    lam, part = lam[ok], part[ok]
    order_ = np.argsort(np.abs(lam))
    return lam[order_], part[order_]


def _solve_symmetric(A: np.ndarray, B: np.ndarray) -> np.ndarray | None:
    """Solve ``A X = B`` for symmetric positive semi-definite ``A``: Jacobi scaling, then a
    symmetric indefinite (Bunch–Kaufman LDLᵀ) factorisation; least squares if it is singular.

    ``A`` is the reduced normal matrix ``M``, which squares the condition number of the
    linearised least-squares problem: on noise-free data at orders above the true one it is
    singular to round-off (1e17–1e19 here), and numerically indefinite. A Cholesky factor
    needs a ridge there (the former ``1e-13`` on the scaled matrix), which biases the solution
    in the near-null directions; LDLᵀ solves the rounded system backward-stably without one.
    On the noise-free two-mode set of ``benchmarks/identify.py`` (its ``sanity``) this took
    the pole errors at order 20 from 2.8e-8 to 6.6e-9 (receptance) and from 1.8e-8 to 8.3e-10
    (inertance); orders 1…100 on 138 FRFs × 160 lines take the same time (1.9 s CPU both);
    with noise the poles are the same to well within their scatter.
    """
    scale = np.sqrt(np.abs(np.diag(A)))
    scale[scale == 0] = 1.0
    As = A / scale[:, None] / scale[None, :]
    Bs = B / scale[:, None]
    # LAPACK's ?sysv directly: scipy.linalg.solve(assume_a="sym") adds a condition estimate
    # and a LinAlgWarning, expected here and not thread-safe to silence (orders run on threads).
    (sysv,) = sla.get_lapack_funcs(("sysv",), (As, Bs))
    _, _, X, info = sysv(As, Bs, lower=1)
    if info != 0:  # exactly singular pivot (info > 0): least squares instead
        try:
            X = np.linalg.lstsq(As, Bs, rcond=None)[0]
        except np.linalg.LinAlgError:
            return None
    X = X / scale[:, None]
    return X if np.all(np.isfinite(X)) else None


def _companion_eigvals(alpha: np.ndarray, m: int) -> np.ndarray:
    """Roots of ``det(Σ_r α_r x^r)`` with ``α_p = I`` (block companion of ``Dᵀ``)."""
    pm = alpha.shape[0]
    p = pm // m
    C = np.zeros((pm, pm))
    if p > 1:
        C[: pm - m, m:] = np.eye(pm - m)
    # last block row: [-α_0ᵀ, …, -α_{p-1}ᵀ]
    blocks = alpha.reshape(p, m, m)  # α_r[i, j]
    C[pm - m :, :] = -blocks.transpose(2, 0, 1).reshape(m, pm)
    return sla.eigvals(C, overwrite_a=True, check_finite=False)


def _left_null_vectors(alpha: np.ndarray, x: np.ndarray, m: int) -> np.ndarray:
    """Unit vectors ``l`` with ``lᵀ D(x) = 0`` for each root ``x`` (|x| > 1), ``(n, m)``."""
    p = alpha.shape[0] // m
    blocks = alpha.reshape(p, m, m)
    # D(x)/x^p = I + Σ_r α_r x^(r-p): bounded for |x| > 1.
    powers = x[:, None] ** (np.arange(p)[None, :] - p)  # (n, p)
    D = np.eye(m)[None] + np.einsum("nr,rij->nij", powers, blocks)
    _, _, vh = np.linalg.svd(np.transpose(D, (0, 2, 1)))
    l = vh[:, -1, :].conj()
    # Phase: largest component real positive.
    k = np.argmax(np.abs(l), axis=1)
    ph = l[np.arange(l.shape[0]), k]
    return l * (np.abs(ph) / np.where(ph == 0, 1, ph))[:, None]
