"""H1 estimation: modalcorr beside pyFRF (sdypy-FRF) on the same arrays.

46 hammer DOFs × 5 hits × (1 force + 3 response channels) × 16384 samples (the paper's
4 s at 4096 Hz), no windows (pyFRF 1.5's exponential window scales |H1| wrongly). Ours runs
as the library does by default (its FFTs on ``workers=-1`` threads: one per CPU, each DOF's
hits in one batched ``scipy.fft.rfft``); ``--workers 1`` times it on one thread. pyFRF as its
documentation sets it up (one ``FRF`` object per hammer DOF with that DOF's hits), without hit
checks (its default) and with its documented ``is_data_ok`` (equal work to our default checks).
Best of ``--repeat``, interleaved, wall and CPU time (the CPU time is the steadier figure on a
shared machine).
Run in the benchmarks' environment (benchmarks/README.md):

    .venv-bench/bin/python benchmarks/h1.py [--repeat 5] [--workers N]
"""

from __future__ import annotations

import argparse
import json
import os
import time

import numpy as np

from ema import DOF, Hit
from ema.signal.estimate import estimate_frf

N_DOF, N_HIT, N_OUT, N_T, FS = 46, 5, 3, 16384, 4096.0


def make_records(seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """Force (dof, hit, t) and response (dof, hit, out, t): hammer pulses through three
    damped modes (frequency-domain product, then noise on both channels)."""
    rng = np.random.default_rng(seed)
    t = np.arange(N_T) / FS
    pulse = np.where((t > 0.05) & (t < 0.053), np.sin(np.pi * (t - 0.05) / 0.003), 0.0)
    force = pulse[None, None, :] * (100 * (1 + 0.1 * rng.standard_normal((N_DOF, N_HIT, 1))))
    f = np.fft.rfftfreq(N_T, 1 / FS)
    s = 2j * np.pi * f
    modes = [(8.0, 0.03), (17.0, 0.02), (29.0, 0.05)]
    shapes = rng.normal(size=(N_DOF, N_OUT, len(modes)))
    H = sum(shapes[:, :, k, None] * s**2 / (s**2 + 2 * z * (2 * np.pi * fn) * s + (2 * np.pi * fn) ** 2) for k, (fn, z) in enumerate(modes))
    X = np.fft.irfft(H[:, None] * np.fft.rfft(force)[:, :, None, :], n=N_T)
    force = force + 0.05 * rng.standard_normal(force.shape)
    response = X + 0.01 * np.abs(X).max() * rng.standard_normal(X.shape)
    return force, response


def ours(force: np.ndarray, response: np.ndarray, *, checks: bool, workers: int = -1) -> tuple[float, tuple[float, float], np.ndarray]:
    """(time to wrap the arrays in Hit objects, (wall, CPU) of the estimate, the FRFs)."""
    outputs = tuple(DOF(k + 1, 3) for k in range(N_OUT))
    t0 = time.perf_counter()
    hits = [Hit(FS, DOF(100 + d, 1), force[d, h], outputs, response[d, h], "m/s^2", 0.05) for d in range(N_DOF) for h in range(N_HIT)]
    t1, c1 = time.perf_counter(), time.process_time()
    frf = estimate_frf(hits, checks=None if not checks else estimate_frf.__kwdefaults__["checks"], workers=workers).frf
    t2, c2 = time.perf_counter(), time.process_time()
    return t1 - t0, (t2 - t1, c2 - c1), frf.data  # (out, in, f)


def peer(force: np.ndarray, response: np.ndarray, *, checks: bool = False) -> tuple[tuple[float, float], np.ndarray, int]:
    """pyFRF as its README sets it up: one ``FRF`` per hammer DOF with that DOF's hits
    (``exc`` (hits, 1, t), ``resp`` (hits, outputs, t)), ``get_FRF``. With ``checks`` it also
    runs its hit check (``FRF.is_data_ok``: overflow and double impact; a public method, not in
    the README), the work our default checks do; by default it runs none (pyFRF's default).
    Returns the times, the FRFs and the number of DOFs whose hits ``is_data_ok`` flags (its
    double-impact test, a ratio of the force's "PSD of the PSD" against 1e-3, flags these
    clean single pulses with 0.05 N of noise: 0.0016; the FRFs are formed all the same)."""
    import pyFRF

    out = np.empty((N_OUT, N_DOF, N_T // 2 + 1), dtype=complex)
    flagged = 0
    t0, c0 = time.perf_counter(), time.process_time()
    for d in range(N_DOF):
        frf = pyFRF.FRF(int(FS), exc=force[d][:, None, :], resp=response[d], exc_type="f", resp_type="a", window="none", frf_estimator="H1")
        if checks:
            flagged += not frf.is_data_ok(force[d][:, None, :], response[d])
        out[:, d] = frf.get_FRF(frf_form="accelerance")[:, 0, :]
    return (time.perf_counter() - t0, time.process_time() - c0), out, flagged


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument("--workers", type=int, default=-1, help="FFT threads of ours (-1: one per CPU)")
    args = parser.parse_args()
    force, response = make_records()
    best: dict[str, tuple[float, float]] = {}  # name -> (wall, CPU), each the best of --repeat
    for _ in range(args.repeat):  # interleaved
        wrap_s, ours_t, H_ours = ours(force, response, checks=True, workers=args.workers)
        _, ours_nochk_t, _ = ours(force, response, checks=False, workers=args.workers)
        peer_t, H_peer, _ = peer(force, response)
        peer_chk_t, _, flagged = peer(force, response, checks=True)
        for key, value in (("wrap", (wrap_s, wrap_s)), ("ours", ours_t), ("ours_nochecks", ours_nochk_t), ("peer", peer_t), ("peer_checks", peer_chk_t)):
            old = best.get(key, (np.inf, np.inf))
            best[key] = (min(old[0], value[0]), min(old[1], value[1]))
    lines = slice(1, None)  # pyFRF's 0 Hz line of an inertance conversion is inf/nan by design
    rel = np.abs(H_ours[..., lines] - H_peer[..., lines]) / np.abs(H_peer[..., lines])
    w, c = {k: v[0] for k, v in best.items()}, {k: v[1] for k, v in best.items()}
    print(f"records: {N_DOF} DOFs × {N_HIT} hits × (1 + {N_OUT}) channels × {N_T} samples; load average {os.getloadavg()[0]:.1f}")
    print(f"modalcorr estimate_frf, hit checks on (default): {w['ours']:.3f} s wall, {c['ours']:.3f} s CPU;"
          f" without checks {w['ours_nochecks']:.3f} s, {c['ours_nochecks']:.3f} s CPU (wrapping arrays in Hit objects {w['wrap']:.3f} s)")
    print(f"pyFRF {getattr(__import__('pyFRF'), '__version__', '?')} H1, no checks (its default): {w['peer']:.3f} s wall, {c['peer']:.3f} s CPU;"
          f" with is_data_ok: {w['peer_checks']:.3f} s, {c['peer_checks']:.3f} s CPU (it flags {flagged} of {N_DOF} DOFs; ours rejects none)")
    print(f"speedup, ours with checks against pyFRF without: {w['peer'] / w['ours']:.1f}× wall, {c['peer'] / c['ours']:.1f}× CPU")
    print(f"equal work: checks on both {w['peer_checks'] / w['ours']:.1f}× wall ({c['peer_checks'] / c['ours']:.1f}× CPU),"
          f" checks on neither {w['peer'] / w['ours_nochecks']:.1f}× wall ({c['peer'] / c['ours_nochecks']:.1f}× CPU)")
    print(f"max relative difference of the FRFs: {rel.max():.2e}")
    print(json.dumps({
        "ours_s": round(w["ours"], 4),
        "ours_cpu_s": round(c["ours"], 4),
        "ours_nochecks_s": round(w["ours_nochecks"], 4),
        "wrap_s": round(w["wrap"], 4),
        "peer_s": round(w["peer"], 4),
        "peer_cpu_s": round(c["peer"], 4),
        "peer_checks_s": round(w["peer_checks"], 4),
        "speedup": round(w["peer"] / w["ours"], 2),
        "speedup_cpu": round(c["peer"] / c["ours"], 2),
        "speedup_equal_checks": round(w["peer_checks"] / w["ours"], 2),
        "speedup_equal_nochecks": round(w["peer"] / w["ours_nochecks"], 2),
        "peer_checks_flagged_dofs": flagged,
        "max_rel_diff": float(f"{rel.max():.3e}"),
        "workers": args.workers,
        "load_average": round(os.getloadavg()[0], 2),
    }))


if __name__ == "__main__":
    main()
