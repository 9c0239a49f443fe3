"""Time the absorber study: the 100 × 100 objective map and the 20 s walking simulation.

Targets (issue 8): the map in under 2 s, the walk in under 1 s. The map is the scalar
Sherman–Morrison coupling evaluated on 100 × 100 (k_a, c_a) points × 400 frequency lines of the
band; the walk is the analytic modal superposition (R = 20 complex modes) of the 20 s mission
sampled every 2 ms, without and with the absorber. Setup (FE modes, contact calibration,
complex modes, mission calibration) is timed apart. Prints the figures and, as its last line,
one JSON object with ``map_s``, ``walk_s``, ``walk_absorber_s``, the setup times and where the
model stands against the paper (issue 17): ``head_mode_hz``, ``head_mode_zeta``, ``k_a``, ``c_a``,
``split_f_hz``, ``split_zeta``, ``table1_within_5pct`` (Table 1 Num. modes 2–10 within 5 %, of 9),
``a1_within_5pct`` (Table A1 Num. rows met with the robot's spring, of 4); the same under
``proposed`` for the calibration study's proposal (data/models/rollo_proposed.toml).

    python benchmarks/absorber.py [--repeat 5]
"""

from __future__ import annotations

import argparse
import json
import statistics
import time
from pathlib import Path

import numpy as np

from correlation.absorber.design import default_band, design_absorber, walking_study
from correlation.absorber.reference import declared_reference
from correlation.absorber.tmd import couple_absorber, den_hartog, head_transfer, objective_map
from correlation.absorber.walking import PiecewiseLinear, mission_forces, simulate
from correlation.fe.model import load_model
from correlation.fe.reference import compare_table1, compare_table_a1

PROPOSED = Path(__file__).resolve().parent.parent / "data" / "models" / "rollo_proposed.toml"


def paper_targets(overrides: dict[str, float] | None = None, study=None) -> dict:
    """The model (with ``overrides``) against the paper: head mode, design, Table 1 and A1 counts."""
    study = study or walking_study(load_model(config="walking", overrides=overrides))
    design = design_absorber(study)
    t1 = compare_table1(load_model(config="free", overrides=overrides).modes(36))
    a1 = compare_table_a1(load_model(config="spring-test", overrides=overrides).modes(10))
    return {
        "head_mode_hz": round(study.target.frequency, 4),
        "head_mode_zeta": round(study.target.zeta, 5),
        "k_a": round(design.absorber.stiffness, 3),
        "c_a": round(design.absorber.damping, 4),
        "split_f_hz": [round(abs(p) / (2 * np.pi), 4) for p in design.split],
        "split_zeta": [round(-p.real / abs(p), 4) for p in design.split],
        "table1_within_5pct": sum(c.paired and abs(c.errors[0]) <= 0.05 for c in t1[1:]),
        "a1_within_5pct": sum(c.met for c in a1),
    }


def _median(fn, repeat):
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times), out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=5)
    args = parser.parse_args()
    t0 = time.perf_counter()
    model = load_model(config="walking")
    study = walking_study(model)
    setup_study = time.perf_counter() - t0
    target = study.target
    m_a = 0.01 * study.reference_mass
    dh = den_hartog(m_a, target.modal_mass, target.frequency)
    band = default_band(target.frequency, declared_reference(model))
    transfer = head_transfer(study.system, np.linspace(*band, 400), wheels=study.walking.excitation_labels)
    k = dh.absorber.stiffness * np.geomspace(0.4, 2.5, 100)
    c = dh.absorber.damping * np.geomspace(0.1, 5.0, 100)
    map_s, omap = _median(lambda: objective_map(transfer, m_a, k, c), args.repeat)
    t0 = time.perf_counter()
    design = design_absorber(study)
    design_s = time.perf_counter() - t0
    t0 = time.perf_counter()
    forces = mission_forces(study.system, study.mission, feet=study.feet)
    mission_s = time.perf_counter() - t0
    walk_s, before = _median(lambda: simulate(study.system, forces, duration=20.0, dt=0.002), args.repeat)
    coupled = couple_absorber(study.system, design.absorber)
    F = PiecewiseLinear(forces.time, forces.values, coupled.inputs)
    walk_abs_s, after = _median(lambda: simulate(coupled, F, duration=20.0, dt=0.002), args.repeat)
    result = {
        "map_s": round(map_s, 4),
        "walk_s": round(walk_s, 4),
        "walk_absorber_s": round(walk_abs_s, 4),
        "map_points": int(omap.values.size),
        "map_lines": int(transfer.frequency.size),
        "walk_samples": int(before.time.size),
        "modes": int(study.modes.count),
        "setup_study_s": round(setup_study, 3),
        "design_s": round(design_s, 3),
        "mission_calibration_s": round(mission_s, 3),
        "repeat": args.repeat,
        **paper_targets(study=study),
    }
    if PROPOSED.exists():
        import tomllib

        result["proposed"] = paper_targets({k: float(v) for k, v in tomllib.loads(PROPOSED.read_text())["overrides"].items()})
    print(f"objective map {omap.values.shape[0]} × {omap.values.shape[1]} points × {transfer.frequency.size} lines: {map_s:.3f} s (target 2 s)")
    print(f"20 s walk, {before.time.size} samples, R = {study.modes.count} modes: {walk_s:.3f} s; with the absorber {walk_abs_s:.3f} s (target 1 s)")
    print(f"setup: study (FE modes, contact calibration, complex modes) {setup_study:.2f} s, design {design_s:.2f} s, mission calibration {mission_s:.2f} s")
    print(json.dumps(result))


if __name__ == "__main__":
    main()
