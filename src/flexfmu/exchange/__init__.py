"""Model exchange: results, linear models and whole systems in the formats other tools read.

* :mod:`.table`, :mod:`.results` and one module per format (:mod:`.fmt_csv`,
  :mod:`.fmt_parquet`, :mod:`.fmt_mat`, :mod:`.fmt_h5`): ``--format csv|parquet|mat|h5``
  of ``flexfmu simulate`` and ``flexfmu run``, with units and descriptions as metadata;
* :mod:`.linear_export`: ``flexfmu linearize --format mat|npz|json``;
* :mod:`.ssp_export`, :mod:`.ssp_import`, :mod:`.ssp_run`, :mod:`.ssp_schema`:
  SSP 1.0 (System Structure and Parameterization) export and import.

Imports are lazy (pyarrow, scipy.io, h5py, lxml load only when their format is used).
See docs/exchange.md.
"""
