"""Error types.

``InputError`` is raised for bad user input; the message names the field, the value and what
is allowed, and the CLI prints it without a traceback (exit status 2).  ``NumericalError`` is
raised when a run breaks numerically (NaN, overlap beyond a bound, inverted element); the CLI
exits with status 3 after writing a diagnostic.

A ``NumericalError`` raised by a solver's health check carries a structured diagnosis (what
failed, in which solver, which particle / sphere / element / node / contact, where, when, the
measured value against its bound, the likely cause and a hint).  ``str(error)`` is one
multi-line message for a person; ``error.diagnostic`` is the same as a JSON-serialisable dict
for the run layer (``json.dumps(error.diagnostic, allow_nan=False)`` works: non-finite floats
are written as the strings ``"nan"``, ``"inf"``, ``"-inf"``)::

    NumericalError("dem overlap: body 12 and body 7 overlap by 0.35 of the smaller radius",
                   what="overlap", solver="dem", entity="body", index=12,
                   position=(0.10, 0.05, 0.011), time=1.2e-3, step=62,
                   quantity="overlap / smaller radius", value=0.35, bound=0.2,
                   cause="time step 3.2e-05 s is 4x the DEM limit 8e-06 s (Rayleigh/Hertz)",
                   hint="reduce dt to at most 8e-06 s",
                   related={"sphere": 48, "other_body": 7, "other_sphere": 30})

A plain ``NumericalError("message")`` still works: its ``str()`` is the message and its
diagnostic holds only ``summary``.
"""

from __future__ import annotations

import math

import numpy as np


class RutlabError(Exception):
    """Base class of all errors rutlab raises on purpose."""


class InputError(RutlabError, ValueError):
    """Bad user input: ``field`` is the name of the offending item, ``allowed`` what is allowed."""

    def __init__(self, field: str, value: object, allowed: str):
        self.field = field
        self.value = value
        self.allowed = allowed
        super().__init__(f"{field} = {value!r} is not allowed: {allowed}")

    def __reduce__(self):  # picklable (Dask sweeps report a worker's error with its fields)
        return (type(self), (self.field, self.value, self.allowed))


DIAGNOSTIC_KEYS = ("summary", "what", "solver", "entity", "index", "position", "time", "step",
                   "quantity", "value", "bound", "cause", "hint", "related")
"""Keys of :attr:`NumericalError.diagnostic`, in order (absent items are ``None``)."""


