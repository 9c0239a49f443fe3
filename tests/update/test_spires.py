"""The inactive-spires search against the spring test (Lisitano et al. 2021, Appendix A, Table A1).

Rollo's model file declares its spring test (``[spires]``: Table A1 and the overrides of
``data/models/spring_test_a1.toml``); the search runs on that compact spring, whose dimensions were
fitted to Table A1's Num. column *with 2 inactive spires per end* (docs/calibrate_spring_test.py).
That the search then lands on 2 per end against the Exp. column is a calibration regression (the
test named so): it checks that the fit and the search agree, it is not evidence that the spring
has two inactive spires. What the search can be trusted for is tested on a known answer below
(a spring test made by the model with 1 and 3 locked spires: the two ends told apart).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from correlation.cli import main
from correlation.fe.model import default_model_path, load_model, read_overrides
from correlation.update.parameters import DampingSettings, SpiresSettings, UpdateSettings, UpdateSetup
from correlation.update.spires import (
    SpringTest,
    declared_spring_overrides,
    declared_spring_test,
    evaluate_spires,
    read_spring_test,
    search_inactive_spires,
    with_inactive_spires_per_end,
)
from ema.errors import InputError
from ema.resources import data_path

# the files the library reads (in a wheel install under site-packages, not the checkout's data/)
TABLE_A1 = data_path("tables", "table_a1.csv")
COMPACT = data_path("models", "spring_test_a1.toml")
#: Rollo's spring-test files wherever they lie (the shipped copy and the checkout's), for the traps
ROLLO_SPRING_FILES = {p.resolve() for p in (TABLE_A1, COMPACT)} | {
    (Path(__file__).resolve().parents[2] / "data" / part).resolve() for part in ("tables/table_a1.csv", "models/spring_test_a1.toml")
}


def compact_spring_overrides() -> dict[str, float]:
    return read_overrides(COMPACT)


@pytest.fixture(scope="module")
def compact_search():
    return search_inactive_spires()


def test_table_a1_exp_column_is_the_default_target():
    # Table A1, Exp. column: 29.6–35.0 (two planes), 95.16, 105.98, 187.47–210.32 Hz; Rollo's file declares both
    assert declared_spring_test() == TABLE_A1 and declared_spring_overrides() == compact_spring_overrides()
    target = read_spring_test(declared_spring_test())
    assert target.descriptions == ("1st bending", "1st bending", "1st axial", "1st torsional", "2nd bending", "2nd bending")
    assert target.frequency.tolist() == [29.6, 35.0, 95.16, 105.98, 187.47, 210.32]
    assert read_spring_test(TABLE_A1).frequency.tolist() == target.frequency.tolist()


def test_calibration_regression_search_on_table_a1_lands_on_two_spires_per_end(compact_search):
    # A calibration regression (module notes): the spring was fitted with 2 spires per end; Appendix
    # A: "two spires for each extremity of the spring" minimise the frequency difference.
    result = compact_search
    assert result.n_inactive == {"base": 2.0, "top": 2.0} and not result.at_bound
    assert len(result.candidates) == 25 and {(c.base, c.top) for c in result.candidates} == {(b, t) for b in range(5) for t in range(5)}
    costs = sorted(c.cost for c in result.candidates)
    assert costs[0] < costs[1]  # a unique optimum
    best = result.best
    assert best.frequency.shape == (6,) and not best.by_frequency.any()
    # the residuals are relative errors against the Exp. values, plane by plane
    assert np.allclose(best.residual, best.frequency / result.target.frequency - 1.0, rtol=0, atol=1e-15)
    # what the search gave before the spring test was the model file's declaration (pinned)
    assert result.target.source == str(TABLE_A1) and dict(result.overrides) == compact_spring_overrides()
    assert best.frequency == pytest.approx([30.21622278944472, 30.285746317733068, 95.2770003096732, 97.89253261788392,
                                            198.03804054513415, 198.76692422890036], rel=1e-7)
    assert best.cost == pytest.approx(0.030595717248036773, rel=1e-6)


def test_every_candidate_is_reported_in_the_json(capsys):
    assert main(["spires", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["n_inactive"] == {"base": 2.0, "top": 2.0}
    assert len(out["candidates"]) == 25 and all(len(c["residual"]) == 6 for c in out["candidates"])
    assert out["spring"] == "test_spring" and out["overrides"] == compact_spring_overrides()


def test_the_two_ends_are_told_apart():
    # A "measured" spring test made by the model itself with 1 locked spire at the base and 3 at the
    # top: the search must return exactly that asymmetric candidate, with zero residual.
    model = load_model(config="spring-test", overrides=compact_spring_overrides())
    variant = with_inactive_spires_per_end(model, 1, 3)
    modes = variant.modes(10, method="lanczos")
    keep = [k for k, d in enumerate(modes.descriptions) if d in ("1st bending", "1st axial", "1st torsional", "2nd bending")][:6]
    target = SpringTest(tuple(modes.descriptions[k] for k in keep), modes.frequency[keep], source="synthetic")
    result = search_inactive_spires(target)
    assert result.n_inactive == {"base": 1.0, "top": 3.0}
    assert result.best.max_error < 1e-9
    mirrored = next(c for c in result.candidates if (c.base, c.top) == (3.0, 1.0))
    assert mirrored.max_error > 1e-3


def test_per_end_links_equal_the_symmetric_ones_when_both_ends_agree():
    model = load_model(config="spring-test", overrides=compact_spring_overrides())
    a = with_inactive_spires_per_end(model, 3, 3).structure.rigid_links
    b = model.with_inactive_spires(3).structure.rigid_links
    assert a == b
    with pytest.raises(InputError, match="leave no active spire out of 15"):
        with_inactive_spires_per_end(model, 8, 7)
    with pytest.raises(InputError, match="multiple of 1/8"):
        with_inactive_spires_per_end(model, 1.1, 2)


def test_the_interval_rule_is_reported_as_it_comes(compact_search):
    # With Table A1's ranges read as intervals (any value inside fits) the optimum moves; this pins
    # what docs/updating.md reports, it is not a target.
    interval = search_inactive_spires(range_rule="interval")
    assert interval.n_inactive == {"base": 2.0, "top": 3.0}
    assert interval.best.cost == pytest.approx(0.0031329757660831115, rel=1e-6)
    planes_22 = next(c for c in compact_search.candidates if (c.base, c.top) == (2.0, 2.0))
    interval_22 = next(c for c in interval.candidates if (c.base, c.top) == (2.0, 2.0))
    assert interval_22.cost < planes_22.cost  # inside a range counts as exact under "interval"


def test_the_robot_spring_cannot_reach_table_a1():
    # docs/model.md: the robot-sized module spring has its axial mode near 16 Hz against 95 Hz.
    robot = search_inactive_spires(overrides="own")
    assert min(c.rms for c in robot.candidates) > 0.5 and dict(robot.overrides) == {}
    assert robot.n_inactive == {"base": 4.0, "top": 4.0} and robot.best.cost == pytest.approx(2.4571162703818126, rel=1e-6)


def test_a_measured_spring_test_csv(tmp_path):
    path = tmp_path / "spring.csv"
    path.write_text("# lab, 2024\ndescription,frequency_hz\n1st bending,30.1\n1st bending,30.4\n1st axial,95.0\n")
    target = read_spring_test(path)
    assert target.groups == {"1st bending": pytest.approx(np.array([30.1, 30.4])), "1st axial": pytest.approx(np.array([95.0]))}
    assert target.lines == (3, 4, 5)
    model = load_model(config="spring-test", overrides=compact_spring_overrides())
    cand = evaluate_spires(model, 2, 2, target)
    assert cand.frequency.shape == (3,) and cand.descriptions == ("1st bending", "1st bending", "1st axial")


@pytest.mark.parametrize(
    ("text", "record", "field", "message"),
    [
        ("mode,frequency_hz\n1,30\n", 1, "description", "expected a 'description' column"),
        ("description,f\n1st bending,30\n", 1, "frequency_hz", "expected columns exp_low_hz and exp_high_hz"),
        ("description,frequency_hz\n1st bending,abc\n", 2, "frequency_hz", "expected a number; got 'abc'"),
        ("description,frequency_hz\n1st bending,-3\n", 2, "frequency_hz", "> 0 Hz; got -3"),
        ("description,exp_low_hz,exp_high_hz\n1st bending,35,29\n", 2, "exp_low_hz", "is above exp_high_hz"),
        ("description,frequency_hz\n,30\n", 2, "description", "description is empty"),
    ],
)
def test_bad_spring_test_tables_name_file_line_and_column(tmp_path, text, record, field, message):
    path = tmp_path / "bad.csv"
    path.write_text(text)
    with pytest.raises(InputError, match=message) as info:
        read_spring_test(path)
    assert info.value.file == str(path) and info.value.record == record and info.value.field == field


def test_spires_command_on_a_bad_table_exits_2_with_one_line(tmp_path, capsys):
    path = tmp_path / "bad.csv"
    path.write_text("description,frequency_hz\n1st bending,x\n")
    assert main(["spires", str(path)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and str(path) in err[0] and "record 2" in err[0]


# ------------------------------------------------------------------ a model that declares no spring test
def _undeclared(tmp_path: Path) -> Path:
    """Rollo's model file without its [spires] table (its spring-test configuration: the module spring)."""
    text = default_model_path().read_text(encoding="utf-8")
    start = text.index("[spires]\n")
    end = text.index("\n[", start + 1)
    path = tmp_path / "undeclared.toml"
    path.write_text(text[:start] + text[end + 1:], encoding="utf-8")
    return path


