"""How :mod:`rutlab.core.checkpoint` maps an object tree onto HDF5 nodes and back: one node per
object, tables for long lists of one dataclass or of scalars, references for objects reached
twice (the layout is described in :mod:`rutlab.core.checkpoint`)."""

from __future__ import annotations

import dataclasses
import importlib

import h5py
import numpy as np

from rutlab.core.errors import InputError

COMPRESS_MIN_BYTES = 1 << 16
"""With ``save_checkpoint(..., compress=True)``, arrays of at least this size (bytes) are stored
gzip level 1 + shuffle compressed; smaller ones are not worth a chunked layout."""

_SUPPORTED = ("a rutlab dataclass, numpy array or scalar (bool/int/uint/float/complex), None, bool, "
             "int, float, str, tuple, list, dict with str keys or numpy.random.Generator")
_CLASS_ALLOWED = "a dataclass or NamedTuple class defined at module level in the rutlab package"
_BIT_GENERATORS = ("MT19937", "PCG64", "PCG64DXSM", "Philox", "SFC64")
_NUMERIC_KINDS = "biufc"
TABLE_MIN_ITEMS = 8
"""A tuple or list of at least this many instances of one dataclass with leaf attributes is
stored as one table (one dataset per attribute) instead of one HDF5 node per value."""
_VALUE_KINDS = ("float", "int", "bool", "str", "numpy_scalar")

