"""Results files of :func:`fest.experiments.runs.sweep`: one small JSON file per finished run.

Layout under the output folder ``out``::

    out/<reading>/<domain>[<options>]/<method>/run-00007.json

Each file holds one run's table column by column, the job it belongs to (domain, method,
reading label, seed, episodes, settings, domain options), the code version that computed it
(``fest.__version__`` and a SHA-256 over the fest sources) and a checksum of the data. Files
are written atomically (a temporary file in the same folder, then ``os.replace``), so a
killed sweep leaves either a whole file or none; a file that is nevertheless truncated or
edited fails its checks and raises :class:`~fest.errors.ResultsError`.
"""

from __future__ import annotations

import functools
import hashlib
import json
import os
import re
import tempfile
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any

import pandas as pd

import fest
from fest.errors import ResultsError
from fest.learning.episode import EpisodeResult

__all__ = [
    "COLUMNS",
    "FORMAT",
    "KEY_COLUMNS",
    "RunFile",
    "code_version",
    "first_difference",
    "load_run_files",
    "options_slug",
    "read_run",
    "run_path",
    "table_of",
    "write_run",
]

#: Format tag of a run file; a file with another tag is refused.
FORMAT = "fest-run/3"
#: Columns of one run's table, in order (those of :func:`fest.experiments.runs.run`).
COLUMNS = ("run", "episode", *(f.name for f in fields(EpisodeResult)), "tree_bytes",
           "tree_packed_bytes")
#: Columns that say which job a row belongs to, put first by :func:`load_run_files`.
KEY_COLUMNS = ("reading", "domain", "options", "method")
_DTYPES = {"run": "int64", "episode": "int64",
           **{f.name: {"int": "int64", "float": "float64", "bool": "bool"}[f.type]
              for f in fields(EpisodeResult)}, "tree_bytes": "int64", "tree_packed_bytes": "int64"}
_SAFE = re.compile(r"[A-Za-z0-9_.=,+-]+")


@functools.lru_cache(maxsize=1)
def code_version() -> dict[str, str]:
    """``{"version": fest.__version__, "sources": SHA-256 of every fest/**/*.py}``.

    The hash covers each source file's path (relative to the package) and bytes, in sorted
    order, so any edit of the library changes it. Computed once per process.

    Examples
    --------
    >>> v = code_version()
    >>> sorted(v), len(v["sources"])
    (['sources', 'version'], 64)
    """
    root = Path(fest.__file__).resolve().parent
    digest = hashlib.sha256()
    for path in sorted(root.rglob("*.py")):
        digest.update(path.relative_to(root).as_posix().encode() + b"\0")
        digest.update(path.read_bytes() + b"\0")
    return {"version": fest.__version__, "sources": digest.hexdigest()}


def options_slug(domain_options: Mapping[str, Any]) -> str:
    """A short, file-name-safe text for domain options: ``"base=taxi,k=4"`` ("" for none).

    Options whose text is not file-name safe, or too long, become a 12-digit hash of their
    canonical JSON instead.

    Examples
    --------
    >>> options_slug({"k": 4, "base": "taxi"}), options_slug({})
    ('base=taxi,k=4', '')
    >>> len(options_slug({"start": (3, 4)}))
    12
    """
    if not domain_options:
        return ""
    text = ",".join(f"{k}={v}" for k, v in sorted(domain_options.items()))
    if _SAFE.fullmatch(text) and len(text) <= 60:
        return text
    canonical = json.dumps(dict(domain_options), sort_keys=True)
    return hashlib.sha256(canonical.encode()).hexdigest()[:12]


def run_path(out: str | os.PathLike, reading: str, domain: str, options: str, method: str,
             run: int) -> Path:
    """The file of one run: ``out/reading/domain[options]/method/run-00007.json``.

    Examples
    --------
    >>> run_path("res", "working", "distractors", "k=4", "est", 7).as_posix()
    'res/working/distractors[k=4]/est/run-00007.json'
    """
    folder = f"{domain}[{options}]" if options else domain
    return Path(out, reading, folder, method, f"run-{run:05d}.json")


def _checksum(data: Mapping[str, Sequence[Any]]) -> str:
    return hashlib.sha256(json.dumps(data, sort_keys=True).encode()).hexdigest()


@dataclass(frozen=True)
class RunFile:
    """The contents of one run file.

    Attributes
    ----------
    job : dict
        What was run: reading, domain, options, method, seed, episodes, settings (a dict),
        domain_options. Two runs of the same job differ only in ``run``.
    run : int
        The run index (0-based).
    code : dict
        :func:`code_version` of the process that wrote the file.
    table : pandas.DataFrame
        The run's rows, columns :data:`COLUMNS`.
    """

    job: dict[str, Any]
    run: int
    code: dict[str, str]
    table: pd.DataFrame


