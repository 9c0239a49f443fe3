"""Configurations are the model file's own: their names, the one loaded by default, the spring test's.

A toy model whose configurations are ``hanging`` and ``standing`` (no ``free``) loads, updates and
answers ``modalcorr fe-modes`` with no configuration named; a configuration a file does not declare
is refused naming the file and the field.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from correlation.cli import main
from correlation.fe.model import declared_configuration, load_model
from correlation.update.defaults import update_setup_for
from correlation.update.spires import search_inactive_spires
from ema import InputError

TOY = Path(__file__).resolve().parents[1] / "data" / "toy_walker.toml"


def _renamed(tmp_path: Path, header: str = 'configuration = "standing"') -> Path:
    """The toy walker with its ``free`` configuration renamed ``hanging`` and ``header`` in [model]."""
    text = TOY.read_text(encoding="utf-8")
    assert "[configurations.free]" in text and '[model]\nname = "toy walker"' in text
    text = text.replace("[configurations.free]", "[configurations.hanging]")
    text = text.replace('[model]\nname = "toy walker"', f'[model]\nname = "toy walker"\n{header}')
    path = tmp_path / "walker.toml"
    path.write_text(text, encoding="utf-8")
    return path


def test_rollo_names_its_configurations_in_its_file():
    assert declared_configuration() == "free"
    assert declared_configuration(key="spring_test") == "spring-test"
    assert load_model().config == "free"


def test_the_default_is_the_one_the_file_names_else_its_first(tmp_path):
    named = _renamed(tmp_path)
    assert load_model(named).config == "standing"
    (tmp_path / "first").mkdir()
    first = _renamed(tmp_path / "first", header="")
    assert declared_configuration(first) == "hanging"
    model = load_model(first)
    assert model.config == "hanging" and not model.structure.fixed
    # the standing one, asked by name, holds its feet: 4 contacts × (ux, uy)
    assert len(load_model(first, config="standing").structure.fixed) == 8


def test_a_model_without_free_updates_in_its_own_configuration(tmp_path):
    path = _renamed(tmp_path, header='configuration = "hanging"')
    setup, model = update_setup_for(path)
    assert model.config == "hanging" and setup.settings.config == "hanging"
    assert {p.target for p in setup.parameters} >= {"leg_port", "leg_starboard"}
    # a parameter file that names no configuration updates in the model's own
    params = tmp_path / "params.toml"
    params.write_text('[update]\nmodes = 8\n\n[[parameters]]\nname = "k"\ntype = "stiffness"\nregion = "leg_port"\n', encoding="utf-8")
    setup, model = update_setup_for(path, params)
    assert (setup.settings.config, model.config, setup.settings.modes) == ("hanging", "hanging", 8)
    params.write_text('[update]\nconfig = "standing"\n\n[[parameters]]\nname = "k"\ntype = "stiffness"\nregion = "leg_port"\n', encoding="utf-8")
    setup, model = update_setup_for(path, params)
    assert (setup.settings.config, model.config) == ("standing", "standing")


def test_fe_modes_command_on_other_configuration_names(tmp_path, capsys):
    path = _renamed(tmp_path, header='configuration = "hanging"')
    assert main(["fe-modes", "--model", str(path), "--count", "8", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["config"] == "hanging"
    assert main(["fe-modes", "--model", str(path), "--config", "standing", "--count", "4", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["config"] == "standing"


def test_an_undeclared_configuration_is_refused_naming_the_file(tmp_path, capsys):
    path = _renamed(tmp_path)
    with pytest.raises(InputError) as err:
        load_model(path, config="free")
    assert err.value.file == str(path) and err.value.field == "config"
    assert "unknown configuration 'free'" in str(err.value) and "hanging, standing" in str(err.value)
    assert main(["fe-modes", "--model", str(path), "--config", "free"]) == 2
    line = capsys.readouterr().err.strip().splitlines()
    assert len(line) == 1 and str(path) in line[0] and "unknown configuration 'free'" in line[0]


def test_a_header_naming_an_undeclared_configuration_is_refused(tmp_path):
    path = _renamed(tmp_path, header='configuration = "sitting"')
    with pytest.raises(InputError) as err:
        load_model(path)
    assert (err.value.file, err.value.record, err.value.field) == (str(path), "model", "configuration")
    assert "'sitting'" in str(err.value)


def test_the_spring_test_configuration_must_be_named(tmp_path):
    path = _renamed(tmp_path)
    with pytest.raises(InputError) as err:
        search_inactive_spires(model_path=path, overrides={})
    assert (err.value.file, err.value.record, err.value.field) == (str(path), "model", "spring_test")


def _hung(tmp_path: Path) -> Path:
    """The toy walker hung on three soft cords at its top (region ``cords``, no ``bands``)."""
    path = _renamed(tmp_path, header='configuration = "hanging"')
    text = path.read_text(encoding="utf-8").replace(
        "[configurations.hanging]\n",
        '[configurations.hanging]\nsprings = [{ name = "cords", node = "top", directions = [1, 2, 3], k = 5.0, region = "cords" }]\n')
    path.write_text(text, encoding="utf-8")
    return path


def test_the_suspension_is_the_configurations_springs_to_ground_whatever_their_name(tmp_path):
    from correlation.fe.eigen import solve_modes
    from correlation.update.parameters import load_update_setup
    from correlation.virtual.effects import BandStiffness, apply_effects

    model = load_model(_hung(tmp_path))
    assert model.structure.suspension == ("cords",)
    assembly = model.assemble()
    default = solve_modes(assembly, count=10)
    # the cords' modes are rigid-body modes of the walker: flagged as when the cords are named,
    # not as when no region is taken for suspension (their strain energy is then "structural")
    assert np.array_equal(default.rigid, solve_modes(assembly, count=10, suspension=("cords",)).rigid)
    assert default.rigid.sum() == 6 and solve_modes(assembly, count=10, suspension=()).rigid.sum() < 6
    # the suspension-stiffness effect and parameter act on the cords: 20 N/m against the file's 5 N/m
    truth = apply_effects(model, [BandStiffness(20.0)])
    assert dict(truth.stiffness_scale) == {"cords": 4.0}
    params = tmp_path / "params.toml"
    params.write_text('[[parameters]]\nname = "cords_k"\ntype = "bands"\n', encoding="utf-8")
    setup = load_update_setup(params, model)
    assert setup.parameters[0].start == 5.0
