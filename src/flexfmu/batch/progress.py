"""Progress of a batch over its members, on stderr: :class:`flexfmu.progress.BatchProgress`
(one implementation with the progress of single runs; see there)."""
from __future__ import annotations

from ..progress import BatchProgress, duration as _duration

__all__ = ["BatchProgress", "_duration"]
