"""Native thread pools held to one thread around many small products and transforms (BLAS,
FINUFFT's OpenMP): there a second thread only adds overhead, and much of it when another
process holds the other core. The libraries are looked up once per process (threadpoolctl's
scan of the loaded libraries costs far more than the limit itself)."""

from __future__ import annotations

import functools
from contextlib import AbstractContextManager
from typing import Any

from threadpoolctl import ThreadpoolController


@functools.cache
def _controller() -> ThreadpoolController:
    return ThreadpoolController()


def one_thread(user_api: str | None = None) -> AbstractContextManager[Any]:
    """A block in which the thread pools of `user_api` ("blas", "openmp"; None: all) run one
    thread."""
    return _controller().limit(limits=1, user_api=user_api)
