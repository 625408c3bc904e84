"""MATLAB-valid variable names for signal names such as ``sc.B1.tip``.

A MATLAB name starts with a letter, holds letters, digits and underscores,
is at most ``namelengthmax`` = 63 characters and is no keyword.  Every other
character becomes ``_``; a name that would start otherwise gets an ``x`` in
front; a name taken already (or reserved) gets ``_2``, ``_3``, ... so the
mapping is one-to-one and can be stored beside the variables."""
from __future__ import annotations

import re

MAX_LENGTH = 63
KEYWORDS = frozenset("break case catch classdef continue else elseif end for function global if otherwise "
                     "parfor persistent return spmd switch try while".split())
_BAD = re.compile(r"[^A-Za-z0-9_]")


def matlab_name(name: str) -> str:
    """``name`` made MATLAB-valid (not yet unique)."""
    s = _BAD.sub("_", name)
    if not s or not s[0].isalpha():
        s = "x" + s
    if s in KEYWORDS:
        s += "_"
    return s[:MAX_LENGTH]


def matlab_names(names, reserved=()) -> list[str]:
    """One distinct MATLAB-valid name per entry of ``names``, none in ``reserved``."""
    taken = set(reserved)
    out = []
    for n in names:
        base = matlab_name(n)
        cand, k = base, 1
        while cand in taken:
            k += 1
            suffix = f"_{k}"
            cand = base[:MAX_LENGTH - len(suffix)] + suffix
        taken.add(cand)
        out.append(cand)
    return out


def is_valid(name: str) -> bool:
    return (bool(re.fullmatch(r"[A-Za-z][A-Za-z0-9_]*", name)) and len(name) <= MAX_LENGTH
            and name not in KEYWORDS)
