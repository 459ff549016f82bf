"""The results table: one row per run, written as Apache Parquet (pyarrow) or CSV, always to a temporary file
beside the target and renamed over it, so a reader never sees half a file and an interrupt loses nothing that
was written. The spec's TOML travels in the Parquet file's metadata (report reads its gates from there)."""
from __future__ import annotations

import csv
import json
import os
from pathlib import Path
from typing import Iterable, Optional

from ..errors import ConfigError

SPEC_KEY = b"hil.campaign.spec"
FIRST_COLUMNS = ("run_id", "index", "status", "error")


def _columns(rows: list) -> list:
    cols: dict = {c: None for c in FIRST_COLUMNS}
    for row in rows:
        for key in row:
            cols.setdefault(key, None)
    return list(cols)


def _is_csv(path: Path) -> bool:
    return path.suffix.lower() == ".csv"


def write_results(rows: Iterable[dict], path: Path, spec_text: str = "") -> None:
    """Write rows (sorted by index) to path atomically: Parquet, or CSV when path ends in .csv."""
    path = Path(path)
    rows = sorted(rows, key=lambda r: r["index"])
    cols = _columns(rows)
    tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}")
    try:
        if _is_csv(path):
            with open(tmp, "w", newline="") as fh:
                w = csv.DictWriter(fh, fieldnames=cols, restval="")
                w.writeheader()
                for row in rows:
                    w.writerow({k: ("" if v is None else v) for k, v in row.items()})
        else:
            import pyarrow as pa
            import pyarrow.parquet as pq

            # a value a run does not have is NULL, not an empty string (as the CSV reader reads an empty cell)
            table = _table(pa, [{c: (None if row.get(c) == "" else row.get(c)) for c in cols} for row in rows], cols)
            table = table.replace_schema_metadata({SPEC_KEY: spec_text.encode()})
            pq.write_table(table, tmp)
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()


def _table(pa, rows: list, cols: list):
    """The rows as an Arrow table; a column whose values mix kinds (a figure that is a number in one run and
    text in another) is stored as text rather than losing the campaign's results."""
    try:
        return pa.Table.from_pylist(rows)
    except (pa.ArrowInvalid, pa.ArrowTypeError):
        mixed = set()
        for c in cols:
            kinds = {("num" if isinstance(r[c], (int, float)) and not isinstance(r[c], bool) else type(r[c]).__name__)
                     for r in rows if r[c] is not None}
            if len(kinds) > 1:
                mixed.add(c)
        fixed = [{c: (str(v) if c in mixed and v is not None else v) for c, v in r.items()} for r in rows]
        return pa.Table.from_pylist(fixed)


def read_results(path: Path) -> tuple[list, str]:
    """(rows, spec TOML text) of a results file; ConfigError (exit 2) when it cannot be read or is not a
    campaign's table (a folder, a FIFO, someone else's Parquet)."""
    from ..record.output import require_regular

    path = Path(path)
    require_regular(path, "results file")
    if not path.is_file():
        raise ConfigError(f"results file {path} does not exist", "give the --out file of 'hil campaign run'")
    try:
        if _is_csv(path):
            with open(path, newline="") as fh:
                reader = csv.DictReader(fh)
                rows, spec_text = [_typed(r) for r in reader], ""
                columns = reader.fieldnames or []
        else:
            import pyarrow.parquet as pq

            table = pq.read_table(path)
            rows, columns = table.to_pylist(), table.column_names
            spec_text = (table.schema.metadata or {}).get(SPEC_KEY, b"").decode()
    except Exception as exc:          # noqa: BLE001 - whatever the reader says, one line and exit 2
        raise ConfigError(f"cannot read results file {path}: {exc}", "give a Parquet or CSV file written by 'hil campaign run'") from None
    _check_columns(path, columns)
    return rows, spec_text


def _check_columns(path: Path, columns) -> None:
    """A table without a campaign's key columns is someone else's file: one line, not a KeyError later."""
    missing = [c for c in ("run_id", "index", "status") if c not in columns]
    if missing:
        raise ConfigError(f"{path} is not a campaign results table (no column {missing[0]!r})",
                          "give the --out file of 'hil campaign run'")


def _typed(row: dict) -> dict:
    """A CSV row's text back to numbers where it reads as one (empty cells as None)."""
    out = {}
    for k, v in row.items():
        if v == "":
            out[k] = None
            continue
        try:
            out[k] = int(v)
        except ValueError:
            try:
                out[k] = float(v)
            except ValueError:
                out[k] = {"True": True, "False": False}.get(v, v)
    return out


def check_target(path: Path, resume: bool, overwrite: bool, inputs: Iterable = ()) -> Optional[list]:
    """Existing rows to keep (resume), [] for a fresh file; ConfigError when the file exists and neither
    --resume nor --overwrite was given (a results file is never replaced by accident). The output rule first:
    never one of the campaign's inputs (by inode, whatever --overwrite says), never a folder or a FIFO."""
    from ..record.output import check_output

    path = Path(path)
    check_output(path, overwrite=True, inputs=inputs, what="results file --out")
    if not path.parent.is_dir():
        raise ConfigError(f"folder {path.parent} does not exist", "create it or choose another --out")
    if not path.exists():
        return []
    if resume:
        rows, _ = read_results(path)
        return rows
    if overwrite:
        return []
    raise ConfigError(f"results file {path} exists", "add --resume to continue it or --overwrite to replace it")


def row_json(row: dict) -> str:
    """A row as canonical JSON (tests compare tables with it)."""
    return json.dumps(row, sort_keys=True, default=str)
