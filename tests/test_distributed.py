"""Serial and Dask runs of the same pure tasks give identical results, in input order."""

from __future__ import annotations

import numpy as np
import pytest

from correlation.distributed import map_tasks


def _task(seed: int) -> tuple[int, float]:
    # a pure function of its input: a seeded random computation
    rng = np.random.default_rng(seed)
    return seed, float(np.linalg.eigvalsh(np.cov(rng.standard_normal((6, 50))))[-1])


def test_serial_and_local_dask_agree():
    pytest.importorskip("dask.distributed")
    seeds = list(range(8))
    serial = map_tasks(_task, seeds)
    distributed = map_tasks(_task, seeds, scheduler="local", workers=2)
    assert serial == distributed and [s for s, _ in distributed] == seeds


def _scaled(seed: int, *, matrix: np.ndarray, extra: tuple = ()) -> float:
    return float(_task(seed)[1] * matrix.sum()) + len(extra)


def test_shared_arguments_reach_every_task_on_an_open_client():
    pytest.importorskip("dask.distributed")
    from correlation.distributed import dask_client

    matrix = np.arange(12.0).reshape(3, 4)
    serial = map_tasks(_scaled, range(5), shared={"matrix": matrix})
    assert serial == [_task(k)[1] * 66.0 for k in range(5)]
    with dask_client("local", workers=2) as client:
        first = map_tasks(_scaled, range(5), shared={"matrix": matrix}, client=client)
        second = map_tasks(_scaled, range(5), shared={"matrix": 2 * matrix}, client=client)  # the same client, new shared data
        empty = map_tasks(_scaled, range(2), shared={"matrix": matrix, "extra": ()}, client=client)  # a sequence goes whole
        pair = map_tasks(_scaled, range(2), shared={"matrix": matrix, "extra": ("a", "b")}, client=client)
    assert first == serial and second == [2 * v for v in serial]
    assert empty == serial[:2] and pair == [v + 2 for v in serial[:2]]
