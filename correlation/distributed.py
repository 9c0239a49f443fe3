"""Run independent pure tasks serially or on a Dask cluster, with identical results.

The blind suite and the diagnosis's candidate fits are lists of independent tasks, each a
pure function of its arguments (and of a seed it carries). :func:`map_tasks` runs them in
order on this process, or on ``dask.distributed``: a local cluster of ``workers`` processes
(``scheduler="local"``) or an existing cluster by address (``scheduler="tcp://host:8786"``).
Results come back in the order of the inputs, so serial and distributed runs compare equal.
"""

from __future__ import annotations

import contextlib
from typing import Any, Callable, Iterable, Iterator, Mapping

from ema.errors import InputError

__all__ = ["map_tasks", "dask_client"]


@contextlib.contextmanager
def dask_client(scheduler: str, *, workers: int = 2) -> Iterator[Any]:
    """A ``dask.distributed.Client``: a local cluster (``"local"``, ``workers`` processes of
    one thread each) or the cluster at an address."""
    try:
        from dask.distributed import Client, LocalCluster
    except ImportError as err:  # pragma: no cover - dask is a dependency of the extras
        raise InputError("Dask is not installed: pip install 'modalcorr[distributed]'", field="scheduler") from err
    if scheduler == "local":
        import dask

        # Measured on the blind suite (the same 4 cases, one worker): under Dask's defaults the
        # tasks ran ~40 % slower than in this process or in a plain spawned subprocess. With the
        # worker's housekeeping polled less often (system monitor 5 s instead of 0.5 s, memory
        # monitor 1 s, event-loop tick 200 ms), its statistical profiler off and glibc's own
        # malloc trimming (not the nanny's fixed 64 KiB threshold) they run within ~10 %
        # (benchmarks/scale.py --parts dask; the largest single step came with the monitors).
        environ = {k: v for k, v in dask.config.get("distributed.nanny.pre-spawn-environ", {}).items() if k != "MALLOC_TRIM_THRESHOLD_"}
        settings = {"distributed.worker.profile.enabled": False, "distributed.nanny.pre-spawn-environ": environ,
                    "distributed.admin.system-monitor.gil.enabled": False, "distributed.admin.tick.interval": "200ms",
                    "distributed.admin.system-monitor.interval": "5s", "distributed.worker.memory.monitor-interval": "1s"}
        with dask.config.set(settings), \
                LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None) as cluster, Client(cluster) as client:
            yield client
    else:
        with Client(scheduler) as client:
            yield client


def map_tasks(
    function: Callable[..., Any],
    items: Iterable[Any],
    *,
    scheduler: str | None = None,
    workers: int = 2,
    progress: bool = False,
    shared: Mapping[str, Any] | None = None,
    client: Any = None,
) -> list[Any]:
    """``[function(item, **shared) for item in items]``, serially (``scheduler=None`` and no
    ``client``) or on Dask: on ``client`` if given (kept open between calls), else on a client
    made for this call from ``scheduler``.

    ``function`` and the items must be picklable (module-level functions, plain data);
    ``shared`` holds the large arguments common to every task (a model, its cache): on Dask they
    are sent to every worker once per call rather than once per task.
    """
    items = list(items)
    shared = dict(shared or {})
    if scheduler is None and client is None:
        if progress:
            from tqdm.auto import tqdm

            items = tqdm(items, unit="task", leave=False, disable=None)
        return [function(item, **shared) for item in items]
    if client is None:
        with dask_client(scheduler, workers=workers) as made:
            return _on_dask(made, function, items, shared, progress)
    return _on_dask(client, function, items, shared, progress)


def _on_dask(client: Any, function: Callable[..., Any], items: list[Any], shared: dict[str, Any], progress: bool) -> list[Any]:
    # each value scattered whole (a list or dict given to scatter alone would go element-wise),
    # under a key of its own (equal data scattered by a later call must not share a released key)
    kwargs = {name: client.scatter([value], broadcast=True, hash=False)[0] for name, value in shared.items()}
    futures = client.map(function, items, pure=False, **kwargs)
    if progress:
        from dask.distributed import progress as dask_progress

        dask_progress(futures)
    try:
        return client.gather(futures)
    finally:
        for f in kwargs.values():
            f.release()
