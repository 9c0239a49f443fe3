"""Shape correlation: MAC, MACX, AutoMAC and the modal scale factor — the one home of these formulas.

Shapes are arrays ``(n_dofs, n_modes)`` (one mode per column, as ``ModalModel.shapes``),
real or complex, both sets at the same DOFs in the same order (see
:func:`correlation.compare.align.common_shapes` for two models with DOF labels).

MAC (Allemang & Brown 1982)::

    MAC(a, b) = |aᴴb|² / ((aᴴa)(bᴴb))

MACX, the MAC for complex modes (Vacher, Jacquier & Bucharles 2010; Eq. 4 of Lisitano et al.
2021)::

    MACX(a, b) = (|aᴴb| + |aᵀb|)² / ((aᴴa + |aᵀa|)(bᴴb + |bᵀb|))

MACX equals MAC for real vectors, is invariant to a complex scaling and to the conjugation
of either vector, and lies in [0, 1]. It does not penalise complexity: against a real vector
``b``, ``MACX = MAC · 2aᴴa / (aᴴa + |aᵀa|) ≥ MAC``, and a circular complex mode
(``a = u + iw`` with ``u ⟂ w``, ``|u| = |w|``) reads MACX = 1 against ``u`` while MAC = 0.5.
Always show MAC and the test mode's MPC (:func:`ema.complexity.mpc`) beside it.

Two layers, one formula: :func:`correlation_matrix` and :func:`paired_correlation` are the
vectorised kernels (no checks; a zero vector correlates 0 with anything; an optional symmetric
weight matrix such as a mass matrix) that inner loops call (stabilization, pole clustering,
mode tracking in the updating); :func:`subspace_correlation` is the MAC of a shape with a set
of close modes taken together (the higher-order MAC of D'Ambrogio & Fregolent 2003); :func:`mac`,
:func:`macx`, :func:`mac_matrix`,
:func:`macx_matrix`, :func:`automac` check their input and refuse zero vectors.
:mod:`correlation.compare` re-exports the public names.
"""

from __future__ import annotations

from typing import Any, Literal

import numpy as np

from .errors import InputError

__all__ = [
    "mac",
    "macx",
    "mac_matrix",
    "macx_matrix",
    "automac",
    "automacx",
    "msf",
    "correlation_matrix",
    "paired_correlation",
    "subspace_correlation",
    "macx_gradient",
    "as_shape_matrix",
    "as_shape_vector",
    "require_nonzero",
]

Measure = Literal["mac", "macx"]


def _weighted(weight: Any, x: np.ndarray) -> np.ndarray:
    return x if weight is None else weight @ x


def _ratio(num: np.ndarray, den: np.ndarray) -> np.ndarray:
    return np.divide(num, den, out=np.zeros(np.broadcast(num, den).shape), where=den > 0)


def correlation_matrix(a: np.ndarray, b: np.ndarray, *, measure: Measure = "mac", weight: Any = None) -> np.ndarray:
    """MAC or MACX between every column of ``a`` and every column of ``b`` (no checks).

    Parameters
    ----------
    a, b
        Arrays ``(n_dofs, n_a)`` and ``(n_dofs, n_b)``, real or complex.
    measure
        ``"mac"`` or ``"macx"`` (see the module notes).
    weight
        Optional symmetric ``(n_dofs, n_dofs)`` matrix (dense or sparse) put between the vectors,
        ``aᴴWb`` for ``aᴴb``: a mass matrix gives the mass-weighted MAC.

    Returns
    -------
    numpy.ndarray
        Real ``(n_a, n_b)``; 0 wherever a column is all zeros.
    """
    wa = _weighted(weight, a)
    wb = _weighted(weight, b)
    aa = np.real(np.sum(a.conj() * wa, axis=0))  # aᴴWa
    bb = np.real(np.sum(b.conj() * wb, axis=0))
    ab = np.abs(a.conj().T @ wb)  # |aᴴWb|
    if measure == "mac":
        return _ratio(ab**2, np.outer(aa, bb))
    if measure != "macx":
        raise InputError(f"measure must be 'mac' or 'macx'; got {measure!r}", field="measure")
    abt = np.abs(a.T @ wb)  # |aᵀWb|
    at = np.abs(np.sum(a * wa, axis=0))  # |aᵀWa|
    bt = np.abs(np.sum(b * wb, axis=0))
    return _ratio((ab + abt) ** 2, np.outer(aa + at, bb + bt))


def paired_correlation(a: np.ndarray, b: np.ndarray, *, measure: Measure = "mac") -> np.ndarray:
    """MAC or MACX of column ``j`` of ``a`` with column ``j`` of ``b``, for every ``j`` (no checks).

    The diagonal of :func:`correlation_matrix` without the off-diagonal work: ``a`` and ``b``
    of the same shape ``(n_dofs, n)``; returns ``n`` values, 0 where a column is all zeros.
    """
    aa = np.sum(np.abs(a) ** 2, axis=0)
    bb = np.sum(np.abs(b) ** 2, axis=0)
    ab = np.abs(np.sum(a.conj() * b, axis=0))
    if measure == "mac":
        return _ratio(ab**2, aa * bb)
    if measure != "macx":
        raise InputError(f"measure must be 'mac' or 'macx'; got {measure!r}", field="measure")
    abt = np.abs(np.sum(a * b, axis=0))
    at = np.abs(np.sum(a * a, axis=0))
    bt = np.abs(np.sum(b * b, axis=0))
    return _ratio((ab + abt) ** 2, (aa + at) * (bb + bt))


