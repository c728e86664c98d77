"""Run a sweep of seeded trials, skipping the finished ones.

Three ways to run (``scheduler``):

* ``"sync"``: in this process, one trial after another (tests, debugging);
* ``"local"`` (default): a Dask ``LocalCluster`` on all local cores, started
  and closed here;
* an address (``"tcp://host:8786"``) or a ``distributed.Client``: an
  existing Dask cluster.

Whatever the way, every finished trial is stored (atomically) by this
process as it arrives, so an interrupted sweep resumes where it stopped; the
results are returned in the order of ``trials`` and read back from the store,
so the same trials give the same table however they were run.
"""

from __future__ import annotations

import contextlib
import os
import socket
from typing import Any, Callable, Iterator, Sequence

from distributed import Client, LocalCluster, as_completed
from tqdm.auto import tqdm

from .errors import ExperimentError
from .store import Trial, TrialStore

TrialFunction = Callable[[dict, int], Any]
#: Called after each trial is stored with ``(trial, number stored in this run)``.
StoredHook = Callable[[Trial, int], None]


def pending_trials(trials: Sequence[Trial], store: TrialStore) -> list[Trial]:
    """The trials not yet in ``store``, in order, without duplicates."""
    seen: set[str] = set()
    out = []
    for t in trials:
        if t.key not in seen and not store.has(t):
            out.append(t)
        seen.add(t.key)
    return out


def _progress(total: int, done: int, desc: str, enabled: bool) -> tqdm:
    return tqdm(total=total, initial=done, desc=desc, unit="trial", disable=not enabled, dynamic_ncols=True,
                smoothing=0.1)


#: Seconds to wait for an existing scheduler to accept a connection.
CONNECT_TIMEOUT_S = 3.0


def check_scheduler(scheduler: Any) -> None:
    """Refuse, before any work, a scheduler that cannot run trials: anything
    but ``"sync"``, ``"local"``, a ``distributed.Client`` or the address of a
    scheduler that accepts a TCP connection within :data:`CONNECT_TIMEOUT_S`
    (``"tcp://host:port"`` or ``"host:port"``). Raises :class:`ExperimentError`."""
    if isinstance(scheduler, Client) or scheduler in ("sync", "local"):
        return
    text = str(scheduler)
    scheme, _, rest = text.rpartition("://")
    host, _, port = rest.rpartition(":")
    if scheme not in ("", "tcp") or not host or not port.isdigit():
        raise ExperimentError(f"unknown scheduler {text!r}: give 'local', 'sync' or a Dask scheduler's "
                              "address 'tcp://host:port'")
    try:
        socket.create_connection((host, int(port)), timeout=CONNECT_TIMEOUT_S).close()
    except OSError as exc:
        raise ExperimentError(f"cannot reach the Dask scheduler at {text} ({exc.strerror or exc})") from None


@contextlib.contextmanager
def dask_client(scheduler: Any) -> Iterator[Any]:
    """A ``distributed.Client`` for ``scheduler``: ``"local"`` starts (and then
    closes) a LocalCluster with one single-threaded worker per core; a string
    is an existing scheduler's address; a ``Client`` is used as is."""
    if isinstance(scheduler, Client):
        yield scheduler
        return
    if scheduler == "local":
        n = max(1, os.cpu_count() or 1)
        with LocalCluster(n_workers=n, threads_per_worker=1, processes=True, dashboard_address=":0") as cluster:
            with Client(cluster) as client:
                yield client
        return
    with Client(str(scheduler)) as client:
        yield client


def run_trials(fn: TrialFunction, trials: Sequence[Trial], store: TrialStore, scheduler: Any = "local",
               progress: bool = True, desc: str = "trials", on_stored: StoredHook | None = None) -> list[Any]:
    """Run ``fn(params, seed)`` for every trial not yet in ``store``, store each
    result as it finishes, and return all results in the order of ``trials``.

    Parameters
    ----------
    fn : callable
        Module-level (picklable) function ``(params: dict, seed: int) -> JSON-able``.
    trials : sequence of Trial
    store : TrialStore
    scheduler : {"sync", "local"}, str or distributed.Client
        See the module docstring.
    progress : bool
        Show a tqdm bar (count, rate, time left) on stderr.
    on_stored : callable, optional
        Hook called after each stored trial (used to test interruption).
    """
    todo = pending_trials(trials, store)
    unique = len({t.key for t in trials})
    bar = _progress(unique, unique - len(todo), desc, progress)
    try:
        if todo and scheduler == "sync":
            _run_sync(fn, todo, store, bar, on_stored)
        elif todo:
            _run_dask(fn, todo, store, bar, on_stored, scheduler)
    finally:
        bar.close()
    return [store.load(t) for t in trials]


def _run_sync(fn: TrialFunction, todo: list[Trial], store: TrialStore, bar: tqdm, on_stored: StoredHook | None) -> None:
    for n, trial in enumerate(todo, start=1):
        store.save(trial, fn(trial.params, trial.seed))
        bar.update(1)
        if on_stored:
            on_stored(trial, n)


def _run_dask(fn: TrialFunction, todo: list[Trial], store: TrialStore, bar: tqdm, on_stored: StoredHook | None,
              scheduler: Any) -> None:
    with dask_client(scheduler) as client:
        futures = {client.submit(fn, t.params, t.seed, key=f"trial-{t.key}", pure=False): t for t in todo}
        try:
            for n, future in enumerate(as_completed(futures), start=1):
                trial = futures[future]
                store.save(trial, future.result())
                bar.update(1)
                if on_stored:
                    on_stored(trial, n)
        finally:
            client.cancel(list(futures))
