"""Run a campaign: build the truth, simulate every hit, write what an acquisition system writes.

The output folder holds the test files only, as a lab would hand them over: one UFF 58 (58b
by default) file per hit with the force and response channels, the test geometry (UFF 15/82),
and ``setup.json`` (channels, sampling, the processing settings the lab used). The truth —
effects, their values, the truth model's modes — goes to a separate file beside the folder
(``<folder>.truth.json``); nothing downstream of the import reads it.
"""

from __future__ import annotations

import json
import time
from dataclasses import dataclass
from datetime import datetime
from pathlib import Path
from typing import Any

import numpy as np

from ema import DOF, Hit, InputError
from ema.geometry import Geometry
from ema.io.csv import write_time_csv
from ema.io.uff import write_geometry, write_time

from .acquisition import Impact, channel_poles_and_residues, simulate_hit, structure_exponentials
from .campaign import Campaign
from .effects import AddedMass, apply_effects
from ema.complexity import mpc

from .truth import TruthModes, truth_modes

__all__ = ["SimulationResult", "simulate_campaign", "structural_modes", "truth_path_for"]

# The UFF header date of every simulated file: fixed, so the same seed gives the same bytes.
_WRITTEN = datetime(2021, 3, 25, 12, 0, 0)


@dataclass(frozen=True)
class SimulationResult:
    folder: Path
    truth: Path
    files: tuple[Path, ...]
    simulate_s: float
    write_s: float
    truth_s: float


def truth_path_for(folder: str | Path) -> Path:
    """Where the truth of a simulated test folder is written (beside it, never inside)."""
    folder = Path(folder)
    return folder.parent / f"{folder.name}.truth.json"


def structural_modes(truth: dict[str, Any]) -> list[dict[str, Any]]:
    """The truth's modes an identification is scored on: structural (not the suspension's
    ``rigid`` modes), oscillatory (not the overdamped real poles, ζ = 1) and in its ``band_hz``."""
    lo, hi = truth["band_hz"]
    return [m for m in truth["modes"] if not m["rigid"] and m["damping_ratio"] < 1.0 and lo <= m["frequency_hz"] <= hi]


def _file_name(dof: DOF, hit: int) -> str:
    return f"{dof.node}{dof.label[len(str(dof.node)):]}_{hit}"


def _impacts(campaign: Campaign, rng: np.random.Generator) -> list[Impact]:
    exc, acq = campaign.excitation, campaign.acquisition
    jitter = rng.uniform(0.0, 1.0) / acq.sampling_rate  # the trigger falls between samples
    width = exc.pulse_width * max(0.3, 1 + exc.pulse_width_spread * rng.standard_normal())
    amplitude = exc.force * max(0.2, 1 + exc.force_spread * rng.standard_normal())
    return [Impact(acq.pretrigger + jitter, width, amplitude)]


def _with_fault(campaign: Campaign, dof: DOF, hit: int, impacts: list[Impact]) -> tuple[list[Impact], dict[str, Any] | None]:
    for fault in campaign.faults:
        if fault.dof == dof and fault.hit == hit:
            if fault.type == "double_hit":
                first = impacts[0]
                return impacts + [Impact(first.start + fault.delay, first.width, fault.ratio * first.amplitude)], None
            return impacts, {"channel": fault.channel, "ratio": fault.ratio}
    return impacts, None


def _clipped(hit: Hit, spec: dict[str, Any], outputs: tuple[DOF, ...]) -> Hit:
    """The hit with one channel held at an input range of ``ratio`` × its peak (an overload)."""
    if spec["channel"] in ("", "force"):
        rail = spec["ratio"] * np.abs(hit.force).max()
        return Hit(hit.sampling_rate, hit.input, np.clip(hit.force, -rail, rail), hit.outputs, hit.response, hit.response_unit, hit.pretrigger, hit.source)
    target = DOF.parse(spec["channel"])
    k = [d.positive() for d in outputs].index(target.positive())
    response = hit.response.copy()
    rail = spec["ratio"] * np.abs(response[k]).max()
    response[k] = np.clip(response[k], -rail, rail)
    return Hit(hit.sampling_rate, hit.input, hit.force, hit.outputs, response, hit.response_unit, hit.pretrigger, hit.source)


