"""evogait: a reproduction of behavior-evolution-inspired gait training for quadruped robots.

Four layers, each importing only from those below it: ``sim`` (the simulation), ``gait`` (the
paper's reference gait), ``learn`` (the learner) and ``study`` (the experiments and their
analysis), over ``paper`` and ``store``. The Gymnasium id ``evogait/Quadruped-v0`` makes
``sim.env.QuadrupedEnv``.
"""

import importlib
from collections.abc import Callable, Mapping
from typing import Any

from evogait.cpu import bypass_mkl_vendor_check

bypass_mkl_vendor_check()  # before anything imports torch

import gymnasium  # noqa: E402

gymnasium.register(id="evogait/Quadruped-v0", entry_point="evogait.sim.env:QuadrupedEnv")

__version__ = "0.1.0"


def lazy_exports(
    package: str, homes: Mapping[str, tuple[str, ...]]
) -> tuple[Callable[[str], Any], list[str]]:
    """A subpackage's ``__getattr__`` and ``__all__`` for the public names of its modules
    (module → names), each module imported when one of its names is first asked for: importing
    one module of a layer does not import the others (a runtime of the reference gait needs no
    simulator)."""
    home = {name: module for module, names in homes.items() for name in names}

    def __getattr__(name: str) -> Any:
        if name not in home:
            raise AttributeError(f"module {package!r} has no attribute {name!r}")
        return getattr(importlib.import_module(f"{package}.{home[name]}"), name)

    return __getattr__, sorted(home)
