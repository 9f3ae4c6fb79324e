"""Atomic output files: every file of a run directory is written to a hidden temp file beside
its target, fsynced and renamed onto it (``os.replace``), so a crash at any moment leaves the
previous file or the new one, never a truncated one (``DESIGN.md``, run directory contract).

    write_text_atomic(run_dir / "summary.json", json.dumps(summary))
    write_csv_atomic(run_dir / "history.csv", columns, rows)
    with atomic_target(path) as tmp:      # for writers that want a file name (meshio, h5py)
        writer(tmp)
"""

from __future__ import annotations

import csv
import io
import json
import math
import os
import secrets
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path

from rutlab.core.errors import InputError


@contextmanager
def atomic_target(path: str | os.PathLike) -> Iterator[Path]:
    """Yield a fresh temp path beside ``path``; once the body has written it, fsync it and
    rename it onto ``path``.  On any error the temp file is removed and ``path`` left as it was."""
    path = Path(path)
    if not path.parent.is_dir() or path.is_dir():
        raise InputError("output file", str(path), "a file name in an existing directory")
    tmp = path.with_name(f".{path.name}.{os.getpid()}.{secrets.token_hex(4)}.tmp")
    try:
        tmp.open("xb").close()
        yield tmp
        with tmp.open("rb+") as fh:
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def write_bytes_atomic(path: str | os.PathLike, data: bytes) -> None:
    with atomic_target(path) as tmp:
        tmp.write_bytes(data)


def write_text_atomic(path: str | os.PathLike, text: str) -> None:
    write_bytes_atomic(path, text.encode("utf-8"))


def finite_or_null(obj):
    """``obj`` (nested dicts and lists) with every NaN or infinite float replaced by None (JSON
    has no NaN or inf: a missing value, or a bound that does not exist, is written as null)."""
    if isinstance(obj, dict):
        return {k: finite_or_null(v) for k, v in obj.items()}
    if isinstance(obj, list):
        return [finite_or_null(v) for v in obj]
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    return obj


def write_json_atomic(path: str | os.PathLike, obj) -> None:
    """JSON with non-finite floats refused (write them as null or strings first)."""
    write_text_atomic(path, json.dumps(obj, indent=2, allow_nan=False) + "\n")


def write_csv_atomic(path: str | os.PathLike, columns: Sequence[str], rows: Sequence[Sequence]) -> None:
    """A CSV file with a header row; floats written with repr (round-trip exact)."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(columns)
    for row in rows:
        w.writerow([repr(v) if isinstance(v, float) else v for v in row])
    write_text_atomic(path, buf.getvalue())