@pytest.fixture
def opened(monkeypatch):
    """Every path read through Path.read_text while the test runs."""
    seen: list[Path] = []
    original = Path.read_text

    def recording(self, *args, **kwargs):
        seen.append(Path(self).resolve())
        return original(self, *args, **kwargs)

    monkeypatch.setattr(Path, "read_text", recording)
    return seen


def test_a_model_without_a_declaration_searches_its_own_spring_and_reads_no_rollo_table(tmp_path, opened):
    path = _undeclared(tmp_path)
    assert declared_spring_test(path) is None and declared_spring_overrides(path) == {}
    # a known answer made by the file's own spring, 1 locked spire at the base, 2 at the top: zero
    # residual there only if the search runs on that spring (the compact one of Rollo's declaration differs)
    model = load_model(path, config="spring-test")
    modes = with_inactive_spires_per_end(model, 1, 2).modes(8, method="lanczos")
    flex = ~np.asarray(modes.rigid)
    target = SpringTest(tuple(d for d, k in zip(modes.descriptions, flex) if k)[:4], np.asarray(modes.frequency)[flex][:4], source="own")
    result = search_inactive_spires(target, model_path=path, max_inactive=2)
    assert result.n_inactive == {"base": 1.0, "top": 2.0} and result.best.max_error < 1e-9
    assert dict(result.overrides) == {}
    assert not ROLLO_SPRING_FILES & set(opened) and path.resolve() in opened


