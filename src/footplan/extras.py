"""Optional extras: import a package that only an optional feature needs, or say how to get it.

``pip install 'footplan[EXTRA]'`` installs an extra; a feature that needs a missing one raises
:class:`~footplan.errors.MissingDependencyError` (exit code 2) naming that command. Heavy
packages are imported here, on first use, never when ``footplan`` is imported.
"""

from __future__ import annotations

import importlib
from types import ModuleType

from footplan.errors import MissingDependencyError


def require(module: str, *, extra: str, feature: str) -> ModuleType:
    """``import module``, or :class:`MissingDependencyError` if it (or a package it needs)
    is not installed: ``feature`` needs ``pip install 'footplan[extra]'``."""
    try:
        return importlib.import_module(module)
    except ImportError as err:
        if err.name is not None and err.name.startswith("footplan"):
            raise  # a bug of ours, not a missing extra
        raise MissingDependencyError(err.name or module, extra, feature) from None
