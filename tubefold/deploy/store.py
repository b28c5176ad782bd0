"""Where a study's rows go: a directory (a local path, or any URL fsspec and pyarrow
understand: ``s3://bucket/study``, ``gs://...``, a path on a shared file system).

Layout of ``RESULTS/``:

* ``study.json``: the study's name, number of cases and digest (the ids of its cases),
  and the unit of every column (:data:`UNITS`); a store holds one study, and refuses
  rows of another;
* ``spec.toml``: the spec's text, as run;
* ``parts/part-*.parquet``: the rows of each finished batch, one file per batch,
  written whole (to a temporary name, then moved) as the batch finishes, so a crash or
  Ctrl-C loses nothing that finished and leaves no half-written part;
* ``cases.parquet`` (or ``cases.csv``): the table of all rows, one per case id, in the
  study's order, written when the sweep ends (:meth:`ResultStore.compact`), after
  which the parts are removed.  A store keeps the format its table was first written
  in: :meth:`ResultStore.compact` refuses the other one, unless asked to convert, which
  writes the table in both (nothing of a user's results is ever deleted but the parts,
  once the table holds their rows).

Units: every column's field in the Parquet schema has its unit in the field's metadata
(``b"unit"``: ``"s"``, ``"N m"``, ``"1"`` for a dimensionless number or a count, ``""``
for a name), and the schema's metadata holds them all as JSON (``b"units"``); CSV has no
metadata, so ``study.json`` holds them too.

Reading (:meth:`ResultStore.load`) takes the table and any parts, and keeps the first
row of each case id, so a crash between writing the table and removing the parts
duplicates nothing.  CSV cells: floats as their shortest round-tripping repr, lists as
JSON, null as an empty cell.
"""
from __future__ import annotations

import csv
import hashlib
import io
import json
from typing import Iterable, Optional

import fsspec
import pyarrow as pa
import pyarrow.compute as pc
import pyarrow.parquet as pq

from .case import COLUMNS, UNITS as CASE_UNITS

__all__ = ["ResultStore", "StoreError", "SCHEMA", "FORMATS", "UNITS", "rows_to_table"]

#: The table formats of the compacted table.
FORMATS = ("parquet", "csv")
_TYPES = {"str": pa.string(), "int": pa.int64(), "float": pa.float64(), "floats": pa.list_(pa.float64()),
          "ints": pa.list_(pa.int64())}
#: The unit of each column (:data:`tubefold.deploy.case.COLUMNS`) as the schema and
#: study.json give it: SI, "1" for a dimensionless number or a count, "" for a name.
UNITS: dict[str, str] = {
    "case_id": "", "index": "1",
    # the run settings
    "law": "", "engine": "", "step": "s", "until": "", "t_max": "s", "status": "", "error": "",
    # the scene's parameters and what a case measured (tubefold.deploy.case.UNITS)
    **CASE_UNITS,
    "wall_s": "s", "worker": "",
}
#: The Arrow schema of a row (:data:`tubefold.deploy.case.COLUMNS`), each field's unit
#: in its metadata, all of them in the schema's.
SCHEMA = pa.schema([pa.field(name, _TYPES[kind], metadata={"unit": UNITS[name]}) for name, kind in COLUMNS],
                   metadata={"units": json.dumps({name: UNITS[name] for name, _ in COLUMNS})})
_KINDS = dict(COLUMNS)


class StoreError(ValueError):
    """A results directory that cannot take this study's rows."""


def rows_to_table(rows: Iterable[dict]) -> pa.Table:
    """Rows (dicts with every column) as an Arrow table of :data:`SCHEMA`."""
    return pa.Table.from_pylist(list(rows), schema=SCHEMA)


def _csv_cell(kind: str, x) -> str:
    if x is None:
        return ""
    if kind in ("floats", "ints"):
        return json.dumps([float(v) if kind == "floats" else int(v) for v in x])
    return repr(float(x)) if kind == "float" else str(x)


def _csv_value(kind: str, cell: str):
    if cell == "":
        return None
    if kind in ("floats", "ints"):
        return [float(v) if kind == "floats" else int(v) for v in json.loads(cell)]
    if kind == "float":
        return float(cell)
    return int(cell) if kind == "int" else cell


