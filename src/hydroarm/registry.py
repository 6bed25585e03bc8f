"""The registries' common shape: name → entry, in registration order.

:data:`hydroarm.controllers.CONTROLLERS`, :data:`hydroarm.trajectories.TRAJECTORIES`
and :data:`hydroarm.plant.MODES` are :class:`Registry` instances owned by the module
that implements what they hold; everything else loops over them.
"""

from __future__ import annotations

from typing import Generic, TypeVar

from hydroarm.params import ParameterError

T = TypeVar("T")


class Registry(dict[str, T], Generic[T]):
    """A dict of named entries that names what it holds in its errors.

    Args:
        kind: what an entry is ("controller", "trajectory", "hydrodynamics mode").
    """

    def __init__(self, kind: str) -> None:
        super().__init__()
        self.kind = kind

    def add(self, name: str, entry: T) -> T:
        """Register ``entry`` under ``name``.

        Raises:
            ParameterError: the name is taken or not a plain identifier (a TOML key).
        """
        if not name.isidentifier():
            raise ParameterError(f"{self.kind} name {name!r} must be a plain identifier")
        if name in self:
            raise ParameterError(f"{self.kind} {name!r} is already registered")
        self[name] = entry
        return entry

    def remove(self, name: str) -> None:
        """Remove the entry ``name`` if present (tests that add their own)."""
        self.pop(name, None)

    def get_entry(self, name: str) -> T:
        """The entry ``name``.

        Raises:
            ParameterError: none of that name (the message lists the registered ones).
        """
        try:
            return self[name]
        except KeyError:
            raise ParameterError(
                f"unknown {self.kind} {name!r}; choose one of {', '.join(self)}"
            ) from None

    def names(self) -> tuple[str, ...]:
        """The registered names, in registration order."""
        return tuple(self)
