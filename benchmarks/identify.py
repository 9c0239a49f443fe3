"""PolyMAX (modalcorr) beside sdypy-EMA's LSCF on the same 138 FRFs, and how ours scales.

Data (``--data``): by default the default campaign of the virtual test
(``data/campaigns/rollo_lab.toml``: Rollo, 3 accelerometer channels × 46 hammer DOFs = the
paper's 138 FRFs, H1 of 5 hits with the lab's force and exponential windows), simulated on
the spot; its truth file scores the result (the structural, oscillatory modes in 0–40 Hz; the
suspension modes on the bands and overdamped real poles are left out). ``--data synthetic``: 10 modes at Table 1's
experimental frequencies and damping with random shapes, 1 % additive noise
(``ema.testing``). Bands 0–40 Hz and 0–200 Hz at 0.25 Hz. Modes below 1 Hz are printed but
not scored (the campaign's lowest mode among the suspension modes; Table 1's 0.49 Hz mode
with ζ = 55 %): ours reports them as low-confidence or not at all.

Both tools compute the poles of every model order up to ``--max-order`` (100) on the same
lines: the band starts at the first line above 0 Hz (0.25 Hz), as sdypy's documentation sets
it up (``lower=50, upper=10000`` in its examples; its LSCF is about 20× slower with the 0 Hz
line inside the band). Each tool's "order" is its own: sdypy's ``pol_order_high=N`` fits scalar
polynomials of degree 2…2N (common denominator over all 138 FRFs, 2N poles at the top), ours
fits matrix polynomials of degree 1…N with the 3 accelerometers as references (3N poles at the
top). The peer runs twice, at equal order (N = max order) and at an equal number of poles at
the top (N = 1.5 × max order: 2N = 3 × max order), and both speedups are printed. Ours selects
the modes automatically (``select_poles``); the peer is given its best case: for each true
mode, the median over its top 10 orders of the pole nearest to the true pole (an oracle
pick; sdypy's own ``select_closest_poles`` returns no stable pole on these sets). Times are
of the pole estimation over all orders (ours: ``estimate_poles``; peer: ``Model.get_poles``),
best of ``--repeat`` for ours, one run for the peer, both with one BLAS thread (ours always
runs its solves single-threaded; on a shared 2-core machine threaded OpenBLAS slows both by
up to 10× and makes the figures noise). A noise-free two-mode check shows that the peer's
errors are not noise. The scaling runs use synthetic sets (up to 1380 FRFs).

Run in the benchmarks' environment (see README.md)::

    python benchmarks/identify.py            # full run, several minutes (the peer is slow)
    python benchmarks/identify.py --quick    # smaller orders, for a smoke test
"""

from __future__ import annotations

import argparse
import json
import time
import warnings

import numpy as np

from ema.identify import estimate_poles, select_poles
from ema.testing import roving_hammer_frf, table1_modal_model


def make_set(f_max: float, *, n_hammer: int = 46, step: float = 0.25, noise: float = 0.01, seed: int = 1):
    model, hammer, _ = table1_modal_model(n_hammer=n_hammer, seed=0)
    frf = roving_hammer_frf(model, np.arange(0.0, f_max + 1e-9, step), hammer_dofs=hammer, noise=noise, seed=seed)
    return model, frf


def lowest_line(frf) -> float:
    """The first spectral line above 0 Hz: where the band starts for both tools."""
    return float(frf.frequency[frf.frequency > 0][0])


def run_ours(frf, max_order: int, repeat: int):
    best = np.inf
    band = (lowest_line(frf), float(frf.frequency[-1]))
    for _ in range(repeat):
        t0 = time.perf_counter()
        st = estimate_poles(frf, max_order=max_order, band=band)
        best = min(best, time.perf_counter() - t0)
    t0 = time.perf_counter()
    sel = select_poles(st)
    t_sel = time.perf_counter() - t0
    return best, t_sel, st, sel


