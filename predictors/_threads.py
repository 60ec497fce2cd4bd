"""Native thread pools held to one thread around many small products and transforms (BLAS,
FINUFFT's OpenMP): there a second thread only adds overhead, and much of it when another
process holds the other core. The libraries are looked up once per process, at the first
block (threadpoolctl's scan of the loaded libraries costs far more than the limit itself):
a library loaded later is not limited; the BLAS and FINUFFT the models call are loaded with
numpy and `predictors.spectrum`, before any fit."""

from __future__ import annotations

import functools
from contextlib import AbstractContextManager
from typing import Any

from threadpoolctl import ThreadpoolController


@functools.cache
def controller() -> ThreadpoolController:
    """The thread pools of the libraries loaded at the first call."""
    return ThreadpoolController()


def one_thread(user_api: str | None = None) -> AbstractContextManager[Any]:
    """A block in which the thread pools of `user_api` ("blas", "openmp"; None: all) run one
    thread."""
    return controller().limit(limits=1, user_api=user_api)
