"""Modules imported on first use, for the test modules that need torch.

Importing torch and torchvision costs about 8 s of CPU here, and pytest imports every test module while it
collects, on every xdist worker. A test module that names torch (or a torch-importing ``autograsp.model``
module) through :func:`lazy` imports it only when one of its tests runs; ``conftest.py`` puts those tests on
one worker (the ``torch`` marker), so the other worker of ``make test-fast`` never imports torch at all.
"""

from __future__ import annotations

import importlib
from types import ModuleType


class LazyModule:
    """Stands for the module ``name``: the first attribute read imports it (once), then reads from it."""

    def __init__(self, name: str):
        self._name = name
        self._module: ModuleType | None = None

    def __getattr__(self, attr: str):
        if attr.startswith("_"):
            # pytest probes every module-level object while it collects (``__pytest_wrapped__``, ``__test__``
            # ...): those reads must not import the module
            raise AttributeError(attr)
        if self._module is None:
            self._module = importlib.import_module(self._name)
        return getattr(self._module, attr)

    def __repr__(self) -> str:
        return f"<lazy module {self._name!r} ({'imported' if self._module else 'not imported yet'})>"


def lazy(name: str) -> LazyModule:
    """``torch = lazy("torch")``: ``torch.zeros(3)`` imports torch on its first use."""
    return LazyModule(name)
