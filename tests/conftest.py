"""Shared test fixtures."""

from __future__ import annotations

import os

# Keep numba's compiled-kernel cache inside the repository's __pycache__ folders (default)
# and make hypothesis deterministic in CI.
os.environ.setdefault("NUMBA_CACHE_DIR", os.path.join(os.path.dirname(__file__), "..", ".numba_cache"))

from hypothesis import settings  # noqa: E402

settings.register_profile("ci", derandomize=True, deadline=None, max_examples=60)
settings.register_profile("dev", deadline=None, max_examples=100)
settings.load_profile("ci" if os.environ.get("CI") else "dev")
