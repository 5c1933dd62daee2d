"""A plan's trajectory on disk, written chunk by chunk (memory independent of its length) and
read back: CSV (the default), NumPy ``.npz`` or Parquet.

:func:`write_trajectory` samples the plan with :meth:`~footplan.results.records.Plan.
sample_chunks` (``docs/method.md`` §8; the columns of
:data:`~footplan.results.trajectory.CSV_COLUMNS`) and streams each chunk to a temporary file
beside the target, renamed into place at the end (readers never see half a file):

* ``csv`` — one header line, then one line per sample: ``t`` as ``%.6f``, ``stance`` as an
  integer, ``phase`` as single/dual/blend, every other column as ``%.9g``;
* ``npz`` — one ``.npy`` member per column (uncompressed, as :func:`numpy.savez`): each column
  is appended to its own ``.npy`` file in a temporary folder (the row count is known before
  sampling), and the files are then copied into the zip one after the other;
* ``parquet`` — one row group per chunk (:class:`pyarrow.parquet.ParquetWriter`; pyarrow comes
  with ``pip install 'footplan[batch]'``).

The returned :class:`TrajectoryFile` gives the path, format, row count, time span and the
file's SHA-256.
"""

from __future__ import annotations

import csv
import os
import shutil
import tempfile
import zipfile
from collections.abc import Callable, Iterator
from contextlib import ExitStack
from dataclasses import dataclass
from pathlib import Path
from typing import IO, Any

import numpy as np
from numpy.typing import NDArray

from footplan.errors import OutputError
from footplan.extras import require
from footplan.io.atomic import atomic_target
from footplan.io.plan_set import digest
from footplan.results.records import Plan
from footplan.results.sampling import CHUNK_SAMPLES, check_sample_count
from footplan.results.trajectory import CSV_COLUMNS, Trajectory

FORMATS = ("csv", "npz", "parquet")
Progress = Callable[[int, int], None]  # (rows written, rows in all)
Columns = dict[str, NDArray[Any]]
_FLOAT_FORMAT = "%.9g"


@dataclass(frozen=True, kw_only=True)
class TrajectoryFile:
    """A written trajectory: ``path``, ``format`` (csv, npz or parquet), ``rows`` (samples),
    ``duration_s`` (last time − first time) and ``sha256`` (hex digest of the file)."""

    path: Path
    format: str
    rows: int
    duration_s: float
    sha256: str


def trajectory_file_name(fmt: str) -> str:
    """``trajectory.csv``, ``trajectory.npz`` or ``trajectory.parquet``."""
    _check_format(fmt)
    return f"trajectory.{fmt}"


def write_trajectory(
    plan: Plan,
    path: Path,
    *,
    rate_hz: float,
    fmt: str = "csv",
    chunk_samples: int = CHUNK_SAMPLES,
    progress: Progress | None = None,
) -> TrajectoryFile:
    """Sample ``plan`` at ``rate_hz`` and write it to ``path`` as ``fmt``, ``chunk_samples``
    rows at a time; ``progress(rows written, rows in all)`` is called after each chunk.

    Raises :class:`~footplan.errors.SampleLimitError` past the sample cap (before writing
    anything), :class:`~footplan.errors.MissingDependencyError` for parquet without pyarrow and
    :class:`~footplan.errors.OutputError` when the file cannot be written (no partial file is
    left)."""
    _check_format(fmt)
    rows = check_sample_count(plan.duration_s, rate_hz, start_s=plan.start_time_s)
    pq = None
    if fmt == "parquet":  # before sampling: a missing pyarrow is told at once
        pq = require("pyarrow.parquet", extra="batch", feature="--format parquet")
    chunks = plan.sample_chunks(rate_hz, chunk_samples=chunk_samples)
    counted = _counted(chunks, rows, progress)
    with atomic_target(path) as tmp:
        if fmt == "csv":
            _write_csv(tmp, counted)
        elif fmt == "npz":
            _write_npz(tmp, counted, rows=rows)
        else:
            _write_parquet(tmp, counted, pq)
        sha256 = digest(tmp).sha256  # streamed back from disk
    return TrajectoryFile(
        path=path,
        format=fmt,
        rows=rows,
        duration_s=plan.duration_s - plan.start_time_s,
        sha256=sha256,
    )


