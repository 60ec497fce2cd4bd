"""one_thread holds the native pools to one thread inside its block and restores them."""

from threadpoolctl import threadpool_info

from predictors._threads import one_thread


def threads(api: str) -> list[int]:
    return [pool["num_threads"] for pool in threadpool_info() if pool["user_api"] == api]


def test_one_thread_limits_the_named_pools_and_restores_them():
    before = {api: threads(api) for api in ("blas", "openmp")}
    with one_thread("blas"):
        assert set(threads("blas")) <= {1}
        assert threads("openmp") == before["openmp"]
    with one_thread():
        assert set(threads("blas")) | set(threads("openmp")) <= {1}
    assert {api: threads(api) for api in ("blas", "openmp")} == before
