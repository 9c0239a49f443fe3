"""Small validation helpers shared by the data containers (not public API)."""

from __future__ import annotations

import copyreg
from types import MappingProxyType
from typing import Any, Mapping

import numpy as np

from .errors import InputError

__all__ = ["frozen_array", "frozen_mapping", "require_finite"]


def frozen_array(value: Any, *, dtype: Any, field: str, ndim: int | None = None) -> np.ndarray:
    """A read-only copy of ``value`` as an array of ``dtype`` (complex input to a real dtype is refused)."""
    try:
        raw = np.asarray(value)
    except Exception as err:  # numpy's own errors vary: ragged lists, objects …
        raise InputError(f"cannot be read as an array: {err}", field=field) from err
    if np.issubdtype(raw.dtype, np.complexfloating) and not np.issubdtype(np.dtype(dtype), np.complexfloating):
        raise InputError("must be real; got complex values", field=field)
    if raw.dtype == object or raw.dtype.kind in "USV":
        raise InputError(f"must be numeric; got dtype {raw.dtype}", field=field)
    if raw.dtype == np.dtype(dtype) and _immutable(raw):
        array = raw  # already read-only all the way down (e.g. a view of a frozen array): no copy
    else:
        array = np.array(raw, dtype=dtype, copy=True)
    if ndim is not None and array.ndim != ndim:
        raise InputError(f"must have {ndim} dimension(s); got shape {array.shape}", field=field)
    array.setflags(write=False)
    return array


def _immutable(array: np.ndarray) -> bool:
    """True if neither ``array`` nor any array it is a view of can be written."""
    a: Any = array
    while isinstance(a, np.ndarray):
        if a.flags.writeable:
            return False
        a = a.base
    return a is None or isinstance(a, (bytes,))


def require_finite(array: np.ndarray, *, field: str) -> None:
    """Refuse NaN and Inf, naming the first bad index."""
    bad = ~np.isfinite(array)
    if bad.any():
        index = tuple(int(i) for i in np.argwhere(bad)[0])
        raise InputError(f"holds NaN or Inf (first at index {index})", field=field)


def _pickle_mappingproxy(m: MappingProxyType) -> tuple:
    return MappingProxyType, (dict(m),)


# read-only mappings pickle as copies (so that the containers travel to Dask workers)
copyreg.pickle(MappingProxyType, _pickle_mappingproxy)


def frozen_mapping(value: Mapping[str, Any] | None) -> Mapping[str, Any]:
    """A read-only view of a copy of ``value`` (``{}`` for None)."""
    return MappingProxyType(dict(value or {}))
