"""The env modules of a package, found by reading their task declarations, not by running them.

An env module declares its task once, at module level::

    TASK = EnvTask(env_id="chronoenv/TopoNav-v0", entry_point="chronoenv.envs.topo_nav:...",
                   table_rank=10, ...)

with `env_id`, `entry_point`, `vector_entry_point` and `table_rank` written as literals.
`declared_envs` reads those four from the module's source, so registering the ids imports
no env module (nor the worlds, forecasts, models and planners the env modules import: about
a second). `EnvTasks` imports an env's module when its task is first read.
"""

from __future__ import annotations

import ast
import importlib
import pkgutil
import re
from collections.abc import Iterable, Iterator, Mapping
from dataclasses import dataclass
from importlib.abc import InspectLoader
from typing import Any

from chronoenv.envs.tasks import EnvTask

# The EnvTask fields the registration needs, read from the source; the rest (settings,
# cost) may be any expression and is read by importing the module.
_LITERAL_FIELDS: dict[str, tuple[type, ...]] = {
    "env_id": (str,),
    "entry_point": (str,),
    "vector_entry_point": (str, type(None)),
    "table_rank": (int,),
}
_TASK_LINE = re.compile(r"^TASK\b", re.MULTILINE)
_GOES_ON = ("", " ", "\t", ")", "]", "}")  # first characters of a statement's further lines


@dataclass(frozen=True)
class Declaration:
    """An env module's task as its source declares it (see the module doc)."""

    module: str
    env_id: str
    entry_point: str
    vector_entry_point: str | None
    table_rank: int


def declared_envs(package: str, path: Iterable[str]) -> tuple[Declaration, ...]:
    """The declaration of every module of `package` (searched on `path`) that assigns
    `TASK = EnvTask(...)` at module level, by `table_rank`, then env id.

    Raises
    ------
    ValueError
        A declaration whose literal fields are not literals of the right type (naming the
        file and line), or two modules declaring one env id.
    """
    found: dict[str, Declaration] = {}
    for info in pkgutil.iter_modules(list(path)):
        module = f"{package}.{info.name}"
        spec = info.module_finder.find_spec(module, None)
        if info.ispkg or spec is None or not isinstance(spec.loader, InspectLoader):
            continue
        source = spec.loader.get_source(module) or ""
        filename = spec.origin or module
        statement = _task_statement(source, filename)
        if statement is None:
            continue
        declaration = _declaration(module, f"{filename}:{statement.lineno}", statement)
        other = found.get(declaration.env_id)
        if other is not None:
            raise ValueError(
                f"{other.module} and {module} both declare the env id {declaration.env_id!r}"
            )
        found[declaration.env_id] = declaration
    return tuple(sorted(found.values(), key=lambda d: (d.table_rank, d.env_id)))


def _task_statement(source: str, filename: str) -> ast.Assign | ast.AnnAssign | None:
    """The module-level statement of `source` that assigns TASK, or None.

    A module-level statement starts in column 0, and a formatted one ends before the next
    line that starts in column 0 with anything but a closing bracket: that much is parsed
    (well under a millisecond; a whole large env module takes ~10 ms). A TASK line that
    does not parse so sends the whole module to the parser.
    """
    matches = list(_TASK_LINE.finditer(source))
    for match in matches:
        lines = source[match.start() :].splitlines()
        end = next((i for i, line in enumerate(lines) if i and line[:1] not in _GOES_ON), None)
        try:
            tree = ast.parse("\n".join(lines[:end]), filename)
        except SyntaxError:
            continue
        ast.increment_lineno(tree, source.count("\n", 0, match.start()))
        statement = _task_assignment(tree)
        if statement is not None:
            return statement
    return _task_assignment(ast.parse(source, filename)) if matches else None


def _task_assignment(tree: ast.Module) -> ast.Assign | ast.AnnAssign | None:
    """The first statement of `tree` that assigns the name TASK."""
    for node in tree.body:
        if isinstance(node, ast.Assign):
            targets = node.targets
        elif isinstance(node, ast.AnnAssign):
            targets = [node.target]
        else:
            continue
        if any(isinstance(target, ast.Name) and target.id == "TASK" for target in targets):
            return node
    return None


def _declaration(module: str, where: str, statement: ast.Assign | ast.AnnAssign) -> Declaration:
    """The literal fields of a `TASK = EnvTask(...)` statement; ValueError naming `where`."""
    value = statement.value
    if not (
        isinstance(value, ast.Call)
        and isinstance(value.func, ast.Name)
        and value.func.id == EnvTask.__name__
    ):
        raise ValueError(f"{where}: TASK must be assigned an EnvTask(...) call")
    fields = {keyword.arg: keyword.value for keyword in value.keywords}
    literals: dict[str, Any] = {}
    for name, kinds in _LITERAL_FIELDS.items():
        expression = fields.get(name)
        try:
            literals[name] = None if expression is None else ast.literal_eval(expression)
        except (ValueError, TypeError):
            literals[name] = expression  # not a literal, so of none of the kinds
        if not isinstance(literals[name], kinds):
            raise ValueError(
                f"{where}: EnvTask's {name} must be written as a literal "
                f"({' or '.join(kind.__name__ for kind in kinds)})"
            )
    return Declaration(module, **literals)


class EnvTasks(Mapping[str, EnvTask]):
    """The task of each declared env by id, in declaration order; reading one imports its
    module (once) and returns that module's `TASK`."""

    def __init__(self, declarations: Iterable[Declaration]):
        self._modules = {d.env_id: d.module for d in declarations}

    def __getitem__(self, env_id: str) -> EnvTask:
        task = importlib.import_module(self._modules[env_id]).TASK
        if not isinstance(task, EnvTask) or task.env_id != env_id:
            raise ValueError(f"{self._modules[env_id]}.TASK is not the EnvTask of {env_id!r}")
        return task

    def __contains__(self, env_id: object) -> bool:
        return env_id in self._modules  # without importing the env's module

    def __iter__(self) -> Iterator[str]:
        return iter(self._modules)

    def __len__(self) -> int:
        return len(self._modules)

    def __repr__(self) -> str:
        return f"EnvTasks({list(self._modules)})"