def run_peer(frf, max_order: int, true_f: np.ndarray, true_z: np.ndarray):
    from sdypy import EMA

    from threadpoolctl import threadpool_limits

    H = frf.data.reshape(-1, frf.frequency.size)  # 138 FRFs as rows
    with warnings.catch_warnings(), threadpool_limits(limits=1, user_api="blas"):
        warnings.simplefilter("ignore")
        peer = EMA.Model(frf=H, freq=frf.frequency, lower=lowest_line(frf), upper=float(frf.frequency[-1]),
                         pol_order_high=max_order, frf_form="accelerance")
        t0 = time.perf_counter()
        peer.get_poles(method="lscf", show_progress=False)
        t = time.perf_counter() - t0
    # sdypy's poles come out as conjugates in its z-convention; its own pole_freq (signed
    # |λ|/2π) and pole_xi give natural frequency and damping: physical where 0 < ζ < 1.
    f, z = oracle_pick(peer.pole_freq[-10:], peer.pole_xi[-10:], true_f, true_z)
    return t, f, z


def oracle_pick(freq_per_order, damp_per_order, true_f: np.ndarray, true_z: np.ndarray):
    """For each true mode, the physical pole nearest to the true pole (complex plane,
    relative to |λ|) at each of the given orders; the median frequency and damping.

    The most favourable pick a peer can get: it uses the answer. (sdypy's own
    ``select_closest_poles`` returns no stable pole on this set, all zeros, and its other
    selection is interactive.)"""
    f_out, z_out = [], []
    for f0, z0 in zip(true_f, true_z):
        lam0 = complex(-z0, np.sqrt(1 - z0**2)) * f0
        fs, zs = [], []
        for fr, xi in zip(freq_per_order, damp_per_order):
            fr, xi = np.abs(np.asarray(fr, dtype=float)), np.asarray(xi, dtype=float)
            ok = (xi > 0) & (xi < 1) & np.isfinite(fr)
            if not ok.any():
                continue
            fr, xi = fr[ok], xi[ok]
            lam = (-xi + 1j * np.sqrt(1 - xi**2)) * fr
            j = int(np.argmin(np.abs(lam - lam0)))
            fs.append(fr[j])
            zs.append(xi[j])
        f_out.append(np.median(fs) if fs else np.nan)
        z_out.append(np.median(zs) if zs else np.nan)
    return np.array(f_out), np.array(z_out)


def errors(freq: np.ndarray, damp: np.ndarray, true_f: np.ndarray, true_z: np.ndarray):
    """Per true mode: the nearest found mode's relative errors (nan if nothing within 10 %)."""
    ef = np.full(true_f.size, np.nan)
    ez = np.full(true_f.size, np.nan)
    for k, (f, z) in enumerate(zip(true_f, true_z)):
        if freq.size == 0:
            continue
        j = int(np.argmin(np.abs(freq - f)))
        if abs(freq[j] / f - 1) < 0.1:
            ef[k] = freq[j] / f - 1
            ez[k] = damp[j] / z - 1
    return ef, ez


def campaign_set():
    """The default campaign (data/campaigns/rollo_lab.toml) simulated, H1 with the lab's
    windows: the 138 FRFs to 2048 Hz and the truth's structural modes in 0–40 Hz."""
    import tempfile
    from pathlib import Path

    from correlation.diagnose.testdata import read_test_folder
    from correlation.virtual.campaign import load_campaign
    from correlation.virtual.simulate import simulate_campaign, structural_modes, truth_path_for

    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp) / "rollo_lab"
        simulate_campaign(load_campaign(), folder, progress=False)
        frf = read_test_folder(folder).frf  # H1 with the lab's windows (setup.json)
        modes = structural_modes(json.loads(truth_path_for(folder).read_text()))
    return frf, np.array([m["frequency_hz"] for m in modes]), np.array([m["damping_ratio"] for m in modes])


