"""Fit the default campaign's effects to Table 1's Exp. columns (issue 4, item 5).

The nominal model (``data/models/rollo.toml``, calibrated on Table 1's Num. column) stays fixed;
the campaign's effects make the "real" robot of the virtual lab test. This script searches their
values so that the truth model's modes, paired with Table 1 by description
(:func:`correlation.fe.reference.compare_table1`, the tests' pairing), approach Table 1's Exp.
frequencies (5 % for modes 2–10, 20 % for mode 1) and damping ratios (30 % relative), with the
left leg more flexible than the right and visibly complex modes.

Two stages, each a seeded derivative-free global search (CMA-ES, package ``cma`` from
``docs/requirements.txt``):

``--stage frequency``
    the stiffness and mass effects (``STRUCTURE``), on the undamped modes of the truth (about
    0.07 s per model). Cost in tolerance units ``r = ln(f/f_exp)/tol`` per Table 1 mode, through
    the loss ``ρ(r) = c² ln(1 + r²/c²)`` (``--loss-scale c``; quadratic inside ``c`` tolerances,
    logarithmic beyond, so one mode that no plausible effect can move does not drag all the others
    off; ``--loss-scale 0`` gives plain squares); ``MISSING`` per Table 1 mode without a truth
    mode of its description; a hinge that keeps the left leg at least 10 % softer than the right.
    Robustness: the cost is the worst of the point and two copies moved by ±1 % (``--robust``)
    along a fixed random sign pattern, so a result keeps its pairing nearby (mode descriptions
    flip at knife edges, ``docs/model.md``).
``--stage damping``
    the Rayleigh α, β and the localized damping (``DAMPING``), with the structure fixed
    (``--structure JSON``, the first stage's result), on the truth's complex modes
    (:func:`correlation.virtual.truth.truth_modes`, about 0.2 s). Cost ``Σ ((ζ/ζ_exp − 1)/0.3)²``
    over modes 2–10, plus a hinge asking for at least one mode with MPC < 0.85 at the hammer DOFs.

Nothing is written: the script prints the values to copy into ``data/campaigns/rollo_lab.toml``
and the per-mode comparison. Run (one core)::

    OMP_NUM_THREADS=1 python docs/calibrate_campaign.py --stage frequency --seed 1 --maxfev 3000
    OMP_NUM_THREADS=1 python docs/calibrate_campaign.py --stage damping --seed 2 --maxfev 1200 --structure '{…}'
    OMP_NUM_THREADS=1 python docs/calibrate_campaign.py --report --structure '{…}' --damping '{…}'
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import sys
import time
from dataclasses import dataclass
from types import SimpleNamespace
from typing import Any, Callable

import numpy as np

from correlation.fe.eigen import solve_modes
from correlation.fe.reference import compare_table1
from correlation.virtual.campaign import load_campaign
from correlation.virtual.effects import (
    AddedMass,
    LocalDamper,
    MassScale,
    RegionDamping,
    StiffnessScale,
    apply_effects,
)
from ema.complexity import mpc as mpc_of
from correlation.virtual.truth import truth_modes
from ema.resources import data_path

MISSING = 9.0    # a Table 1 mode with no truth mode of its description (3 tolerances squared)
COUNT = 36       # undamped modes solved in the frequency stage


@dataclass(frozen=True)
class Parameter:
    name: str
    low: float
    high: float
    log: bool
    start: float
    note: str


#: Stiffness effects: every one a named change of a named region. Earlier searches (same cost):
#: 13 parameters — the four module scales separately, rotational flexibility of the four hip and
#: knee joints, masses at the head and knees, mass scales of the feet, head and plates — met the
#: same three targets at cost 46.3 with the masses at their neutral bounds; five (these three and
#: the two hip joints, 500–1e5 N·m/rad) gave 47.8 with joints whose removal changed no mode by
#: more than 1 %. These three carry the fit.
STRUCTURE = (
    Parameter("k_lower", 0.5, 2.0, True, 1.8, "stiffness scale of lower_module_left and lower_module_right"),
    Parameter("k_upper", 0.5, 2.0, True, 1.1, "stiffness scale of upper_module_left and upper_module_right"),
    Parameter("k_left_leg", 0.5, 0.85, True, 0.75, "stiffness scale of left_leg (on top of the module scales)"),
)

#: Damping: distributed Rayleigh and localized (lossy left modules, the bands' losses at the
#: suspension point). (A first run also had dampers across the left upper and lower modules,
#: knee–hip and ankle–knee in x and z: the search set both below 0.002 N·s/m, i.e. useless.)
DAMPING = (
    Parameter("alpha", 0.0, 3.0, False, 0.65, "Rayleigh α (rad/s)"),
    Parameter("beta", 0.0, 2.0e-3, False, 7.9e-4, "Rayleigh β (s/rad)"),
    Parameter("beta_upper_left", 0.0, 0.02, False, 0.002, "region_damping β of upper_module_left (s/rad)"),
    Parameter("beta_lower_left", 0.0, 0.02, False, 0.002, "region_damping β of lower_module_left (s/rad)"),
    Parameter("c_bands", 0.0, 20.0, False, 10.0, "damper head_point → ground, x, y, z: the bands' losses (N·s/m)"),
)


def structure_effects(p: dict[str, float]) -> list[Any]:
    """The stiffness/joint effects of a parameter set (the campaign file's ``[[effects]]``)."""
    out: list[Any] = [
        StiffnessScale("lower_module_left", p["k_lower"]),
        StiffnessScale("lower_module_right", p["k_lower"]),
        StiffnessScale("upper_module_left", p["k_upper"]),
        StiffnessScale("upper_module_right", p["k_upper"]),
        StiffnessScale("left_leg", p["k_left_leg"]),
    ]
    return [e for e in out if not _neutral(e)]


def _neutral(e: Any) -> bool:
    """Effects at their 'absent' value are left out."""
    if isinstance(e, (StiffnessScale, MassScale)):
        return e.scale == 1.0
    if isinstance(e, AddedMass):
        return e.mass <= 0.0
    return False


def damping_effects(p: dict[str, float]) -> tuple[list[Any], tuple[float, float]]:
    out: list[Any] = [
        RegionDamping("upper_module_left", p["beta_upper_left"]),
        RegionDamping("lower_module_left", p["beta_lower_left"]),
        LocalDamper("head_point", p["c_bands"], (1, 2, 3)),
    ]
    out = [e for e in out if (e.beta if isinstance(e, RegionDamping) else e.value) > 0]
    return out, (p["alpha"], p["beta"])


def exp_table() -> list[dict[str, Any]]:
    """Table 1 (paper): mode, description, Exp. frequency (Hz) and damping ratio (1)."""
    with data_path("tables", "table1.csv").open() as fh:
        rows = list(csv.DictReader(line for line in fh if not line.startswith("#")))
    return [{"mode": int(r["mode"]), "description": r["description"], "f": float(r["exp_frequency_hz"]),
             "zeta": float(r["exp_damping_pct"]) / 100, "tol": 0.20 if r["mode"] == "1" else 0.05} for r in rows]


TABLE = exp_table()
CAMPAIGN = load_campaign()
SENSORS = [AddedMass((s.point,), s.mass) for s in CAMPAIGN.sensors if s.mass > 0]


def truth_of(structure: list[Any], damping: list[Any] = (), rayleigh: tuple[float, float] = (0.0, 0.0)):
    return apply_effects(CAMPAIGN.nominal, list(structure) + list(damping) + SENSORS, rayleigh=rayleigh)


def undamped_rows(structure: list[Any]):
    truth = truth_of(structure)
    modes = solve_modes(truth.assembly, count=COUNT, stiffness_scale=truth.stiffness_scale,
                        mass_scale=truth.mass_scale, describe=CAMPAIGN.nominal.describe)
    return compare_table1(modes)


def loss(r: float, c: float) -> float:
    return r * r if c <= 0 else c * c * math.log1p((r / c) ** 2)


def frequency_cost(p: dict[str, float], c: float) -> float:
    rows = undamped_rows(structure_effects(p))
    cost = 0.0
    for comp, t in zip(rows, TABLE):
        if not comp.paired:
            cost += MISSING
            continue
        cost += loss(math.log(comp.model_hz[0] / t["f"]) / t["tol"], c)
    # the left leg more flexible than the right (paper, Section 3.2): at least 10 % softer (the
    # bound of k_left_leg asks for 15 %)
    cost += (max(0.0, math.log(p["k_left_leg"]) + 0.1) / 0.05) ** 2
    return cost


def complex_rows(structure: list[Any], damping: list[Any], rayleigh: tuple[float, float]):
    """Table 1 beside the truth's complex modes: (comparison, ζ, MPC) per mode."""
    truth = truth_of(structure, damping, rayleigh)
    tm = truth_modes(truth, basis=CAMPAIGN.basis)
    cm = tm.modes
    mpc = mpc_of(cm.at(CAMPAIGN.hammer_dofs))
    view = SimpleNamespace(frequency=cm.frequency, descriptions=tm.descriptions, rigid=tm.rigid | (cm.poles.imag <= 0))
    out = []
    for comp in compare_table1(view):
        if comp.paired:
            i = int(np.argmin(np.abs(cm.frequency - comp.model_hz[0])))
            out.append((comp, float(cm.damping[i]), float(mpc[i])))
        else:
            out.append((comp, math.nan, math.nan))
    return out


def damping_cost(structure: list[Any], p: dict[str, float]) -> float:
    damping, rayleigh = damping_effects(p)
    rows = complex_rows(structure, damping, rayleigh)
    cost, mpcs = 0.0, []
    for (comp, zeta, mpc), t in zip(rows, TABLE):
        if not comp.paired:
            cost += MISSING
            continue
        if t["mode"] == 1:
            continue
        cost += ((zeta / t["zeta"] - 1.0) / 0.3) ** 2
        mpcs.append(mpc)
    cost += (max(0.0, min(mpcs, default=1.0) - 0.85) / 0.05) ** 2
    return cost


def search(params: tuple[Parameter, ...], cost_of: Callable[[dict[str, float]], float], *, start: dict[str, float],
           seed: int, maxfev: int, sigma: float, robust: float) -> tuple[dict[str, float], float, int, float]:
    """CMA-ES in normalised coordinates (log or linear between the bounds); the start counts."""
    import cma

    def value(q: Parameter, u: float) -> float:
        u = min(max(u, 0.0), 1.0)
        return q.low * (q.high / q.low) ** u if q.log else q.low + u * (q.high - q.low)

    def coordinate(q: Parameter, v: float) -> float:
        u = math.log(v / q.low) / math.log(q.high / q.low) if q.log else (v - q.low) / (q.high - q.low)
        return min(max(u, 0.0), 1.0)

    def params_of(u) -> dict[str, float]:
        return {q.name: value(q, float(x)) for q, x in zip(params, u)}

    signs = np.random.default_rng(seed).choice([-1.0, 1.0], size=len(params))
    state = {"n": 0, "best": math.inf, "p": None}

    def one(p: dict[str, float]) -> float:
        try:
            return cost_of(p)
        except Exception:  # a numerically impossible candidate
            return 1e6

    def cost(u) -> float:
        state["n"] += 1
        p = params_of(u)
        c = one(p)
        if robust:
            for s in (1.0, -1.0):
                c = max(c, one({k: v * (1.0 + s * robust * g) for (k, v), g in zip(p.items(), signs)}))
        if c < state["best"]:
            state["best"], state["p"] = c, p
        if state["n"] % 200 == 0:
            print(f"  {time.time() - t0:6.0f} s {state['n']:5d} candidates, best {state['best']:.4g}", file=sys.stderr, flush=True)
        return c

    t0 = time.time()
    u0 = np.array([coordinate(q, start.get(q.name, q.start)) for q in params])
    cost(u0)
    es = cma.CMAEvolutionStrategy(u0, sigma, {"bounds": [0.0, 1.0], "seed": seed, "maxfevals": maxfev, "verbose": -9, "tolfun": 1e-6})
    while not es.stop():
        pop = es.ask()
        es.tell(pop, [cost(u) for u in pop])
    return state["p"], state["best"], state["n"], time.time() - t0


def report(structure_p: dict[str, float], damping_p: dict[str, float] | None) -> None:
    structure = structure_effects(structure_p)
    print("structure: " + json.dumps({k: float(f"{v:.4g}") for k, v in structure_p.items()}))
    rows_u = undamped_rows(structure)
    if damping_p is None:
        damping, rayleigh = [], (0.0, 0.0)
    else:
        print("damping: " + json.dumps({k: float(f"{v:.4g}") for k, v in damping_p.items()}))
        damping, rayleigh = damping_effects(damping_p)
    rows_c = complex_rows(structure, damping, rayleigh)
    met_f = met_z = 0
    print("mode | truth f (Hz) | Exp f | Δf | truth ζ (%) | Exp ζ | Δζ | MPC | description")
    for cu, (cc, zeta, mpc), t in zip(rows_u, rows_c, TABLE):
        if not cc.paired:
            print(f"{t['mode']:2d} | – | {t['f']:.3f} | missing | | {100 * t['zeta']:.2f} | | | {t['description']}")
            continue
        f = cc.model_hz[0]
        df, dz = f / t["f"] - 1, zeta / t["zeta"] - 1
        ok_f, ok_z = abs(df) <= t["tol"], abs(dz) <= 0.3
        if t["mode"] > 1:
            met_f += ok_f
            met_z += ok_z
        print(f"{t['mode']:2d} | {f:7.3f} | {t['f']:7.3f} | {100 * df:+6.1f} %{'' if ok_f else ' ✗'} | {100 * zeta:5.2f} | "
              f"{100 * t['zeta']:5.2f} | {100 * dz:+6.1f} %{'' if ok_z else ' ✗'} | {mpc:.3f} | {t['description']} (undamped {cu.model_hz[0] if cu.paired else math.nan:.3f} Hz, rank {cc.rank[0]})")
    print(f"modes 2–10 met: frequency {met_f} of 9, damping {met_z} of 9")
    print("effects:")
    for e in structure + damping:
        print("  " + json.dumps({"type": e.type, **{k: v for k, v in e.__dict__.items() if k != "type"}}))
    print(f"  rayleigh alpha = {rayleigh[0]:.4g}, beta = {rayleigh[1]:.4g}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--stage", choices=("frequency", "damping"), default="frequency")
    parser.add_argument("--report", action="store_true", help="only evaluate and print --structure/--damping")
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--maxfev", type=int, default=3000, help="candidates (× 3 models with --robust)")
    parser.add_argument("--sigma", type=float, default=0.25, help="initial step in units of each bound range")
    parser.add_argument("--robust", type=float, default=0.01, help="relative size of the perturbed copies (0: the point alone)")
    parser.add_argument("--loss-scale", type=float, default=2.0, help="c of the loss ρ (tolerances); 0: squares")
    parser.add_argument("--structure", default="{}", help="JSON of structure parameters (start, or fixed in the damping stage)")
    parser.add_argument("--damping", default="{}", help="JSON of damping parameters (start)")
    args = parser.parse_args()
    sp_ = {**{q.name: q.start for q in STRUCTURE}, **json.loads(args.structure)}
    dp_ = {**{q.name: q.start for q in DAMPING}, **json.loads(args.damping)}
    if args.report:
        report(sp_, dp_ if args.damping != "{}" else None)
        return
    if args.stage == "frequency":
        p, c, n, dt = search(STRUCTURE, lambda p: frequency_cost(p, args.loss_scale), start=sp_, seed=args.seed,
                             maxfev=args.maxfev, sigma=args.sigma, robust=args.robust)
        print(f"frequency stage: {n} candidates ({3 if args.robust else 1} models each), {dt:.0f} s, seed {args.seed}, cost {c:.4g}")
        report(p, None)
    else:
        structure = structure_effects(sp_)
        p, c, n, dt = search(DAMPING, lambda p: damping_cost(structure, p), start=dp_, seed=args.seed,
                             maxfev=args.maxfev, sigma=args.sigma, robust=0.0)
        print(f"damping stage: {n} candidates, {dt:.0f} s, seed {args.seed}, cost {c:.4g}")
        report(sp_, p)


if __name__ == "__main__":
    main()
