"""The binary dataset 58 fast path of the writer against pyuff's own writer, byte for byte."""

from __future__ import annotations

import numpy as np
import pyuff
import pytest

from ema import DOF
from ema.records import Hit
from ema.io import uff
from ema.io.uff import _bytes_58b, _dset58, _plain_58b


def _pyuff_bytes(tmp_path, dset) -> bytes:
    piece = tmp_path / "piece.uff"
    piece.unlink(missing_ok=True)
    pyuff.UFF(str(piece)).write_sets([dict(dset)], mode="add")
    return piece.read_bytes()


@pytest.mark.parametrize("kind", ["force", "response", "coherence", "nan", "float32"])
def test_the_fast_binary_58_is_pyuffs_byte_for_byte(tmp_path, kind):
    rng = np.random.default_rng(5)
    data = rng.normal(size=1031) * 10.0 ** rng.uniform(-8, 3, 1031)
    args = dict(func_type=1, response=DOF(3030, 2), reference=DOF(11, -3), x0=-0.01, dx=1 / 512, data=data, ordinate_si="m/s^2",
                abscissa_si="s", binary=True, ids={"load_case_id": 4, "id1": "Response 3030+Y hit 4", "id3": "2026-12-16"})
    if kind == "force":
        args.update(reference=None, ordinate_si="N")
    elif kind == "coherence":
        args.update(func_type=6, ordinate_si="1", abscissa_si="Hz", x0=0.0, dx=0.25, data=rng.uniform(0, 1, 1031))
    elif kind == "nan":
        data[[3, 70]] = np.nan
        data[5] = np.inf
    elif kind == "float32":
        args.update(data=data.astype(np.float32))
    dset = _dset58(**args)
    assert _plain_58b(dset)
    assert _bytes_58b(dset) == _pyuff_bytes(tmp_path, dset)


def test_sets_the_fast_path_does_not_write_go_to_pyuff():
    frf = _dset58(func_type=4, response=DOF(1, 1), reference=DOF(2, 1), x0=0.0, dx=0.25, data=np.ones(8, complex), ordinate_si="m/s^2/N",
                  abscissa_si="Hz", binary=True, ids={})
    ascii_ = _dset58(func_type=1, response=DOF(1, 1), reference=None, x0=0.0, dx=0.25, data=np.ones(8), ordinate_si="N", abscissa_si="s",
                     binary=False, ids={})
    assert not _plain_58b(frf) and not _plain_58b(ascii_) and not _plain_58b({"type": 151})


def test_a_time_file_is_the_one_pyuff_alone_writes(tmp_path, monkeypatch):
    rng = np.random.default_rng(2)
    hit = Hit(512.0, DOF(11, -3), rng.normal(size=2048), (DOF(3030, 2), DOF(4, 1)), rng.normal(size=(2, 2048)) * 1e-3, pretrigger=0.01,
              metadata={"date": "2026-12-16"})
    fast, slow = tmp_path / "fast.uff", tmp_path / "slow.uff"
    created = uff.datetime(2026, 12, 16, 12, 0, 0)
    uff.write_time(fast, [hit, hit], binary=True, created=created)
    monkeypatch.setattr(uff, "_plain_58b", lambda dset: False)
    uff.write_time(slow, [hit, hit], binary=True, created=created)
    assert fast.read_bytes() == slow.read_bytes()
    back = uff.read_time(fast)
    assert np.array_equal(back[0].response, hit.response) and np.array_equal(back[0].force, hit.force)
