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