def subspace_correlation(a: np.ndarray, basis: np.ndarray) -> np.ndarray:
    """The MAC of each column of ``a`` with the subspace spanned by the columns of ``basis``
    (no checks): ``‖P a‖² / ‖a‖²``, ``P`` the orthogonal projector on the (complex) span — the
    largest MAC of ``a`` with any combination of the basis' columns, i.e. the squared cosine of
    the angle between ``a`` and the span (the higher-order MAC of D'Ambrogio & Fregolent,
    "Higher-order MAC for the correlation of close and multiple modes", MSSP 17, 2003). Two modes
    closer than an identification separates come out as any two combinations of them: each
    identified shape is then judged against their span, which no rotation within it changes.

    ``a`` is ``(n_dofs, n)`` or ``(n_dofs,)``, ``basis`` ``(n_dofs, k)`` with independent
    columns; returns ``n`` values (a scalar array for a vector), 0 for a zero column or an empty
    basis: ``Re(pᴴ G⁻¹ p)/aᴴa`` with ``p = Bᴴa`` and ``G = BᴴB``, at most 1."""
    a = np.asarray(a)
    b = np.asarray(basis)
    a2 = a[:, None] if a.ndim == 1 else a
    if b.size == 0:
        out = np.zeros(a2.shape[1])
    else:
        bh = b.conj().T
        products = bh @ a2
        inside = np.sum(np.real(products.conj() * np.linalg.solve(bh @ b, products)), axis=0)
        out = np.minimum(_ratio(inside, np.sum(np.abs(a2) ** 2, axis=0)), 1.0)
    return out[0] if a.ndim == 1 else out


def macx_gradient(a: np.ndarray, b: np.ndarray) -> tuple[float, np.ndarray]:
    """MACX of a complex shape ``a`` with a real shape ``b``, and ∂MACX/∂b.

    For real ``b``, ``|aᴴb| = |aᵀb|`` and ``|bᵀb| = bᵀb``, so
    ``MACX = 2|aᵀb|² / ((aᴴa + |aᵀa|) bᵀb)`` (Vacher et al. 2010; Eq. 4 of Lisitano et al. 2021),
    whose gradient in ``b`` is ``k (2 Re(c̄ a)/g − 2|c|² b/g²)`` with ``c = aᵀb``, ``g = bᵀb``,
    ``k = 2/(aᴴa + |aᵀa|)``.
    """
    a = np.asarray(a, dtype=complex)
    b = np.asarray(b, dtype=float)
    c = complex(a @ b)
    g = float(b @ b)
    k = 2.0 / (float(np.real(np.vdot(a, a))) + abs(complex(a @ a)))
    value = k * abs(c) ** 2 / g
    grad = k * (2.0 * np.real(np.conj(c) * a) / g - abs(c) ** 2 * 2.0 * b / g**2)
    return float(value), grad


# ---------------------------------------------------------------------------------------------
# Checked forms


def as_shape_matrix(value: Any, *, field: str) -> np.ndarray:
    """A complex ``(n_dofs, n_modes)`` array; a 1-D vector is taken as one mode.

    Raises :class:`ema.errors.InputError` naming ``field`` for non-numeric, ragged, empty or
    non-finite input.
    """
    try:
        array = np.asarray(value)
    except Exception as err:  # ragged lists, objects …
        raise InputError(f"cannot be read as an array: {err}", field=field) from err
    if array.dtype == object or array.dtype.kind not in "biufc":
        raise InputError(f"must be numeric; got dtype {array.dtype}", field=field)
    if array.ndim == 1:
        array = array[:, None]
    if array.ndim != 2:
        raise InputError(f"must have shape (n_dofs, n_modes); got shape {array.shape}", field=field)
    if array.shape[0] == 0:
        raise InputError("has no DOFs (shape has 0 rows)", field=field)
    array = array.astype(complex)
    bad = ~np.isfinite(array)
    if bad.any():
        index = tuple(int(i) for i in np.argwhere(bad)[0])
        raise InputError(f"holds NaN or Inf (first at index {index})", field=field)
    return array


def as_shape_vector(value: Any, *, field: str) -> np.ndarray:
    """A complex 1-D shape vector (checked as :func:`as_shape_matrix`)."""
    array = np.asarray(value)
    if array.ndim != 1:
        raise InputError(f"must be one shape vector (1-D); got shape {array.shape}", field=field)
    return as_shape_matrix(array, field=field)[:, 0]


