"""Result files of a run directory: rows back from ``results.json`` / ``.csv``, traces, run info.

:func:`load_results` / :func:`load_traces` read a run directory back (``edsm-qp report DIR``);
:func:`save_trace` writes one figure trace; :func:`run_info` is the "how this was run" block
(versions, platform, command line).
"""

from __future__ import annotations

import json
import math
import platform
import sys
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ..compare.runner import atomic_write_text, read_json_file, read_results
from ..errors import InputError

__all__ = ["TRACE_KEYS", "load_results", "load_traces", "run_info", "save_trace"]


def load_results(directory: str | Path, stem: str = "results") -> tuple[dict[str, Any],
                                                                        list[dict[str, Any]]]:
    """``(meta, rows)`` of a run directory: ``<stem>.json``, else ``<stem>.csv``, checked
    (:func:`edsm_qp.compare.results.read_results`: ``meta`` a mapping, ``rows`` a list of rows
    with the expected keys and types, every number finite).

    Raises
    ------
    FileNotFoundError
        If neither file exists.
    InputError
        Naming the file and what was expected when it is not a results file of edsm-qp
        (empty, not UTF-8, not JSON / CSV, NaN, a list, missing keys, wrong types).  A
        broken ``<stem>.json`` is an error even when ``<stem>.csv`` is there too.
    """
    return read_results(directory, stem)


def _jsonable(obj: Any) -> Any:
    if isinstance(obj, Mapping):
        return {str(k): _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        if obj.dtype.kind == "f":
            return [_jsonable(v) for v in obj.tolist()] if obj.ndim else _jsonable(obj.item())
        return obj.tolist()
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    return obj


def save_trace(trace: Mapping[str, Any], path: Path) -> None:
    """Write one figure trace as JSON (so ``edsm-qp report DIR`` can redraw the figures),
    atomically (:func:`~edsm_qp.compare.results.atomic_write_text`)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    atomic_write_text(path, json.dumps(_jsonable(trace)))


def _arrays(obj: Any) -> Any:
    if isinstance(obj, dict):
        return {k: _arrays(v) for k, v in obj.items()}
    if isinstance(obj, list) and obj and isinstance(obj[0], dict):
        return [_arrays(v) for v in obj]
    if isinstance(obj, list) and obj and isinstance(obj[0], (int, float, list)) \
            and not isinstance(obj[0], bool):
        try:
            return np.array(obj, dtype=float)
        except (TypeError, ValueError):
            return obj
    return obj


#: Keys every figure trace holds (text each).
TRACE_KEYS = ("kind", "scenario", "method")


def load_traces(directory: str | Path) -> dict[int, dict[str, Any]]:
    """The traces saved under ``directory/traces/<task index>.json``, by task index.

    Raises
    ------
    InputError
        Naming the file when a trace is not one :func:`save_trace` writes (empty, not UTF-8,
        not JSON, NaN, not an object with text ``kind``, ``scenario`` and ``method``).
    """
    out: dict[int, dict[str, Any]] = {}
    expected = ("a figure trace of edsm-qp compare, an object with text "
                f"{', '.join(TRACE_KEYS)} (remove the file, or pass --no-figures)")
    for p in sorted((Path(directory) / "traces").glob("*.json")):
        if p.stem.isdigit() and p.is_file():
            tr = read_json_file(p, expected)
            if not isinstance(tr, dict) or not all(isinstance(tr.get(k), str)
                                                   for k in TRACE_KEYS):
                raise InputError(f"{str(p)!r} is not a figure trace; expected {expected}")
            tr = _arrays(tr)
            for key in ("obstacles", "upper", "radii"):
                if key in tr and isinstance(tr[key], np.ndarray):
                    tr[key] = tr[key].tolist()
            out[int(p.stem)] = tr
    return out


def run_info(command: Sequence[str] | None = None, **extra: Any) -> dict[str, Any]:
    """Versions, platform and command line of this run (the "how this was run" block)."""
    import importlib.metadata as md

    versions = {"python": platform.python_version()}
    for pkg in ("edsm_qp", "numpy", "scipy", "osqp", "dask", "distributed", "matplotlib"):
        try:
            versions[pkg] = md.version(pkg)
        except md.PackageNotFoundError:
            versions[pkg] = "not installed"
    info: dict[str, Any] = {
        "command": " ".join(command if command is not None else sys.argv),
        "platform": platform.platform(),
        "machine": platform.machine(),
        "versions": versions,
    }
    info.update(extra)
    return info