class TreeWriter:
    """Writes one object tree; ``memo`` maps id -> (object, HDF5 path) of every container written
    (the object is held so that its id is not reused), ``active`` the ids on the current branch."""

    def __init__(self, compress: bool) -> None:
        self.compress = compress
        self.memo: dict[int, tuple[object, str]] = {}
        self.active: set[int] = set()

    def write(self, group: h5py.Group, name: str, obj, path: str) -> None:
        kind = type(obj)
        if obj is None:
            _scalar(group, name, h5py.Empty("i1"), "none")
        elif kind is bool:
            _scalar(group, name, np.bool_(obj), "bool")
        elif kind is int:
            _scalar(group, name, np.int64(obj) if -(2**63) <= obj < 2**63 else str(obj), "int")
        elif kind is float:
            _scalar(group, name, np.float64(obj), "float")
        elif kind is str:
            _scalar(group, name, obj, "str")
        elif isinstance(obj, np.generic) and obj.dtype.kind in _NUMERIC_KINDS:
            _scalar(group, name, obj, "numpy_scalar")
        elif id(obj) in self.active:
            raise InputError(path, kind, "an object tree without reference cycles")
        elif id(obj) in self.memo:
            _scalar(group, name, h5py.Empty("i1"), "ref").attrs["target"] = self.memo[id(obj)][1]
        else:
            self.memo[id(obj)] = (obj, f"{group.name.rstrip('/')}/{name}")
            self.active.add(id(obj))
            self._write_container(group, name, obj, path)
            self.active.discard(id(obj))

    def _write_container(self, group, name, obj, path) -> None:
        kind = type(obj)
        if kind is np.ndarray:
            if obj.dtype.kind not in _NUMERIC_KINDS:
                raise InputError(path, f"array of dtype {obj.dtype}",
                                 "an array of bool, integer, float or complex dtype")
            big = self.compress and obj.nbytes >= COMPRESS_MIN_BYTES
            ds = group.create_dataset(name, data=obj, compression="gzip" if big else None,
                                      compression_opts=1 if big else None, shuffle=big)
            ds.attrs["type"] = "ndarray"
            if not obj.flags.writeable:
                ds.attrs["readonly"] = True
        elif isinstance(obj, tuple) and _is_record(kind):
            g = _group(group, name, "namedtuple")
            g.attrs["class"] = _class_name(kind, path)
            for attr, value in zip(kind._fields, obj):
                self.write(g, link_name(attr, f"{path}.{attr}"), value, f"{path}.{attr}")
        elif kind in (tuple, list) and len(obj) >= TABLE_MIN_ITEMS and _column_kind(obj) in _VALUE_KINDS:
            _values(group, name, obj, _column_kind(obj), f"{kind.__name__}_values")
        elif kind in (tuple, list) and (columns := self._table_columns(obj)) is not None:
            self._write_table(_group(group, name, f"{kind.__name__}_table"), obj, columns)
        elif kind in (tuple, list):
            g = _group(group, name, kind.__name__)
            for k, item in enumerate(obj):
                self.write(g, str(k), item, f"{path}[{k}]")
        elif kind is dict:
            g = _group(group, name, "dict")
            self._write_items(g, obj, path)
        elif kind is np.random.Generator:
            state = obj.bit_generator.state
            if state["bit_generator"] not in _BIT_GENERATORS:
                raise InputError(path, state["bit_generator"], f"a Generator over one of {_BIT_GENERATORS}")
            self._write_items(_group(group, name, "generator"), state, path)
        elif dataclasses.is_dataclass(obj) and not isinstance(obj, type) and hasattr(obj, "__dict__"):
            g = _group(group, name, "dataclass")
            g.attrs["class"] = _class_name(kind, path)
            for attr, value in vars(obj).items():
                self.write(g, link_name(attr, f"{path}.{attr}"), value, f"{path}.{attr}")
        else:
            raise InputError(path, kind, _SUPPORTED)

    def _table_columns(self, items) -> dict[str, str] | None:
        """{attribute: column kind} if ``items`` can be stored as one table (module docstring),
        else None: at least TABLE_MIN_ITEMS instances of one rutlab dataclass with the same
        attributes, each attribute of one leaf kind in every item (float, int, bool, str, NumPy
        scalars of one dtype, or arrays of one dtype with the same trailing shape), and no item or
        array reached anywhere else so far or twice in the table."""
        if len(items) < TABLE_MIN_ITEMS:
            return None
        cls = type(items[0])
        if not (dataclasses.is_dataclass(cls) and hasattr(items[0], "__dict__")) or not cls.__module__.startswith("rutlab"):
            return None
        names = tuple(vars(items[0]))
        seen: set[int] = set()
        for item in items:
            if type(item) is not cls or tuple(vars(item)) != names or id(item) in self.memo or id(item) in seen:
                return None
            seen.add(id(item))
        columns = {}
        for attr in names:
            values = [vars(item)[attr] for item in items]
            kind = _column_kind(values)
            if kind is None:
                return None
            if kind == "ndarray":
                for v in values:
                    if id(v) in self.memo or id(v) in seen:
                        return None
                    seen.add(id(v))
            columns[attr] = kind
        return columns

    def _write_table(self, g: h5py.Group, items, columns: dict[str, str]) -> None:
        cls = type(items[0])
        g.attrs["class"] = f"{cls.__module__}:{cls.__qualname__}"
        g.attrs["count"] = len(items)
        for k, item in enumerate(items):
            self.memo[id(item)] = (item, f"{g.name}#{k}")
        for attr, kind in columns.items():
            values = [vars(item)[attr] for item in items]
            name = link_name(attr, f"{g.name}.{attr}")
            if kind == "ndarray":
                col = _group(g, name, "ndarray")
                col.create_dataset("data", data=np.concatenate(values, axis=0))
                col.create_dataset("lengths", data=np.array([v.shape[0] for v in values], np.int64))
                col.create_dataset("readonly", data=np.array([not v.flags.writeable for v in values]))
                for k, v in enumerate(values):
                    self.memo[id(v)] = (v, f"{col.name}#{k}")
            else:
                _values(g, name, values, kind, kind)

    def _write_items(self, g: h5py.Group, items: dict, path: str) -> None:
        for k, (key, value) in enumerate(items.items()):
            if type(key) is not str:
                raise InputError(f"{path}[{key!r}]", key, "a str dict key (dicts must have str keys)")
            self.write(g, str(k), value, f"{path}[{key!r}]")
            g[str(k)].attrs["key"] = key


def _is_record(cls: type) -> bool:
    """A NamedTuple class (a tuple subclass with ``_fields``)."""
    return issubclass(cls, tuple) and cls is not tuple and isinstance(getattr(cls, "_fields", None), tuple)


def _class_name(cls: type, path: str) -> str:
    """``module:qualname`` of a class that :func:`_resolve_class` finds again, else InputError."""
    name = f"{cls.__module__}:{cls.__qualname__}"
    if _resolve_class(name, path) is not cls:
        raise InputError(path, name, _CLASS_ALLOWED)
    return name


