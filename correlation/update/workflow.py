"""A full updating run: inactive spires, continuous parameters, Rayleigh damping; tables and storage.

:func:`run_update` chains the three steps a parameter file declares (docs/updating.md):

1. ``[spires]``: :func:`correlation.update.spires.search_inactive_spires` on the spring test, and
   the per-end result applied to the robot's springs;
2. ``[[parameters]]``: :func:`correlation.update.sensitivity.update_parameters` against the test
   modes (re-paired at every iteration);
3. ``[damping]``: :func:`correlation.update.rayleigh.fit_rayleigh` on the damping of the test modes
   paired after the update (ζ = ½(α/ω + βω), Lisitano et al. 2021, Appendix B).

:func:`correlate` is the correlation alone (no parameter changed). Results go to the HDF5 project
store (:func:`ema.io.store.write_stage`) and to CSV files.
"""

from __future__ import annotations

import json
import math
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Mapping

import numpy as np

from ema.errors import InputError
from ema.modal import ModalModel

from ..compare.geometry import DOFMapping, map_dofs, reduce_modes
from ..compare.pairing import DEFAULT_FREQUENCY_WINDOW, PairingResult, pair_modes
from ..compare.table import correlation_table, storable_frame
from .parameters import UpdateSetup, UpdateSettings
from .rayleigh import RayleighFit, fit_rayleigh
from .sensitivity import UpdateResult, update_parameters
from .spires import SpiresSearch, declared_spring_test, search_inactive_spires, with_inactive_spires_per_end

__all__ = ["Correlation", "UpdateRun", "correlate", "run_update", "correlation_table"]  # correlation_table: from compare.table


def _band_select(test: ModalModel, band: tuple[float, float] | None) -> tuple[ModalModel, np.ndarray]:
    idx = np.arange(test.n_modes)
    if band is not None:
        lo, hi = band
        idx = np.flatnonzero((test.frequency >= lo) & (test.frequency <= hi))
        if idx.size == 0:
            raise InputError(f"no test mode in the band {lo:g}–{hi:g} Hz (test modes at {', '.join(f'{f:.3g}' for f in test.frequency)} Hz)", field="band_hz")
    return test.select(modes=idx), idx


@dataclass(frozen=True, eq=False)
class Correlation:
    """Test modes against an FE model: the pairing, the DOF mapping, the test-mode numbering
    (0-based indices into the test model given) and the FE modes at the test DOFs (if kept)."""

    pairing: PairingResult
    mapping: DOFMapping
    test_modes: np.ndarray
    fe: ModalModel | None = None

    def table(self) -> Any:
        return correlation_table(self.pairing, test_modes=self.test_modes)


def correlate(
    test: ModalModel,
    model: Any,
    *,
    mapping: DOFMapping | None = None,
    count: int = 20,
    band_hz: tuple[float, float] | None = None,
    min_macx: float = 0.5,
    frequency_weight: float = 0.1,
    frequency_window: float | None = DEFAULT_FREQUENCY_WINDOW,
    modes: Any = None,
) -> Correlation:
    """Pair test modes with the FE model's modes at the test DOFs (no parameter changed).

    Parameters
    ----------
    test
        Identified modes.
    model
        The FE model (:class:`~correlation.fe.model.FEModel`).
    mapping
        Test DOFs on the model (default: by node id).
    count
        FE modes solved (rigid-body modes included).
    band_hz
        Test modes used (Hz); FE modes are all flexible modes solved.
    min_macx, frequency_weight, frequency_window
        Pairing settings (:func:`correlation.compare.pair_modes`: smallest MACX, MACX given up
        per 100 % of |Δf|, largest |Δf| in percent or None).
    modes
        Already solved :class:`correlation.fe.eigen.Modes` of ``model`` (skips the solution).
    """
    selected, idx = _band_select(test, band_hz)
    mapping = mapping or map_dofs(selected.dofs, model)
    mapping = mapping.select(selected.dofs) if mapping.test_dofs != selected.dofs else mapping
    if modes is None:
        modes = model.modes(count, assembly=model.assemble())
    fe = reduce_modes(modes, mapping)
    pairing = pair_modes(selected, fe, min_measure=min_macx, frequency_weight=frequency_weight, frequency_window=frequency_window,
                         descriptions=fe.metadata["descriptions"])
    return Correlation(pairing, mapping, idx, fe)


