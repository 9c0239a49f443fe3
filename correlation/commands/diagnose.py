"""``modalcorr diagnose TESTDIR [--model FILE] [--json] [--out DIR] [--band LO HI] [--max-effects K]``: the sim-to-real gap diagnosis.

Reads only the test folder (time records, geometry, ``setup.json``) and the nominal model,
estimates the FRFs (H1), identifies the modes (PolyMAX, LSFD, MLMM), correlates and diagnoses
(docs/diagnosis.md): where the gap lies, which candidate effect explains it (or that none does,
or that there is no gap beyond noise), and how far it shrinks. Prints a summary (or, with
``--json``, the machine-readable result) and writes ``summary.txt``, ``diagnosis.json``,
``tables/*.csv`` and ``figures/gap_per_mode.png``, ``figures/gap_per_region.png`` into ``--out``.
"""

from __future__ import annotations

import argparse
import json
import logging
import sys
from pathlib import Path
from typing import Any

log = logging.getLogger("modalcorr")

__all__ = ["register", "run"]


def register(subparsers: Any) -> None:
    p = subparsers.add_parser(
        "diagnose",
        help="diagnose the sim-to-real gap: where, which unmodelled effect, how far it shrinks",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("testdir", metavar="TESTDIR", help="a test folder (what `modalcorr simulate-test` writes: time/, geometry.uff, setup.json)")
    p.add_argument("--model", metavar="FILE", default=None, help="nominal FE model (.toml/.json); default the shipped Rollo model")
    p.add_argument("--json", action="store_true", help="print the machine-readable result instead of the summary")
    p.add_argument("--out", metavar="DIR", type=Path, default=None, help="output folder (default modalcorr-out/diagnose/<TESTDIR name>)")
    p.add_argument("--band", nargs=2, type=float, default=None, metavar=("LO", "HI"), help="band of the diagnosis, Hz (default 3 spectral lines to 40 Hz)")
    p.add_argument("--sensor-mass", type=float, default=None, metavar="KG", help="accelerometer mass where setup.json gives none (default 0.0105)")
    p.add_argument("--max-effects", type=int, default=None, metavar="K", help="most effects the stepwise selection takes (default 3)")
    p.add_argument("--no-figures", action="store_true", help="do not draw the figures")
    p.add_argument("--scheduler", default=None, metavar="ADDRESS",
                   help="run the candidate fits on Dask: 'local' (a local cluster) or a scheduler address (default: this process)")
    p.add_argument("--workers", type=int, default=2, metavar="K", help="processes of the local Dask cluster (default 2)")
    p.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    from correlation.diagnose import diagnose_folder
    from correlation.diagnose.outputs import write_outputs
    from correlation.diagnose.testdata import read_test_folder  # noqa: F401  (errors name the folder)
    from correlation.fe.model import load_model
    from ema.errors import InputError

    folder = Path(args.testdir)
    if not folder.is_dir():
        raise InputError("no such test folder", file=str(folder))
    setup_path = folder / "setup.json"
    config = None  # the model file's own (its [model] configuration)
    if setup_path.is_file():
        try:
            config = json.loads(setup_path.read_text(encoding="utf-8")).get("config")
        except json.JSONDecodeError as err:
            raise InputError(f"setup.json is not valid JSON: {err}", file=str(setup_path)) from err
    model = load_model(args.model, config=config)
    progress = (lambda msg: None) if args.json else (lambda msg: log.info("diagnose: %s", msg))
    settings = None
    if args.max_effects is not None:
        from correlation.diagnose import SelectionSettings

        if args.max_effects < 1:
            raise InputError(f"--max-effects must be >= 1; got {args.max_effects}", field="max_effects")
        settings = SelectionSettings(max_effects=args.max_effects)
    diagnosis = diagnose_folder(folder, model=model, band_hz=tuple(args.band) if args.band else None, sensor_mass=args.sensor_mass, settings=settings,
                                progress=progress, scheduler=args.scheduler, workers=args.workers)
    out = args.out or Path("modalcorr-out") / "diagnose" / folder.resolve().name
    geometry = None
    if (folder / "geometry.uff").is_file():
        from ema.io.uff import read_geometry

        geometry = read_geometry(folder / "geometry.uff")
    write_outputs(diagnosis, out, model=model, geometry=geometry, figures=not args.no_figures)
    if args.json:
        json.dump(diagnosis.to_dict(), sys.stdout, indent=1, default=float)
        sys.stdout.write("\n")
    else:
        sys.stdout.write(diagnosis.summary() + "\n")
        sys.stdout.write(f"results in {out}\n")
    return 0
