"""Checkpoints: the complete Model and State of a run in one HDF5 file, written atomically.

Example::

    from rutlab.core.checkpoint import load_checkpoint, save_checkpoint

    save_checkpoint(run_dir / "checkpoint.h5", model=model, state=state, rng=rng)
    saved = load_checkpoint(run_dir / "checkpoint.h5")   # {"model": ..., "state": ..., "rng": ...}

What can be saved: any tree of

* instances of NamedTuple classes defined at module level in the ``rutlab`` package (the
  kernel records; read back by calling the class with the saved fields);
* instances of dataclasses defined at module level in the ``rutlab`` package, frozen or not.
  Their ``__dict__`` is saved, so ``init=False`` fields and private attributes set later
  (``State._checked_dt``, ``FemState._acc``) come back too.  Loading looks the class up by
  ``module:qualname`` (nothing outside ``rutlab``, nothing unpickled or evaluated), creates the
  instance with ``object.__new__`` and restores the ``__dict__`` as it was: ``__init__`` and
  ``__post_init__`` are not run again;
* ``numpy.ndarray`` of bool, integer, unsigned, float or complex dtype (dtype, shape and the
  read-only flag kept; the memory order is not, arrays come back C-contiguous) and NumPy scalars
  of those dtypes;
* ``None``, ``bool``, ``int`` (any size), ``float`` (inf, nan, -0.0 exact), ``str``;
* ``tuple``, ``list``, ``dict`` with ``str`` keys (order kept);
* ``numpy.random.Generator`` (its ``bit_generator.state``: the stream continues where it was).

Everything reads back bit-identical.  An object reached twice (one array or Generator in two
places) is stored once and read back as one object; a reference cycle is refused.  Anything else
(sets, dicts with other keys, foreign classes, subclasses of the types above) raises
:class:`InputError` naming its place in the tree, e.g. ``state.stage_seconds[1]``.

Layout (``h5ls -r`` shows it): one HDF5 node per object, named by its keyword (top level) or
attribute name (dataclasses); items of tuples, lists and dicts are numbered children ``0, 1, ...``,
a dict item keeps its key in the attribute ``key``.  A tuple or list of at least
:data:`TABLE_MIN_ITEMS` instances of one dataclass with leaf attributes (the per-particle clump
templates of a bed) is one ``tuple_table``/``list_table`` node instead, one dataset per attribute
(arrays concatenated along their first axis with their ``lengths`` and ``readonly`` flags): a
checkpoint of N particles is then a few dozen HDF5 nodes, not several per particle.  Likewise a
tuple or list of at least that many scalars of one kind (the history columns) is one
``tuple_values``/``list_values`` dataset with the attribute ``kind``.  Every node has an attribute ``type``
(``dataclass`` with ``class``, ``ndarray``, ``dict``, ..., ``ref`` with ``target``, the HDF5 path
of an object stored earlier).  The root has ``format``, ``format_version`` and
``rutlab_version``.  The first 512 bytes (an HDF5 user block, skipped by HDF5 tools) hold
``rutlab-checkpoint sha256 <hex digest of the rest of the file>``.

Atomicity: the file is written as ``.<name>.<pid>.<random>.tmp`` in the same directory, sealed
with its SHA-256 and fsynced, renamed onto ``path`` (``os.replace``) and the directory fsynced.
A crash at any moment leaves the previous checkpoint or the new one, never a mix; a writer killed
mid-write leaves its temporary file, which nothing reads and which may be deleted.  Loading
checks the digest before HDF5 parses anything, so a truncated or damaged file gives an
:class:`InputError` (HDF5 itself can hang on a damaged header).
"""

from __future__ import annotations

import hashlib
import os
import secrets
from pathlib import Path

import h5py

import rutlab
from rutlab.core.checkpoint_tree import COMPRESS_MIN_BYTES, TABLE_MIN_ITEMS, TreeReader, TreeWriter, link_name
from rutlab.core.errors import InputError

__all__ = ["save_checkpoint", "load_checkpoint", "FORMAT", "FORMAT_VERSION", "COMPRESS_MIN_BYTES", "TABLE_MIN_ITEMS"]

