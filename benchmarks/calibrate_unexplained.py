"""Calibrate the "unexplained" thresholds of the diagnosis on what the *true* model class leaves.

Blind cases whose truth the library can express (null, one or two effects, a fault of the test
chain) are drawn from a calibration seed disjoint from the blind suite's evaluation seeds
(default 9001), simulated and identified exactly as ``modalcorr diagnose`` does; the true effects
(and the test fault) are then fitted with α, β from their true values (the true model class,
no selection), and the goodness-of-fit statistics of the diagnosis are measured on it: the
robust misfit per mode, per residual kind, and each sensor's median participation ratio. A
threshold is 1.2 × the largest value over the cases (as in issue 7's calibration): a correct
model is then called unexplained in none of them.

    python benchmarks/calibrate_unexplained.py [--n 32] [--seed 9001] [--campaign FILE]

Prints one line per case and, as its last line, one JSON object (``misfit_per_mode``,
``per_kind``, ``gain_abs_log``: each ``{"max", "q90", "median", "threshold"}``, ``n_cases``;
``few_modes_flagged``: the true models the few-mode test calls a gap as the diagnosis applies it,
``few_modes_flagged_all_modes``: on every paired mode — the level of ``stepwise.frequency_tail``
on true models; ``--n 48 --seed 21`` is calibration seed 21's 48 in-library cases).
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
import warnings
from pathlib import Path
from types import SimpleNamespace

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

KINDS = ("frequency", "damping", "shape", "participation")
#: The modes of the largest frequency residuals summed in ``frequency_top``.
TOP = 3


def true_fit(case, folder, gen):
    from correlation.compare.geometry import map_dofs
    from correlation.diagnose.diagnosis import LONE_DF, overlap_counts
    from correlation.diagnose.engine import Engine
    from correlation.diagnose.fit import fit_effects
    from correlation.diagnose.library import candidate_library
    from correlation.diagnose.residuals import pair_prediction
    from correlation.diagnose.testdata import default_band, identify_test, read_test_folder
    from ema import DOF

    tf = read_test_folder(folder)
    band = default_band(tf)
    ident = identify_test(tf.frf, band_hz=(0.0, band[1]))
    obs = ident.observations
    model = gen.nominal
    cands = candidate_library(model, references=obs.references, sensors=tf.sensors)
    axes = [DOF(d.node, a) for d in obs.references for a in (1, 2, 3)]
    dofs = list({(d.node, d.axis): d for d in reversed([*obs.dofs, *obs.references, *axes])}.values())[::-1]
    engine = Engine(model, cands, sensors=tf.sensors, mapping=map_dofs(dofs, model), test_dofs=obs.dofs, sensor_dofs=obs.references, band_hz=band)
    pred0 = engine.predict([], 0.5, 5e-4)
    pairs0 = pair_prediction(obs, pred0, max_df=LONE_DF)
    obs = obs.with_overlap(overlap_counts(obs, pred0, pairs0)).select([i for i in range(obs.n_modes) if i in pairs0])
    truth, values = [], []
    for e in case.effects:
        c = next(c for c in cands if c.type == e["type"] and c.target == e["target"])
        truth.append(c)
        values.append(float(e["value"]))
    if case.fault is not None:
        f = case.fault
        if f["type"] == "sensor_mass":
            c = next(c for c in cands if c.type == "sensor_mass" and c.target == f["point"])
        else:
            c = next(c for c in cands if c.type == f["type"] and (f.get("sensor") is None or c.sensor == int(f["sensor"])))
        truth.append(c)
        values.append(float(f["value"]))
    alpha, beta = case.rayleigh
    return obs, fit_effects(engine, obs, truth, start=values, alpha=alpha, beta=beta, schedule=(1.0,))


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=32)
    ap.add_argument("--seed", type=int, default=9001)
    ap.add_argument("--campaign", type=Path, default=None)
    args = ap.parse_args(argv)
    from correlation.diagnose.blind import generator, simulate_case
    from correlation.diagnose.localize import channel_gains
    from correlation.diagnose.stepwise import SelectionSettings, frequency_tail, goodness_of_fit
    from ema.threads import serial_blas

    warnings.simplefilter("ignore")
    gen = generator(args.campaign)
    t0 = time.perf_counter()
    rows = []
    with tempfile.TemporaryDirectory(prefix="calibrate-") as work, serial_blas():
        k = 0
        while len(rows) < args.n:
            case = gen.draw_case(args.seed, k)
            k += 1
            if case.kind == "out_of_library":
                continue
            folder = simulate_case(case, Path(work) / case.name)
            obs, fit = true_fit(case, folder, gen)
            vec = fit.residuals.vector.reshape(-1, 4)
            n = max(vec.shape[0], 1)
            gains = [abs(g["log_gain"]) for g in channel_gains(obs, fit) if g["log_gain"] is not None]
            # the few modes a gap may sit on: the sum of the TOP largest squared frequency
            # pseudo-residuals of the paired modes (an unpaired one is charged a constant)
            paired = ~np.isnan(fit.residuals.raw).any(axis=1)
            top = np.sort(vec[paired, 0] ** 2)[::-1][:TOP]
            # the few-mode test as the diagnosis applies it, and on every paired mode
            tail = goodness_of_fit(obs, fit, SelectionSettings())["frequency_tail"]["p"]
            tail_all = frequency_tail(fit.residuals, obs.noise.nu)["p"]
            row = {"case": case.name, "kind": case.kind, "misfit_per_mode": float(np.sum(vec**2) / n), "tail_p": tail, "tail_p_all": tail_all,
                   "per_kind": [float(np.sum(vec[:, j] ** 2) / n) for j in range(4)], "gain_abs_log": max(gains) if gains else 0.0,
                   "frequency_top": float(np.sum(top)), "worst_mode": float(np.max(np.sum(vec**2, axis=1)))}
            rows.append(row)
            print(f"{case.name} {case.kind:<11} misfit/mode {row['misfit_per_mode']:6.2f}  per kind " + " ".join(f"{x:5.2f}" for x in row["per_kind"])
                  + f"  |log gain| max {row['gain_abs_log']:.3f}  frequency top {TOP} {row['frequency_top']:6.2f}  worst mode {row['worst_mode']:6.2f}"
                  + f"  few-mode P {tail:.2g} (all modes {tail_all:.2g})", flush=True)

    def stats(x):
        x = np.asarray(x, dtype=float)
        return {"max": float(x.max()), "q90": float(np.quantile(x, 0.9)), "median": float(np.median(x)), "threshold": float(1.2 * x.max())}

    out = {"misfit_per_mode": stats([r["misfit_per_mode"] for r in rows]),
           "per_kind": {k: stats([r["per_kind"][j] for r in rows]) for j, k in enumerate(KINDS)},
           "gain_abs_log": stats([r["gain_abs_log"] for r in rows]), "frequency_top": stats([r["frequency_top"] for r in rows]),
           "worst_mode": stats([r["worst_mode"] for r in rows]), "n_cases": len(rows),
           "few_modes_flagged": sum(r["tail_p"] < SelectionSettings().few_modes_alpha for r in rows),
           "few_modes_flagged_all_modes": sum(r["tail_p_all"] < SelectionSettings().few_modes_alpha for r in rows), "seed": args.seed, "total_s": time.perf_counter() - t0}
    print(json.dumps(out))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
