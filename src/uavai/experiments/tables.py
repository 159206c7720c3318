"""Tables of experiment rows on disk: CSV (appendable, read back with a cut last line dropped) and
Parquet (pyarrow), with typed columns.

A table is a list of tuples in column order; its columns are (name, kind) pairs, kind one of
``"int"``, ``"float"``, ``"float?"`` (a float or missing) and ``"str"``. Both formats hold the same
values: floats are written to CSV by ``repr`` (the shortest text that reads back to the same float).
"""

from __future__ import annotations

import csv
import io
import os
from collections.abc import Callable, Iterable, Sequence
from pathlib import Path
from typing import Any

from uavai.errors import UavaiError
from uavai.experiments import runner
from uavai.fileio import atomic_write, read_text_if_exists

_DYNAMIC_STR = ("method", "replan_ms_events")
_DYNAMIC_FLOAT = ("completion_time_s", "distance_m", "sum_rate_mbps", "plan_ms", "replan_ms_p50",
                  "replan_ms_max")


def experiment_columns(experiment: str) -> list[tuple[str, str]]:
    """(name, kind) of the experiment's own row columns (kind: "int", "float" or "str")."""
    if experiment == "static":
        return [(c, "int" if c in runner._INT_COLUMNS else "float" if c in runner._FLOAT_COLUMNS else "str")
                for c in runner.COLUMNS]
    if experiment == "fleet":
        from uavai.experiments import fleet

        return [(c, fleet.COLUMN_KINDS[c]) for c in fleet.COLUMNS]
    from uavai.experiments import dynamic

    return [(c, "str" if c in _DYNAMIC_STR else "float" if c in _DYNAMIC_FLOAT else "int")
            for c in dynamic.COLUMNS]


def timing_columns(experiment: str) -> tuple[str, ...]:
    """Columns that measure time: the only ones that differ between two runs of one configuration."""
    if experiment == "static":
        return runner.TIMING_COLUMNS
    if experiment == "fleet":
        return ("plan_ms",)
    from uavai.experiments import dynamic

    return dynamic.TIMING


Table = list[tuple]


def _format(value: Any) -> str:
    if value is None:
        return ""
    if isinstance(value, float):
        return repr(value)
    return str(value)


def _parser(kind: str) -> Callable[[str], Any]:
    if kind == "int":
        return int
    if kind == "float":
        return float
    if kind == "float?":
        return lambda s: None if s == "" else float(s)
    return str


def csv_text(rows: Iterable[tuple], header: Sequence[str] | None = None) -> str:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    if header is not None:
        w.writerow(header)
    for r in rows:
        w.writerow([_format(v) for v in r])
    return buf.getvalue()


def read_csv_table(path: str | os.PathLike, columns: Sequence[tuple[str, str]]) -> Table:
    """Rows of a sweep CSV as tuples in column order; a last line cut short is dropped.

    A header other than ``columns`` or a malformed line in the middle is a :class:`UavaiError`.
    """
    p = Path(path)
    text = read_text_if_exists(p)
    if text is None:
        return []
    lines = text.split("\n")
    lines.pop()          # "" after the final newline, or a last line cut short
    if not lines:
        return []
    names = [c for c, _ in columns]
    header = next(csv.reader([lines[0]]))
    if header != names:
        raise UavaiError(f"{p}: its columns ({', '.join(header[:5])}, ...) are not those of this sweep; "
                         "use another --out")
    parsers = [_parser(k) for _, k in columns]
    rows = []
    for k, line in enumerate(lines[1:], start=2):
        cells = next(csv.reader([line]), [])
        try:
            if len(cells) != len(names):
                raise ValueError(f"{len(cells)} fields, expected {len(names)}")
            rows.append(tuple(f(c) for f, c in zip(parsers, cells, strict=True)))
        except ValueError as exc:
            if k == len(lines):  # the last line, cut short while it was written
                break
            raise UavaiError(f"{p}, line {k}: malformed row ({exc})") from None
    return rows


def _arrow_type(kind: str):
    import pyarrow as pa

    return {"int": pa.int64(), "float": pa.float64(), "float?": pa.float64(), "str": pa.string()}[kind]


def write_parquet(path: str | os.PathLike, columns: Sequence[tuple[str, str]], rows: Sequence[tuple]) -> None:
    """Write the rows as one Parquet file (pyarrow), atomically."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    arrays = [pa.array([r[k] for r in rows], type=_arrow_type(kind)) for k, (_, kind) in enumerate(columns)]
    table = pa.Table.from_arrays(arrays, names=[c for c, _ in columns])
    with atomic_write(path, "wb") as fh:
        pq.write_table(table, fh)


def read_parquet_table(path: str | os.PathLike, columns: Sequence[tuple[str, str]]) -> Table:
    """Rows of a sweep Parquet file as tuples in column order."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    p = Path(path)
    if not p.exists():
        return []
    try:
        table = pq.read_table(p)
    except (OSError, pa.ArrowException) as exc:
        raise UavaiError(f"cannot read {p}: {exc}") from None
    names = [c for c, _ in columns]
    if table.column_names != names:
        raise UavaiError(f"{p}: its columns are not those of this sweep; use another --out")
    cols = [table.column(c).to_pylist() for c in names]
    return list(zip(*cols, strict=True))


def write_csv(path: str | os.PathLike, columns: Sequence[tuple[str, str]], rows: Iterable[tuple]) -> None:
    with atomic_write(path, "w", encoding="utf-8", newline="") as fh:
        fh.write(csv_text(rows, [c for c, _ in columns]))


def write_rows_parquet(path: str | os.PathLike, columns: Sequence[tuple[str, str]],
                       rows: Iterable[dict[str, Any]]) -> None:
    """Write dict rows (e.g. :func:`uavai.experiments.runner.read_results`) as Parquet, atomically."""
    names = [c for c, _ in columns]
    write_parquet(path, columns, [tuple(r[c] for c in names) for r in rows])