class ResultStore:
    """The results directory ``url`` of one study (see the module docstring)."""

    def __init__(self, url: str) -> None:
        self.url = str(url)
        self.fs, self.root = fsspec.core.url_to_fs(self.url)
        self.root = self.root.rstrip("/")

    def _path(self, *parts: str) -> str:
        return "/".join([self.root, *parts])

    @property
    def is_local(self) -> bool:
        """Whether the store is on this machine's file system."""
        return "file" in (self.fs.protocol if isinstance(self.fs.protocol, tuple) else (self.fs.protocol,))

    def _write(self, path: str, data: bytes) -> None:
        """Write ``data`` whole: to a temporary name, then moved into place."""
        tmp = path + ".tmp"
        with self.fs.open(tmp, "wb") as f:
            f.write(data)
        self.fs.mv(tmp, path)

    def check(self, digest: str) -> None:
        """StoreError if the directory holds a study other than the one of ``digest``
        (:attr:`Study.digest`); reads only."""
        if self.fs.exists(self._path("study.json")):
            old = self.meta()
            if old.get("digest") != digest:
                raise StoreError(f"{self.url} holds another study ({old.get('name')!r}, {old.get('cases')} cases); "
                                 "give another --out, or remove it to start again")

    def open(self, name: str, digest: str, cases: int, source: str, **about) -> None:
        """Make the directory for the study (``digest``: :attr:`Study.digest`), or check
        that it holds that study; StoreError if it holds another.  ``about``: more
        entries for study.json (JSON values)."""
        self.check(digest)
        meta_path = self._path("study.json")
        if self.fs.exists(meta_path):
            return
        meta = {"name": name, "cases": cases, "digest": digest, **about,
                "units": {n: UNITS[n] for n, _ in COLUMNS}}
        self.fs.makedirs(self._path("parts"), exist_ok=True)
        self._write(self._path("spec.toml"), source.encode())
        self._write(meta_path, json.dumps(meta, indent=1).encode())

    def table_format(self) -> Optional[str]:
        """The format of the table written ("parquet" or "csv"; the first of FORMATS when
        there are both), None before there is one."""
        return next((fmt for fmt in FORMATS if self.fs.exists(self._path(f"cases.{fmt}"))), None)

    def check_format(self, fmt: str, convert: bool = False) -> None:
        """StoreError if the table is stored in the other format and ``convert`` is false
        (:meth:`compact` would have to replace it); reads only."""
        if fmt not in FORMATS:
            raise ValueError(f"format must be one of {', '.join(FORMATS)}; got {fmt!r}")
        have = self.table_format()
        if have is None or convert or self.fs.exists(self._path(f"cases.{fmt}")):
            return
        flag = "--csv" if fmt == "csv" else "no --csv"
        keep = "without --csv" if have == "parquet" else "with --csv"
        raise StoreError(f"{self.url} holds the study's table as cases.{have}; {flag} asks for cases.{fmt}: "
                         f"rerun {keep} to keep cases.{have}, or add --convert to write cases.{fmt} beside it "
                         f"(cases.{have} is kept)")

    def meta(self) -> dict:
        """The contents of study.json; StoreError if there is none."""
        path = self._path("study.json")
        if not self.fs.exists(path):
            raise StoreError(f"{self.url} holds no study (no study.json)")
        with self.fs.open(path, "rb") as f:
            return json.loads(f.read().decode())

    def write(self, rows: list[dict]) -> Optional[str]:
        """Store the rows of one finished batch as a part; returns its path (None for no rows)."""
        if not rows:
            return None
        ids = "".join(r["case_id"] for r in rows)
        name = f"part-{min(r['index'] for r in rows):09d}-{hashlib.sha256(ids.encode()).hexdigest()[:12]}.parquet"
        buf = io.BytesIO()
        pq.write_table(rows_to_table(rows), buf)
        path = self._path("parts", name)
        self._write(path, buf.getvalue())
        return path

    def _parts(self) -> list[str]:
        return sorted(p for p in self.fs.glob(self._path("parts", "part-*.parquet")))

    def _read_parquet(self, path: str) -> pa.Table:
        with self.fs.open(path, "rb") as f:
            return pq.read_table(f, schema=SCHEMA)

    def _read_csv(self, path: str) -> pa.Table:
        with self.fs.open(path, "rb") as f:
            reader = csv.DictReader(io.StringIO(f.read().decode()))
            rows = [{k: _csv_value(_KINDS[k], row[k]) for k in _KINDS} for row in reader]
        return rows_to_table(rows)

    def load(self) -> pa.Table:
        """Every stored row, one per case id (the first found), ordered by index."""
        tables = []
        for fmt in FORMATS:
            path = self._path(f"cases.{fmt}")
            if self.fs.exists(path):
                tables.append(self._read_parquet(path) if fmt == "parquet" else self._read_csv(path))
        tables += [self._read_parquet(p) for p in self._parts()]
        if not tables:
            return SCHEMA.empty_table()
        table = pa.concat_tables(tables)
        seen, keep = set(), []
        for i, cid in enumerate(table.column("case_id").to_pylist()):
            if cid not in seen:
                seen.add(cid)
                keep.append(i)
        table = table.take(keep)
        return table.take(pc.sort_indices(table, sort_keys=[("index", "ascending")]))

    def done_ids(self) -> set[str]:
        """The case ids that have a row."""
        return set(self.load().column("case_id").to_pylist())

    def compact(self, fmt: str = "parquet", convert: bool = False) -> str:
        """Write every row into ``cases.parquet`` or ``cases.csv`` (``fmt``), then remove
        the parts; returns the table's path (a URL for a store that is not local).  A
        table of the other format is never removed: StoreError if there is one, unless
        ``convert`` (then both are kept, with the same rows)."""
        self.check_format(fmt, convert)
        table = self.load()
        path = self._path(f"cases.{fmt}")
        buf = io.BytesIO()
        if fmt == "parquet":
            pq.write_table(table, buf)
        else:
            text = io.StringIO()
            w = csv.writer(text, lineterminator="\n")
            w.writerow(table.column_names)
            for row in table.to_pylist():
                w.writerow([_csv_cell(_KINDS[k], row[k]) for k in table.column_names])
            buf.write(text.getvalue().encode())
        self._write(path, buf.getvalue())
        for p in self._parts():
            self.fs.rm(p)
        return path if self.is_local else f"{self.url.rstrip('/')}/cases.{fmt}"
