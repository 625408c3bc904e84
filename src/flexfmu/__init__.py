"""flexfmu: dynamics of flexible orbiting spacecraft, FMUs and their co-simulation.

    import flexfmu
    res = flexfmu.run("scenarios/B1-sfu-deploy-in-plane.toml", {"experiment.stop_time": 600})
    res.data["sc.pitch"], res.summary["verdict"]          # in memory, nothing written
    df = flexfmu.batch("scenarios/batches/b1-deploy-retrieve.toml", out="out/b1-sweep")

Importing flexfmu imports nothing else: each entry point imports what it needs.
"""
from __future__ import annotations

#: the package version (pyproject.toml's; a test holds them equal)
__version__ = "0.1.0"


def run(scenario, overrides=None, **kwargs):
    """Run a scenario (a TOML path or a Scenario) with ``overrides`` (a mapping, pairs or
    "NAME=VALUE" strings with the names of ``flexfmu run --set``: ``sc.pitch0``,
    ``sc.overrides.orientation``, ``experiment.stop_time``) and return a RunSummary:
    ``verdict``, ``message``, ``summary`` (summary.json's content) and ``data``, the
    recording as a numpy structured array (``time`` [s], then ``instance.variable``).

    Keywords: ``stop_time`` [s], ``out`` (a folder: write results.csv and summary.json
    there; default None: nothing is written but missing FMUs), ``fmus`` (default
    ~/.cache/flexfmu/fmus), ``plots``, ``overwrite``, ``rebuild``, ``progress``.
    A path ending in ``.ssp`` is an SSP file, imported and run (:func:`flexfmu.ssp.run.run`).
    See :func:`flexfmu.cosim.run.run`."""
    if str(scenario).lower().endswith(".ssp"):
        from .ssp.run import run as _run  # lazy: `import flexfmu` (each FMU's bootstrap) imports nothing else
    else:
        from .cosim.run import run as _run  # lazy: `import flexfmu` (each FMU's bootstrap) imports nothing else

    return _run(scenario, overrides, **kwargs)


def __getattr__(name):
    if name == "batch":               # the package flexfmu.batch, which is callable (flexfmu.batch.run)
        import importlib  # lazy: `import flexfmu` loads no module beyond the interpreter's start-up set

        return importlib.import_module(".batch", __name__)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
