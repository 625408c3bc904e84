"""The time-table load descriptions (``[[loads]]``): :mod:`flexfmu.config.loads`, re-exported
here under their documented names (``flexfmu.loads.table.Load``, ``from_mapping``, ...).  They
are pure data read by the spacecraft loader, so they live in ``config``, below the dynamics."""
from ..config.loads import AXES, INTERPOLATIONS, SHAPES, TORQUE_TARGETS, Load, check_coordinates, from_mapping

__all__ = ["AXES", "INTERPOLATIONS", "SHAPES", "TORQUE_TARGETS", "Load", "check_coordinates", "from_mapping"]
