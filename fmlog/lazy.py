"""Lazy package exports (PEP 562), so a light submodule imports without its heavy siblings.

`fmlog.scene` and `fmlog.seed` export names from several submodules; with these hooks a name's
submodule loads on first use, and `fmlog.scene.types` (the constants) or `fmlog.seed.registry`
(the initializer names) import without torch.
"""

from __future__ import annotations

import importlib
import sys


def lazy_exports(package: str, exports: dict[str, str]):
    """-> (`__getattr__`, `__dir__`) for package `package`; exports: {name: submodule that defines it}."""

    def __getattr__(name: str):
        if name not in exports:
            raise AttributeError(f"module {package!r} has no attribute {name!r}")
        value = getattr(importlib.import_module(exports[name]), name)
        setattr(sys.modules[package], name, value)  # resolved once
        return value

    def __dir__():
        return sorted(exports)

    return __getattr__, __dir__
