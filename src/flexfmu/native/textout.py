"""Results as text through the compiled core (``c/textout.c``): CSV rows of doubles in
the shortest-digits round-trip form (Grisu2), 10x faster than ``repr`` in Python.

Every value reads back to the same double.  The digits equal ``repr``'s except in
~0.1 % of arbitrary doubles, where Grisu2 gives a longer or a different digit string
that still reads back exactly.  Without the compiled core, :func:`csv_rows` falls back
to ``repr`` (identical text in the common case, the same values always).
"""
from __future__ import annotations

import ctypes

import numpy as np

from . import NativeUnavailable, available, library

__all__ = ["csv_rows", "format_double"]


def _lib():
    """The compiled core's library, None without it (the callers fall back to repr)."""
    if not available():
        return None
    try:
        return library()
    except NativeUnavailable:
        return None


def csv_rows(table: np.ndarray) -> bytes:
    """The rows of a 2-D float table as CSV text (``,`` between values, ``\\r\\n`` after
    each row, as :func:`csv.writer` writes them), encoded ASCII."""
    a = np.ascontiguousarray(table, dtype=np.float64)
    if a.ndim != 2:
        raise ValueError(f"csv_rows: a 2-D table is needed, got shape {a.shape}")
    rows, cols = a.shape
    if rows == 0:
        return b""
    lib = _lib()
    if lib is None:
        return "".join(",".join(map(repr, r)) + "\r\n" for r in a.tolist()).encode("ascii")
    cap = lib.ft_csv_capacity(rows, cols)
    buf = ctypes.create_string_buffer(cap)
    n = lib.ft_csv_rows(a.ctypes.data, rows, cols, buf, cap)
    if n < 0:                                   # cannot happen with cap from ft_csv_capacity
        raise RuntimeError(f"ft_csv_rows: capacity {cap} bytes refused for {rows} x {cols}")
    return buf.raw[:n]


def format_double(value: float) -> str:
    """One double as ``c/textout.c`` writes it (for tests; ``repr`` without the core)."""
    lib = _lib()
    if lib is None:
        return repr(float(value))
    buf = ctypes.create_string_buffer(32)
    n = lib.ft_format_double(float(value), buf)
    return buf.raw[:n].decode("ascii")