def compare(frf_all, tf: np.ndarray, tz: np.ndarray, f_max: float, max_order: int, repeat: int, with_peer: bool) -> dict:
    frf = frf_all.select(band=(0.0, f_max))
    t_ours, t_sel, st, sel = run_ours(frf, max_order, repeat)
    of, oz = errors(sel.frequency, sel.damping, tf, tz)
    scored = tf > 1.0  # modes below 1 Hz are printed, not scored (see the docstring)

    def worst(e):
        """Largest |error| (%) over the scored modes that were found (``*_found`` counts them)."""
        e = e[scored]
        e = e[np.isfinite(e)]
        return float(100 * np.max(np.abs(e))) if e.size else None

    out = {
        "band_hz": [0.0, f_max],
        "n_frf": int(np.prod(frf.shape[:2])),
        "n_lines": int(frf.frequency.size),
        "ours_s": t_ours,
        "ours_selection_s": t_sel,
        "ours_n_modes": int(sel.n_modes),
        "ours_found": int(np.isfinite(of[scored]).sum()),
        "n_scored": int(scored.sum()),
        "ours_low_confidence_hz": [round(float(f), 4) for f in sel.frequency[sel.low_confidence]],
        "ours_max_freq_err_pct": worst(of),
        "ours_max_damp_err_pct": worst(oz),
    }
    print(f"\n== band 0–{f_max:g} Hz: {out['n_frf']} FRFs × {out['n_lines']} lines, orders 1…{max_order} ==")
    print(f"ours (modalcorr estimate_poles): {t_ours:.3f} s  (+ automatic selection {t_sel:.3f} s), {sel.n_modes} modes")
    if with_peer:
        t_peer, pf, pz = run_peer(frf, max_order, tf, tz)
        n_equal = (3 * max_order + 1) // 2  # sdypy's 2N poles at the top = our 3 × max_order
        t_peer_poles, _, _ = run_peer(frf, n_equal, tf, tz)
        ef, ez = errors(pf, pz, tf, tz)
        out.update(
            peer_s=t_peer,
            speedup=t_peer / t_ours,
            peer_equal_poles_order=n_equal,
            peer_equal_poles_s=t_peer_poles,
            speedup_equal_poles=t_peer_poles / t_ours,
            peer_found=int(np.isfinite(ef[scored]).sum()),
            peer_max_freq_err_pct=worst(ef),
            peer_max_damp_err_pct=worst(ez),
        )
        print(f"peer (sdypy-EMA lscf), equal order N = {max_order} ({2 * max_order} poles): {t_peer:.3f} s   → speedup {t_peer / t_ours:.1f}×")
        print(f"peer, equal poles N = {n_equal} ({2 * n_equal} poles, ours {3 * max_order}): {t_peer_poles:.3f} s   → speedup {t_peer_poles / t_ours:.1f}×")
    print(f"{'mode':>4} {'true f':>8} {'true ζ%':>8} | {'ours Δf%':>9} {'ours Δζ%':>9}" + (f" | {'peer Δf%':>9} {'peer Δζ%':>9}" if with_peer else ""))
    for k in range(tf.size):
        line = f"{k + 1:>4} {tf[k]:>8.3f} {100 * tz[k]:>8.2f} | {100 * of[k]:>+9.4f} {100 * oz[k]:>+9.2f}"
        if with_peer:
            line += f" | {100 * ef[k]:>+9.4f} {100 * ez[k]:>+9.2f}"
        print(line + ("" if scored[k] else "   (not scored)"))
    return out


