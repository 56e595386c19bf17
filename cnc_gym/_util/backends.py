"""Where independent pieces of work run: in this process, or as tasks on a Ray cluster.

A *backend* maps a module-level function over a list of argument tuples and yields
``(index, result)`` pairs as the pieces finish. ``cnc-gym dataset`` hands it tool lives,
``cnc-gym benchmark`` its (seed, scenario) cells; the results are the same on either backend,
because each piece is a function of its arguments only (its seeds among them) and the caller
puts them back in index order.

``"local"``
    The pieces one after the other, in index order, in this process.
``"ray"``
    Each piece a Ray task of ``num_cpus=1``. Without ``address`` a local Ray cluster is
    started with ``workers`` CPUs (and shut down at the end); with ``address`` (``"auto"``, or
    ``"ray://head:10001"``) the existing cluster is joined. If Ray is already initialised in
    this process (a test's cluster, a notebook), that one is used and left running. Every node
    needs cnc-gym installed (``pip install "cnc-gym[ray]"``, the same version): the tasks
    import the functions they run by module name.
"""

from __future__ import annotations

from typing import Callable, Iterator, Sequence

from cnc_gym._util.validation import positive_int

BACKENDS = ("local", "ray")
RAY_INSTALL_HINT = 'pip install "cnc-gym[ray]"  (or: pip install "ray[default]>=2.60")'


class LocalBackend:
    """The pieces in this process, one after the other."""

    name = "local"

    def map_unordered(self, fn: Callable, items: Sequence[tuple]) -> Iterator[tuple[int, object]]:
        """``(i, fn(*items[i]))`` for every i, in index order."""
        for i, args in enumerate(items):
            yield i, fn(*args)

    def close(self) -> None:
        pass

    def __enter__(self):
        return self

    def __exit__(self, *exc) -> None:
        self.close()


class RayBackend(LocalBackend):
    """Each piece a Ray task (see the module docstring for ``address`` and ``workers``)."""

    name = "ray"

    def __init__(self, address: str | None = None, workers: int | None = None) -> None:
        try:
            import ray
        except ImportError:
            raise ImportError(f"backend 'ray' needs Ray, which is not installed: {RAY_INSTALL_HINT}") from None
        if address is not None and (not isinstance(address, str) or not address):
            raise ValueError(f"address must be a Ray cluster address such as 'auto' or 'ray://host:10001', "
                             f"got {address!r}")
        if workers is not None:
            workers = positive_int("workers", workers)
        self._ray = ray
        self._owned = not ray.is_initialized()
        if self._owned:
            kwargs = {"include_dashboard": False, "logging_level": "warning", "log_to_driver": False}
            if address is None:
                kwargs["num_cpus"] = workers
            ray.init(address=address, **kwargs)

    def map_unordered(self, fn: Callable, items: Sequence[tuple]) -> Iterator[tuple[int, object]]:
        """``(i, fn(*items[i]))`` as the tasks finish (any order)."""
        ray = self._ray
        remote = ray.remote(num_cpus=1)(fn)
        index = {}
        for i, args in enumerate(items):
            index[remote.remote(*args)] = i
        pending = list(index)
        try:
            while pending:
                done, pending = ray.wait(pending, num_returns=1)
                yield index[done[0]], ray.get(done[0])
        finally:
            for ref in pending:  # an interrupted caller: cancel what has not run
                ray.cancel(ref)

    def close(self) -> None:
        if self._owned and self._ray.is_initialized():
            self._ray.shutdown()


def get_backend(name: str = "local", address: str | None = None, workers: int | None = None) -> LocalBackend:
    """The backend ``name`` (``BACKENDS``); use it as a context manager (``with ...``) so a
    Ray cluster it started is shut down."""
    if name not in BACKENDS:
        raise ValueError(f"backend must be one of {list(BACKENDS)}, got {name!r}")
    if name == "local":
        if address is not None:
            raise ValueError(f"address is only for backend 'ray', got address={address!r} with backend 'local'")
        return LocalBackend()
    return RayBackend(address, workers)
