"""The updating parameters of a model that has no parameter file: the file its model declares,
or a default set generated from its regions.

A model file may name its parameter file (relative to the model file)::

    [updating]
    parameters = "../updating/rollo.toml"

Without one, :func:`default_update_setup` makes one stiffness scale per structural region and
one mass scale per region but the heaviest: scaling every stiffness and every mass by the same
factor leaves every frequency and shape unchanged, so one mass is held as the reference (with a
single region, stiffness alone). The suspension (the region of the configuration's lumped
springs, e.g. soft bands) is left out. The bounds are generic scale bounds, the same for every
model (:data:`STIFFNESS_BOUNDS` ×0.3–3, :data:`MASS_BOUNDS` ×0.5–2: a region's stiffness known to
within a factor of 3, its mass to within 2); they are numbers of this module, no file is read.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from ema.errors import ModelError

from .parameters import DampingSettings, Parameter, SpiresSettings, UpdateSettings, UpdateSetup, load_update_setup

__all__ = ["declared_parameter_file", "default_update_setup", "update_setup_for", "STIFFNESS_BOUNDS", "MASS_BOUNDS"]

#: Generic bounds of the generated scale parameters (factors on the model's values, any model).
STIFFNESS_BOUNDS = (0.3, 3.0)
MASS_BOUNDS = (0.5, 2.0)


def declared_parameter_file(model: Any) -> Path | None:
    """The parameter file the model file declares in ``[updating] parameters``, or None."""
    from correlation.fe.model import declared_file

    return declared_file(model.file, "updating", "parameters") if model.file else None


def default_update_setup(model: Any) -> UpdateSetup:
    """Stiffness and mass scales per region of ``model`` (see the module notes)."""
    import numpy as np

    assembly = model.assemble()
    suspension = {s.region for s in model.structure.springs}
    regions = [r for r in model.structure.regions if r not in suspension]
    stiff = [r for r in regions if r in assembly.stiffness_parts and assembly.stiffness_parts[r].nnz]
    rigid_x = np.zeros(assembly.N)
    rigid_x[0::6] = 1.0  # a unit rigid translation along x: eᵀ M_r e is region r's mass in kg
    masses = {r: float(rigid_x @ (assembly.mass_parts[r] @ rigid_x)) for r in regions if r in assembly.mass_parts and assembly.mass_parts[r].nnz}
    if not stiff:
        raise ModelError("the model has no region with stiffness to update", file=model.file, field="regions")
    reference = max(masses, key=masses.get) if masses else None
    params = [Parameter(f"{r}_stiffness", "stiffness", r, 1.0, *STIFFNESS_BOUNDS) for r in stiff]
    params += [Parameter(f"{r}_mass", "mass", r, 1.0, *MASS_BOUNDS) for r in masses if r != reference]
    return UpdateSetup(tuple(params), UpdateSettings(config=model.config), SpiresSettings(search=False), DampingSettings(fit=True),
                       file=f"generated from the regions of {model.file}")


def update_setup_for(model_path: str | Path | None, parameters: str | Path | None = None, *, config: str | None = None) -> tuple[UpdateSetup, Any]:
    """The parameter file given, else the one the model file declares, else the generated
    default; with the model loaded in the configuration the setup asks for.

    Returns ``(setup, model)``; ``model_path`` None is the shipped default model.
    """
    from correlation.fe.model import load_model

    probe = load_model(model_path, config=config)
    path = parameters if parameters is not None else declared_parameter_file(probe)
    if path is None:
        return default_update_setup(probe), probe
    setup = load_update_setup(path, probe)
    if setup.settings.config == probe.config:
        return setup, probe
    model = load_model(model_path, config=setup.settings.config)
    return load_update_setup(path, model), model
