"""Reading a configuration dataclass back from its dict (a run's ``config.json``): one check that
names what is wrong and what the dataclass accepts, so a malformed file loses nothing."""

from __future__ import annotations

from dataclasses import MISSING, fields
from typing import Any, TypeVar

T = TypeVar("T")


def check_fields(cls: type, data: dict[str, Any]) -> None:
    """Raise a ValueError when ``data`` has keys the dataclass ``cls`` does not know, or lacks
    one it needs (a field without a default), naming them and ``cls``'s fields."""
    names = [f.name for f in fields(cls)]
    unknown = sorted(set(data) - set(names))
    missing = [
        f.name
        for f in fields(cls)
        if f.name not in data and f.default is MISSING and f.default_factory is MISSING
    ]
    if unknown or missing:
        raise ValueError(
            f"malformed {cls.__name__}: unknown keys {unknown}, missing {missing}; "
            f"its fields: {names}"
        )


def from_fields(cls: type[T], data: dict[str, Any]) -> T:
    """The dataclass ``cls`` made from ``data`` once ``check_fields`` has passed it."""
    check_fields(cls, data)
    return cls(**data)