def read_trajectory(path: Path) -> Columns:
    """The columns of a trajectory file written by :func:`write_trajectory` (format from the
    suffix), by name in the order of :data:`CSV_COLUMNS`: ``t`` and the physical columns
    float64, ``stance`` int64, ``phase`` str. Raises :class:`~footplan.errors.OutputError`
    for a missing, unreadable or foreign file."""
    fmt = path.suffix.lower().lstrip(".")
    if fmt not in FORMATS:
        raise OutputError(
            f"{path}: unknown trajectory format {path.suffix!r} (expected .csv, .npz or .parquet)"
        )
    try:
        if fmt == "csv":
            cols = _read_csv(path)
        elif fmt == "npz":
            with np.load(path, allow_pickle=False) as data:
                cols = {name: data[name] for name in data.files}
        else:
            pq = require("pyarrow.parquet", extra="batch", feature="reading a .parquet trajectory")
            table = pq.read_table(path)
            cols = {name: table.column(name).to_numpy() for name in table.column_names}
    except (OSError, ValueError, KeyError, zipfile.BadZipFile) as err:
        raise OutputError(f"cannot read the trajectory {path}: {err}") from None
    missing = [name for name in CSV_COLUMNS if name not in cols]
    if missing:
        raise OutputError(f"{path} is not a footplan trajectory: no column {missing[0]!r}")
    out: Columns = {}
    for name in CSV_COLUMNS:
        col = np.asarray(cols[name])
        if name == "phase":
            out[name] = col.astype(str)
        elif name == "stance":
            out[name] = col.astype(np.int64)
        else:
            out[name] = col.astype(np.float64)
    return out


def csv_lines(trajectory: Trajectory) -> str:
    """The CSV lines (no header, each ending in a newline) of the samples of ``trajectory``:
    one line per sample, ``t`` to µs, ``stance`` as an integer, ``phase`` as its name, the
    other columns to 9 significant digits."""
    cols = trajectory.columns()
    lists = [cols[name].tolist() for name in CSV_COLUMNS]
    row = ",".join(_column_format(name) for name in CSV_COLUMNS)
    return "".join([row % values + "\n" for values in zip(*lists, strict=True)])


def _column_format(name: str) -> str:
    return {"t": "%.6f", "stance": "%d", "phase": "%s"}.get(name, _FLOAT_FORMAT)


def _check_format(fmt: str) -> None:
    if fmt not in FORMATS:
        raise OutputError(f"unknown trajectory format {fmt!r}; use one of {', '.join(FORMATS)}")


def _counted(
    chunks: Iterator[Trajectory], rows: int, progress: Progress | None
) -> Iterator[Trajectory]:
    done = 0
    for chunk in chunks:
        yield chunk
        done += len(chunk)
        if progress is not None:
            progress(done, rows)


def _write_csv(tmp: Path, chunks: Iterator[Trajectory]) -> None:
    with tmp.open("w", encoding="utf-8", newline="") as fh:
        fh.write(",".join(CSV_COLUMNS) + "\n")
        for chunk in chunks:
            fh.write(csv_lines(chunk))
        fh.flush()
        os.fsync(fh.fileno())


def _write_npz(tmp: Path, chunks: Iterator[Trajectory], *, rows: int) -> None:
    """Each column appended to its own ``.npy`` file (header first: ``rows`` is known), then
    the files copied one by one into an uncompressed zip (what :func:`numpy.savez` writes)."""
    with tempfile.TemporaryDirectory(prefix=f".{tmp.name}.", dir=tmp.parent) as folder:
        files: dict[str, Path] = {}
        written = 0
        with ExitStack() as stack:
            handles: dict[str, IO[bytes]] = {}
            for chunk in chunks:
                cols = chunk.columns()
                if not handles:
                    for name in CSV_COLUMNS:
                        files[name] = Path(folder) / f"{name}.npy"
                        handles[name] = stack.enter_context(files[name].open("wb"))
                        header = {
                            "descr": np.lib.format.dtype_to_descr(cols[name].dtype),
                            "fortran_order": False,
                            "shape": (rows,),
                        }
                        np.lib.format.write_array_header_1_0(handles[name], header)
                for name in CSV_COLUMNS:
                    handles[name].write(np.ascontiguousarray(cols[name]).tobytes())
                written += len(chunk)
        if written != rows:  # (sample_count and sample_chunks agree; a guard for the header)
            raise OutputError(f"sampled {written} rows, expected {rows}")
        with zipfile.ZipFile(tmp, "w", compression=zipfile.ZIP_STORED, allowZip64=True) as zf:
            for name in CSV_COLUMNS:
                with (
                    files[name].open("rb") as src,
                    zf.open(f"{name}.npy", "w", force_zip64=True) as dst,
                ):
                    shutil.copyfileobj(src, dst, 1 << 20)


def _write_parquet(tmp: Path, chunks: Iterator[Trajectory], pq: Any) -> None:
    pa = require("pyarrow", extra="batch", feature="--format parquet")
    writer = None
    try:
        for chunk in chunks:
            cols = chunk.columns()
            table = pa.table({name: pa.array(cols[name]) for name in CSV_COLUMNS})
            if writer is None:
                writer = pq.ParquetWriter(str(tmp), table.schema)
            writer.write_table(table, row_group_size=max(1, len(chunk)))
    finally:
        if writer is not None:
            writer.close()


def _read_csv(path: Path) -> Columns:
    with path.open(encoding="utf-8", newline="") as fh:
        reader = csv.reader(fh)
        header = next(reader, None)
        if header is None:
            raise ValueError("empty file")
        values: list[list[str]] = [[] for _ in header]
        for line in reader:
            for col, text in zip(values, line, strict=True):
                col.append(text)
    return {name: np.array(col) for name, col in zip(header, values, strict=True)}
