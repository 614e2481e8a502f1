"""Where a sweep's points run: one after another in this process, or on Dask workers.

An engine takes the jobs of a sweep and a function, runs the function on each job and
hands every row back as it arrives (``on_row(job, row)``), in the order the runs
finish. Jobs given as a ``collections.deque`` may grow while the engine runs: what
``on_row`` appends is run too (a search whose next trial depends on the last).
:class:`SerialEngine` is the plain loop. :class:`DaskEngine` uses
``dask.distributed``: its own ``LocalCluster`` of processes with one thread each
(NGSolve is fastest single-threaded at a growth step's size, so the BLAS and OpenMP
pools of every worker are set to one thread), a running cluster by its scheduler's
address (any Dask deployment: ``dask-jobqueue``, Kubernetes, workers started by hand),
or a ``Client`` made by the caller.

Robustness, where a sweep of hundreds of runs needs it: at most as many runs are
handed to the cluster as it has threads, so a worker holds one run at a time, and a
worker that dies (a crash, the nanny's memory limit, a kill) takes down that run only;
its row says so and the sweep goes on (the cluster's nanny starts a new worker).
"""

from __future__ import annotations

import logging
import os
import time
import uuid
from collections import deque

from ..errors import ParameterError

__all__ = ["SerialEngine", "DaskEngine", "make_engine", "map_jobs", "THREAD_ENV"]

log = logging.getLogger(__name__)