def _sensor_rows(campaign: Campaign, outputs: tuple[DOF, ...], sensor: int) -> list[int]:
    node = campaign.sensors[sensor].node
    return [k for k, d in enumerate(outputs) if d.node == node]


def _physical_outputs(campaign: Campaign, outputs: tuple[DOF, ...]) -> tuple[DOF, ...]:
    """The DOFs the channels really record: a sensor mounted turned (``sensor_axis``) records
    another axis under its declared channel's name (with every axis recorded, the two swap)."""
    physical = list(outputs)
    for fault in campaign.chain_faults:
        if fault.type != "sensor_axis":
            continue
        s = campaign.sensors[fault.sensor]  # type: ignore[index]
        for k, d in enumerate(outputs):
            if d.node == s.node and d.axis == s.axis:
                physical[k] = DOF(s.node, fault.axis)
            elif d.node == s.node and d.axis == fault.axis:
                physical[k] = DOF(s.node, s.axis)
    return tuple(physical)


def _recorded(campaign: Campaign, hit: Hit, declared: tuple[DOF, ...]) -> Hit:
    """The hit as the faulty chain records it: hammer calibration on the force, gains and
    signs on the sensors' channels, the channels named as declared."""
    force = hit.force
    response = hit.response
    for fault in campaign.chain_faults:
        if fault.type == "hammer_calibration":
            force = force * fault.factor
        elif fault.type in ("sensor_gain", "sensor_sign"):
            response = response.copy()
            rows = _sensor_rows(campaign, declared, fault.sensor)  # type: ignore[arg-type]
            response[rows] *= fault.factor if fault.type == "sensor_gain" else -1.0
    return Hit(hit.sampling_rate, hit.input, force, declared, response, hit.response_unit, hit.pretrigger, hit.source)


def _geometry(campaign: Campaign) -> Geometry:
    """The test wireframe: sensor and hammer points, joined leg by leg and along the top beam."""
    model = campaign.nominal
    nodes: dict[int, np.ndarray] = {}
    for name in [s.point for s in campaign.sensors] + [h.point for h in campaign.hammer]:
        p = model.points[name]
        nodes[p.node] = np.asarray(p.coords)
    lines = []
    for line in campaign.lines:
        lines.append(tuple(model.points[name].node for name in line))
        for name in line:
            p = model.points[name]
            nodes.setdefault(p.node, np.asarray(p.coords))
    ids = np.array(sorted(nodes))
    return Geometry(ids, np.array([nodes[i] for i in ids]), tuple(lines), metadata={"campaign": campaign.name})


def _truth_document(campaign: Campaign, effects: list[Any], modes: TruthModes, hammer_dofs: tuple[DOF, ...]) -> dict[str, Any]:
    lo, hi = campaign.band
    cm = modes.modes
    keep = [i for i, f in enumerate(cm.frequency) if lo <= f <= hi]
    shapes = cm.at(hammer_dofs)
    mpcs = np.atleast_1d(mpc(shapes))
    return {
        "campaign": campaign.name,
        "campaign_file": campaign.file,
        "seed": campaign.seed,
        "model_file": campaign.model_file,
        "config": campaign.config,
        "rayleigh": {"alpha": campaign.rayleigh[0], "beta": campaign.rayleigh[1]},
        "effects": [{"type": e.type, "region": getattr(e, "region", ""), **{k: v for k, v in e.__dict__.items() if k != "type"}} for e in effects],
        "chain_faults": [dict(f.__dict__, sensor_name=None if f.sensor is None else campaign.sensors[f.sensor].name) for f in campaign.chain_faults],
        "band_hz": list(campaign.band),
        "modes": [
            {
                "frequency_hz": float(cm.frequency[i]),
                "damped_frequency_hz": float(cm.poles[i].imag / (2 * np.pi)),
                "damping_ratio": float(cm.damping[i]),
                "mpc": float(mpcs[i]),
                "description": modes.descriptions[i],
                "rigid": bool(modes.rigid[i]),
                "pole": [float(cm.poles[i].real), float(cm.poles[i].imag)],
                "shape": {"dofs": [str(d) for d in hammer_dofs], "real": shapes[:, i].real.tolist(), "imag": shapes[:, i].imag.tolist()},
            }
            for i in keep
        ],
        "basis": {"count": int(modes.basis.count), "highest_hz": float(modes.basis.frequency[-1])},
    }


