"""``modalcorr correlate``: test modes against the FE model — pairing, Table 1 layout, MACX matrix."""

from __future__ import annotations

import argparse
import json
import sys
from typing import Any

from ._modes_input import add_test_arguments, frequency_window, read_mapping_inputs, read_test_modes

__all__ = ["register", "run"]


def register(subparsers: Any) -> None:
    p = subparsers.add_parser(
        "correlate",
        help="pair test modes with the FE model's modes (MACX) and print the correlation table",
        description=(
            "Map the test DOFs onto the FE model (by node id, or by nearest node with --geometry), solve the FE "
            "modes, pair them with the test modes on MACX and print the table in the layout of Table 1 of "
            "Lisitano et al. (2021): mode, description, Num. f, Exp. f, delta f %%, Exp. zeta, MACX."
        ),
    )
    add_test_arguments(p)
    p.add_argument("--config", default=None, help="a configuration the model file declares (default the one its [model] table names, else its first)")
    p.add_argument("--count", type=int, default=20, metavar="R", help="FE modes solved, rigid-body modes included (default 20)")
    p.add_argument("--fe-modes", metavar="FE.unv", default=None,
                   help="FE modes exported by another FE program (UFF 55, or 2414 with 2411/15 nodes) instead of the model file; "
                        "test DOFs mapped by node number, else by nearest node (--geometry for the test points, --tolerance)")
    p.add_argument("--plot", metavar="FILE", default=None, help="save the MACX matrix plot (PNG, PDF, SVG …)")
    p.set_defaults(handler=run)


def print_table(frame: Any, out: Any = None) -> None:
    """The correlation table as text (Table 1 layout), on ``out`` (default: the standard output
    at the time of the call, not of the import)."""
    out = sys.stdout if out is None else out
    out.write(f"{'mode':>4} {'test':>4}  {'description':<50} {'Num. f':>9} {'Exp. f':>9} {'df %':>8} {'Exp. z %':>8} {'MACX':>6}\n")
    for row in frame.itertuples(index=False):
        def num(v: Any, fmt: str) -> str:
            try:
                return "" if v != v else format(v, fmt)
            except TypeError:
                return ""

        mode = "" if row.mode is None or str(row.mode) == "<NA>" else str(row.mode)
        test = "" if row.test_mode is None or str(row.test_mode) == "<NA>" else str(row.test_mode)
        out.write(f"{mode:>4} {test:>4}  {row.description[:50]:<50} {num(row.num_frequency_hz, '9.4g'):>9} {num(row.exp_frequency_hz, '9.4g'):>9} "
                  f"{num(row.frequency_difference_pct, '+8.2f'):>8} {num(row.exp_damping_pct, '8.2f'):>8} {num(row.macx, '6.3f'):>6}"
                  f"{'  swapped' if row.swapped else ''}\n")


def run(args: argparse.Namespace) -> int:
    from ema.errors import InputError

    from correlation.compare.geometry import map_dofs
    from correlation.fe.model import load_model
    from correlation.update.workflow import correlate

    if args.count < 1:
        raise InputError(f"--count must be >= 1; got {args.count}", field="--count")
    test = read_test_modes(args.test, args.stage)
    if args.fe_modes is not None:
        return _run_fe_modes(args, test)
    model = load_model(args.model, config=args.config)
    geometry = read_mapping_inputs(args)
    try:
        mapping = map_dofs(test.dofs, model, geometry=geometry, tolerance=args.tolerance)
    except InputError as err:  # the test file is the one to look at (the geometry names itself)
        raise err.located(file=args.test) from err
    result = correlate(
        test, model, mapping=mapping, count=args.count, band_hz=None if args.band is None else tuple(args.band),
        min_macx=0.5 if args.min_macx is None else args.min_macx,
        frequency_weight=0.1 if args.frequency_weight is None else args.frequency_weight,
        frequency_window=frequency_window(args),
    )
    table = result.table()
    if args.store is not None:
        from ema.io.store import write_stage

        from correlation.compare.table import storable_frame

        params = {"test": args.test, "model": model.file, "min_macx": result.pairing.min_measure, "frequency_window_pct": result.pairing.frequency_window}
        write_stage(args.store, "correlation/table", storable_frame(table), parameters=params)
        write_stage(args.store, "correlation/mapping", mapping.to_frame(), parameters=params)
    if args.csv is not None:
        from pathlib import Path

        folder = Path(args.csv)
        folder.mkdir(parents=True, exist_ok=True)
        table.to_csv(folder / "correlation.csv", index=False)
        mapping.to_frame().to_csv(folder / "correlation_mapping.csv", index=False)
    if args.plot is not None:
        _save_plot(args.plot, result.pairing)
    if args.json:
        json.dump({
            "test": args.test, "model": model.file, "config": model.config,
            "mapping": {"method": mapping.method, "max_distance_m": mapping.max_distance, "tolerance_m": mapping.tolerance},
            "n_pairs": result.pairing.n_pairs, "swaps": [[p.test + 1, q.test + 1] for p, q in result.pairing.swaps],
            "frequency_window_pct": result.pairing.frequency_window,
            "aliased": [[int(result.test_modes[i]) + 1, int(result.test_modes[j]) + 1] for i, j in result.pairing.aliased],
            "table": json.loads(table.to_json(orient="records")),
        }, sys.stdout, indent=1)
        sys.stdout.write("\n")
        return 0
    print(f"{len(test.dofs)} test DOFs mapped {mapping.method} (largest distance {1e3 * mapping.max_distance:.2f} mm); "
          f"{result.pairing.n_pairs} pairs, {len(result.pairing.swaps)} swap(s), {len(result.pairing.unpaired_test)} test mode(s) unpaired, "
          f"{len(result.pairing.aliased)} aliased test pair(s) (AutoMACX ≥ {result.pairing.alias_threshold:g})")
    print_table(table)
    return 0


