"""The chronoenv Gymnasium environments, registered on import.

- "chronoenv/TopoNav-v0": `chronoenv.envs.topo_nav.TopoNavEnv`, with the native vectorised
  `chronoenv.envs.vector_topo_nav.VectorTopoNavEnv` as its `vector_entry_point`;
- "chronoenv/InfoTerminal-v0": `chronoenv.envs.info_terminal.InfoTerminalEnv`;
- "chronoenv/PersonSearch-v0": `chronoenv.envs.person_search.PersonSearchEnv`;
- "chronoenv/TaskDay-v0": `chronoenv.envs.task_day.TaskDayEnv`.

Entry points are strings, so importing this package loads no env module, world or model.
"""

from gymnasium.envs.registration import register, registry

# Per env id: its entry point and its vector entry point (None: Gymnasium's vector envs).
_ENTRY_POINTS = {
    "chronoenv/TopoNav-v0": (
        "chronoenv.envs.topo_nav:TopoNavEnv",
        "chronoenv.envs.vector_topo_nav:VectorTopoNavEnv",
    ),
    "chronoenv/InfoTerminal-v0": ("chronoenv.envs.info_terminal:InfoTerminalEnv", None),
    "chronoenv/PersonSearch-v0": ("chronoenv.envs.person_search:PersonSearchEnv", None),
    "chronoenv/TaskDay-v0": ("chronoenv.envs.task_day:TaskDayEnv", None),
}
ENV_IDS = tuple(_ENTRY_POINTS)

for _id, (_entry_point, _vector_entry_point) in _ENTRY_POINTS.items():
    if _id not in registry:
        register(id=_id, entry_point=_entry_point, vector_entry_point=_vector_entry_point)
