"""Where the chunks of a study run: ``--executor process|thread|dask[=ADDRESS]|ray[=ADDRESS]``.

``montecarlo``, ``sweep``, ``pt-study`` and ``reproduce`` cut their work into
tasks that are plain functions of plain data (``montecarlo.run_chunk``,
``study._execute``) and hand them to a ``concurrent.futures.Executor``:

* ``process`` (default): a local process pool of ``--workers`` processes
  (``--workers 1``: in this process);
* ``thread``: a thread pool (numpy releases the GIL only in large array
  operations, so this mostly helps tests and debugging);
* ``dask``: a ``dask.distributed`` cluster.  ``dask`` alone starts a
  ``LocalCluster`` of ``--workers`` single-threaded worker processes;
  ``dask=tcp://host:8786`` connects to a running scheduler (see
  ``docs/montecarlo.md`` for a multi-machine run).  Extra ``[dask]``;
* ``ray``: a Ray cluster, ``ray`` alone a local one, ``ray=ADDRESS`` (e.g.
  ``ray=auto`` or ``ray=ray://host:10001``) an existing one.  Extra ``[ray]``.

A task's result does not depend on where it ran, so neither do a study's
results (``tests/test_executors.py`` checks montecarlo on the process pool
against dask).
"""

from __future__ import annotations

import contextlib
import os
from concurrent.futures import Executor, ThreadPoolExecutor
from dataclasses import dataclass

from ..base.errors import ScenarioError

KINDS = ("process", "thread", "dask", "ray")
HELP = (
    "where the runs go: process (default; a local pool of --workers), thread, dask[=ADDRESS] "
    "(no address: a local dask cluster of --workers processes; tcp://host:8786: a running scheduler), "
    "ray[=ADDRESS] (no address: a local Ray; auto or ray://host:10001: a running cluster)"
)


@dataclass(frozen=True)
class ExecutorSpec:
    kind: str = "process"
    address: str | None = None

    def __str__(self):
        return self.kind if self.address is None else f"{self.kind}={self.address}"


def parse_executor(text) -> ExecutorSpec:
    """``"dask=tcp://10.0.0.1:8786"`` -> ExecutorSpec("dask", "tcp://10.0.0.1:8786")."""
    if text is None:
        return ExecutorSpec()
    kind, sep, rest = str(text).partition("=")
    kind = kind.strip()
    if kind not in KINDS:
        raise ScenarioError("--executor", text, "one of process, thread, dask[=ADDRESS], ray[=ADDRESS]")
    address = rest.strip() if sep else None
    if sep and not address:
        raise ScenarioError("--executor", text, f"{kind}=ADDRESS with an address, or {kind} alone")
    if address is not None and kind in ("process", "thread"):
        raise ScenarioError("--executor", text, f"{kind} without an address (it runs on this machine)")
    return ExecutorSpec(kind, address)


class RayExecutor(Executor):
    """``concurrent.futures`` on Ray: each submit is a remote task, its
    ``ObjectRef.future()`` the future (Ray has no Executor of its own)."""

    def __init__(self, address=None, workers=None):
        import ray

        self._ray = ray
        self._started = not ray.is_initialized()
        if self._started:
            kwargs = {"address": address, "include_dashboard": False, "log_to_driver": False}
            if address is None and workers:
                kwargs["num_cpus"] = workers
            ray.init(**kwargs)
        self._remote = {}

    def submit(self, fn, /, *args, **kwargs):
        remote = self._remote.get(fn)
        if remote is None:
            remote = self._remote[fn] = self._ray.remote(num_cpus=1)(fn)
        return remote.remote(*args, **kwargs).future()

    def shutdown(self, wait=True, *, cancel_futures=False):
        if self._started:
            self._ray.shutdown()
            self._started = False


def _missing(kind, err):
    return ScenarioError(
        "--executor", kind, f"the {kind} package (pip install 'auv-mujoco[{kind}]'; importing it failed: {err})"
    )


@contextlib.contextmanager
def open_executor(spec: ExecutorSpec | str | None, workers: int | None = None):
    """The executor of ``spec`` for the block; None for the default process pool
    (``montecarlo.execute`` makes it, and runs in this process for ``workers = 1``)."""
    spec = spec if isinstance(spec, ExecutorSpec) else parse_executor(spec)
    workers = workers or os.cpu_count() or 1
    if spec.kind == "process":
        yield None
    elif spec.kind == "thread":
        with ThreadPoolExecutor(max_workers=workers) as pool:
            yield pool
    elif spec.kind == "dask":
        try:
            import logging

            from distributed import Client, LocalCluster
        except ImportError as err:
            raise _missing("dask", err) from None
        cluster = None
        try:
            if spec.address is None:
                cluster = LocalCluster(
                    n_workers=workers,
                    threads_per_worker=1,
                    processes=True,
                    dashboard_address=None,
                    silence_logs=logging.ERROR,
                )
                client = Client(cluster)
            else:
                client = Client(spec.address, timeout="5s")
        except (OSError, TimeoutError) as err:
            if cluster is not None:
                cluster.close()
            raise ScenarioError("--executor", str(spec), f"a reachable dask scheduler ({err})") from None
        try:
            with client.get_executor() as executor:
                yield executor
        finally:
            client.close()
            if cluster is not None:
                cluster.close()
    else:
        try:
            import ray  # noqa: F401
        except ImportError as err:
            raise _missing("ray", err) from None
        try:
            executor = RayExecutor(spec.address, workers)
        except (ConnectionError, RuntimeError) as err:
            raise ScenarioError("--executor", str(spec), f"a reachable Ray cluster ({err})") from None
        try:
            yield executor
        finally:
            executor.shutdown()
