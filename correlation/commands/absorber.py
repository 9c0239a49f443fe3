"""``modalcorr absorber``: head-vibration absorber design, walking simulation and the proof on the truth."""

from __future__ import annotations

import argparse
import json
import logging
import sys
from pathlib import Path

log = logging.getLogger("modalcorr")

__all__ = ["register", "run"]


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "absorber",
        help="design the head absorber (walking simulation, TMD optimisation) and prove it on the truth",
        description=(
            "Simulate the structure in the service configuration its model file declares ([absorber]; Rollo: its walk), "
            "design a tuned mass damper for the target point (Rollo: the head; Den Hartog, then k_a × c_a optimisation "
            "on the summed excitation→target inertance), check the "
            "constraints, size its springs, and evaluate it on the default campaign's truth model. "
            "Writes the figures and a table of the design and its constraints."
        ),
    )
    parser.add_argument("--model", metavar="FILE", default=None, help="nominal model file with an [absorber] table (default the shipped Rollo model), in the configuration it declares")
    parser.add_argument("--overrides", metavar="FILE", default=None,
                        help="TOML file with an [overrides] table of the model's parameters (e.g. data/models/rollo_proposed.toml)")
    parser.add_argument("--updated-model", metavar="FILE", default=None, help="updated model file: design (b), evaluated on the truth")
    parser.add_argument("--campaign", metavar="FILE", default=None, help="campaign whose truth is the 'real robot' (default campaign)")
    parser.add_argument("--out", metavar="DIR", default="absorber", help="folder for the figures and tables (default ./absorber)")
    parser.add_argument("--mass-fraction", type=float, default=0.01, help="absorber mass over the reference mass: the model file's reference_mass, else the model's mass (default 0.01)")
    parser.add_argument("--band", type=float, nargs=2, metavar=("LO", "HI"), default=None, help="objective band in Hz (default the model file's [absorber.reference] band scaled to the target mode, Rollo: the paper's 2–6 Hz; else 0.5–1.5 × the target mode)")
    parser.add_argument("--no-figures", action="store_true", help="write the tables only")
    parser.add_argument("--json", action="store_true", help="print the result as one JSON object")
    parser.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    from ema.errors import InputError

    from correlation.absorber.outputs import write_absorber_outputs
    from correlation.absorber.study import run_absorber_study

    if not 0 < args.mass_fraction < 1:
        raise InputError(f"--mass-fraction must lie in (0, 1); got {args.mass_fraction}", field="mass_fraction")
    if args.band is not None and not 0 < args.band[0] < args.band[1]:
        raise InputError(f"--band needs 0 < LO < HI; got {args.band}", field="band")
    for opt in ("model", "overrides", "updated_model", "campaign"):
        value = getattr(args, opt)
        if value is not None and not Path(value).is_file():
            raise InputError("file does not exist", file=value, field=f"--{opt.replace('_', '-')}")
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    nominal = args.model
    if args.overrides is not None:
        from correlation.absorber.study import load_declared
        from correlation.fe.model import read_overrides

        nominal = load_declared(args.model, overrides=read_overrides(args.overrides))
    study = run_absorber_study(
        nominal, updated=args.updated_model, campaign=args.campaign, mass_fraction=args.mass_fraction,
        band=None if args.band is None else tuple(args.band),
    )
    summary = write_absorber_outputs(study, out, figures=not args.no_figures)
    if args.json:
        json.dump(summary, sys.stdout, indent=1)
        sys.stdout.write("\n")
    else:
        for name, ours, paper, verdict in study.table():
            print(f"{name:45s} {ours}" + (f"   [paper: {paper}]" if paper else "") + (f"   {verdict}" if verdict else ""))
        print(f"figures and tables → {out}")
    return 0


