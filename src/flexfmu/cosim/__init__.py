"""Co-simulation: participants (units: FMUs through fmpy, Python models), connections, master algorithms."""
from .connections import Connection, ConnectionError_, Port, algebraic_loops, gauss_seidel_order, validate
from .master import ALGORITHMS, Adaptive, GaussSeidel, Jacobi, Master, StopCondition
from .participants import FMUUnit, PythonUnit, Unit, UnitError, Variable

__all__ = ["Connection", "ConnectionError_", "Port", "algebraic_loops", "gauss_seidel_order", "validate",
           "ALGORITHMS", "Adaptive", "GaussSeidel", "Jacobi", "Master", "StopCondition", "FMUUnit",
           "PythonUnit", "Unit", "UnitError", "Variable"]
