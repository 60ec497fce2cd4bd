"""The chronoenv Gymnasium environments, registered on import.

- "chronoenv/TopoNav-v0": `chronoenv.envs.topo_nav.TopoNavEnv`, with the native vectorised
  `chronoenv.envs.vector_topo_nav.VectorTopoNavEnv` as its `vector_entry_point`;
- "chronoenv/InfoTerminal-v0": `chronoenv.envs.info_terminal.InfoTerminalEnv`;
- "chronoenv/PersonSearch-v0": `chronoenv.envs.person_search.PersonSearchEnv`;
- "chronoenv/TaskDay-v0": `chronoenv.envs.task_day.TaskDayEnv`.

Each id, its entry points, settings and cost are one `EnvTask` of `chronoenv.envs.tasks`:
a new env is its module and its entry there. Entry points are strings, so importing this
package loads no env module, world or model.
"""

from gymnasium.envs.registration import register, registry

from chronoenv.envs.tasks import ENV_TASKS

ENV_IDS = tuple(ENV_TASKS)

for _task in ENV_TASKS.values():
    if _task.env_id not in registry:
        register(
            id=_task.env_id,
            entry_point=_task.entry_point,
            vector_entry_point=_task.vector_entry_point,
        )