def _column_kind(values: list) -> str | None:
    """The table column kind of ``values`` (one per item), or None if they are not one leaf kind."""
    kinds = {type(v) for v in values}
    if len(kinds) != 1:
        return None
    kind = kinds.pop()
    if kind in (float, bool, str):
        return kind.__name__
    if kind is int:
        return "int" if all(-(2**63) <= v < 2**63 for v in values) else None
    if issubclass(kind, np.generic):
        dtypes = {v.dtype for v in values}
        return "numpy_scalar" if len(dtypes) == 1 and values[0].dtype.kind in _NUMERIC_KINDS else None
    if kind is np.ndarray:
        first = values[0]
        if first.ndim == 0 or first.dtype.kind not in _NUMERIC_KINDS:
            return None
        if all(v.dtype == first.dtype and v.shape[1:] == first.shape[1:] for v in values):
            return "ndarray"
    return None


def _values(group: h5py.Group, name: str, values, kind: str, type_name: str) -> None:
    """One dataset of scalars of one ``kind`` (a table column, or a long list of numbers)."""
    data = list(values) if kind == "str" else np.array(values, dtype=np.int64 if kind == "int" else None)
    ds = group.create_dataset(name, data=data, dtype=h5py.string_dtype() if kind == "str" else None)
    ds.attrs["type"] = type_name
    ds.attrs["kind"] = kind


def _read_values(ds, kind: str) -> list:
    if kind == "str":
        return list(ds.asstr()[...])
    if kind in ("float", "int", "bool"):
        return ds[...].tolist()
    return list(ds[...])


def _scalar(group: h5py.Group, name: str, value, type_name: str) -> h5py.Dataset:
    dtype = h5py.string_dtype() if isinstance(value, str) else None
    ds = group.create_dataset(name, data=value, dtype=dtype)
    ds.attrs["type"] = type_name
    return ds


def _group(group: h5py.Group, name: str, type_name: str) -> h5py.Group:
    g = group.create_group(name, track_order=True)
    g.attrs["type"] = type_name
    return g


def link_name(name: str, path: str) -> str:
    """A top-level or attribute name as an HDF5 link name (no '/', not '' or '.')."""
    if "/" in name or name in ("", "."):
        raise InputError(path, name, "a name without '/' that is not '' or '.'")
    return name


class TreeReader:
    """Reads one file; ``memo`` maps HDF5 path -> object read, for the ``ref`` nodes of shared objects."""

    def __init__(self) -> None:
        self.memo: dict[str, object] = {}

    def read(self, group: h5py.Group, name: str, path: str):
        node = group[name]
        kind = node.attrs.get("type")
        if kind == "ref":
            target = node.attrs["target"]
            if target not in self.memo:
                raise InputError(path, target, "a reference to an object stored earlier in the file")
            return self.memo[target]
        obj = self._read_node(node, kind, path)
        self.memo[node.name] = obj
        return obj

    def _read_node(self, node, kind, path: str):
        if kind == "none":
            return None
        if kind == "bool":
            return bool(node[()])
        if kind == "int":
            return int(node.asstr()[()]) if h5py.check_string_dtype(node.dtype) else int(node[()])
        if kind == "float":
            return float(node[()])
        if kind == "str":
            return node.asstr()[()]
        if kind == "numpy_scalar":
            return node[()]
        if kind == "ndarray":
            a = node[...]
            if node.attrs.get("readonly", False):
                a.setflags(write=False)
            return a
        if kind in ("tuple", "list"):
            items = [self.read(node, k, f"{path}[{i}]") for i, k in enumerate(node)]
            return tuple(items) if kind == "tuple" else items
        if kind in ("tuple_values", "list_values"):
            values = _read_values(node, node.attrs["kind"])
            return tuple(values) if kind == "tuple_values" else values
        if kind in ("tuple_table", "list_table"):
            items = self._read_table(node, path)
            return tuple(items) if kind == "tuple_table" else items
        if kind in ("dict", "generator"):
            items = {}
            for k in node:
                key = node[k].attrs["key"]
                items[key] = self.read(node, k, f"{path}[{key!r}]")
            return items if kind == "dict" else _generator(items, path)
        if kind == "namedtuple":
            cls = _resolve_class(node.attrs["class"], path, record=True)
            if list(node) != list(cls._fields):
                raise InputError(path, list(node), f"the fields {list(cls._fields)} of {cls.__qualname__}")
            return cls(*(self.read(node, attr, f"{path}.{attr}") for attr in node))
        if kind == "dataclass":
            cls = _resolve_class(node.attrs["class"], path, record=False)
            obj = object.__new__(cls)
            for attr in node:
                object.__setattr__(obj, attr, self.read(node, attr, f"{path}.{attr}"))
            return obj
        raise InputError(path, kind, "a node type written by save_checkpoint (none, bool, int, float, str, "
                                     "numpy_scalar, ndarray, tuple, list, tuple_values, list_values, tuple_table, "
                                     "list_table, dict, generator, dataclass, namedtuple)")

    def _read_table(self, node, path: str) -> list:
        cls = _resolve_class(node.attrs["class"], path, record=False)
        n = int(node.attrs["count"])
        columns = {}
        for attr in node:
            col = node[attr]
            kind = col.attrs["type"]
            if kind == "ndarray":
                data, lengths, readonly = col["data"][...], col["lengths"][...], col["readonly"][...]
                if lengths.shape != (n,) or readonly.shape != (n,) or int(lengths.sum()) != data.shape[0]:
                    raise InputError(f"{path}.{attr}", "inconsistent table column", "a file written by save_checkpoint")
                values = np.split(data, np.cumsum(lengths)[:-1])
                for k, (v, ro) in enumerate(zip(values, readonly)):
                    v = values[k] = v.copy()
                    v.setflags(write=not ro)
                    self.memo[f"{col.name}#{k}"] = v
            elif kind in _VALUE_KINDS:
                values = _read_values(col, kind)
            else:
                raise InputError(f"{path}.{attr}", kind, f"a table column of type ndarray or one of {_VALUE_KINDS}")
            if len(values) != n:
                raise InputError(f"{path}.{attr}", f"{len(values)} values", f"{n}, one per item")
            columns[attr] = values
        items = []
        for k in range(n):
            obj = object.__new__(cls)
            for attr, values in columns.items():
                object.__setattr__(obj, attr, values[k])
            self.memo[f"{node.name}#{k}"] = obj
            items.append(obj)
        return items


