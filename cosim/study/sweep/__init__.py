"""Sweeps and Monte Carlo studies of the car on a Dask cluster (``cosim sweep``), and the engine tuning uses.

Modules, in data order:

* :mod:`~cosim.study.sweep.keys` — what a sweep may vary: ``cosim run --param`` keys and scenario keys
  (``road.seed``);
* :mod:`~cosim.study.sweep.design` — grid (``--param KEY=V1,V2``) x Latin hypercube (``--vary KEY=LO:HI``);
* :mod:`~cosim.study.sweep.request` — a run specification as plain data, and its run key (hash of the full
  specification);
* :mod:`~cosim.study.sweep.plan` — every design point with every scenario and controller, as requests;
* :mod:`~cosim.study.sweep.worker` — the task on a Dask worker, with the per-process FMU cache;
* :mod:`~cosim.study.sweep.engine` — :func:`~cosim.study.sweep.engine.evaluate`, the one function that runs
  requests and streams their outcomes (``cosim sweep`` and ``cosim tune``), and the Dask clients;
* :mod:`~cosim.study.sweep.table` — rows streamed to Parquet parts, merged into ``sweep.parquet``/``sweep.csv``;
* :mod:`~cosim.study.sweep.state` — ``sweep.json`` and the ``--resume`` check;
* :mod:`~cosim.study.sweep.report` — ``report.md`` and figures;
* :mod:`~cosim.study.sweep.command` — the command line.
"""
