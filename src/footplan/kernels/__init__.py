"""Compiled kernels (optional ``fast`` extra: numba) for the planner's hottest loops.

Each kernel computes exactly what a numpy function of the core computes — the same formulas,
iterations and tolerances, sample by sample instead of batched — so that numba can compile it
to machine code. The numpy functions stay the reference: they run when numba is not installed
or ``FOOTPLAN_NUMBA=0`` is set, and wherever a compiled result is not finite or an error is
found (the numpy code then raises the error the planner reports: the compiled loops compute
inf/NaN instead of raising, and clamp a few intermediate values, so in degenerate cases — an
exactly flat chord, a subnormal velocity — they may return a finite result where numpy would
raise). The tests compare the two.

* :mod:`footplan.kernels.phase_map` — the dual-support phase map
(:mod:`footplan.dynamics.dual_phase_map`).
* :mod:`footplan.kernels.split_dual` — the internal-force optimum of two contacts
  (:func:`footplan.contact_forces.split_dual`).
* :mod:`footplan.kernels.load_extremes` — the least and largest vertical load over the blend
  pieces (:mod:`footplan.contact.vertical_load`).
* :mod:`footplan.kernels.panel_kinematics` — single support on the blend panels of the stance
  table (:func:`footplan.dynamics.blend_profile.panel_kinematics`).
* :mod:`footplan.kernels.panel_transfers` — the lateral transfer of the blend panels
  (:func:`footplan.dynamics.blend_profile.panel_transfers`).

numba is imported on first use only; each kernel is compiled on its first call, or loaded from
numba's on-disk cache (``__pycache__`` next to the module, or ``NUMBA_CACHE_DIR``).

``FOOTPLAN_NUMBA`` chooses: unset (or ``auto``) uses the kernels when numba is installed;
``0`` never uses them; ``1`` requires them — without numba, the first plan raises
:class:`~footplan.errors.MissingDependencyError` with the install command (``make bench``
sets it, so that a benchmark never silently times the numpy code).
"""

from __future__ import annotations

import importlib
import os
import warnings
from typing import Any

from footplan.errors import MissingDependencyError

_LOADED: dict[str, Any] = {}
# a phase-map status (:mod:`footplan.kernels.phase_map`): the transition has more pieces than
# the record arrays have room for (the caller grows them and runs it again)
PIECES_FULL = -3
# the blend-load families of :mod:`footplan.kernels.load_extremes` (single support: explicit in
# x on the stance's panels; dual support: in time on the collocation solution)
LOAD_SINGLE = 0
LOAD_DUAL = 1


def compiled(name: str) -> Any | None:
    """The compiled kernel ``name`` (a module of this package holding a function of the same
    name), or ``None`` when numba is missing or ``FOOTPLAN_NUMBA=0``."""
    setting = os.environ.get("FOOTPLAN_NUMBA", "auto")
    if setting == "0":
        return None
    if name not in _LOADED:
        try:
            module = importlib.import_module(f"footplan.kernels.{name}")
        except ImportError as err:  # numba is the optional ``fast`` extra
            if err.name is not None and err.name.startswith("footplan"):
                raise  # a bug of ours, not a missing extra
            if err.name != "numba":  # installed but unusable (e.g. its numpy version check)
                warnings.warn(
                    f"numba cannot be imported ({err}); footplan uses its numpy code",
                    RuntimeWarning,
                    stacklevel=2,
                )
            _LOADED[name] = None
        else:
            _LOADED[name] = getattr(module, name)
    if _LOADED[name] is None and setting == "1":
        raise MissingDependencyError("numba", "fast", "FOOTPLAN_NUMBA=1 (the compiled kernels)")
    return _LOADED[name]
