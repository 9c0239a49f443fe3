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


def _resonator_row(region):
    """A selected resonator as ``Diagnosis.effects()`` reports it (the subsystem as a candidate of its own)."""
    return {"type": "resonator", "region": "1020+X", "value": 0.23, "interval_90": [0.2, 0.26], "score": 80.0, "level": "point", "size": 0.23,
            "selected": True, "attachment": {"dof": "1020+X", "point": "hammer_14", "region": region},
            "parameters": {"resonator_tuning": {"value": 8.1, "unit": "Hz", "uncertainty": 0.01, "interval_90": [8.08, 8.12]}}}


def test_a_selected_resonator_flags_an_out_of_library_case_where_it_is_attached():
    """An explained verdict whose effect is a resonator is the subsystem claim (flagged), and
    "where" is its attachment's part — right at the truth's part, wrong elsewhere, whatever the
    localisation ranks first."""
    case = draw_case(21, 3)  # 0.227 kg tuned to 8.13 Hz at hammer_14, in motor_right
    assert case.ool["type"] == "resonator" and case.ool["where"] == ["motor_right"]
    right = score_case(case, _result("explained", [_resonator_row("motor_right")]))
    assert right.flagged is True and right.where_right is True
    wrong = score_case(case, _result("explained", [_resonator_row("top_beam")]))
    assert wrong.flagged is True and wrong.where_right is False


def test_a_selected_resonator_is_a_false_alarm_in_a_null_case_and_spurious_beside_a_truth():
    null = draw_case(21, 0)
    s = score_case(null, _result("explained", [_resonator_row("motor_right")]))
    assert s.false_alarm is True and s.spurious is True
    single = draw_case(21, 7)
    s = score_case(single, _result("explained", [_row(single), _resonator_row("motor_right")]))
    assert s.top1 is True and s.spurious is True