def write_run(path: str | os.PathLike, job: Mapping[str, Any], run: int,
              table: pd.DataFrame | Mapping[str, Sequence[Any]]) -> Path:
    """Write one run's table atomically (temporary file in the same folder, ``os.replace``).

    Parameters
    ----------
    path : path
        Usually :func:`run_path`; parent folders are created.
    job : mapping
        JSON-serialisable description of the job (see :class:`RunFile`).
    run : int
    table : DataFrame or mapping column -> values
        The columns :data:`COLUMNS`.

    Returns
    -------
    Path

    Raises
    ------
    ResultsError
        If the table's columns are not :data:`COLUMNS`.
    """
    data = {c: list(v) for c, v in table.items()}
    if tuple(data) != COLUMNS:
        raise ResultsError(f"a run table needs the columns {list(COLUMNS)}, got {list(data)}")
    data = {c: pd.Series(v, dtype=_DTYPES[c]).tolist() for c, v in data.items()}  # plain types
    record = {"format": FORMAT, "job": dict(job), "run": int(run), "code": code_version(),
              "data": data, "checksum": _checksum(data)}
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as f:
            json.dump(record, f, separators=(",", ":"))
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


def read_run(path: str | os.PathLike) -> RunFile:
    """Read and check one run file.

    Raises
    ------
    ResultsError
        If the file is missing, not valid JSON (e.g. truncated), of another format, lacks a
        field, has columns of unequal lengths or other than :data:`COLUMNS`, or its data
        does not match its checksum; the message names the file and the reason.
    """
    path = Path(path)
    try:
        record = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as error:
        raise ResultsError(f"results file {path} is unreadable or corrupt: {error}") from error
    if not isinstance(record, dict) or record.get("format") != FORMAT:
        raise ResultsError(f"results file {path} is not a {FORMAT!r} file")
    missing = [k for k in ("job", "run", "code", "data", "checksum") if k not in record]
    if missing:
        raise ResultsError(f"results file {path} is corrupt: fields {missing} are missing")
    data = record["data"]
    if not isinstance(data, dict) or tuple(data) != COLUMNS:
        raise ResultsError(f"results file {path} is corrupt: expected the columns "
                           f"{list(COLUMNS)}")
    if len({len(v) for v in data.values()}) != 1:
        raise ResultsError(f"results file {path} is corrupt: columns of unequal lengths")
    if _checksum(data) != record["checksum"]:
        raise ResultsError(f"results file {path} is corrupt: its data do not match its "
                           "checksum")
    table = pd.DataFrame({c: pd.Series(v, dtype=_DTYPES[c]) for c, v in data.items()})
    return RunFile(record["job"], int(record["run"]), record["code"], table)


def first_difference(stored: Any, wanted: Any, prefix: str = "") -> str | None:
    """The dotted name of the first field where two JSON-like values differ, or None.

    Examples
    --------
    >>> first_difference({"settings": {"alpha": 0.1, "gamma": 0.9}},
    ...                  {"settings": {"alpha": 0.1, "gamma": 0.5}})
    'settings.gamma'
    >>> first_difference({"a": [1, 2]}, {"a": (1, 2)}) is None
    True
    """
    if isinstance(stored, Mapping) and isinstance(wanted, Mapping):
        for key in sorted(set(stored) | set(wanted), key=str):
            if key not in stored or key not in wanted:
                return f"{prefix}{key}"
            found = first_difference(stored[key], wanted[key], f"{prefix}{key}.")
            if found is not None:
                return found
        return None
    if isinstance(stored, (list, tuple)) and isinstance(wanted, (list, tuple)):
        if len(stored) == len(wanted) and all(
                first_difference(a, b) is None for a, b in zip(stored, wanted, strict=True)):
            return None
        return prefix.rstrip(".") or "value"
    return None if stored == wanted else (prefix.rstrip(".") or "value")


def table_of(run_file: RunFile) -> pd.DataFrame:
    """A run's table with the key columns (:data:`KEY_COLUMNS`) in front."""
    job = run_file.job
    keys = pd.DataFrame({k: [job[k]] * len(run_file.table) for k in KEY_COLUMNS})
    return pd.concat([keys, run_file.table], axis=1)


def load_run_files(out: str | os.PathLike) -> pd.DataFrame:
    """Every run file under ``out`` as one table.

    Parameters
    ----------
    out : path
        A folder :func:`fest.experiments.runs.sweep` wrote.

    Returns
    -------
    pandas.DataFrame
        Columns ``reading, domain, options, method`` and then :data:`COLUMNS`; rows ordered
        by file path (reading, domain, method, run) and episode. Empty (with these columns)
        when there are no files.

    Raises
    ------
    ResultsError
        If ``out`` is not a folder (a mistyped path must not look like "no results yet"), or
        a run file is corrupt (see :func:`read_run`); ``sweep`` redoes such runs.
    """
    if not Path(out).is_dir():
        raise ResultsError(f"no results folder {str(out)!r}")
    paths = sorted(Path(out).glob("*/*/*/run-*.json"))
    tables = [table_of(read_run(p)) for p in paths]
    if not tables:
        return pd.DataFrame({c: pd.Series(dtype=_DTYPES.get(c, "object"))
                             for c in (*KEY_COLUMNS, *COLUMNS)})
    return pd.concat(tables, ignore_index=True)