RENAMED_MODULES = {
    "rutlab.rigs.bed": "rutlab.rigs.soil_bin.bed", "rutlab.rigs.tire_test": "rutlab.rigs.soil_bin.tire_test",
    "rutlab.rigs.sweep": "rutlab.rigs.soil_bin.sweep", "rutlab.rigs.triaxial": "rutlab.rigs.calibration.triaxial",
    "rutlab.rigs.triaxial_series": "rutlab.rigs.calibration.triaxial_series",
    "rutlab.rigs.repose": "rutlab.rigs.calibration.repose", "rutlab.rigs.calibration": "rutlab.rigs.calibration.fit",
    "rutlab.rigs.ground_contact": "rutlab.rigs.flat_ground.ground_contact",
}
"""Modules of classes that checkpoints name and that have moved since (the rigs grouped into
packages): a class saved under the old module is looked up in the new one, so that older
checkpoints and cached beds still load."""


def _resolve_class(name: str, path: str, record: bool | None = None) -> type:
    """The rutlab dataclass (or, with ``record``, NamedTuple class) named ``module:qualname``;
    nothing outside the rutlab package.  ``record=None`` accepts either."""
    module, _, qualname = str(name).partition(":")
    module = RENAMED_MODULES.get(module, module)
    if module != "rutlab" and not module.startswith("rutlab."):
        raise InputError(path, name, _CLASS_ALLOWED)
    try:
        cls = importlib.import_module(module)
        for part in qualname.split("."):
            cls = getattr(cls, part)
    except (ImportError, AttributeError):
        raise InputError(path, name, _CLASS_ALLOWED) from None
    is_record = isinstance(cls, type) and _is_record(cls)
    is_dataclass = isinstance(cls, type) and dataclasses.is_dataclass(cls)
    if not (is_record if record else is_dataclass if record is False else is_record or is_dataclass):
        raise InputError(path, name, _CLASS_ALLOWED)
    return cls


def _generator(state: dict, path: str) -> np.random.Generator:
    name = state.get("bit_generator")
    if name not in _BIT_GENERATORS:
        raise InputError(path, name, f"a Generator over one of {_BIT_GENERATORS}")
    bit_generator = getattr(np.random, name)()
    bit_generator.state = state
    return np.random.Generator(bit_generator)
