"""diagnose_folder loads the model in the setup's configuration, else in the one the model file
names (``[model] configuration``), never in a configuration the library assumes."""

from __future__ import annotations

from pathlib import Path
from types import SimpleNamespace

import pytest

import correlation.diagnose.diagnosis as diagnosis
import correlation.diagnose.testdata as testdata

TOY = Path(__file__).resolve().parents[1] / "data" / "toy_walker.toml"


class _Loaded(Exception):
    def __init__(self, model):
        self.model = model


@pytest.mark.parametrize(("setup", "expected"), [({}, "standing"), ({"config": "free"}, "free")])
def test_the_folder_is_diagnosed_in_the_setups_configuration_else_the_model_files(tmp_path, monkeypatch, setup, expected):
    path = tmp_path / "walker.toml"
    text = TOY.read_text(encoding="utf-8")
    assert '[model]\nname = "toy walker"' in text and "[configurations.standing]" in text
    path.write_text(text.replace('[model]\nname = "toy walker"', '[model]\nname = "toy walker"\nconfiguration = "standing"'), encoding="utf-8")
    monkeypatch.setattr(testdata, "read_test_folder", lambda folder, sensor_mass=None: SimpleNamespace(setup=setup))

    def stop(test, *, model, **_):
        raise _Loaded(model)

    monkeypatch.setattr(diagnosis, "diagnose_test", stop)
    with pytest.raises(_Loaded) as info:
        diagnosis.diagnose_folder(tmp_path, model_path=path)
    assert info.value.model.config == expected and info.value.model.file == str(path)
