"""SSP 1.0 (System Structure and Parameterization): a scenario as an ``.ssp`` file and back.

* :mod:`.export`: ``flexfmu ssp export SCENARIO --out FILE.ssp`` (SystemStructure.ssd, the
  FMUs in resources/, parameter bindings as SSV files or inline);
* :mod:`.reader`: an SSP file opened as a scenario plus the connections' unit conversions
  and linear transformations;
* :mod:`.run`: ``flexfmu run FILE.ssp`` (and ``flexfmu.run("FILE.ssp")``) with flexfmu's master;
* :mod:`.schema`, :mod:`.units`, :mod:`.annotation`: the SSP 1.0 schemas (validation), the
  SI units of FMI/SSP unit definitions, flexfmu's master-settings annotation.

This package sits above :mod:`flexfmu.cosim` (it builds and runs scenarios with it);
nothing in cosim imports it.  lxml and fmpy's schemas load only when an SSP is used.
See docs/exchange.md.
"""
