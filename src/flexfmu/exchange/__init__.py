"""Model exchange: results, linear models and whole systems in the formats other tools read.

* :mod:`.table`, :mod:`.results` and one module per format (:mod:`.fmt_csv`,
  :mod:`.fmt_parquet`, :mod:`.fmt_mat`, :mod:`.fmt_h5`): ``--format csv|parquet|mat|h5``
  of ``flexfmu simulate`` and ``flexfmu run``, with units and descriptions as metadata;
* :mod:`.linear_export`: ``flexfmu linearize --format mat|npz|json``.

SSP files (a whole system) are :mod:`flexfmu.ssp`, which builds on :mod:`flexfmu.cosim`;
this package is below cosim (the master's ``--format`` writes through it).

Imports are lazy (pyarrow, scipy.io, h5py load only when their format is used).
See docs/exchange.md.
"""
