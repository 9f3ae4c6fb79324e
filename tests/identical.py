"""Bit-for-bit comparison of object trees (checkpointed Models and States), shared by the
restart tests."""

import dataclasses
import struct

import numpy as np


def assert_identical(a, b, path):
    """Same types and bytes, recursively through dataclasses (their __dict__, private entries
    included), dicts, tuples and lists; ``stage_seconds`` (wall time) is skipped."""
    assert type(a) is type(b), path
    if isinstance(a, np.ndarray):
        assert (a.dtype, a.shape) == (b.dtype, b.shape), path
        assert np.array_equal(a, b, equal_nan=a.dtype.kind in "fc") and a.tobytes() == b.tobytes(), path
    elif isinstance(a, float):
        assert struct.pack("<d", a) == struct.pack("<d", b), path
    elif dataclasses.is_dataclass(a):
        assert_identical(vars(a), vars(b), path)
    elif isinstance(a, dict):
        assert list(a) == list(b), path
        for key in a:
            if key != "stage_seconds":
                assert_identical(a[key], b[key], f"{path}.{key}")
    elif isinstance(a, (list, tuple)):
        assert len(a) == len(b), path
        for i, (x, y) in enumerate(zip(a, b)):
            assert_identical(x, y, f"{path}[{i}]")
    else:
        assert a == b, path
