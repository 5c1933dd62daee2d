"""Batch planning: sweeps of many plans, on this machine or a Dask cluster (``docs/batch.md``).

    import footplan
    table = footplan.sweep("SWEEP.toml", out="sweep-out")      # a pyarrow.Table, one row per run
    frame = table.to_pandas()
    table = footplan.sweep("SWEEP.toml", executor="tcp://10.0.0.5:8786")

One concept per module:

* :mod:`~footplan.batch.paths` — parameter paths (``steps[*].apex_velocity``) against the schema;
* :mod:`~footplan.batch.spec` — the sweep file, parsed once into a :class:`SweepSpec`;
* :mod:`~footplan.batch.expand` — a run's number → its values → its scenario;
* :mod:`~footplan.batch.runs` — one run planned and recorded (what a worker executes);
* :mod:`~footplan.batch.tasks` — chunks of runs and the retry rule for dead workers;
* :mod:`~footplan.batch.engine`, :mod:`~footplan.batch.local_pool`,
  :mod:`~footplan.batch.dask_engine` — the engines;
* :mod:`~footplan.batch.store` — the results directory (Parquet parts, results.parquet/.csv);
* :mod:`~footplan.batch.sweep` — all of it put together.

The ``batch`` extra (``pip install 'footplan[batch]'``: pyarrow, pandas, dask[distributed]) is
imported inside the functions that need it, never by ``import footplan.batch``.
"""

from footplan.batch.dask_engine import DaskCluster
from footplan.batch.engine import Engine, InProcess
from footplan.batch.local_pool import ProcessPool
from footplan.batch.runs import RunRecord, SweepJob
from footplan.batch.spec import Parameter, SweepSpec, load_sweep, spec_from_dict
from footplan.batch.store import SweepResults, load_results
from footplan.batch.sweep import SweepOutcome, SweepProgress, run_sweep, sweep

__all__ = [
    "DaskCluster",
    "Engine",
    "InProcess",
    "Parameter",
    "ProcessPool",
    "RunRecord",
    "SweepJob",
    "SweepOutcome",
    "SweepProgress",
    "SweepResults",
    "SweepSpec",
    "load_results",
    "load_sweep",
    "run_sweep",
    "spec_from_dict",
    "sweep",
]
