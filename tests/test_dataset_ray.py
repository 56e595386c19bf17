"""The Ray backend of ``cnc-gym dataset``: a local Ray cluster (2 CPUs) started by the test
gives the local backend's bytes; without Ray the error says how to install it."""

import sys

import pytest

from cnc_gym._util import backends
from cnc_gym._util.validation import positive_int

SPEC = dict(track="shop", scenarios="steel-slot,job-shop", tools=2, seed=11, wear_scale=20.0, sample_rate=2000.0,
            signals=True, signal_rate=500.0)


def _files(root):
    return {p.relative_to(root).as_posix(): p.read_bytes() for p in sorted(root.rglob("*")) if p.is_file()}


def test_backend_arguments_are_checked():
    with pytest.raises(ValueError, match="backend must be one of"):
        backends.get_backend("spark")
    with pytest.raises(ValueError, match="address is only for backend 'ray'"):
        backends.get_backend("local", address="auto")
    with backends.get_backend("local") as local:
        assert list(local.map_unordered(pow, [(2, 3), (3, 2)])) == [(0, 8), (1, 9)]


def test_without_ray_the_error_says_how_to_install(monkeypatch, tmp_path):
    pytest.importorskip("pyarrow")
    from cnc_gym import datasets

    monkeypatch.setitem(sys.modules, "ray", None)
    with pytest.raises(ImportError, match=r"cnc-gym\[ray\]"):
        datasets.generate(tmp_path / "x", backend="ray", **SPEC)


@pytest.fixture(scope="module")
def ray_cluster():
    ray = pytest.importorskip("ray")
    pytest.importorskip("pyarrow")
    ray.init(num_cpus=2, include_dashboard=False, logging_level="warning", log_to_driver=False)
    yield ray
    ray.shutdown()


@pytest.mark.slow
def test_ray_backend_writes_the_local_backends_bytes(ray_cluster, tmp_path):
    from cnc_gym import datasets

    local = tmp_path / "local"
    remote = tmp_path / "ray"
    datasets.generate(local, backend="local", **SPEC)
    manifest = datasets.generate(remote, backend="ray", **SPEC)
    assert manifest["generation"] == {"simulated": 4, "reused": 0}
    assert _files(remote) == _files(local)
    assert ray_cluster.is_initialized()  # the test's cluster is used and left running
    with backends.get_backend("ray") as runner:  # tasks finish in any order; indices say which is which
        items = [("n", 10 * k + 1) for k in range(6)]
        assert sorted(runner.map_unordered(positive_int, items)) == [(k, 10 * k + 1) for k in range(6)]
