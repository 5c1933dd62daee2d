"""Test configuration: property tests draw the same examples on every run (CI must not be
flaky); set HYPOTHESIS_PROFILE=explore to search with fresh random examples."""

from __future__ import annotations

import os

from hypothesis import settings

settings.register_profile("deterministic", derandomize=True, deadline=None)
settings.register_profile("explore", derandomize=False, deadline=None)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "deterministic"))
