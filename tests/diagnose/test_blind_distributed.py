"""The blind suite on a local Dask cluster gives the same diagnoses as the serial run (issue 10,
item 4): the same pure per-case function (:func:`correlation.diagnose.blind.run_blind_task`)
through :func:`correlation.distributed.map_tasks`."""

from __future__ import annotations

import pytest

from correlation.diagnose.blind import BlindTask, run_suite


def _comparable(score, result):
    s = {k: v for k, v in score.__dict__.items() if k != "seconds"}
    r = {k: v for k, v in result.items() if k != "timings_s"}
    return s, r


def test_dask_and_serial_blind_runs_agree(tmp_path):
    pytest.importorskip("dask.distributed")
    # two tiny cases of suite 5: a null case and a single-effect case
    # (the same work folder for both runs: a case's folder is removed once it is diagnosed)
    tasks = [BlindTask(5, 0, str(tmp_path), kind="null"), BlindTask(5, 1, str(tmp_path), kind="single")]
    serial = run_suite(tasks)
    distributed = run_suite(tasks, scheduler="local", workers=2)
    assert len(serial) == len(distributed) == 2
    for (s1, r1), (s2, r2) in zip(serial, distributed):
        assert _comparable(s1, r1) == _comparable(s2, r2)
    assert [s.kind for s, _ in distributed] == ["null", "single"]