def _plain(value):
    """``value`` as JSON-ready Python data: NumPy scalars/arrays to numbers/lists, tuples to
    lists, non-finite floats to "nan"/"inf"/"-inf", anything else to its ``str``."""
    if value is None or isinstance(value, (bool, str)):
        return value
    if isinstance(value, np.bool_):
        return bool(value)
    if isinstance(value, (int, np.integer)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        v = float(value)
        if math.isfinite(v):
            return v
        return "nan" if math.isnan(v) else ("inf" if v > 0 else "-inf")
    if isinstance(value, np.ndarray):
        return [_plain(v) for v in value.tolist()] if value.ndim else _plain(value.item())
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if isinstance(value, dict):
        return {str(k): _plain(v) for k, v in value.items()}
    return str(value)


def _num(v) -> str:
    """Short text of a measured value or identifier (floats to 6 significant digits)."""
    if isinstance(v, (float, np.floating)):
        return f"{float(v):.6g}"
    if isinstance(v, (list, tuple, np.ndarray)):
        return "[" + ", ".join(_num(x) for x in (v.tolist() if isinstance(v, np.ndarray) else v)) + "]"
    return str(v)


class NumericalError(RutlabError, RuntimeError):
    """The integration broke down (NaN, blow-up, inverted element, unstable time step).

    Parameters (all optional, keyword-only except ``message``; SI units):

    message   : one-line summary (default: built from the fields below)
    what      : what failed: "non-finite", "overlap", "inverted element", "energy growth",
                "unstable time step"
    solver    : "dem", "fem" or "coupling"
    entity, index : the failing item and its index: "body" (clump), "sphere", "element",
                "node", "contact", ...
    position  : (3,) m, where (a contact point, a centroid, a node)
    time, step: simulated time (s) and step count of the state that failed
    quantity, value, bound : what was measured, its value and the bound it broke
    cause, hint : the likely cause (e.g. "time step 3.2e-05 s is 4x the DEM limit 8e-06 s")
                and what to do about it
    related   : other identifiers and measurements (sphere, other body, segment nodes, ...)
    """

    def __init__(self, message: str | None = None, *, what: str | None = None, solver: str | None = None,
                 entity: str | None = None, index: int | None = None, position=None,
                 time: float | None = None, step: int | None = None, quantity: str | None = None,
                 value: float | None = None, bound: float | None = None, cause: str | None = None,
                 hint: str | None = None, related: dict | None = None):
        fields = {"what": what, "solver": solver, "entity": entity, "index": index, "position": position,
                  "time": time, "step": step, "quantity": quantity, "value": value, "bound": bound,
                  "cause": cause, "hint": hint, "related": dict(related) if related else None}
        self.structured = any(v is not None for v in fields.values())
        if message is None:
            message = self._headline(fields) if self.structured else "numerical failure"
        self.summary = message
        for k, v in fields.items():
            setattr(self, k, v)
        super().__init__(message)

    @staticmethod
    def _headline(f) -> str:
        head = " ".join(str(x) for x in (f["solver"], f["what"]) if x is not None) or "numerical failure"
        if f["entity"] is not None:
            head += f": {f['entity']}" + (f" {f['index']}" if f["index"] is not None else "")
        if f["time"] is not None:
            head += f" at t = {f['time']:.9g} s"
        return head

    @property
    def diagnostic(self) -> dict:
        """The diagnosis as a JSON-serialisable dict with the keys :data:`DIAGNOSTIC_KEYS`."""
        return {k: _plain(getattr(self, k, None)) for k in DIAGNOSTIC_KEYS}

    def __str__(self) -> str:
        if not self.structured:
            return self.summary
        lines = [self.summary]
        if self.what is not None or self.solver is not None:
            lines.append(f"  what: {self.what or '?'}" + (f" ({self.solver})" if self.solver else ""))
        where = ""
        if self.entity is not None:
            where = self.entity + (f" {self.index}" if self.index is not None else "")
        if self.position is not None:
            pos = ", ".join(f"{float(p):.6g}" for p in np.asarray(self.position, dtype=float).ravel())
            where += f" at ({pos}) m"
        if self.related:
            where += "; " + ", ".join(f"{k} {_num(v)}" for k, v in self.related.items())
        if where:
            lines.append(f"  where: {where.strip()}")
        when = []
        if self.time is not None:
            when.append(f"t = {self.time:.9g} s")
        if self.step is not None:
            when.append(f"step {self.step}")
        if when:
            lines.append(f"  when: {', '.join(when)}")
        if self.value is not None:
            m = f"  measured: {self.quantity or 'value'} = {_num(self.value)}"
            if self.bound is not None:
                m += f" (bound {_num(self.bound)})"
            lines.append(m)
        if self.cause:
            lines.append(f"  likely cause: {self.cause}")
        if self.hint:
            lines.append(f"  hint: {self.hint}")
        return "\n".join(lines)

    def __reduce__(self):  # picklable (multiprocessing sweeps) with all fields
        kw = {k: getattr(self, k) for k in DIAGNOSTIC_KEYS if k != "summary"}
        return (_rebuild, (self.summary, kw))


def _rebuild(summary, kw):
    return NumericalError(summary, **kw)


class RunStopped(RutlabError):
    """A run stopped on request (SIGINT, SIGTERM or a requested stop time) after writing its
    checkpoint; ``rutlab resume run_dir`` continues it.  ``exit_status`` follows the shell
    convention 128 + signal number (130 for SIGINT, 143 for SIGTERM) and is 0 for a requested
    stop time."""

    def __init__(self, run_dir, time: float, step: int, reason: str, signal_number: int | None = None):
        self.run_dir, self.time, self.step, self.reason = str(run_dir), float(time), int(step), reason
        self.signal_number = signal_number
        super().__init__(f"run stopped ({reason}) at t = {self.time:.6g} s, step {self.step}, after writing "
                         f"{self.run_dir}/checkpoint.h5; continue it with: rutlab resume {self.run_dir}")

    def __reduce__(self):
        return (type(self), (self.run_dir, self.time, self.step, self.reason, self.signal_number))

    @property
    def exit_status(self) -> int:
        return 0 if self.signal_number is None else 128 + int(self.signal_number)


def require(condition: bool, field: str, value: object, allowed: str) -> None:
    """Raise :class:`InputError` for ``field`` unless ``condition`` holds."""
    if not condition:
        raise InputError(field, value, allowed)
