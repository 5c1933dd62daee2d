"""The results directory of a sweep: written as runs finish, resumable, one table at the end.

``DIR`` holds:

* ``sweep.json`` — what sweep this is: its name, sweep file, the fingerprint of its runs
  (:attr:`~footplan.batch.spec.SweepSpec.fingerprint`), run count, columns, the planner and
  the footplan version. Written once, when the directory is created.
* ``parts/part-NNNNNN.parquet`` — the finished runs, a part every few seconds (or 4096 runs),
  each written whole to a temporary file and renamed into place: a sweep interrupted at any
  instant, even killed, keeps every part it wrote. These are the results; the two files below
  are their consolidation.
* ``results.parquet`` and ``results.csv`` — every finished run, one row each, sorted by run
  number, rewritten (atomically) at the end of every session — finished, stopped by
  ``--limit``, interrupted by Ctrl-C or by an error.

Resuming reads the run numbers of the parts and plans only the others, so no run is planned
twice and none is lost. A directory is refused when it holds another sweep (another
fingerprint, planner or footplan version), or this one without ``--resume``; a lock
(``.lock``) keeps two sweeps from writing into one directory at once.

The table's columns: ``run`` (the run's number), one per parameter (named as in the sweep, with
the parameter's type), then :data:`RESULT_COLUMNS` (see :class:`~footplan.batch.runs.RunRecord`);
a figure of an infeasible run is null (NaN in pandas). The Parquet schema's metadata key
``footplan.sweep`` holds the sweep's name, fingerprint, run count and parameters as JSON.
"""

from __future__ import annotations

import io
import json
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from types import ModuleType
from typing import Any

import numpy as np

from footplan._version import __version__
from footplan.batch.expand import parameter_columns
from footplan.batch.runs import RunRecord, SweepJob
from footplan.errors import OutputError, SweepError
from footplan.extras import require
from footplan.io.atomic import atomic_write_bytes
from footplan.io.json_text import strict_dumps

MANIFEST = "sweep.json"
PARTS = "parts"
RESULTS_PARQUET = "results.parquet"
RESULTS_CSV = "results.csv"
LOCK = ".lock"
METADATA_KEY = b"footplan.sweep"
FORMAT = "footplan-sweep"
FORMAT_VERSION = 1

FLUSH_ROWS = 4096
FLUSH_SECONDS = 2.0

# (column, arrow type name) of every RunRecord field but ``run``, in table order
RESULT_COLUMNS: tuple[tuple[str, str], ...] = (
    ("feasible", "bool"),
    ("failure", "str"),
    ("failure_step", "int"),
    ("min_friction_margin", "float"),
    ("min_load", "float"),
    ("peak_velocity", "float"),
    ("peak_com_speed_y", "float"),
    ("duration_s", "float"),
    ("compute_time_s", "float"),
    ("message", "str"),
    ("remedy", "str"),
)


def pyarrow() -> ModuleType:
    return require("pyarrow", extra="batch", feature="footplan sweep (the results tables)")


def _arrow_type(pa: ModuleType, kind: str) -> Any:
    return {"float": pa.float64(), "int": pa.int64(), "bool": pa.bool_(), "str": pa.string()}[kind]


def sweep_metadata(job: SweepJob) -> dict[str, Any]:
    """What identifies a sweep (the manifest and the tables' metadata)."""
    spec = job.spec
    return {
        "format": FORMAT,
        "format_version": FORMAT_VERSION,
        "name": spec.name,
        "source": spec.source,
        "fingerprint": spec.fingerprint,
        "run_count": spec.run_count,
        "parameters": [
            {"column": p.column, "path": p.path.text, "apply": p.apply, "kind": p.kind}
            for p in spec.parameters
        ],
        "planner": job.planner_name,
        "footplan_version": __version__,
        "spec": spec.canonical(),
    }


