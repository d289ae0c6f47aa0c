"""Medians before / after of the JSON files ``benchmarks/ab_trees.sh`` wrote (every timing or
throughput number in them, by its path in the JSON), and their ratio after / before.

    python benchmarks/ab_table.py OUT_DIR
"""

from __future__ import annotations

import json
import statistics
import sys
from collections import defaultdict
from collections.abc import Iterator
from pathlib import Path
from typing import Any

KEYS = ("median_us", "states_per_s", "mean_us", "median_s")


def numbers(obj: Any, path: str = "") -> Iterator[tuple[str, float]]:
    """Every number in a JSON value with its path (list entries named by their ``name``)."""
    if isinstance(obj, dict):
        for key, value in obj.items():
            yield from numbers(value, f"{path}.{key}")
    elif isinstance(obj, list):
        for i, value in enumerate(obj):
            tag = str(value.get("name", i)) if isinstance(value, dict) else str(i)
            if isinstance(value, dict):
                tag += "".join(f",{k}={value[k]}" for k in ("dim", "n_obstacles", "K")
                               if k in value)
            yield from numbers(value, f"{path}[{tag}]")
    elif isinstance(obj, (int, float)) and not isinstance(obj, bool):
        yield path, float(obj)


def main(out: str) -> None:
    values: dict[tuple[str, str], dict[str, list[float]]] = defaultdict(lambda: defaultdict(list))
    for f in sorted(Path(out).glob("*.json")):
        tree, rest = f.stem.split("_", 1)
        bench = rest.rsplit("_", 1)[0]
        for key, v in numbers(json.loads(f.read_text())):
            if any(k in key for k in KEYS) and "machine" not in key and "target" not in key:
                values[(bench, key)][tree].append(v)
    print(f"{'benchmark':14} {'quantity':70} {'before':>10} {'after':>10} {'ratio':>6}")
    for (bench, key), d in sorted(values.items()):
        if d["before"] and d["after"]:
            b, a = statistics.median(d["before"]), statistics.median(d["after"])
            ratio = a / b if b else float("nan")
            print(f"{bench:14} {key[:70]:70} {b:10.4g} {a:10.4g} {ratio:6.2f}")


if __name__ == "__main__":
    main(sys.argv[1])
