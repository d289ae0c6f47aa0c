"""Result files of a run directory: rows back from ``results.json`` / ``.csv``, traces, run info.

:func:`load_results` / :func:`load_traces` read a run directory back (``edsm-qp report DIR``);
:func:`save_trace` writes one figure trace; :func:`run_info` is the "how this was run" block
(versions, platform, command line).
"""

from __future__ import annotations

import csv
import json
import math
import platform
import sys
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["load_results", "load_traces", "run_info", "save_trace"]


def _csv_value(text: str) -> Any:
    if text == "":
        return None
    if text in ("True", "False"):
        return text == "True"
    if text.startswith("{"):
        return json.loads(text)
    try:
        return int(text)
    except ValueError:
        pass
    try:
        return float(text)
    except ValueError:
        return text


def load_results(directory: str | Path, stem: str = "results") -> tuple[dict[str, Any],
                                                                        list[dict[str, Any]]]:
    """``(meta, rows)`` of a run directory: ``<stem>.json``, else ``<stem>.csv``.

    Raises
    ------
    FileNotFoundError
        If neither file exists.
    """
    d = Path(directory)
    jp, cp = d / f"{stem}.json", d / f"{stem}.csv"
    if jp.is_file():
        try:
            data = json.loads(jp.read_text(encoding="utf-8"))
            return dict(data.get("meta") or {}), list(data.get("rows") or [])
        except (ValueError, AttributeError):
            if not cp.is_file():
                raise
    if not cp.is_file():
        raise FileNotFoundError(f"no {stem}.json or {stem}.csv in {str(d)!r}")
    with cp.open(encoding="utf-8", newline="") as fh:
        rows = [{k: _csv_value(v) for k, v in r.items()} for r in csv.DictReader(fh)]
    for r in rows:
        r["params"] = r.get("params") or {}
    return {}, rows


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
    """Write one figure trace as JSON (so ``edsm-qp report DIR`` can redraw the figures)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(_jsonable(trace)), encoding="utf-8")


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


def load_traces(directory: str | Path) -> dict[int, dict[str, Any]]:
    """The traces saved under ``directory/traces/<task index>.json``, by task index."""
    out: dict[int, dict[str, Any]] = {}
    for p in sorted((Path(directory) / "traces").glob("*.json")):
        if p.stem.isdigit():
            try:
                tr = json.loads(p.read_text(encoding="utf-8"))
            except ValueError:  # a trace cut short by an interrupt
                continue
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