@dataclass(frozen=True, eq=False)
class UpdateRun:
    """What :func:`run_update` did: the spires search, the continuous update, the damping fit."""

    spires: SpiresSearch | None
    update: UpdateResult | None
    before: Correlation
    after: Correlation | None
    rayleigh: RayleighFit | None
    setup: UpdateSetup
    model_file: str
    timings: Mapping[str, float] = field(default_factory=dict)

    @property
    def final(self) -> Correlation:
        return self.after if self.after is not None else self.before

    def tables(self) -> dict[str, Any]:
        """Named data frames: correlation before/after, parameters, history, spires candidates, damping."""
        out: dict[str, Any] = {"correlation_before": self.before.table()}
        if self.after is not None:
            out["correlation_after"] = self.after.table()
        if self.update is not None:
            out["parameters"] = self.update.parameters_frame()
            out["history"] = self.update.history
        if self.spires is not None:
            out["spires"] = self.spires.to_frame()
        if self.rayleigh is not None:
            out["damping"] = self.rayleigh.to_frame()
        return out

    def to_dict(self) -> dict[str, Any]:
        """A JSON-able summary."""

        def records(frame: Any) -> list[dict[str, Any]]:
            return json.loads(frame.to_json(orient="records"))

        out: dict[str, Any] = {"model": self.model_file, "parameter_file": self.setup.file, "timings_s": dict(self.timings)}
        if self.spires is not None:
            out["spires"] = {"n_inactive": self.spires.n_inactive, "best_rms_pct": 100 * self.spires.best.rms, "spring": self.setup.spires.spring,
                             "range_rule": self.spires.range_rule, "at_bound": self.spires.at_bound}
        if self.update is not None:
            u = self.update
            out["parameters"] = records(u.parameters_frame())
            out["converged"] = u.converged
            out["message"] = u.message
            out["iterations"] = int(len(u.history) - 1)
            out["evaluations"] = u.evaluations
            out["history"] = records(u.history)
        if self.rayleigh is not None:
            out["rayleigh"] = {"alpha": self.rayleigh.alpha, "beta": self.rayleigh.beta, "units": {"alpha": "rad/s", "beta": "s/rad"}}
        out["correlation_before"] = records(self.before.table())
        if self.after is not None:
            out["correlation_after"] = records(self.after.table())
        return out

    def write(self, *, store: str | Path | None = None, csv_dir: str | Path | None = None, prefix: str = "update") -> list[str]:
        """Store the tables as stages ``<prefix>/<name>`` of an HDF5 project store and/or as
        ``<csv_dir>/<prefix>_<name>.csv``; returns what was written."""
        written = []
        tables = self.tables()
        if store is not None:
            from ema.io.store import write_stage

            params = {"model": self.model_file, "parameter_file": self.setup.file}
            for name, frame in tables.items():
                write_stage(store, f"{prefix}/{name}", storable_frame(frame), parameters=params)
                written.append(f"{store}:{prefix}/{name}")
            write_stage(store, f"{prefix}/summary", {k: v for k, v in self.to_dict().items() if k not in ("history", "correlation_before", "correlation_after")}, parameters=params)
            written.append(f"{store}:{prefix}/summary")
        if csv_dir is not None:
            folder = Path(csv_dir)
            folder.mkdir(parents=True, exist_ok=True)
            for name, frame in tables.items():
                path = folder / f"{prefix}_{name}.csv"
                frame.to_csv(path, index=False)
                written.append(str(path))
        return written


