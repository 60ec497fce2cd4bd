"""The chronoenv Gymnasium environments, registered on import.

Every module of this package that declares `TASK = EnvTask(...)` (see
`chronoenv.envs.tasks`) is an env, registered under the task's id with its entry points;
`ENV_IDS` lists the ids by the tasks' `table_rank`: "chronoenv/TopoNav-v0" (with the native
vectorised `VectorTopoNavEnv` as its `vector_entry_point`), "chronoenv/InfoTerminal-v0",
"chronoenv/PersonSearch-v0" and "chronoenv/TaskDay-v0" today.

A new env is its module and its test. The ids are read from the modules' source
(`chronoenv.envs.discovery`), so importing this package loads no env module, world or
model; `ENV_TASKS[env_id]` imports the env's module when it is first read.
"""

from gymnasium.envs.registration import register, registry

from chronoenv.envs.discovery import EnvTasks, declared_envs

_DECLARED = declared_envs(__name__, __path__)

ENV_IDS = tuple(declaration.env_id for declaration in _DECLARED)
ENV_TASKS = EnvTasks(_DECLARED)

for _declaration in _DECLARED:
    if _declaration.env_id not in registry:
        register(
            id=_declaration.env_id,
            entry_point=_declaration.entry_point,
            vector_entry_point=_declaration.vector_entry_point,
        )

__all__ = ["ENV_IDS", "ENV_TASKS"]