#: The environment of every worker process: one BLAS/OpenMP thread (the cores are the workers').
THREAD_ENV = {"OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}

MISSING_DASK = ("a sweep on Dask needs dask.distributed: pip install 'ngslimb[sweep]' "
                "(or workers = 0, --workers 0: the points one after another in this process)")


def cores() -> int:
    """The cores this process may use."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not Linux
        return os.cpu_count() or 1


def _queue(jobs) -> deque:
    """The jobs as a queue: a deque given by the caller stays the same object, so that
    ``on_row`` may append jobs that the results so far make ready (a search's next trial)."""
    return jobs if isinstance(jobs, deque) else deque(jobs)


def _died(job: dict, exc) -> dict:
    worker = getattr(getattr(exc, "last_worker", None), "address", None)
    where = f" ({worker})" if worker else ""
    return {"id": job["id"], **job["values"], "status": "failed",
            "message": f"the worker process running it died{where}: a crash, its memory limit, or a kill"}


class SerialEngine:
    """The points one after another in this process (``workers = 0``): the reference loop."""

    name = "serial"
    slots = 1

    def run(self, fn, jobs, on_row) -> None:
        queue = _queue(jobs)
        while queue:
            job = queue.popleft()
            row = fn(job)
            on_row(job, row)
            if row.get("status") == "stopped":  # Ctrl-C inside the run: the sweep stops too
                raise KeyboardInterrupt

    def describe(self) -> str:
        return "in this process, one point after another"

    def close(self) -> None:
        pass


class DaskEngine:
    """The points on a Dask cluster.

    Parameters
    ----------
    client : distributed.Client, optional
        A client of the caller's; it is left open.
    scheduler : str, optional
        Address of a running scheduler (``tcp://host:8786``); its workers need ngslimb.
    workers : int, optional
        Without `client` and `scheduler`: a ``LocalCluster`` of this many processes
        (default: one per core), one thread each.
    """

    name = "dask"

    def __init__(self, client=None, scheduler=None, workers: int | None = None):
        try:
            import dask
            import distributed
        except ImportError:
            raise ParameterError(MISSING_DASK) from None
        self._own, self._level, self._asked = [], None, (-1e9, 1)
        if client is not None:
            self.client = client
        elif scheduler is not None:
            try:
                self.client = distributed.Client(scheduler, timeout="20s")
            except OSError as exc:
                raise ParameterError(f"no Dask scheduler at {scheduler}: {exc}") from None
            self._own.append(self.client)
        else:
            n = workers or cores()
            # Dask's own log (every worker's start and stop) only when this library's is shown.
            self._level = logging.getLogger("distributed").level
            if not log.isEnabledFor(logging.INFO):
                logging.getLogger("distributed").setLevel(logging.ERROR)
            # A run that kills its worker is not retried elsewhere (it would kill that one too);
            # one run per worker thread, so no innocent run shares the worker that dies.
            with dask.config.set({"distributed.scheduler.allowed-failures": 0,
                                  "distributed.scheduler.worker-saturation": 1.0}):
                cluster = distributed.LocalCluster(n_workers=n, threads_per_worker=1, processes=True,
                                                   dashboard_address=None, env=THREAD_ENV,
                                                   silence_logs=logging.ERROR)
            self.client = distributed.Client(cluster)
            self._own += [self.client, cluster]
        self._distributed = distributed

    @property
    def slots(self) -> int:
        """Runs handed to the cluster at once: its threads (at least one, for a cluster still scaling up)."""
        return max(1, sum(self.client.nthreads().values()))

    def _slots(self) -> int:
        """:attr:`slots`, asked of the scheduler at most once a second (each ask is a round trip)."""
        now = time.monotonic()
        if now - self._asked[0] > 1.0:
            self._asked = (now, self.slots)
        return self._asked[1]

    def describe(self) -> str:
        n = self.client.nthreads()
        return f"Dask at {self.client.scheduler.address}: {len(n)} workers, {sum(n.values())} threads"

    def run(self, fn, jobs, on_row) -> None:
        d = self._distributed
        pending = _queue(jobs)
        inflight: dict = {}
        done = d.as_completed()
        token = uuid.uuid4().hex[:8]

        def submit_next() -> bool:
            if not pending:
                return False
            job = pending.popleft()
            fut = self.client.submit(fn, job, key=f"ngslimb-point-{job['id']}-{token}", pure=False)
            inflight[fut.key] = (fut, job)
            done.add(fut)
            return True

        # One run per thread in flight: a worker never holds a second run that its death would fail.
        for _ in range(self._slots()):
            if not submit_next():
                break
        try:
            for fut in done:
                _, job = inflight.pop(fut.key)
                try:
                    row = fut.result()
                except d.KilledWorker as exc:
                    row = _died(job, exc)
                except Exception as exc:  # noqa: BLE001 - whatever the cluster says, the sweep goes on
                    row = {"id": job["id"], **job["values"], "status": "failed",
                           "message": f"{type(exc).__name__}: {exc}"}
                fut.release()
                on_row(job, row)
                while len(inflight) < self._slots() and submit_next():
                    pass
        finally:  # stopped (Ctrl-C) or an error here: what is still running is cancelled
            if inflight:
                log.info("cancelling %d points", len(inflight))
                self.client.cancel([f for f, _ in inflight.values()])

    def close(self) -> None:
        for obj in self._own:
            obj.close()
        self._own = []
        if self._level is not None:
            logging.getLogger("distributed").setLevel(self._level)
            self._level = None


def _call(job: dict) -> dict:
    """The task of :func:`map_jobs`: ``fn(item)``, wrapped so that a result always has ``"result"``."""
    return {"result": job["fn"](job["item"])}


def map_jobs(fn, items, workers: int = 0, on_result=None) -> list:
    """``[fn(item) for item in items]`` on the sweep engine (here for 0 workers, else on Dask), in order.

    Parameters
    ----------
    fn : callable
        Applied where the job lands (it must pickle for Dask: an importable function, or
        one of a script run as ``__main__``).
    items : iterable
    workers : int
        As for :func:`make_engine`.
    on_result : callable, optional
        ``on_result(item, result)`` as each result arrives (in the order they finish).

    Raises
    ------
    RuntimeError
        A job whose worker died or whose task raised, naming the item.
    """
    items = list(items)
    results = {}

    def on_row(job, row):
        if "result" not in row:  # the engine's own row: the worker died or the task raised
            raise RuntimeError(f"job {job['id']} ({repr(job['item'])[:80]}): {row.get('message')}")
        results[job["id"]] = row["result"]
        if on_result is not None:
            on_result(job["item"], row["result"])

    engine = make_engine(workers)
    try:
        engine.run(_call, [{"id": k, "values": {}, "item": it, "fn": fn} for k, it in enumerate(items)], on_row)
    finally:
        engine.close()
    return [results[k] for k in range(len(items))]


def make_engine(workers: int | None = None, scheduler: str | None = None, client=None):
    """The engine of ``sweep(workers=..., scheduler=..., client=...)``: serial for ``workers = 0``, else Dask."""
    given = [x is not None for x in (client, scheduler)]
    if sum(given) > 1 or (any(given) and workers is not None):
        raise ParameterError("give one of workers, scheduler (an address) or client")
    if workers is not None and (not isinstance(workers, int) or workers < 0):
        raise ParameterError(f"workers must be an integer >= 0, got {workers!r}")
    if workers == 0:
        return SerialEngine()
    return DaskEngine(client=client, scheduler=scheduler, workers=workers)
