"""A package's public names, each loaded from its module on first use (PEP 562 module ``__getattr__``),
so that importing the package stays fast."""

from __future__ import annotations

import importlib
from collections.abc import Callable
from typing import Any


def lazy_names(package: str, exports: dict[str, str], namespace: dict[str, Any],
               shown: list[str]) -> tuple[Callable[[str], Any], Callable[[], list[str]]]:
    """``(__getattr__, __dir__)`` for ``package``: ``exports`` maps a public name to the module that
    defines it; a name once loaded is kept in ``namespace`` (the package's globals); ``dir`` lists
    ``shown``."""

    def __getattr__(name: str) -> Any:
        module = exports.get(name)
        if module is None:
            raise AttributeError(f"module {package!r} has no attribute {name!r}")
        value = getattr(importlib.import_module(module), name)
        namespace[name] = value
        return value

    def __dir__() -> list[str]:
        return sorted(shown)

    return __getattr__, __dir__
