"""`modalcorr diagnose` on bad input: one line naming the file (and field), exit code 2."""

from __future__ import annotations

import json

from correlation.cli import main


def test_missing_folder_is_named(tmp_path, capsys):
    code = main(["diagnose", str(tmp_path / "nope")])
    err = capsys.readouterr().err
    assert code == 2 and "nope" in err and "no such test folder" in err and len(err.strip().splitlines()) == 1


def test_invalid_setup_json_is_named(tmp_path, capsys):
    (tmp_path / "setup.json").write_text("{bad")
    code = main(["diagnose", str(tmp_path)])
    err = capsys.readouterr().err
    assert code == 2 and "setup.json" in err and "not valid JSON" in err


def test_a_missing_time_record_is_named(tmp_path, capsys):
    (tmp_path / "setup.json").write_text(json.dumps({"files": ["time/1012+X_1.uff"]}))
    code = main(["diagnose", str(tmp_path)])
    err = capsys.readouterr().err
    assert code == 2 and "1012+X_1.uff" in err and "missing" in err


def test_max_effects_must_be_positive(tmp_path, capsys):
    (tmp_path / "setup.json").write_text(json.dumps({"files": []}))
    code = main(["diagnose", str(tmp_path), "--max-effects", "0"])
    err = capsys.readouterr().err
    assert code == 2 and "max-effects" in err
