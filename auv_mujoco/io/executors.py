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

from ..base.errors import ScenarioError, WorkLost
from ..base.limits import WORKERLESS_SECONDS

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


class WatchedExecutor(Executor):
    """A dask ``ClientExecutor`` that gives up when the cluster is gone, instead of waiting forever.

    dask keeps a task waiting while no worker is there to run it (the only worker was killed, a machine
    left): a study would hang.  A thread asks the scheduler every :data:`POLL_SECONDS` how many workers it
    has; with none, or no scheduler, for ``limits.WORKERLESS_SECONDS`` (default 60 s), every pending future
    fails with :class:`~auv_mujoco.base.errors.WorkLost`, which the study turns into exit 3 with its
    finished chunks kept.  ``shutdown`` does not wait for running tasks (Ctrl-C stops at once: the
    ``with`` form of ``Client.get_executor`` waited for every submitted task, over 70 s).
    """

    POLL_SECONDS = 1.0

    def __init__(self, client, patience: float):
        import threading
        import weakref

        self._client = client
        self._inner = client.get_executor()
        self._patience = patience
        self._pending: weakref.WeakSet = weakref.WeakSet()
        self._stop = threading.Event()
        self._watcher = threading.Thread(target=self._watch, name="auv-dask-watch", daemon=True)
        self._watcher.start()

    def submit(self, fn, /, *args, **kwargs):
        future = self._inner.submit(fn, *args, **kwargs)
        self._pending.add(future)
        return future

    def _workers(self) -> int | None:
        """Workers the scheduler has (None: the scheduler cannot be reached)."""
        try:
            if self._client.status not in ("running", "connecting", "newly-created"):
                return None
            return len(self._client.scheduler_info(n_workers=-1).get("workers", {}))
        except Exception:  # a dead scheduler shows as OSError, CommClosedError, TimeoutError ...
            return None

    def _watch(self) -> None:
        import time

        since = None
        while not self._stop.wait(self.POLL_SECONDS):
            workers = self._workers()
            if workers:
                since = None
                continue
            since = since if since is not None else time.monotonic()
            if time.monotonic() - since >= self._patience:
                why = (
                    "the dask scheduler could not be reached"
                    if workers is None
                    else "the dask cluster had no worker left"
                ) + f" for {self._patience:g} s ({WORKERLESS_SECONDS.variable} sets how long)"
                for future in list(self._pending):
                    if not future.done():
                        try:
                            future.set_exception(WorkLost(why, 0, 0, None))
                        except Exception:  # it finished meanwhile
                            pass
                since = None

    def shutdown(self, wait=True, *, cancel_futures=False):
        self._stop.set()
        self._inner.shutdown(wait=False)  # cancels what is still queued: nothing is waited for


_DASK_SCHEMES = ("tcp", "ws", "wss", "ucx")  # tls:// needs certificates, which --executor cannot pass


def check_dask_address(text: str, spec) -> str:
    """``scheme://host:port`` (or ``host:port``, tcp), else bad input naming what is allowed."""
    import re

    allowed = (
        "a scheduler address scheme://host:port with scheme " + ", ".join(_DASK_SCHEMES) + " (or host:port for "
        "tcp), e.g. dask=tcp://10.0.0.1:8786; tls:// needs certificates (a dask Client in Python: "
        "docs/montecarlo.md); inproc:// is only within one process"
    )
    scheme, sep, rest = text.rpartition("://")
    scheme = scheme if sep else "tcp"
    match = re.fullmatch(r"(\[[0-9A-Fa-f:.]+\]|[A-Za-z0-9_.-]+):(\d{1,5})", rest)
    if scheme not in _DASK_SCHEMES or match is None or not 0 < int(match.group(2)) < 65536:
        raise ScenarioError("--executor", str(spec), allowed)
    return f"{scheme}://{rest}"


@contextlib.contextmanager
def _workers_ignore_interrupts():
    """Start worker processes with SIGINT ignored (they inherit it, and Python and asyncio then install no
    handler of their own): Ctrl-C reaches the whole process group, and the command, not each worker,
    stops the study; without this every worker printed its own KeyboardInterrupt traceback."""
    import signal
    import threading

    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)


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
        address = None if spec.address is None else check_dask_address(spec.address, spec)
        patience = WORKERLESS_SECONDS.value()
        cluster = None
        try:
            if address is None:
                with _workers_ignore_interrupts():
                    cluster = LocalCluster(
                        n_workers=workers,
                        threads_per_worker=1,
                        processes=True,
                        dashboard_address=None,
                        silence_logs=logging.ERROR,
                    )
                client = Client(cluster)
            else:
                client = Client(address, timeout="5s")
        except (OSError, TimeoutError, ValueError, TypeError) as err:  # unreachable, or an address dask refuses
            if cluster is not None:
                cluster.close()
            raise ScenarioError("--executor", str(spec), f"a reachable dask scheduler ({err})") from None
        watched = WatchedExecutor(client, patience)
        try:
            yield watched
        finally:
            watched.shutdown(wait=False)
            for closing in (client, cluster):  # bounded: a dead scheduler must not hold the exit
                if closing is not None:
                    try:
                        closing.close(timeout=5)
                    except Exception:  # already gone: nothing left to close
                        pass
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
