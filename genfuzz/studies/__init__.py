"""Studies at scale: Monte Carlo robustness and gain tuning, on one machine or a Dask cluster.

- :mod:`.spec`: the study file (a genfuzz study file plus ``[study]``);
- :mod:`.distributions`: what each sampled parameter follows;
- :mod:`.sample`: sample ``i`` as a scenario and a (wrong) nominal model;
- :mod:`.model_error`: the nominal URDF's masses and inertias off by a fraction;
- :mod:`.task`: one (robot, controller, sample) as plain data, and its row;
- :mod:`.executor`: where tasks run (serial, processes, Dask);
- :mod:`.store`: ``rows.jsonl``, append-only and fsync-ed, the key to resuming;
- :mod:`.study`: plan, compute what is missing, report;
- :mod:`.statistics`, :mod:`.figures`, :mod:`.report`: the answer;
- :mod:`.gains`, :mod:`.tune`: gains files, and optuna tuning over samples;
- ``genfuzz study`` and ``genfuzz tune`` are :mod:`genfuzz.cli`'s ``study`` module.

Submodules are imported on use (``from genfuzz.studies.study import run_study``),
so that :mod:`genfuzz.compare` can use :mod:`.executor` alone.
"""

__all__ = [
    "distributions",
    "executor",
    "figures",
    "gains",
    "model_error",
    "report",
    "sample",
    "spec",
    "statistics",
    "store",
    "study",
    "task",
    "tune",
]
