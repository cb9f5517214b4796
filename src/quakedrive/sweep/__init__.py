"""Sweeps at scale on Dask: records x vehicles x azimuths x PGA levels x speeds.

>>> from quakedrive.sweep import load_spec, run_sweep, read_results   # doctest: +SKIP
>>> res = run_sweep("examples/sweep.toml", "sweep-out", workers=2)    # doctest: +SKIP
>>> df = read_results("sweep-out")           # or pandas.read_parquet("sweep-out")

See ``docs/sweep.md``.
"""

from __future__ import annotations

from quakedrive.sweep.cases import Case, Task, case_id, enumerate_tasks, remaining_tasks
from quakedrive.sweep.orchestrate import MAIN_RESPONSES, SweepResult, run_sweep, summarize
from quakedrive.sweep.runner import failed_rows, run_task
from quakedrive.sweep.spec import RecordSpec, SweepSpec, VehicleSpec, load_spec, parse_spec
from quakedrive.sweep.store import COLUMNS, SCHEMA, done_case_ids, read_results, write_part

__all__ = [
    "COLUMNS",
    "MAIN_RESPONSES",
    "SCHEMA",
    "Case",
    "RecordSpec",
    "SweepResult",
    "SweepSpec",
    "Task",
    "VehicleSpec",
    "case_id",
    "done_case_ids",
    "enumerate_tasks",
    "failed_rows",
    "load_spec",
    "parse_spec",
    "read_results",
    "remaining_tasks",
    "run_sweep",
    "run_task",
    "summarize",
    "write_part",
]
