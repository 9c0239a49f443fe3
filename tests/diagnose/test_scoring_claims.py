"""The blind scorer counts a reported unmodelled subsystem as what it is, a claim about the
structure: an out-of-library flag where the truth is out of the library, a false alarm in a null
case, a spurious finding beside a known truth (docs/diagnosis.md, "The blind suite")."""

from __future__ import annotations

from correlation.diagnose.blind import draw_case
from correlation.diagnose.scoring import score_case

SUBSYSTEM = [{"frequency_hz": 28.31, "region": "upper_module_left", "point": "knee_left", "fit": None}]


def _result(verdict, effects=(), subsystems=()):
    return {"verdict": verdict, "effects": list(effects), "subsystems": list(subsystems), "where": {"regions": []}, "gap": {}}


def _row(case, k=0):
    e = case.effects[k]
    v = float(e["value"])
    return {"type": e["type"], "region": e["target"], "value": v, "interval_90": [v * 0.99, v * 1.01], "score": 100.0, "level": "group",
            "size": v - 1.0, "selected": True}


def test_a_subsystem_in_a_null_case_is_a_false_alarm():
    case = draw_case(21, 0)
    assert case.kind == "null"
    assert score_case(case, _result("no significant gap")).false_alarm is False
    s = score_case(case, _result("no significant gap", subsystems=SUBSYSTEM))
    assert s.false_alarm is True and s.spurious is True


def test_a_subsystem_beside_a_right_effect_is_spurious():
    case = draw_case(21, 7)  # all springs' stiffness
    assert case.kind == "single"
    right = score_case(case, _result("explained", [_row(case)]))
    assert right.top1 is True and right.spurious is False
    s = score_case(case, _result("explained", [_row(case)], SUBSYSTEM))
    assert s.top1 is True and s.spurious is True


def test_a_subsystem_flags_an_out_of_library_case():
    case = draw_case(21, 3)  # a resonator
    assert case.kind == "out_of_library"
    assert score_case(case, _result("explained")).flagged is False
    assert score_case(case, _result("explained", subsystems=SUBSYSTEM)).flagged is True
    assert score_case(case, _result("unexplained")).flagged is True