FORMAT = "rutlab-checkpoint"
FORMAT_VERSION = 2
"""Version of the file layout; files with a newer version are refused by :func:`load_checkpoint`
(version 2 added the tables; version 1 files are read as before)."""

_HEADER_BYTES = 512  # HDF5 user block, ignored by HDF5 tools
_MAGIC = b"rutlab-checkpoint sha256 "


# --------------------------------------------------------------------------------------------
# public API
# --------------------------------------------------------------------------------------------
def save_checkpoint(path: str | os.PathLike, *, compress: bool = False, **objects) -> None:
    """Write ``objects`` (name -> object tree) to the HDF5 file ``path`` atomically.

    The previous file at ``path`` stays intact until the new one is complete on disk.
    ``compress``: store arrays of at least :data:`COMPRESS_MIN_BYTES` gzip level 1 + shuffle
    compressed (for a 50k-sphere DEM state 1.7x smaller but 6x slower to write; off by default,
    see docs/checkpoint.md).  Raises :class:`InputError` for an object that cannot be saved; the
    previous file is then left as it was.
    """
    path = Path(path)
    if not path.parent.is_dir() or path.is_dir():
        raise InputError("checkpoint", str(path), "a file name in an existing directory")
    tmp = path.with_name(f".{path.name}.{os.getpid()}.{secrets.token_hex(4)}.tmp")
    try:
        with h5py.File(tmp, "x", userblock_size=_HEADER_BYTES, track_order=True) as f:
            f.attrs["format"] = FORMAT
            f.attrs["format_version"] = FORMAT_VERSION
            f.attrs["rutlab_version"] = rutlab.__version__
            writer = TreeWriter(compress)
            for name, obj in objects.items():
                writer.write(f, link_name(name, name), obj, name)
        _seal(tmp)
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    _fsync_directory(path.parent)


def load_checkpoint(path: str | os.PathLike) -> dict:
    """Read a file written by :func:`save_checkpoint`; returns {name: object} in saved order.

    Raises :class:`InputError` naming the file for a missing, truncated or corrupt file (checked
    against the SHA-256 in its header before HDF5 reads it), a file of a newer format version, or
    a class outside the rutlab package.
    """
    path = Path(path)
    field = f"checkpoint {path}"
    if not path.is_file():
        raise InputError("checkpoint", str(path), "an existing checkpoint file written by save_checkpoint")
    allowed = "a complete checkpoint file written by save_checkpoint (this one is truncated or corrupt)"
    with open(path, "rb") as fh:
        header = fh.read(_HEADER_BYTES)
        if len(header) < _HEADER_BYTES or not header.startswith(_MAGIC):
            raise InputError(field, "no rutlab checkpoint header", allowed)
        if header[len(_MAGIC):len(_MAGIC) + 64] != _sha256(fh).encode():
            raise InputError(field, "SHA-256 mismatch", allowed)
    try:
        with h5py.File(path, "r") as f:
            version = int(f.attrs["format_version"])
            if version > FORMAT_VERSION:
                raise InputError(f"{field}: format_version", version,
                                 f"<= {FORMAT_VERSION} (written by rutlab {f.attrs.get('rutlab_version')}, "
                                 f"this is rutlab {rutlab.__version__}: update rutlab)")
            reader = TreeReader()
            return {name: reader.read(f, name, name) for name in f}
    except InputError:
        raise
    except (OSError, KeyError, ValueError, TypeError) as exc:
        raise InputError(field, f"unreadable ({type(exc).__name__}: {exc})", allowed) from None


def _sha256(fh) -> str:
    """Hex SHA-256 of the rest of the open binary file ``fh``."""
    return hashlib.file_digest(fh, "sha256").hexdigest()


def _seal(path: Path) -> None:
    """Write the header (magic + SHA-256 of everything after it) into the HDF5 user block and
    flush the file to disk."""
    with open(path, "r+b") as fh:
        fh.seek(_HEADER_BYTES)
        header = _MAGIC + _sha256(fh).encode() + b"\n"
        fh.seek(0)
        fh.write(header.ljust(_HEADER_BYTES, b"\0"))
        fh.flush()
        os.fsync(fh.fileno())


def _fsync_directory(directory: Path) -> None:
    """Make the rename durable (POSIX); directories cannot be opened on Windows."""
    if os.name == "posix":
        fd = os.open(directory, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)