def sanity(with_peer: bool) -> dict:
    """Noise-free two-mode set (8 Hz 1 %, 19 Hz 2 %; 3 DOFs, one reference): pole errors of
    the peer's LSCF (pol_order_high=10) and ours (max_order=20, same number of poles) in
    receptance and inertance, 0–30 Hz at 0.1 Hz. Shows what the peer's errors above are
    made of: they are there without noise."""
    from ema.testing import make_frf, random_modal_model

    truth = random_modal_model([8.0, 19.0], [0.01, 0.02], dofs=["1+Z", "2+Z", "3+Z"], references=["1+Z"], seed=0)
    out: dict = {}
    print("\n== noise-free sanity check: 2 modes, 3 FRFs, 0–30 Hz ==")
    for quantity in ("receptance", "inertance"):
        frf = make_frf(truth, np.arange(0.0, 30.0 + 1e-9, 0.1), quantity=quantity)
        st = estimate_poles(frf, max_order=20, reference="inputs")
        top = st.poles[st.order == 20]
        ours = [float(np.min(np.abs(top - lam)) / abs(lam)) for lam in truth.poles]
        line = f"  {quantity:>10}: ours max |Δλ|/|λ| = {max(ours):.1e}"
        out[f"ours_{quantity}_max_rel_pole_err"] = max(ours)
        if with_peer:
            import warnings as _w

            from sdypy import EMA

            with _w.catch_warnings():
                _w.simplefilter("ignore")
                peer = EMA.Model(frf=frf.data.reshape(-1, frf.frequency.size), freq=frf.frequency, lower=lowest_line(frf),
                                 upper=float(frf.frequency[-1]), pol_order_high=10, frf_form="accelerance")
                peer.get_poles(method="lscf", show_progress=False)
            fr, xi = np.abs(np.asarray(peer.pole_freq[-1])), np.asarray(peer.pole_xi[-1])
            ok = (xi > 0) & (xi < 1)
            lam = (-xi[ok] + 1j * np.sqrt(1 - xi[ok] ** 2)) * 2 * np.pi * fr[ok]
            theirs = [float(np.min(np.abs(lam - l)) / abs(l)) for l in truth.poles]
            out[f"peer_{quantity}_max_rel_pole_err"] = max(theirs)
            line += f", peer {max(theirs):.1e}"
        print(line)
    return out


def scaling(max_order: int, repeat: int) -> dict:
    """Our time against the number of FRFs (at 161 lines) and of lines (at 138 FRFs)."""
    res: dict = {"frf_counts": [], "frf_total_s": [], "frf_assembly_s": [], "line_counts": [], "line_total_s": [], "line_assembly_s": []}
    print(f"\n== scaling of ours, orders 1…{max_order} ==")
    for n_hammer in (46, 138, 276, 460):
        _, frf = make_set(40.0, n_hammer=n_hammer)
        best = (np.inf, np.inf)
        for _ in range(repeat):
            st = estimate_poles(frf, max_order=max_order)
            best = min(best, (st.metadata["total_s"], st.metadata["assembly_s"]))
        res["frf_counts"].append(3 * n_hammer)
        res["frf_total_s"].append(best[0])
        res["frf_assembly_s"].append(best[1])
        print(f"  {3 * n_hammer:>5} FRFs × 161 lines: total {best[0]:.3f} s, normal-equation assembly {best[1]:.3f} s")
    for f_max in (40.0, 100.0, 200.0, 400.0):
        _, frf = make_set(f_max)
        best = (np.inf, np.inf)
        for _ in range(repeat):
            st = estimate_poles(frf, max_order=max_order)
            best = min(best, (st.metadata["total_s"], st.metadata["assembly_s"]))
        res["line_counts"].append(int(frf.frequency.size))
        res["line_total_s"].append(best[0])
        res["line_assembly_s"].append(best[1])
        print(f"  138 FRFs × {frf.frequency.size:>5} lines: total {best[0]:.3f} s, assembly {best[1]:.3f} s")

    def slope(x, y):
        return float(np.polyfit(np.log(x), np.log(y), 1)[0])

    res["frf_total_exponent"] = slope(res["frf_counts"], res["frf_total_s"])
    res["frf_assembly_exponent"] = slope(res["frf_counts"], res["frf_assembly_s"])
    res["line_total_exponent"] = slope(res["line_counts"], res["line_total_s"])
    res["line_assembly_exponent"] = slope(res["line_counts"], res["line_assembly_s"])
    print(
        f"  log-log slopes: FRFs {res['frf_total_exponent']:.2f} (assembly {res['frf_assembly_exponent']:.2f}), "
        f"lines {res['line_total_exponent']:.2f} (assembly {res['line_assembly_exponent']:.2f}); 1 = linear"
    )
    return res


