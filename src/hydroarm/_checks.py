"""Entry checks shared by every layer: array shapes and finiteness."""

from __future__ import annotations

import numpy as np


class StateError(ValueError):
    """An array handed to hydroarm has the wrong shape or a non-finite entry."""


class NonFiniteError(StateError):
    """A value became NaN or infinite (or would overflow): a diverging state, not a bug.

    A closed-loop episode ends as diverged when its controller raises this; a
    :class:`StateError` of another kind (a wrong shape) is a programming error.
    """


def vector(name: str, value: object, size: int) -> np.ndarray:
    """``value`` as a float array of shape (size,), finite, or a :class:`StateError`.

    Args:
        name: what the caller calls the argument, for the message.
        value: anything ``numpy.asarray`` accepts.
        size: the required length.

    Returns:
        A new float64 array of shape (size,).

    Raises:
        StateError: not numeric or the wrong shape; :class:`NonFiniteError` (a
            StateError) for a NaN or infinite entry.
    """
    try:
        arr = np.array(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise StateError(f"{name} must be numeric, got {value!r}") from exc
    if arr.shape != (size,):
        raise StateError(f"{name} must have shape ({size},), got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise NonFiniteError(f"{name} must be finite, got {arr.tolist()}")
    return arr
