"""Shared test configuration: a deterministic hypothesis profile and scenario fixtures."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, settings

settings.register_profile(
    "edsm_qp",
    derandomize=True,
    deadline=None,
    max_examples=150,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
)
settings.load_profile("edsm_qp")


@pytest.fixture
def rng() -> np.random.Generator:
    """A seeded generator (each test gets the same stream)."""
    return np.random.default_rng(20221212)


def pytest_collection_modifyitems(config, items):
    """Run the long closed-loop studies (``@pytest.mark.slow``) first: with ``-n 2`` the
    workers then share them instead of one worker finishing them alone at the end."""
    items.sort(key=lambda item: item.get_closest_marker("slow") is None)