def run_update(
    test: ModalModel,
    setup: UpdateSetup,
    *,
    model_path: str | Path | None = None,
    mapping: DOFMapping | None = None,
    geometry: Any = None,
    tolerance: float = 0.005,
    progress: Callable[[str], None] | None = None,
    progress_bar: bool = False,
) -> UpdateRun:
    """Run the updating steps a parameter file declares (module notes).

    Parameters
    ----------
    test
        Identified modes (shapes at the test DOFs, damping for the Rayleigh fit).
    setup
        The parameter file (:func:`correlation.update.parameters.load_update_setup`).
    model_path
        The FE model file (default the shipped Rollo model).
    mapping
        Test DOFs on the model; default by node id, or by nearest node with ``geometry``.
    geometry, tolerance
        Test geometry (:class:`ema.geometry.Geometry`) and the mapping tolerance (m).
    progress
        Called with one line per step.
    progress_bar
        A tqdm bar over the updating iterations (on a terminal only); off by default.
    """
    from correlation.fe.model import load_model

    say = progress or (lambda _msg: None)
    timings: dict[str, float] = {}
    t0 = time.perf_counter()
    s = setup.settings
    nominal = load_model(model_path, config=s.config)
    transform: Callable[[Any], Any] = lambda m: m
    spires = None
    if setup.spires.search and setup.spires.test is None and declared_spring_test(model_path) is None:
        say("spires: skipped (no spring test in the parameter file's [spires] test, and the model file declares none)")
    elif setup.spires.search:
        t = time.perf_counter()
        spires = search_inactive_spires(setup.spires.test, model_path=model_path, overrides=setup.spires.spring,  # type: ignore[arg-type]
                                        max_inactive=setup.spires.max_inactive, range_rule=setup.spires.range_rule)  # type: ignore[arg-type]
        n = spires.n_inactive
        springs = setup.spires.springs
        transform = lambda m, n=n, springs=springs: with_inactive_spires_per_end(m, n["base"], n["top"], springs=springs)
        timings["spires_s"] = time.perf_counter() - t
        say(f"spires: {n['base']:g} at the base, {n['top']:g} at the top (rms {100 * spires.best.rms:.2f} % on {len(spires.candidates)} candidates)")
    model = transform(nominal)
    selected, idx = _band_select(test, s.band_hz if math.isfinite(s.band_hz[1]) or s.band_hz[0] > 0 else None)
    if mapping is None:
        mapping = map_dofs(selected.dofs, model, geometry=geometry, tolerance=tolerance)
    update = None
    after = None
    if setup.parameters:
        t = time.perf_counter()

        def reload(overrides: Mapping[str, float]) -> Any:
            return transform(load_model(model_path, config=s.config, overrides=overrides))

        update = update_parameters(selected, model, setup.parameters, settings=UpdateSettings(**{**s.__dict__, "band_hz": (0.0, math.inf)}),
                                   mapping=mapping, reload=reload, progress=progress_bar)
        timings["update_s"] = time.perf_counter() - t
        assert update.final_evaluation is not None
        before = Correlation(update.before, mapping, idx, None)
        after = Correlation(update.after, mapping, idx, update.final_evaluation.fe_model())
        say(f"update: {update.message}; " + ", ".join(f"{k} = {v:.5g}" for k, v in update.values.items()))
    else:
        t = time.perf_counter()
        before = correlate(selected, model, mapping=mapping, count=s.modes, min_macx=s.min_macx, frequency_weight=s.frequency_weight,
                           frequency_window=s.frequency_window)
        before = Correlation(before.pairing, before.mapping, idx, before.fe)
        timings["correlate_s"] = time.perf_counter() - t
    rayleigh = None
    if setup.damping.fit:
        t = time.perf_counter()
        final = after or before
        pairs = final.pairing.pairs
        if len(pairs) >= 2:
            numbers = [int(idx[p.test]) + 1 for p in pairs]
            exclude = [k for k, num in enumerate(numbers) if num in setup.damping.exclude]
            rayleigh = fit_rayleigh([p.test_frequency for p in pairs], [p.test_damping for p in pairs], weights=setup.damping.weights, exclude=exclude)  # type: ignore[arg-type]
            say(f"damping: alpha = {rayleigh.alpha:.4g} rad/s, beta = {rayleigh.beta:.4g} s/rad on {int(rayleigh.used.sum())} paired modes")
        timings["damping_s"] = time.perf_counter() - t
    timings["total_s"] = time.perf_counter() - t0
    return UpdateRun(spires, update, before, after, rayleigh, setup, nominal.file, timings)
