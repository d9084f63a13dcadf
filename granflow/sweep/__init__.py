"""Parameter sweeps and replicates of a study, run on Dask: ``granflow sweep SWEEP.yaml``.

* :mod:`granflow.sweep.spec` -- the sweep file (or a study's ``sweep:`` section): the base
  study, axes of ``--set`` overrides, replicates, what to collect;
* :mod:`granflow.sweep.members` -- the members a sweep expands to (grid of the axes times
  the replicates), each with its overrides, seed and a name derived from its study text;
* :mod:`granflow.sweep.member_run` -- one member, run on a worker: resumed from its
  restart file if it has one, stopped cleanly when the sweep is asked to stop, its result
  written beside its trajectory;
* :mod:`granflow.sweep.cluster` -- the Dask cluster (local worker processes, or an existing
  scheduler), the compilation before the fan-out, progress, stop on SIGINT / SIGTERM;
* :mod:`granflow.sweep.combine` -- every member's analyses and run summary in one xarray
  Dataset with the sweep axes and ``replicate`` as dimensions.
"""
