"""Run a sweep's tasks on Dask distributed: a LocalCluster for the command, or a scheduler.

Without an address a LocalCluster starts with one worker process per core (one thread
each, loopback only, its HTTP server on a free port) and stops with the command. With
`tcp://HOST:PORT` the tasks go to that running cluster; its workers must be able to import
`dcl_gcs` and `experiments` (an install of dcl-gcs).
"""

from __future__ import annotations

import logging
import os
import re
import sys
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from typing import Any

from dcl_gcs.errors import ConfigError
from experiments import SweepError
from experiments.plan import Task
from experiments.work import TaskOutput, execute

log = logging.getLogger(__name__)
CONNECT_TIMEOUT_S = 5.0
_ADDRESS = re.compile(r"^(tcp|tls)://(\[[0-9a-fA-F:]+\]|[A-Za-z0-9_.\-]+):(\d{1,5})$")


def check_address(address: str) -> str:
    """A scheduler address `tcp://HOST:PORT` (or tls://), validated; else ConfigError."""
    m = _ADDRESS.match(address.strip())
    if not m or not 0 < int(m.group(3)) < 65536:
        raise ConfigError(f"scheduler address must look like tcp://HOST:PORT, got {address!r}")
    return address.strip()


def default_workers() -> int:
    return max(
        1, len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1
    )


@contextmanager
def dask_client(
    scheduler: str | None = None, workers: int | None = None, preload: Sequence[str] = ()
) -> Iterator[Any]:
    """A connected distributed.Client; the LocalCluster (if any) is closed on exit.

    A LocalCluster's workers are forked from a forkserver that has imported distributed,
    the domain and `preload` (modules the tasks use) once: a worker then starts in a
    fraction of a second instead of a fresh interpreter importing everything (seconds on a
    busy 2-core machine, paid before the first task and never shared between workers)."""
    import dask
    from distributed import Client, LocalCluster

    if logging.getLogger().getEffectiveLevel() > logging.DEBUG:  # -vv shows Dask's own chatter
        for name in ("distributed", "tornado"):
            logging.getLogger(name).setLevel(logging.WARNING)

    if scheduler is not None:
        address = check_address(scheduler)
        try:
            client = Client(address, timeout=CONNECT_TIMEOUT_S, set_as_default=False)
        except (OSError, TimeoutError) as exc:
            raise SweepError(
                f"cannot reach the Dask scheduler at {address} within {CONNECT_TIMEOUT_S:.0f} s ({type(exc).__name__})"
            ) from None
        try:
            yield client
        finally:
            client.close()
        return
    n = workers if workers is not None else default_workers()
    if n < 1:
        raise ConfigError(f"--workers must be at least 1, got {n}")
    log.info("starting a LocalCluster with %d worker processes", n)
    with (
        dask.config.set({"distributed.worker.multiprocessing-method": _forkserver(preload)}),
        LocalCluster(
            n_workers=n,
            threads_per_worker=1,
            processes=True,
            host="127.0.0.1",
            scheduler_port=0,
            dashboard_address="127.0.0.1:0",  # loopback, a free port: never 8787
            silence_logs=logging.CRITICAL,  # task failures come back through the futures
        ) as cluster,
        Client(cluster, set_as_default=False) as client,
    ):
        yield client


def _forkserver(preload: Sequence[str]) -> str:
    """ "forkserver" with distributed, numpy, scipy, the domain and `preload` imported in
    the server, which starts here (once per process: later calls keep its modules) with
    the environment Dask gives a spawned worker (`distributed.nanny.pre-spawn-environ`:
    one BLAS thread), since its forked workers inherit the libraries as loaded there."""
    import multiprocessing
    from multiprocessing import forkserver

    import dask
    from distributed.utils import get_mp_context

    with dask.config.set({"distributed.worker.multiprocessing-method": "forkserver"}):
        ctx = get_mp_context()  # distributed's own preload first, then ours on top
    if isinstance(ctx, multiprocessing.context.ForkServerContext):
        ctx.set_forkserver_preload(["distributed", "numpy", "scipy", "dcl_gcs.engine", *preload])
        env = {
            str(k): str(v)
            for k, v in dask.config.get("distributed.nanny.pre-spawn-environ").items()
        }
        saved = {k: os.environ.get(k) for k in env}
        os.environ.update(env)
        try:
            forkserver.ensure_running()
        finally:
            for k, v in saved.items():
                if v is None:
                    os.environ.pop(k, None)
                else:
                    os.environ[k] = v
    return "forkserver"


def run_tasks(client: Any, tasks: Sequence[Task], progress: bool = True) -> list[TaskOutput]:
    """Submit every task, follow completion with a progress bar; outputs in task order."""
    from distributed import as_completed
    from tqdm import tqdm

    futures = [client.submit(execute, t, pure=False) for t in tasks]
    index = {f.key: i for i, f in enumerate(futures)}
    outputs: list[TaskOutput | None] = [None] * len(tasks)
    bar = tqdm(total=len(tasks), desc="sweep", unit="task", file=sys.stderr, disable=not progress)
    try:
        for fut in as_completed(futures, loop=client.loop):
            try:
                outputs[index[fut.key]] = fut.result()
            except Exception as exc:  # a worker-side failure: say which task
                task = tasks[index[fut.key]]
                raise SweepError(
                    f"task {task.point.experiment}/{task.point.panel}/x={task.point.x}/{task.method} failed: {exc}"
                ) from exc
            bar.update(1)
    finally:
        bar.close()
        for f in futures:
            f.release()
    return [o for o in outputs if o is not None]
