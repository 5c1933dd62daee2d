"""Test configuration: property tests draw the same examples on every run (CI must not be
flaky); set HYPOTHESIS_PROFILE=explore to search with fresh random examples."""

from __future__ import annotations

import os

import pytest
from hypothesis import settings

settings.register_profile("deterministic", derandomize=True, deadline=None)
settings.register_profile("explore", derandomize=False, deadline=None)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "deterministic"))


@pytest.fixture(params=["compiled", "numpy"])
def implementation(request: pytest.FixtureRequest, monkeypatch: pytest.MonkeyPatch) -> str:
    """Run a test with the numba kernels (skipped without numba) and with the numpy code."""
    from footplan.kernels import compiled

    if request.param == "numpy":
        monkeypatch.setenv("FOOTPLAN_NUMBA", "0")
    else:
        monkeypatch.delenv("FOOTPLAN_NUMBA", raising=False)
        if compiled("phase_map") is None:
            pytest.skip("numba is not installed (the fast extra)")
    return str(request.param)
