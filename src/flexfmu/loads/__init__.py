"""Time-varying loads for ``flexfmu simulate``: descriptions, CSV files, evaluation."""
from .table import AXES, INTERPOLATIONS, SHAPES, Load, check_coordinates, from_mapping
from .csvfile import check_csv_coordinates, read_csv
from .schedule import Schedule, schedule

__all__ = ["AXES", "INTERPOLATIONS", "SHAPES", "Load", "check_coordinates", "from_mapping", "read_csv",
           "check_csv_coordinates", "Schedule", "schedule"]