def table_schema(job: SweepJob) -> Any:
    """The Arrow schema of a sweep's results (see the module docstring)."""
    pa = pyarrow()
    fields = [pa.field("run", pa.int64(), nullable=False)]
    fields += [pa.field(p.column, _arrow_type(pa, p.kind)) for p in job.spec.parameters]
    fields += [pa.field(name, _arrow_type(pa, kind)) for name, kind in RESULT_COLUMNS]
    meta = strict_dumps({k: v for k, v in sweep_metadata(job).items() if k != "spec"}, indent=None)
    return pa.schema(fields, metadata={METADATA_KEY: meta.encode("utf-8")})


def records_table(job: SweepJob, records: Sequence[RunRecord], schema: Any = None) -> Any:
    """The rows of ``records`` (parameter values computed from their run numbers), with
    ``schema`` (default :func:`table_schema`)."""
    pa = pyarrow()
    runs = [r.run for r in records]
    columns: dict[str, list[Any]] = {"run": runs}
    columns |= parameter_columns(job.spec, runs)
    for name, _ in RESULT_COLUMNS:
        columns[name] = [getattr(r, name) for r in records]
    return pa.Table.from_pydict(columns, schema=schema or table_schema(job))


def _parquet_bytes(table: Any) -> bytes:
    import pyarrow.parquet as pq

    buffer = io.BytesIO()
    pq.write_table(table, buffer, compression="zstd")
    return buffer.getvalue()


def _csv_bytes(table: Any) -> bytes:
    import pyarrow.csv as pcsv

    buffer = io.BytesIO()
    pcsv.write_csv(table, buffer)
    return buffer.getvalue()


class ResultStore:
    """Where a sweep's records go: a results directory (see the module docstring), or memory
    when ``directory`` is ``None``. Use as a context manager (the lock is held inside)."""

    def __init__(self, directory: Path | None, job: SweepJob, *, resume: bool) -> None:
        self.directory = directory
        self.job = job
        self.resume = resume
        self.done = np.zeros(job.spec.run_count, dtype=bool)
        self._buffer: list[RunRecord] = []
        self._tables: list[Any] = []  # in memory: the flushed tables
        self._last_flush = time.monotonic()
        self._next_part = 0
        self._lock: Any = None
        self._schema: Any = None

    # -- opening ---------------------------------------------------------------------------
    def __enter__(self) -> ResultStore:
        self._schema = table_schema(self.job)
        if self.directory is not None:
            try:
                self._open(self.directory)
            except BaseException:
                self.__exit__()
                raise
        return self

    def __exit__(self, *exc: object) -> None:
        if self._lock is not None:
            self._lock.close()
            self._lock = None

    def _open(self, directory: Path) -> None:
        where = f"--out {directory}"
        if directory.exists() and not directory.is_dir():
            raise OutputError(f"{where}: exists and is not a directory")
        try:
            (directory / PARTS).mkdir(parents=True, exist_ok=True)
            self._lock = _lock(directory / LOCK, where)
        except OSError as err:
            raise OutputError(f"{where}: cannot write there: {err.strerror or err}") from None
        manifest_path = directory / MANIFEST
        mine = sweep_metadata(self.job)
        if manifest_path.exists():
            theirs = _read_manifest(manifest_path, where)
            differences = _differences(theirs, mine)
            done = self._read_parts(directory)
            if differences:
                raise SweepError(
                    f"holds another sweep ({theirs.get('name')!r}, {done} of "
                    f"{theirs.get('run_count')} runs done): " + "; ".join(differences),
                    location=where,
                    remedy="choose another --out for this sweep (a directory holds one sweep)",
                )
            if not self.resume:
                raise SweepError(
                    f"already holds this sweep ({done} of {self.job.spec.run_count} runs done)",
                    location=where,
                    remedy="add --resume to continue it, or choose another --out",
                )
        else:
            leftovers = [p.name for p in (directory / PARTS).glob("*.parquet")]
            leftovers += [n for n in (RESULTS_PARQUET, RESULTS_CSV) if (directory / n).exists()]
            if leftovers:
                raise SweepError(
                    f"holds sweep results ({', '.join(sorted(leftovers)[:3])} …) but no "
                    f"{MANIFEST}: they cannot be told apart from this sweep's",
                    location=where,
                    remedy="choose another --out",
                )
            atomic_write_bytes(manifest_path, (strict_dumps(mine) + "\n").encode())

    def _read_parts(self, directory: Path) -> int:
        """Mark the runs of every part as done (and remove half-written temporary files)."""
        import pyarrow.parquet as pq

        for stale in (directory / PARTS).glob(".*.tmp"):
            stale.unlink(missing_ok=True)
        for part in sorted((directory / PARTS).glob("part-*.parquet")):
            try:
                runs = pq.read_table(part, columns=["run"]).column("run").to_numpy()
            except Exception as err:  # a damaged file: say which
                raise SweepError(
                    f"cannot read {part.name}: {err}",
                    location=f"--out {directory}",
                    remedy=f"delete {part} to plan its runs again",
                ) from None
            self.done[runs] = True
            self._next_part = max(self._next_part, int(part.stem.split("-")[1]) + 1)
        return int(self.done.sum())

    # -- writing ---------------------------------------------------------------------------
    def pending(self) -> np.ndarray:
        """The run numbers not done yet, in order."""
        return np.flatnonzero(~self.done)

    def add(self, records: Sequence[RunRecord]) -> None:
        """Take finished records; a part is written when enough have come or time has passed."""
        self._buffer.extend(records)
        for r in records:
            self.done[r.run] = True
        if len(self._buffer) >= FLUSH_ROWS or time.monotonic() - self._last_flush >= FLUSH_SECONDS:
            self.flush()

    def flush(self) -> None:
        """Write the records taken since the last flush (a part, or a table in memory)."""
        self._last_flush = time.monotonic()
        if not self._buffer:
            return
        table = records_table(self.job, self._buffer, self._schema)
        if self.directory is None:
            self._tables.append(table)
        else:
            name = f"part-{self._next_part:06d}.parquet"
            atomic_write_bytes(self.directory / PARTS / name, _parquet_bytes(table))
            self._next_part += 1
        self._buffer = []

    def finish(self) -> Any:
        """Flush, then the table of every finished run (written as results.parquet and
        results.csv in a directory)."""
        self.flush()
        if self.directory is None:
            pa = pyarrow()
            tables = self._tables or [self._schema.empty_table()]
            return pa.concat_tables(tables).sort_by("run")
        table = read_parts(self.directory)
        atomic_write_bytes(self.directory / RESULTS_PARQUET, _parquet_bytes(table))
        atomic_write_bytes(self.directory / RESULTS_CSV, _csv_bytes(table))
        return table


