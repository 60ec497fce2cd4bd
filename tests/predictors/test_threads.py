"""one_thread holds the native pools it knows (those loaded at its first use) to one thread
inside its block, and restores them; threadpoolctl's own look-up is the reference."""

from threadpoolctl import threadpool_info

from predictors._threads import controller, one_thread


def threads(api: str) -> dict[str, int]:
    """The live thread count of each pool of `api` one_thread knows, by library file."""
    known = {p["filepath"] for p in controller().info()}
    pools = threadpool_info()
    return {
        p["filepath"]: p["num_threads"]
        for p in pools
        if p["user_api"] == api and p["filepath"] in known
    }


def test_one_thread_limits_the_named_pools_and_restores_them():
    before = {api: threads(api) for api in ("blas", "openmp")}
    with one_thread("blas"):
        assert set(threads("blas").values()) <= {1}
        assert threads("openmp") == before["openmp"]
    with one_thread():
        assert set(threads("blas").values()) | set(threads("openmp").values()) <= {1}
    assert {api: threads(api) for api in ("blas", "openmp")} == before
