"""The files of a compare or sweep run: writing them atomically, reading them back checked,
the run signature that ``--resume`` compares, and the incremental :class:`ResultWriter`.

A resumed run never loses or rewrites a row it did not produce: the signature of the run
(scenarios, methods, seeds, horizon, step, grid) is stored in ``results.json``'s meta and a
resume with any other setting is refused before anything is written; every file is replaced
atomically (a temp file in the same directory, then :func:`os.replace`).
"""

from __future__ import annotations

import csv
import dataclasses
import hashlib
import io
import json
import math
import os
import threading
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

from ..errors import InputError
from .kinds import KINDS, resolve
from .metrics import COLUMNS, HIST_KEY, TIMING_KEYS, check_histogram
from .scenarios import DSScenario

if TYPE_CHECKING:
    from .runner import Task

__all__ = [
    "ROW_KEYS",
    "SIGNATURE_LABELS",
    "TEXT_COLUMNS",
    "ResultWriter",
    "atomic_write_text",
    "is_finished",
    "read_json_file",
    "read_results",
    "resume_rows",
    "row_key",
    "run_signature",
    "scenario_digest",
    "task_key",
    "task_rows_equal",
]


# -- files ----------------------------------------------------------------------------------
#: Keys every row of a results file holds, with the type each must have.
ROW_KEYS: dict[str, type] = {"kind": str, "scenario": str, "method": str, "seed": int,
                             "params": dict, "status": str}
#: Columns holding text or null; every other known column holds a number, a boolean or null.
TEXT_COLUMNS: frozenset[str] = frozenset({"kind", "scenario", "method", "status",
                                          "clearance_measure"})
_RESULTS = "the results of edsm-qp compare / sweep"


def atomic_write_text(path: str | Path, text: str) -> None:
    """Write ``text`` (UTF-8) to ``path`` through a temporary file in the same directory and
    :func:`os.replace`: a reader, or a run killed mid-write, sees the old file or the new one,
    never a part of one."""
    path = Path(path)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.{threading.get_ident()}.tmp")
    try:
        with tmp.open("w", encoding="utf-8", newline="") as fh:
            fh.write(text)
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


class _NonFinite(ValueError):
    """A ``NaN`` / ``Infinity`` literal in a JSON file."""


def _no_constant(name: str) -> Any:
    raise _NonFinite(name)


def _json_type(value: Any) -> str:
    names = {dict: "an object", list: "a list", str: "a string", bool: "a boolean",
             type(None): "null", int: "a number", float: "a number"}
    return names.get(type(value), type(value).__name__)


def _bad(path: Path, what: str, expected: str) -> InputError:
    return InputError(f"{str(path)!r} {what}; expected {expected}")


def _brief(value: Any) -> str:
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


def _read_text(path: Path, expected: str) -> str:
    data = path.read_bytes()
    if not data.strip():
        raise _bad(path, "is empty", expected)
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise _bad(path, f"is not UTF-8 text (byte {data[exc.start]:#04x} at offset "
                   f"{exc.start})", expected) from None


def _check_finite(path: Path, value: Any, where: str, expected: str) -> None:
    """Reject an infinite number anywhere in ``value`` (JSON reads ``1e999`` as inf)."""
    if isinstance(value, float) and not math.isfinite(value):
        raise _bad(path, f"holds {value} at {where}", expected)
    if isinstance(value, dict):
        for k, v in value.items():
            _check_finite(path, v, f"{where}.{k}", expected)
    elif isinstance(value, list):
        for i, v in enumerate(value):
            _check_finite(path, v, f"{where}[{i}]", expected)


def read_json_file(path: str | Path, expected: str) -> Any:
    """The JSON value of ``path``, every number finite.

    Raises
    ------
    InputError
        Naming the file and ``expected`` when it is empty, not UTF-8, not JSON, or holds
        ``NaN`` / ``Infinity`` (or a number too large for a float).
    """
    path = Path(path)
    text = _read_text(path, expected)
    try:
        value = json.loads(text, parse_constant=_no_constant)
    except _NonFinite as exc:
        raise _bad(path, f"holds {exc} where a finite number or null belongs", expected) \
            from None
    except json.JSONDecodeError as exc:
        raise _bad(path, f"is not valid JSON ({exc})", expected) from None
    except RecursionError:
        raise _bad(path, "is nested too deeply", expected) from None
    except ValueError as exc:  # e.g. an integer of more than 4300 digits
        raise _bad(path, f"is not valid JSON ({str(exc).split(';')[0]})", expected) from None
    _check_finite(path, value, "top level", expected)
    return value