def _lock(path: Path, where: str) -> Any:
    """An exclusive lock on ``path`` (released when the file closes, or the process dies)."""
    handle = path.open("a+")
    try:
        import fcntl
    except ImportError:  # not POSIX: no lock
        return handle
    try:
        fcntl.flock(handle.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        handle.close()
        raise SweepError(
            "another footplan sweep is writing into this directory",
            location=where,
            remedy="wait for it to finish, or choose another --out",
        ) from None
    return handle


def _read_manifest(path: Path, where: str) -> dict[str, Any]:
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError) as err:
        raise SweepError(f"cannot read {path.name}: {err}", location=where) from None
    if not isinstance(data, dict) or data.get("format") != FORMAT:
        raise SweepError(f"{path.name} is not a footplan sweep manifest", location=where)
    return data


def _differences(theirs: dict[str, Any], mine: dict[str, Any]) -> list[str]:
    """How the sweep recorded in a directory differs from this one, in words."""
    out = []
    if theirs.get("footplan_version") != mine["footplan_version"]:
        out.append(
            f"it was planned with footplan {theirs.get('footplan_version')}, this is "
            f"{mine['footplan_version']}"
        )
    if theirs.get("planner") != mine["planner"]:
        out.append(f"its planner is {theirs.get('planner')}, this one {mine['planner']}")
    if theirs.get("fingerprint") != mine["fingerprint"]:
        old, new = theirs.get("spec", {}), mine["spec"]
        if old.get("base") != new["base"]:
            out.append("the base scenario differs (or its file has changed since)")
        old_params = old.get("parameters", [])
        new_params = new["parameters"]
        if [p.get("column") for p in old_params] != [p["column"] for p in new_params]:
            out.append(
                "it varies "
                + ", ".join(str(p.get("column")) for p in old_params)
                + "; this sweep "
                + ", ".join(p["column"] for p in new_params)
            )
        else:
            for i, (a, b) in enumerate(zip(old_params, new_params, strict=True)):
                if a != b:
                    out.append(f"vary[{i}] ({b['column']}) has other values")
        if old.get("groups") != new["groups"] and not out:
            out.append("its entries are combined otherwise (grid, zip or groups)")
        if not out:
            out.append("its runs differ")
    return out