def time_mlmm(frf, repeat: int) -> dict:
    """MLMM (``refine_model``) on the identification of ``modalcorr run`` (0–50 Hz, PolyMAX to
    order 80, automatic selection, LSFD), best of ``repeat``; and the start's time."""
    from ema.identify import fit_shapes, refine_model

    t0 = time.perf_counter()
    sel = select_poles(estimate_poles(frf, max_order=80, band=(0.0, 50.0)))
    start = fit_shapes(frf, sel).model
    t_start = time.perf_counter() - t0
    best = np.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        ref = refine_model(frf, start)
        best = min(best, time.perf_counter() - t0)
    print(f"\n== MLMM on 0–50 Hz, {start.n_modes} modes ==")
    print(f"PolyMAX + selection + LSFD {t_start:.3f} s; MLMM (refine_model) {best:.3f} s, "
          f"{len(ref.metadata['held_modes'])} of {start.n_modes} modes held, {ref.iterations} iterations")
    return {"start_s": t_start, "mlmm_s": best, "n_modes": start.n_modes, "held": len(ref.metadata["held_modes"])}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--max-order", type=int, default=100)
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--quick", action="store_true", help="orders up to 20, no 0–200 Hz peer run")
    parser.add_argument("--no-peer", action="store_true", help="skip sdypy-EMA")
    parser.add_argument("--data", choices=("campaign", "synthetic"), default="campaign",
                        help="the simulated default campaign (default) or synthetic Table 1 modes")
    args = parser.parse_args()
    max_order = 20 if args.quick else args.max_order
    with_peer = not args.no_peer
    if with_peer:
        try:
            import sdypy.EMA  # noqa: F401
        except ImportError:
            print("sdypy-EMA is not installed here (see benchmarks/README.md); running ours only")
            with_peer = False
    if args.data == "campaign":
        frf_all, tf, tz = campaign_set()
        print(f"data: the default campaign, simulated: {frf_all}; {tf.size} structural modes in 0–40 Hz")
    else:
        model, frf_all = make_set(200.0)
        order = np.argsort(model.frequency)
        tf, tz = model.frequency[order], model.damping[order]
        print(f"data: synthetic, Table 1's frequencies and damping: {frf_all}")
    results = {"max_order": max_order, "data": args.data, "bands": []}
    for f_max in (40.0, 200.0):
        results["bands"].append(compare(frf_all, tf, tz, f_max, max_order, args.repeat, with_peer and not (args.quick and f_max > 40)))
    results["sanity"] = sanity(with_peer)
    results["mlmm"] = time_mlmm(frf_all, 1 if args.quick else args.repeat)
    results["scaling"] = scaling(max_order, 1 if args.quick else args.repeat)
    first = results["bands"][0]
    summary = {
        "max_order": max_order,
        "data": args.data,
        "ours_found": first["ours_found"],
        "peer_found": first.get("peer_found"),
        "n_scored_modes": first["n_scored"],
        "ours_s": first["ours_s"],
        "peer_s": first.get("peer_s"),
        "speedup": first.get("speedup"),
        "peer_equal_poles_s": first.get("peer_equal_poles_s"),
        "speedup_equal_poles": first.get("speedup_equal_poles"),
        "ours_max_freq_err_pct": first["ours_max_freq_err_pct"],
        "peer_max_freq_err_pct": first.get("peer_max_freq_err_pct"),
        "ours_max_damp_err_pct": first["ours_max_damp_err_pct"],
        "peer_max_damp_err_pct": first.get("peer_max_damp_err_pct"),
        "mlmm_s": results["mlmm"]["mlmm_s"],
        "mlmm_start_s": results["mlmm"]["start_s"],
        "band_200hz": {k: v for k, v in results["bands"][1].items() if k.endswith(("_s", "_pct", "speedup", "n_modes", "n_lines", "_found"))},
        "noise_free_check": results["sanity"],
        "scaling_frf_counts": results["scaling"]["frf_counts"],
        "scaling_frf_s": results["scaling"]["frf_total_s"],
        "scaling_frf_exponent": results["scaling"]["frf_total_exponent"],
        "scaling_frf_assembly_exponent": results["scaling"]["frf_assembly_exponent"],
        "scaling_line_counts": results["scaling"]["line_counts"],
        "scaling_line_s": results["scaling"]["line_total_s"],
        "scaling_line_exponent": results["scaling"]["line_total_exponent"],
        "scaling_line_assembly_exponent": results["scaling"]["line_assembly_exponent"],
    }
    print(json.dumps(summary))


if __name__ == "__main__":
    main()
