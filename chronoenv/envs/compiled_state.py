"""State handed to compiled (numba) kernels behind one reference, and calls that skip the
dispatcher.

A numba call unboxes every array it is given and types a tuple of them element by element,
which for a kernel's dozens of arrays costs more than its work; a StructRef crosses as one
pointer, its fields typed by name, so a kernel handed another structure does not compile.
An env declares its state as

    @structref.register
    class DayStateType(StateType): ...

    class DayState(StateProxy): ...

    structref.define_proxy(DayState, DayStateType, ["graph", "truth", ...])

and builds it positionally, in Python or inside compiled code.
"""

from __future__ import annotations

from typing import Any

import numba
from numba.core import types
from numba.experimental import structref


class StateType(types.StructRef):
    """The numba type of a kernel state; its fields typed without literal values (a field
    first set to 0 holds any int64)."""

    def preprocess_fields(self, fields):
        return tuple((name, types.unliteral(typ)) for name, typ in fields)


class StateProxy(structref.StructRefProxy):
    """The Python side of a kernel state, built from its field values in order
    (`StructRefProxy.__new__` passes them to the compiled constructor)."""


class KernelHolder:
    """An object holding kernel states and their machine code in the attributes
    `kernel_attributes`, which do not pickle: a copy (pickle, deepcopy) leaves them out and
    rebuilds them with `_new_state()` around its own arrays."""

    kernel_attributes: tuple[str, ...] = ()

    def _new_state(self) -> None:
        raise NotImplementedError

    def __getstate__(self) -> dict:
        skipped = self.kernel_attributes
        return {key: value for key, value in self.__dict__.items() if key not in skipped}

    def __setstate__(self, state: dict) -> None:
        self.__dict__.update(state)
        self._new_state()


def machine_code(dispatcher: Any, *args: Any) -> Any:
    """The compiled `dispatcher` for the numba types of `args`, to be called with arguments
    of those types only: it skips the dispatcher's look-up of the argument types, which for
    a StructRef costs a sizeable part of a step as short as TopoNav's."""
    signature = tuple(numba.typeof(arg) for arg in args)
    dispatcher.compile(signature)
    return dispatcher.get_overload(signature)