def simulate_campaign(campaign: Campaign, folder: str | Path, *, fmt: str = "uff", progress: bool = True) -> SimulationResult:
    """Simulate the campaign's hammer test into ``folder`` and write its truth beside it.

    ``fmt`` is ``"uff"`` (UFF 58/58b per hit, the default) or ``"csv"`` (one CSV per hit).
    """
    if fmt not in ("uff", "csv"):
        raise InputError(f"format must be 'uff' or 'csv'; got {fmt!r}", field="format")
    folder = Path(folder)
    t0 = time.perf_counter()
    true_mass = {f.sensor: f.mass for f in campaign.chain_faults if f.type == "sensor_mass"}
    effects = list(campaign.effects) + [AddedMass((s.point,), true_mass.get(k, s.mass)) for k, s in enumerate(campaign.sensors) if true_mass.get(k, s.mass) > 0]
    truth = apply_effects(campaign.nominal, effects, rayleigh=campaign.rayleigh)
    modes = truth_modes(truth, basis=campaign.basis)
    hammer_dofs = campaign.hammer_dofs
    declared = campaign.output_dofs
    outputs = _physical_outputs(campaign, declared)
    model = modes.modal_model(outputs, hammer_dofs)
    t1 = time.perf_counter()

    acq = campaign.acquisition
    rng = np.random.default_rng(campaign.seed)
    exponentials = structure_exponentials(model.poles, acq)
    (folder / "time").mkdir(parents=True, exist_ok=True)
    jobs = [(dof, k) for dof in hammer_dofs for k in range(1, campaign.excitation.hits + 1)]
    simulate_s = write_s = 0.0
    files = []
    from tqdm.auto import tqdm

    channels = None
    for dof, k in tqdm(jobs, desc=f"simulating {campaign.name}", unit="hit", disable=None if progress else True, leave=False):
        ts = time.perf_counter()
        if k == 1:
            channels = channel_poles_and_residues(model, dof, outputs, quantity=acq.quantity, anti_alias=acq.anti_alias, sampling_rate=acq.sampling_rate)
        impacts, clip = _with_fault(campaign, dof, k, _impacts(campaign, rng))
        name = _file_name(dof, k)
        hit = simulate_hit(model, dof, outputs, impacts, acq, rng=rng, source=name, channels=channels, exponentials=exponentials)
        if clip is not None:
            hit = _clipped(hit, clip, declared)
        if campaign.chain_faults or outputs != declared:
            hit = _recorded(campaign, hit, declared)
        tw = time.perf_counter()
        path = folder / "time" / f"{name}.{fmt}"
        if fmt == "uff":
            write_time(path, [hit], binary=campaign.binary, created=_WRITTEN)
        else:
            write_time_csv(path, hit)
        files.append(path)
        simulate_s += tw - ts
        write_s += time.perf_counter() - tw

    tw = time.perf_counter()
    write_geometry(folder / "geometry.uff", _geometry(campaign), created=_WRITTEN)
    setup = {
        "campaign": campaign.name,
        "description": campaign.description,
        "sampling_rate_hz": acq.sampling_rate,
        "duration_s": acq.duration,
        "pretrigger_s": acq.pretrigger,
        "hits_per_dof": campaign.excitation.hits,
        "response_channels": [str(d) for d in declared],
        "sensors": [{"name": s.name, "point": s.point, "node": s.node, "directions": list(s.directions), "mass_kg": s.mass} for s in campaign.sensors],
        "hammer_dofs": [str(d) for d in hammer_dofs],
        "processing": {"estimator": "H1", "force_window_s": campaign.force_window, "exp_window_s": campaign.exp_window},
        "model": Path(campaign.model_file).name,
        "config": campaign.config,
        "band_hz": list(campaign.band),  # the lab's band of interest
        "files": sorted(str(p.relative_to(folder)) for p in files),
    }
    (folder / "setup.json").write_text(json.dumps(setup, indent=2, sort_keys=True) + "\n")
    truth_file = truth_path_for(folder)
    truth_file.write_text(json.dumps(_truth_document(campaign, effects, modes, hammer_dofs), indent=1, sort_keys=True) + "\n")
    write_s += time.perf_counter() - tw
    return SimulationResult(folder, truth_file, tuple(files), simulate_s, write_s, t1 - t0)