def require_nonzero(norms: np.ndarray, *, field: str) -> None:
    """Refuse all-zero shape vectors (``norms`` per column), whose correlation is 0/0."""
    zero = np.flatnonzero(norms == 0)
    if zero.size:
        raise InputError(f"mode (column) {int(zero[0])} is all zeros; a correlation with it is undefined", field=field)


def _same_dofs(a: np.ndarray, b: np.ndarray, *, names: tuple[str, str]) -> None:
    """Both sets must be given at the same DOFs (same number of rows)."""
    if a.shape[0] != b.shape[0]:
        raise InputError(
            f"{names[0]} has {a.shape[0]} DOFs and {names[1]} has {b.shape[0]}; both sets must be given at the same DOFs",
            field=names[1],
        )


def _checked(a: np.ndarray, b: np.ndarray, measure: Measure) -> np.ndarray:
    require_nonzero(np.sum(np.abs(a) ** 2, axis=0), field="a")
    require_nonzero(np.sum(np.abs(b) ** 2, axis=0), field="b")
    return correlation_matrix(a, b, measure=measure)


def _matrix(a: Any, b: Any, measure: Measure) -> np.ndarray:
    a = as_shape_matrix(a, field="a")
    b = as_shape_matrix(b, field="b")
    _same_dofs(a, b, names=("a", "b"))
    return _checked(a, b, measure)


def _pair(a: Any, b: Any, measure: Measure) -> float:
    a = as_shape_vector(a, field="a")
    b = as_shape_vector(b, field="b")
    _same_dofs(a[:, None], b[:, None], names=("a", "b"))
    return float(_checked(a[:, None], b[:, None], measure)[0, 0])


def mac(a: Any, b: Any) -> float:
    """Modal assurance criterion of two shape vectors, ``|aᴴb|² / ((aᴴa)(bᴴb))``.

    Parameters
    ----------
    a, b
        Shape vectors (1-D, real or complex) at the same DOFs.

    Returns
    -------
    float
        MAC in [0, 1]: 1 for proportional vectors (any complex factor), 0 for orthogonal ones.
    """
    return _pair(a, b, "mac")


def macx(a: Any, b: Any) -> float:
    """MAC for complex modes (MACX), Eq. 4 of Lisitano et al. (2021), in [0, 1].

    ``(|aᴴb| + |aᵀb|)² / ((aᴴa + |aᵀa|)(bᴴb + |bᵀb|))`` of two shape vectors at the same DOFs, as
    :func:`mac` takes them; see the module notes on reading it beside MAC and MPC.
    """
    return _pair(a, b, "macx")


def mac_matrix(a: Any, b: Any) -> np.ndarray:
    """MAC between every mode of ``a`` and every mode of ``b``.

    Parameters
    ----------
    a
        Shapes ``(n_dofs, n_a)``; a 1-D vector counts as one mode.
    b
        Shapes ``(n_dofs, n_b)`` at the same DOFs.

    Returns
    -------
    numpy.ndarray
        Real array ``(n_a, n_b)``; entry ``[i, j]`` is ``MAC(a[:, i], b[:, j])``.
    """
    return _matrix(a, b, "mac")


def macx_matrix(a: Any, b: Any) -> np.ndarray:
    """MACX between every mode of ``a`` and every mode of ``b``.

    Parameters
    ----------
    a
        Shapes ``(n_dofs, n_a)`` (typically the complex test shapes); 1-D counts as one mode.
    b
        Shapes ``(n_dofs, n_b)`` at the same DOFs (FE shapes, real or complex).

    Returns
    -------
    numpy.ndarray
        Real array ``(n_a, n_b)``; entry ``[i, j]`` is ``MACX(a[:, i], b[:, j])``.
    """
    return _matrix(a, b, "macx")


def automac(shapes: Any) -> np.ndarray:
    """AutoMAC of one set: ``mac_matrix(shapes, shapes)``, shape ``(n_modes, n_modes)``.

    Off-diagonal terms near 1 flag modes the DOF set cannot tell apart (spatial aliasing).
    """
    return mac_matrix(shapes, shapes)


def automacx(shapes: Any) -> np.ndarray:
    """AutoMACX of one set: ``macx_matrix(shapes, shapes)``, shape ``(n_modes, n_modes)``."""
    return macx_matrix(shapes, shapes)


def msf(a: Any, b: Any) -> complex:
    """Modal scale factor: the complex ``s`` minimising ``‖b − s·a‖``, ``s = aᴴb / aᴴa``.

    ``msf(a, b) * a`` is ``a`` scaled (and, for complex shapes, rotated) onto ``b``
    (Allemang 2003). ``|msf(a, b) * a|`` equals ``√MAC(a, b)·‖b‖``.

    Parameters
    ----------
    a, b
        Shape vectors (1-D) at the same DOFs.

    Returns
    -------
    complex
        The scale factor from ``a`` to ``b``.
    """
    a = as_shape_vector(a, field="a")
    b = as_shape_vector(b, field="b")
    _same_dofs(a[:, None], b[:, None], names=("a", "b"))
    aa = np.sum(np.abs(a) ** 2)
    require_nonzero(np.array([aa]), field="a")
    return complex(np.vdot(a, b) / aa)