def test_a_model_without_a_declared_test_needs_one_given(tmp_path, capsys, opened):
    path = _undeclared(tmp_path)
    with pytest.raises(InputError) as info:
        search_inactive_spires(model_path=path)
    assert (info.value.file, info.value.record, info.value.field) == (str(path), "spires", "test")
    assert main(["spires", "--model", str(path)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and str(path) in err[0] and "declares none" in err[0]
    assert not ROLLO_SPRING_FILES & set(opened)


def test_a_declared_file_that_does_not_exist_is_refused_naming_table_and_key(tmp_path):
    path = _undeclared(tmp_path)
    path.write_text(path.read_text(encoding="utf-8") + '\n[spires]\ntest = "missing.csv"\n', encoding="utf-8")
    with pytest.raises(InputError) as info:
        declared_spring_test(path)
    assert (info.value.file, info.value.record, info.value.field) == (str(path), "spires", "test")


def test_the_update_skips_the_search_saying_why_when_no_spring_test_is_declared(tmp_path):
    from correlation.compare.geometry import map_dofs, reduce_modes
    from correlation.update.workflow import run_update

    toy = Path(__file__).resolve().parents[1] / "data" / "toy_walker.toml"
    model = load_model(toy)
    modes = model.modes(8)
    test = reduce_modes(modes, map_dofs([d for p in model.points for d in model.point(p).dofs((1, 2, 3))], model), damping=0.02)
    setup = UpdateSetup((), UpdateSettings(config=model.config, modes=8), SpiresSettings(search=True), DampingSettings(fit=False))
    lines: list[str] = []
    run = run_update(test, setup, model_path=toy, progress=lines.append)
    assert run.spires is None
    assert [l for l in lines if l.startswith("spires")] == ["spires: skipped (no spring test in the parameter file's [spires] test, and the model file declares none)"]
