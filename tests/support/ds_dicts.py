"""Test support (not a test module): the smallest valid DS scenario dictionary, for the input
contract tables (``test_input_contract.py``, ``test_bad_input_round2.py``)."""

from __future__ import annotations

from typing import Any


def ds_dict(**over: Any) -> dict[str, Any]:
    """One circle in front of a 2-D linear attractor, one start; ``over`` replaces keys."""
    d: dict[str, Any] = {
        "name": "t", "dim": 2, "t_final": 1.0, "dt": 0.1,
        "system": {"type": "linear"}, "obstacles": [
            {"type": "sphere", "center": [2.0, 0.0], "radius": 1.0}],
        "x0": [[-2.0, 0.1]],
    }
    d.update(over)
    return d
