"""Entry checks shared by every layer: numbers, array shapes and finiteness.

The one family of argument validators: :func:`number` (a finite float, optionally
bounded), :func:`vector` (a finite (n,) array, optionally bounded or broadcast from a
scalar), :func:`triple` (the same as a 3-tuple, for frozen dataclass fields) and
:func:`series` (a finite (N, 3) record). Each takes the exception class to raise, so
that a parameter (a ``ParameterError``) and a state (a :class:`StateError`) keep
their kinds. The values of configuration files have their own family in
:mod:`hydroarm.config`. Beside them, the hot paths' cheap forms of numpy's:
:func:`all_finite` and :func:`clip`.
"""

from __future__ import annotations

import math

import numpy as np


class StateError(ValueError):
    """An array handed to hydroarm has the wrong shape or a non-finite entry."""


class NonFiniteError(StateError):
    """A value became NaN or infinite (or would overflow): a diverging state, not a bug.

    A closed-loop episode ends as diverged when its controller raises this; a
    :class:`StateError` of another kind (a wrong shape) is a programming error.
    """


def number(
    name: str,
    value: object,
    *,
    above: float | None = None,
    at_least: float | None = None,
    error: type[ValueError] = StateError,
) -> float:
    """``value`` as a finite float, > ``above`` and >= ``at_least`` when given.

    Raises:
        error: naming ``name``: not a number, not finite or out of bounds.
    """
    try:
        result = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError) as exc:
        raise error(f"{name} must be a number, got {value!r}") from exc
    if not math.isfinite(result):
        raise error(f"{name} must be finite, got {result!r}")
    if above is not None and not result > above:
        raise error(f"{name} must be > {above:g}, got {result!r}")
    if at_least is not None and result < at_least:
        raise error(f"{name} must be >= {at_least:g}, got {result!r}")
    return result


def series(name: str, value: object, n: int, width: int = 3) -> np.ndarray:
    """``value`` as a finite float array of shape (n, width), or a :class:`StateError`."""
    arr = np.array(value, dtype=float)
    if arr.shape != (n, width):
        raise StateError(f"{name} must have shape ({n}, {width}), got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise StateError(f"{name} must be finite")
    return arr


def all_finite(*arrays: np.ndarray) -> bool:
    """Whether every entry of the float arrays is finite (fast for the small state vectors).

    For up to 64 entries the floats are checked one by one in Python, which costs a
    fifth of ``np.isfinite(arr).all()`` on such sizes (this runs on every state
    handed between layers, every control period); larger arrays use numpy.
    """
    for arr in arrays:
        if arr.size <= 64:
            if not all(map(math.isfinite, arr.ravel().tolist())):
                return False
        elif not np.isfinite(arr).all():
            return False
    return True


def clip(value: np.ndarray, low: np.ndarray | float, high: np.ndarray | float) -> np.ndarray:
    """``np.clip(value, low, high)`` of float arrays, at half its cost.

    The same numbers (NaN passes through): numpy's clip of floats is min(max(·, low),
    high), behind wrapper layers that cost more than the operation on a control
    period's small vectors.
    """
    return np.minimum(np.maximum(value, low), high)


def vector(
    name: str,
    value: object,
    size: int,
    error: type[ValueError] | None = None,
    *,
    broadcast: bool = False,
    above: float | None = None,
    at_least: float | None = None,
) -> np.ndarray:
    """``value`` as a float array of shape (size,), finite, or a :class:`StateError`.

    Args:
        name: what the caller calls the argument, for the message.
        value: anything ``numpy.asarray`` accepts.
        size: the required length.
        error: raise this instead of StateError and NonFiniteError (e.g. a
            ParameterError for a parameter).
        broadcast: accept a scalar, the same value for every entry.
        above: every entry must be > this, when given.
        at_least: every entry must be >= this, when given.

    Returns:
        A new float64 array of shape (size,).

    Raises:
        StateError: not numeric, the wrong shape or an entry out of bounds;
            :class:`NonFiniteError` (a StateError) for a NaN or infinite entry.
    """
    fail = error or StateError
    try:
        arr = np.array(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise fail(f"{name} must be numeric, got {value!r}") from exc
    if broadcast and arr.shape == ():
        arr = np.full(size, float(arr))
    if arr.shape != (size,):
        scalar = "be a scalar or " if broadcast else ""
        raise fail(f"{name} must {scalar}have shape ({size},), got {arr.shape}")
    # all_finite, its small case inline (this runs on every state handed between layers)
    if not (all(map(math.isfinite, arr.tolist())) if size <= 64 else all_finite(arr)):
        raise (error or NonFiniteError)(f"{name} must be finite, got {arr.tolist()}")
    if above is not None and not (arr > above).all():
        raise fail(f"{name} entries must be > {above:g}, got {arr.tolist()}")
    if at_least is not None and not (arr >= at_least).all():
        raise fail(f"{name} entries must be >= {at_least:g}, got {arr.tolist()}")
    return arr


def triple(
    name: str,
    value: object,
    error: type[ValueError] | None = None,
    *,
    broadcast: bool = False,
    above: float | None = None,
    at_least: float | None = None,
) -> tuple[float, float, float]:
    """:func:`vector` of size 3 as a tuple of floats (for frozen dataclass fields).

    Args and Raises as :func:`vector`.
    """
    x, y, z = vector(name, value, 3, error, broadcast=broadcast, above=above, at_least=at_least)
    return (float(x), float(y), float(z))
