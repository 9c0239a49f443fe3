"""``modalcorr fe-modes``: the FE model's lowest modes."""

from __future__ import annotations

import argparse
import json
import sys

__all__ = ["register", "run"]


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "fe-modes",
        help="lowest modes of the FE model (Rollo by default)",
        description="Assemble the FE model and print its lowest undamped modes.",
    )
    parser.add_argument("--model", metavar="FILE", default=None, help="model file (.toml or .json); default the shipped Rollo model")
    parser.add_argument("--config", default=None, help="a configuration the model file declares (default the one its [model] table names, else its first)")
    parser.add_argument("--count", type=int, default=20, metavar="R", help="number of modes (default 20)")
    parser.add_argument("--json", action="store_true", help="print one JSON object instead of a table")
    parser.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    from ema.errors import InputError

    from correlation.fe.model import load_model

    if args.count < 1:
        raise InputError(f"--count must be >= 1; got {args.count}", field="count")
    model = load_model(args.model, config=args.config)
    assembly = model.assemble()
    modes = model.modes(args.count, assembly=assembly)
    rows = [
        {"mode": i + 1, "frequency_hz": float(f), "description": d, "rigid": bool(r)}
        for i, (f, d, r) in enumerate(zip(modes.frequency, modes.descriptions, modes.rigid))
    ]
    if args.json:
        json.dump({"model": model.name, "file": model.file, "config": model.config, "N": assembly.N, "n": assembly.n,
                   "mass_kg": model.structure.total_mass(), "modes": rows}, sys.stdout, indent=1)
        sys.stdout.write("\n")
        return 0
    print(f"{model.name} ({model.config}): N = {assembly.N} DOFs, n = {assembly.n} independent, mass {model.structure.total_mass():.2f} kg")
    print(f"{'mode':>4} {'f (Hz)':>10}  {'':5} description")
    for row in rows:
        print(f"{row['mode']:>4} {row['frequency_hz']:>10.3f}  {'rigid' if row['rigid'] else '':5} {row['description']}")
    return 0
