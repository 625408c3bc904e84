"""What the ``flexfmu`` commands share: ``--set`` pairs and the atomic JSON summary."""
from __future__ import annotations

import json
import os
from pathlib import Path

from ..problems import ConfigError


def overrides(pairs: list[str]) -> list[tuple[str, str]]:
    """``--set NAME=VALUE`` arguments as (name, value) pairs, in order: a list, not a
    dict, so that the loader reports a name given twice instead of keeping the last."""
    out = []
    for item in pairs or []:
        if "=" not in item:
            raise ConfigError(f"--set {item!r}: expected NAME=VALUE")
        k, v = item.split("=", 1)
        out.append((k.strip(), v.strip()))
    return out


def write_json(path: Path, data: dict) -> None:
    """``data`` as indented JSON at ``path``, atomically: a reader never sees half a summary."""
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(json.dumps(data, indent=2) + "\n")
    os.replace(tmp, path)