def _is_number(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _is_float(v: Any) -> bool:
    """A number (or boolean) that is a finite float (an integer within the float range)."""
    try:
        return isinstance(v, (int, float)) and math.isfinite(float(v))
    except OverflowError:
        return False


def _check_row(path: Path, where: str, row: Any) -> dict[str, Any]:
    """``row`` when it is a row of a results file (the keys of :data:`ROW_KEYS`, text in the
    text columns, numbers / booleans / null in the metric columns)."""
    if not isinstance(row, dict):
        raise _bad(path, f"{where} is {_json_type(row)}", "every row an object (a mapping)")
    missing = [k for k in ROW_KEYS if k not in row]
    if missing:
        raise _bad(path, f"{where} has no {', '.join(map(repr, missing))}",
                   f"every row to hold {', '.join(ROW_KEYS)}")
    for key, typ in ROW_KEYS.items():
        v = row[key]
        if not isinstance(v, typ) or isinstance(v, bool):
            what = {str: "text", int: "a whole number", dict: "an object (a mapping)"}[typ]
            raise _bad(path, f"{where}: {key!r} is {_brief(v)}", f"{what} for {key!r}")
    if row["kind"] not in KINDS:
        raise _bad(path, f"{where}: 'kind' is {row['kind']!r}",
                   f"one of {', '.join(map(repr, KINDS))}")
    for name, v in row["params"].items():
        if not ((_is_number(v) and _is_float(v)) or isinstance(v, str)):
            raise _bad(path, f"{where}: parameter {name!r} is {_brief(v)}",
                       "a finite number or text for each parameter")
    for key, v in row.items():
        if key in ROW_KEYS or v is None:
            continue
        if key == HIST_KEY:
            problem = check_histogram(v)
            if problem:
                raise _bad(path, f"{where}: {key!r} is {_brief(v)}",
                           f"a time histogram for {key!r}: {problem}")
            continue
        if key in TEXT_COLUMNS and not isinstance(v, str):
            raise _bad(path, f"{where}: {key!r} is {_brief(v)}", f"text or null for {key!r}")
        if (key in COLUMNS or key.startswith("param_")) and key not in TEXT_COLUMNS \
                and not _is_float(v):
            raise _bad(path, f"{where}: {key!r} is {_brief(v)}",
                       f"a finite number or null for {key!r}")
    return row


def _csv_cell(path: Path, where: str, column: str, text: str) -> Any:
    """One CSV cell as written by :class:`ResultWriter`, by its column."""
    if column in TEXT_COLUMNS and column not in ("clearance_measure",):
        return text
    if text == "":
        return {} if column == "params" else None
    if column in TEXT_COLUMNS:
        return text
    if column == "params":
        try:
            return json.loads(text, parse_constant=_no_constant)
        except ValueError:
            raise _bad(path, f"{where}: 'params' is {_brief(text)}", "a JSON object for 'params'") \
                from None
    if column == "seed":
        try:
            return int(text)
        except ValueError:
            raise _bad(path, f"{where}: 'seed' is {_brief(text)}", "a whole number for 'seed'") \
                from None
    if text in ("True", "False"):
        return text == "True"
    try:
        v: float = int(text)
    except ValueError:
        try:
            v = float(text)
        except ValueError:
            if column in COLUMNS or column.startswith("param_"):
                raise _bad(path, f"{where}: {column!r} is {_brief(text)}",
                           f"a number or nothing for {column!r}") from None
            return text
    if not math.isfinite(v):
        raise _bad(path, f"{where}: {column!r} is {_brief(text)}",
                   f"a finite number or nothing for {column!r}")
    return v


def _read_csv(path: Path) -> list[dict[str, Any]]:
    text = _read_text(path, f"{_RESULTS} (CSV)")
    try:
        lines = [r for r in csv.reader(io.StringIO(text, newline="")) if r]
    except csv.Error as exc:
        raise _bad(path, f"is not valid CSV ({exc})", f"{_RESULTS} (CSV)") from None
    header = lines[0]
    missing = [k for k in ROW_KEYS if k not in header]
    if missing or len(set(header)) != len(header):
        shown = ",".join(header)
        shown = shown if len(shown) <= 80 else shown[:77] + "..."
        what = f"has no column(s) {', '.join(missing)}" if missing else "repeats a column"
        raise _bad(path, f"{what} in its header ({shown!r})",
                   f"a header naming {', '.join(ROW_KEYS)} once each")
    rows = []
    for n, values in enumerate(lines[1:], start=2):
        where = f"line {n}"
        if len(values) != len(header):
            raise _bad(path, f"{where} has {len(values)} fields",
                       f"{len(header)}, one per header column")
        row = {c: _csv_cell(path, where, c, v) for c, v in zip(header, values, strict=True)}
        rows.append(_check_row(path, where, row))
    return rows


def read_results(directory: str | Path, stem: str = "results") -> tuple[dict[str, Any],
                                                                        list[dict[str, Any]]]:
    """``(meta, rows)`` of a run directory: ``<stem>.json``, else ``<stem>.csv`` (no meta),
    checked: ``meta`` a mapping, ``rows`` a list of rows (:func:`_check_row`), every number
    finite; a sweep's rows (``stem="sweep"``) name the same numeric parameters.

    Raises
    ------
    FileNotFoundError
        If neither file exists.
    InputError
        Naming the file and what was expected when it is not what :class:`ResultWriter`
        writes (empty, not UTF-8, not JSON / CSV, NaN, a list, missing keys, wrong types).
    """
    d = Path(directory)
    jp, cp = d / f"{stem}.json", d / f"{stem}.csv"
    if jp.is_file():
        expected = f"{_RESULTS}: an object with 'meta' and 'rows'"
        data = read_json_file(jp, expected)
        if not isinstance(data, dict):
            raise _bad(jp, f"holds {_json_type(data)}", expected)
        if "rows" not in data:
            raise _bad(jp, "has no 'rows'", expected)
        meta, rows = data.get("meta", {}), data["rows"]
        if not isinstance(meta, dict):
            raise _bad(jp, f"'meta' is {_json_type(meta)}", "an object (a mapping) for 'meta'")
        if not isinstance(rows, list):
            raise _bad(jp, f"'rows' is {_json_type(rows)}", "a list of rows for 'rows'")
        rows = [_check_row(jp, f"rows[{i}]", r) for i, r in enumerate(rows)]
        source = jp
    elif cp.is_file():
        meta, rows, source = {}, _read_csv(cp), cp
    else:
        raise FileNotFoundError(f"no {stem}.json or {stem}.csv in {str(d)!r}")
    if stem == "sweep" and rows:
        names = sorted(rows[0]["params"])
        for i, r in enumerate(rows):
            if sorted(r["params"]) != names or not all(map(_is_number, r["params"].values())):
                raise _bad(source, f"row {i} sweeps {r['params']!r}",
                           f"every row of a sweep to give a number for each of {names}")
    return meta, rows


def task_key(task: Task) -> tuple[str, str, int, str]:
    """What identifies a task's row in a results file: scenario, method, seed, parameters."""
    return (task.scenario_name, task.method, int(task.seed),
            json.dumps(dict(task.params), sort_keys=True))


def row_key(row: Mapping[str, Any]) -> tuple[str, str, int, str]:
    """:func:`task_key` of the task that produced ``row``."""
    return (str(row["scenario"]), str(row["method"]), int(row["seed"]),
            json.dumps(dict(row["params"]), sort_keys=True))


def scenario_digest(ref: DSScenario | str | Any) -> str:
    """A short hash of a scenario's definition (its data, or its TOML file), so a resumed run
    notices an edited scenario."""
    if dataclasses.is_dataclass(ref) and not isinstance(ref, type):
        data = {k: v for k, v in dataclasses.asdict(ref).items() if k != "source"}
        blob = json.dumps(data, sort_keys=True, default=repr).encode("utf-8")
    else:
        path: Path | None = Path(str(ref))
        if not Path(str(ref)).is_file():
            files: dict[str, Path] = {}
            for kind in KINDS.values():
                if kind.files:
                    files.update(resolve(kind.files)())
            path = files.get(str(ref))
        blob = path.read_bytes() if path is not None else str(ref).encode("utf-8")
    return hashlib.sha256(blob).hexdigest()[:16]


def run_signature(command: str, tasks: Sequence[Task], **settings: Any) -> dict[str, Any]:
    """What defines the rows of a run: the command, the scenarios and methods of ``tasks`` (in
    order), the run-defining ``settings`` (seeds, overrides, a sweep's grid) and a digest of
    each scenario (:func:`scenario_digest`); stored as ``meta["signature"]`` and compared by
    :func:`resume_rows`.  Plain JSON values, as read back from a file."""
    refs: dict[str, Any] = {}
    for t in tasks:
        refs.setdefault(t.scenario_name, t.scenario)
    sig = {"command": command, "scenarios": list(refs),
           "methods": list(dict.fromkeys(t.method for t in tasks)), **settings,
           "scenario_digests": {name: scenario_digest(ref) for name, ref in refs.items()}}
    out: dict[str, Any] = json.loads(json.dumps(sig))
    return out


#: How :func:`resume_rows` names each setting of a run signature.
SIGNATURE_LABELS: dict[str, str] = {
    "command": "the command was", "scenarios": "the scenarios were",
    "methods": "the methods were", "seeds": "--seeds was",
    "multirotor_seeds": "--seeds of the multirotor scenarios was", "t_final": "--t-final was",
    "dt": "--dt was", "grid": "the --param grid was",
}


def _shown(value: Any) -> str:
    if value is None:
        return "not given"
    text = value if isinstance(value, str) else json.dumps(value, sort_keys=True)
    return text if len(text) <= 120 else text[:117] + "..."


def _signature_diffs(old: Mapping[str, Any], new: Mapping[str, Any]) -> list[str]:
    keys = [k for k in new if k != "scenario_digests"]
    keys += [k for k in old if k not in new and k != "scenario_digests"]
    diffs = [f"{SIGNATURE_LABELS.get(k, repr(k) + ' was')} {_shown(old.get(k))}, now "
             f"{_shown(new.get(k))}"
             for k in keys if old.get(k) != new.get(k)]
    if diffs:
        return diffs
    was, now = old.get("scenario_digests"), new.get("scenario_digests") or {}
    if not isinstance(was, dict):
        return [f"the scenario digests were {_shown(was)}"]
    return [f"scenario {name!r} has changed since (its file or definition differs)"
            for name in now if was.get(name) != now[name]]


def is_finished(row: Mapping[str, Any]) -> bool:
    """A row that ``--resume`` keeps without running its task again (anything but an error;
    a row that ended in an error is run again)."""
    return not str(row.get("status", "")).startswith("error")


def resume_rows(directory: str | Path, stem: str, signature: Mapping[str, Any],
                tasks: Sequence[Task]) -> dict[int, dict[str, Any]]:
    """The rows of an earlier run in ``directory`` by the index of their task, to carry on
    that run (``--resume``): empty when the directory holds no ``<stem>.json``.

    Raises
    ------
    InputError
        Naming the file and the reason when the directory's results may not be resumed with
        ``signature`` / ``tasks``, so nothing is overwritten: the file is unreadable
        (:func:`read_results`), it records no run signature, the signature differs (the
        message names each differing setting, old and new value), a ``<stem>.csv`` has no
        ``<stem>.json`` beside it, or a row is not a task of this run or repeats one.
    """
    d = Path(directory)
    jp, cp = d / f"{stem}.json", d / f"{stem}.csv"
    fresh = "start a new --out, or run without --resume to overwrite it"
    if not jp.exists():
        if cp.exists():
            raise InputError(f"cannot --resume: {str(cp)!r} has no {jp.name} beside it (the "
                             f"file that records which run it is); {fresh}")
        return {}
    meta, rows = read_results(d, stem)
    old = meta.get("signature")
    if not isinstance(old, dict):
        raise InputError(f"cannot --resume: {str(jp)!r} records no run signature (written by "
                         f"an older edsm-qp, or edited); {fresh}")
    diffs = _signature_diffs(old, dict(signature))
    if diffs:
        raise InputError(f"cannot --resume: {str(jp)!r} is from another run: "
                         f"{'; '.join(diffs)}; resume with the original settings, or give "
                         "another --out")
    index = {task_key(t): t.index for t in tasks}
    out: dict[int, dict[str, Any]] = {}
    for i, row in enumerate(rows):
        key = row_key(row)
        if key not in index or index[key] in out:
            what = "is not a task of this run" if key not in index else "repeats a task"
            raise InputError(f"cannot --resume: {str(jp)!r}: rows[{i}] ({key[0]}, {key[1]}, "
                             f"seed {key[2]}) {what}; {fresh}")
        out[index[key]] = row
    return out


@dataclass
class ResultWriter:
    """Writes rows to ``results.csv`` and ``results.json`` as they arrive.

    Both files are rewritten in task order on every row, each atomically
    (:func:`atomic_write_text`), so an interrupted or killed run keeps every finished row and
    never leaves a file cut short.

    Parameters
    ----------
    out
        Output directory (created).
    extra_columns
        Columns after :data:`~edsm_qp.compare.metrics.COLUMNS` (a sweep's parameters).
    meta
        Run information stored in the JSON next to the rows.
    stem
        File names: ``<stem>.csv`` and ``<stem>.json``.
    rows
        Rows already finished (of a resumed run), by task index: written first, unchanged.
    """

    out: Path
    extra_columns: Sequence[str] = ()
    meta: dict[str, Any] = field(default_factory=dict)
    stem: str = "results"
    rows: dict[int, dict[str, Any]] = field(default_factory=dict)

    def __post_init__(self) -> None:
        self.out = Path(self.out)
        self.out.mkdir(parents=True, exist_ok=True)
        self.columns = list(COLUMNS) + [c for c in self.extra_columns if c not in COLUMNS]
        self.csv_path = self.out / f"{self.stem}.csv"
        self.json_path = self.out / f"{self.stem}.json"
        self.rows = {i: self._filled(r) for i, r in self.rows.items()}
        #: Each row as written (its JSON and its CSV line), by task index: a file is these
        #: joined, so rewriting it per row costs no new encoding of the earlier rows.
        self._text = {i: self._encoded(r) for i, r in self.rows.items()}
        self._write()

    def _filled(self, row: Mapping[str, Any]) -> dict[str, Any]:
        """``row`` with its missing ``param_<name>`` columns filled from its ``params``."""
        row = dict(row)
        for c in self.columns:
            if c.startswith("param_") and c not in row:
                row[c] = dict(row.get("params") or {}).get(c[len("param_"):])
        return row

    def add(self, index: int, row: Mapping[str, Any]) -> None:
        """Record the row of task ``index`` and rewrite the files.

        Extra columns named ``param_<name>`` are filled from the row's ``params``.
        """
        self.rows[index] = self._filled(row)
        self._text[index] = self._encoded(self.rows[index])
        self._write()

    def _encoded(self, row: Mapping[str, Any]) -> tuple[str, str]:
        buf = io.StringIO()
        csv.writer(buf).writerow(self._csv_values(row))
        return json.dumps(row), buf.getvalue()

    def _csv_values(self, row: Mapping[str, Any]) -> list[str]:
        vals = []
        for c in self.columns:
            v = row.get(c)
            if v is None:
                vals.append("")
            elif isinstance(v, dict):
                vals.append(json.dumps(v, sort_keys=True))
            elif isinstance(v, float):  # 12 significant figures (7.5600000000000005 -> 7.56)
                vals.append(f"{v:.12g}")
            else:
                vals.append(str(v))
        return vals

    def ordered(self) -> list[dict[str, Any]]:
        """Rows in task order."""
        return [self.rows[i] for i in sorted(self.rows)]

    def _write(self) -> None:
        """Both files, in task order: the CSV a header and a line per row; the JSON an object
        with ``meta``, ``columns`` and ``rows`` (one row a line)."""
        text = [self._text[i] for i in sorted(self._text)]
        head = io.StringIO()
        csv.writer(head).writerow(self.columns)
        atomic_write_text(self.csv_path, head.getvalue() + "".join(c for _, c in text))
        rows = "[]" if not text else "[\n  " + ",\n  ".join(j for j, _ in text) + "\n ]"
        meta = json.dumps(self.meta, indent=1).replace("\n", "\n ")
        atomic_write_text(self.json_path, f'{{\n "meta": {meta},\n "columns": '
                          f'{json.dumps(self.columns)},\n "rows": {rows}\n}}\n')

    def finalize(self) -> list[dict[str, Any]]:
        """Rewrite both files (with the current ``meta``) and return the rows in task order."""
        self._write()
        return self.ordered()


def task_rows_equal(a: Iterable[Mapping[str, Any]], b: Iterable[Mapping[str, Any]]) -> bool:
    """True when two row lists agree in every non-timing column (the time histogram is
    timing too)."""
    la, lb = list(a), list(b)
    if len(la) != len(lb):
        return False
    for ra, rb in zip(la, lb, strict=True):
        for k in set(ra) | set(rb):
            if k not in TIMING_KEYS and ra.get(k) != rb.get(k):
                return False
    return True
