"""``flexfmu run system.ssp``: an imported SSP (:mod:`.reader`) run by flexfmu's
master, with the connections' unit conversions and linear transformations applied
where the value enters the end FMU (:class:`TransformedInputs`)."""
from __future__ import annotations

from dataclasses import replace
from pathlib import Path
from typing import Callable, Optional

from ..cosim import run as R
from ..exchange.results import check_format
from ..outdir import prepare_output
from .reader import open_ssp


class TransformedInputs:
    """A unit whose inputs in ``maps`` ("variable" -> (a, b)) get ``a * value + b`` when the
    master sets them during the run (start values, set before initialization, are
    taken as they are); input derivatives (extrapolation) are scaled by ``a``.
    Every other call goes to the wrapped unit.  ``units`` gives the unit the
    transformed input presents to the connection check (the start connector's FMU unit)."""

    def __init__(self, inner, maps: dict, units: Optional[dict] = None):
        self._inner, self._maps, self._active = inner, dict(maps), False
        self.variables = dict(inner.variables)
        for n in self._maps:
            self.variables[n] = replace(self.variables[n], unit=(units or {}).get(n, ""))

    def __getattr__(self, name):
        if name == "_inner":                # not yet set (copy, pickle): no endless recursion
            raise AttributeError(name)
        return getattr(self._inner, name)

    def enter_initialization(self):
        self._active = True
        return self._inner.enter_initialization()

    def _apply(self, names, values, derivative: bool = False):
        if not self._active:
            return list(values)
        out = []
        for n, v in zip(names, values):
            m = self._maps.get(n)
            out.append(v if m is None else (m[0] * v if derivative else m[0] * v + m[1]))
        return out

    def set(self, names, values):
        return self._inner.set(names, self._apply(names, values))

    def set_input_derivatives(self, names, order, values):
        return self._inner.set_input_derivatives(names, order, self._apply(names, values, derivative=True))


def wrap_units(units: dict, transforms: dict, input_units: Optional[dict] = None) -> dict:
    """``units`` with those whose inputs are transformed wrapped ("inst.var" keys)."""
    by_inst: dict = {}
    for port, m in transforms.items():
        inst, _, var = port.partition(".")
        by_inst.setdefault(inst, {})[var] = m
    units_of = {}
    for port, u in (input_units or {}).items():
        inst, _, var = port.partition(".")
        units_of.setdefault(inst, {})[var] = u
    return {n: (TransformedInputs(u, by_inst[n], units_of.get(n)) if n in by_inst else u) for n, u in units.items()}


def run(path, overrides=None, *, stop_time: Optional[float] = None, out=None, fmus=None, plots: bool = False,
        overwrite: bool = False, rebuild: bool = False, progress: Optional[Callable[[float], None]] = None,
        results_format: Optional[str] = None, fmu_kind: Optional[str] = None):
    """:func:`flexfmu.cosim.run.run`'s form for an SSP file (what :func:`flexfmu.run` calls for a
    path ending in .ssp): :func:`run_ssp` into ``out`` or in memory.  ``fmus``, ``rebuild``
    and ``fmu_kind`` have no effect: the SSP carries its FMUs."""
    if results_format is not None:
        check_format(results_format, "results_format")
    return run_ssp(path, overrides, out_dir=out, progress=progress, stop_time=stop_time, plots=plots,
                   overwrite=overwrite, results_format=results_format)


def run_ssp(path, overrides=None, *, out_dir=None, progress: Optional[Callable[[float], None]] = None,
            stop_time: Optional[float] = None, plots: bool = True, overwrite: bool = False,
            results_format: Optional[str] = None):
    """Import and run the SSP file ``path``; into ``out_dir`` as ``flexfmu run`` (results.csv,
    summary.json, plots) or, with ``out_dir`` None, in memory.  ``overrides`` use the names
    of ``flexfmu run --set`` (instances are the SSP's components).  Returns the RunSummary;
    what the SSP holds without effect on the run is in the summary's warnings."""
    with open_ssp(path, overrides, stop_time) as system:
        sc = system.scenario
        period, T = R._times(sc, stop_time)
        if out_dir is None:
            master = _master(system, T)
            wall = R._drive(master, progress)
            summary = R._summary(sc, master, T, period, wall)
            summary["warnings"] += list(system.notes)
            return R.RunSummary(summary["verdict"], master.message, None, summary, R._structured(master.recording))
        with prepare_output(out_dir, kind="run", overwrite=overwrite) as out:
            master = _master(system, T)
            stream = R.ResultsStream(out.record("results.csv"), master.recording.names)
            master.recording.sink = stream.append
            wall = R._drive(master, progress, stream.close)
            # the report shows the scenario as text: the imported one's TOML form, not the zip
            res = R._finish(replace(sc, file=None), master, out, T, period, wall, plots, stream.error,
                            results_format)
            if system.notes:
                res.summary["warnings"] += list(system.notes)
                R.write_json(out.path / "summary.json", res.summary)
            return res


def _master(system, T: float):
    sc = system.scenario
    with R._noted(sc):
        units = R._load_units(sc, Path(system.folder), False, fmu_paths=system.fmu_paths)
        try:
            return R._make_master(sc, wrap_units(units, system.transforms, system.input_units), T)
        except BaseException:
            R._release(units)
            raise
