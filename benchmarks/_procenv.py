"""The environment benchmark child processes run in: a user's.

Python compiles a module's source on every import unless its bytecode is cached
(``__pycache__/*.pyc``): pip writes the cache at install, and an editable install writes
it at first import.  ``PYTHONDONTWRITEBYTECODE=1`` (set in some CI and sandbox shells,
this machine's among them) stops that, and flexfmu's ~60 modules are then compiled from
source in every process: +50-60 ms of each run here, a third of a short ``flexfmu
simulate``.  A user's installed package does not pay it, so benchmark children run with
bytecode caching on, after one untimed warm-up run has written the cache.
"""
from __future__ import annotations

import os


def user_env() -> dict:
    """os.environ without PYTHONDONTWRITEBYTECODE."""
    env = dict(os.environ)
    env.pop("PYTHONDONTWRITEBYTECODE", None)
    return env
