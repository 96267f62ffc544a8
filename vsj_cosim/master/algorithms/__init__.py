"""The algorithm seam: an algorithm turns a system's stepping order (and each instance's step ratio) into the
ordered operations of one communication step (vsj_cosim.master.ops), the plan both backends execute.

An algorithm is one module of this package defining a subclass of Algorithm with a `name`; the registry finds
it by itself (pkgutil), so adding an algorithm is adding its file. `--algorithm`'s choices and the run's report
take their list from `names()`.
"""
from __future__ import annotations

import importlib
import pkgutil
from functools import lru_cache

from .base import Algorithm


@lru_cache(maxsize=1)
def registry() -> dict[str, type[Algorithm]]:
    """name -> class of every algorithm module in this package, in file-name order."""
    found: dict[str, type[Algorithm]] = {}
    for info in sorted(pkgutil.iter_modules(__path__), key=lambda m: m.name):
        if info.name == "base":
            continue
        module = importlib.import_module(f"{__name__}.{info.name}")
        for value in vars(module).values():
            if isinstance(value, type) and issubclass(value, Algorithm) and value is not Algorithm \
                    and value.__module__ == module.__name__:
                found[value.name] = value
    return found


def names() -> tuple[str, ...]:
    return tuple(registry())


def algorithm(name: str) -> Algorithm:
    """The algorithm called `name`; ValueError naming the known ones otherwise."""
    try:
        return registry()[name]()
    except KeyError:
        raise ValueError(f"algorithm {name!r} must be one of {', '.join(names())}") from None


__all__ = ["Algorithm", "algorithm", "names", "registry"]