def _save_plot(path: str, pairing: Any) -> None:
    """The MACX matrix (Figure 5 layout) drawn on a matplotlib Figure (no pyplot, no backend switch)."""
    from matplotlib.figure import Figure

    from correlation.plot import plot_macx

    fig = Figure(figsize=(7.5, 6.5), layout="constrained")
    plot_macx(pairing, ax=fig.subplots())
    fig.savefig(path, dpi=150)


def _run_fe_modes(args: argparse.Namespace, test: Any) -> int:
    """Test modes against FE modes exported by another FE program: MACX pairing, CoMAC, the
    Table 1 layout; no model file, so no updating and no diagnosis."""
    from pathlib import Path

    import numpy as np
    import pandas as pd

    from ema.errors import InputError
    from ema.io.uff import list_sets, read_fe_modes, read_geometry

    from correlation.compare.comac import comac
    from correlation.compare.fe_modes import fe_modes_at_test_dofs
    from correlation.compare.pairing import pair_modes
    from correlation.compare.table import correlation_table, storable_frame

    path = Path(args.fe_modes)
    if not path.is_file():
        raise InputError("no such file", file=str(path), field="--fe-modes")
    fe = read_fe_modes(path)
    fe_geometry = read_geometry(path) if any(t in (15, 2411) for _, t, _ in list_sets(path)) else None
    test_geometry = read_mapping_inputs(args)
    if test_geometry is None and Path(args.test).suffix.lower() not in (".h5", ".hdf5") and any(t in (15, 2411) for _, t, _ in list_sets(args.test)):
        test_geometry = read_geometry(args.test)
    idx = np.arange(test.n_modes)
    if args.band is not None:
        idx = np.flatnonzero((test.frequency >= args.band[0]) & (test.frequency <= args.band[1]))
        if idx.size == 0:
            raise InputError(f"no test mode in the band {args.band[0]:g}–{args.band[1]:g} Hz", file=args.test, field="--band")
    selected = test.select(modes=idx)
    at_test, nodes = fe_modes_at_test_dofs(fe, selected.dofs, fe_geometry=fe_geometry, test_geometry=test_geometry,
                                           tolerance=args.tolerance, fe_file=str(path))
    pairing = pair_modes(selected, at_test, min_measure=0.5 if args.min_macx is None else args.min_macx,
                         frequency_weight=0.1 if args.frequency_weight is None else args.frequency_weight,
                         frequency_window=frequency_window(args))
    table = correlation_table(pairing, test_modes=idx)
    paired = (np.asarray(selected.shapes)[:, pairing.test_indices], np.asarray(at_test.shapes)[:, pairing.fe_indices])
    per_dof = comac(*paired) if pairing.n_pairs else np.full(len(selected.dofs), np.nan)
    comac_frame = pd.DataFrame({"test_dof": [str(d) for d in selected.dofs], "fe_node": [nodes.fe_node[d.node] for d in selected.dofs],
                                "distance_m": [nodes.distance[d.node] for d in selected.dofs], "comac": per_dof})
    if args.store is not None:
        from ema.io.store import write_stage

        params = {"test": args.test, "fe_modes": str(path), "node_map": nodes.method, "frequency_window_pct": pairing.frequency_window}
        write_stage(args.store, "correlation/table", storable_frame(table), parameters=params)
        write_stage(args.store, "correlation/comac", comac_frame, parameters=params)
    if args.csv is not None:
        folder = Path(args.csv)
        folder.mkdir(parents=True, exist_ok=True)
        table.to_csv(folder / "correlation.csv", index=False)
        comac_frame.to_csv(folder / "comac.csv", index=False)
    if args.plot is not None:
        _save_plot(args.plot, pairing)
    note = "updating and diagnosis need a model file (--model), not exported modes"
    if args.json:
        json.dump({
            "test": args.test, "fe_modes": str(path), "mapping": {"method": nodes.method, "max_distance_m": nodes.max_distance, "tolerance_m": args.tolerance},
            "n_pairs": pairing.n_pairs, "swaps": [[p.test + 1, q.test + 1] for p, q in pairing.swaps], "frequency_window_pct": pairing.frequency_window,
            "table": json.loads(table.to_json(orient="records")), "comac": json.loads(comac_frame.to_json(orient="records")), "note": note,
        }, sys.stdout, indent=1)
        sys.stdout.write("\n")
        return 0
    print(f"{len(selected.dofs)} test DOFs on {fe.n_modes} FE modes of {path.name}, nodes mapped {nodes.method} (largest distance "
          f"{1e3 * nodes.max_distance:.2f} mm); {pairing.n_pairs} pairs, {len(pairing.swaps)} swap(s), {len(pairing.unpaired_test)} test mode(s) unpaired")
    print_table(table)
    low = comac_frame.nsmallest(3, "comac")
    print("lowest CoMAC: " + ", ".join(f"{r.test_dof} {r.comac:.3f}" for r in low.itertuples()))
    print(note)
    return 0