def read_parts(directory: Path) -> Any:
    """Every run of a results directory's parts, one row each, sorted by run number."""
    import pyarrow.parquet as pq

    pa = pyarrow()
    parts = sorted((directory / PARTS).glob("part-*.parquet"))
    tables = [pq.read_table(p) for p in parts]
    if not tables:
        manifest = _read_manifest(directory / MANIFEST, f"--out {directory}")
        return _empty_like(manifest)
    table = pa.concat_tables(tables).sort_by("run")
    runs = table.column("run").to_numpy()
    if runs.size > 1 and np.any(runs[1:] == runs[:-1]):  # never expected; keep the first
        keep = np.concatenate([[True], runs[1:] != runs[:-1]])
        table = table.filter(pa.array(keep))
    return table


def _empty_like(manifest: dict[str, Any]) -> Any:
    pa = pyarrow()
    fields = [pa.field("run", pa.int64(), nullable=False)]
    fields += [pa.field(p["column"], _arrow_type(pa, p["kind"])) for p in manifest["parameters"]]
    fields += [pa.field(name, _arrow_type(pa, kind)) for name, kind in RESULT_COLUMNS]
    meta = strict_dumps({k: v for k, v in manifest.items() if k != "spec"}, indent=None)
    return pa.schema(fields, metadata={METADATA_KEY: meta.encode("utf-8")}).empty_table()


@dataclass(frozen=True, kw_only=True)
class SweepResults:
    """A sweep's results as read back: the ``table``, the sweep's ``name``, its ``parameters``
    (column names, in sweep order) and ``run_count`` (the table may hold fewer rows)."""

    table: Any
    name: str
    parameters: tuple[str, ...]
    run_count: int

    def columns(self) -> dict[str, np.ndarray]:
        """Every column as a numpy array (nulls as NaN for numbers, "" for text)."""
        out = {}
        for name in self.table.column_names:
            column = self.table.column(name)
            kind = str(column.type)
            if kind in ("string", "large_string"):
                out[name] = np.array(column.fill_null("").to_pylist(), dtype=object)
            elif kind == "bool":
                out[name] = np.array(column.fill_null(False).to_pylist(), dtype=bool)
            else:
                out[name] = column.to_numpy(zero_copy_only=False).astype(float)
        return out


def load_results(path: Path) -> SweepResults:
    """A results directory's runs (from its parts, so that a killed sweep can be read too),
    or a ``results.parquet`` file; :class:`SweepError` if it is neither."""
    import pyarrow.parquet as pq

    pyarrow()
    where = str(path)
    if path.is_dir():
        if not (path / MANIFEST).is_file():
            raise SweepError(
                f"is not a sweep results directory (no {MANIFEST})",
                location=where,
                remedy="give the --out directory of a `footplan sweep`",
            )
        _read_manifest(path / MANIFEST, where)
        parts = (path / PARTS).is_dir()
        table = read_parts(path) if parts else pq.read_table(path / RESULTS_PARQUET)
    elif path.is_file() and path.suffix == ".parquet":
        try:
            table = pq.read_table(path)
        except Exception as err:
            raise SweepError(f"cannot read it: {err}", location=where) from None
    else:
        raise SweepError(
            "not found" if not path.exists() else "is neither a results directory nor .parquet",
            location=where,
            remedy="give the --out directory of a `footplan sweep`",
        )
    raw = (table.schema.metadata or {}).get(METADATA_KEY)
    if raw is None:
        raise SweepError("holds no footplan sweep metadata", location=where)
    meta = json.loads(raw)
    return SweepResults(
        table=table,
        name=str(meta["name"]),
        parameters=tuple(p["column"] for p in meta["parameters"]),
        run_count=int(meta["run_count"]),
    )
