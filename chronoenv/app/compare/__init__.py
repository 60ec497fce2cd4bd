"""`chronoenv compare`: temporal models ranked by the task cost they cause.

Modules, one job each:
- `specs`: world, model and trial specs (JSON values) and trial keys;
- `forecasts`: the per-process cached worlds, part views and model forecasts, and the
  prediction error of a forecast against the truth;
- `task_base`, `navigation` (nav, schedule), `places` (terminal, search), `tasks`: the
  tasks, their episodes and agents; nav, terminal and search run with their env's task
  (settings and cost: the `TASK` of its module, `chronoenv.envs.ENV_TASKS`) through
  `chronoenv.tasks.rollout`;
- `trial`: the pure trial function and its error-capturing wrapper;
- `store`, `sweep`: trials.jsonl and saved forecasts; the resumable joblib/Dask/Ray runner;
- `metrics`, `report`, `frames`: statistics, tables and figures, rendered episodes;
- `comparison`, `command`: a whole comparison, and the command line.

The package imports nothing on its own, so that the `chronoenv` parser stays fast; import
the modules, e.g. `from chronoenv.app.compare.comparison import Comparison, run_comparison`.
"""
