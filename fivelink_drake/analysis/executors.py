"""Where mesh batches run: in this process, a local process pool, or a Dask cluster.

Every executor runs pure tasks ``(key, args)`` through one function, by default
`step_rows(X, controllers, slopes, check_liftoff, model, controller_set)`: the compiled step map on a batch of rows, returning plain
arrays (`run(tasks, fn=...)` runs another module-level function, e.g. a chunk of Monte Carlo
lives). A row's result depends on that row only, so
any executor, worker count or batch size gives identical meshes. Dask (``dask.distributed``)
resubmits a task whose worker died; the local pool is recreated once if a worker dies.
``close(now=True)`` (after a Ctrl-C or an error) ends the workers at once instead of letting
them finish their tasks; the local pool's workers are started with SIGINT blocked
(`errors.children_spared_sigint`), so that a Ctrl-C reaches only this process.
"""
from __future__ import annotations

import concurrent.futures as cf
import multiprocessing as mp
import os

import numpy as np

from ..errors import UserError
from ..errors import children_spared_sigint
from ..records import FAILURE_NAMES, SCALAR_DIAGNOSTICS

_MAPS = {}  # (model digest, set digest) -> FastStepMap, built once per process, model and set
RESULT_FIELDS = ("x_next", "codes") + SCALAR_DIAGNOSTICS  # what `step_rows` returns per row


def failure_names() -> list:
    """Every failure code's name (`records.FAILURE_NAMES`)."""
    return list(FAILURE_NAMES)


def step_map(model=None, controllers=None):
    """The compiled step map of `model` (a `model.spec.ModelSpec`) and `controllers` (a
    `control.sets.ControllerSet`, its ids 1..K), built once per process and (model, set);
    either not given: `control.sets.model_and_set`'s (the literal model, the model's own set)."""
    from ..control.sets import model_and_set
    model, cset = model_and_set(model, controllers)
    key = (model.digest(), cset.digest())  # the model's own set under any name: one map
    if key not in _MAPS:
        from ..fast.stepmap import FastStepMap
        _MAPS[key] = FastStepMap(cset, model=model)
    return _MAPS[key]


def settled_nominal(controller: int, model=None, controllers=None) -> "np.ndarray":
    """The level-ground pre-impact state (rad, rad/s) of `controller` (an id of `controllers`, a
    `ControllerSet`) under `model` (a `ModelSpec`; either not given: `step_map`'s), settled with
    the compiled map (`nominal.nominal_state`)."""
    from ..nominal import nominal_state
    fast = step_map(model, controllers)
    return nominal_state(controller, fast.step, fast.controllers)


def step_rows(X, controllers, slopes_deg, check_liftoff: bool = False, model=None, controller_set=None) -> dict:
    """The compiled step map of `model` on one batch, with the model's failure set applied;
    `controllers` are ids of `controller_set` (a `ControllerSet`); `model` a `ModelSpec` (either
    not given: `step_map`'s).

    check_liftoff (or the model's ``failures.liftoff``): a step whose starting impact leaves the
    trailing foot on or into the ground (lift-off velocity ≤ 0) fails as ``no_liftoff``; one
    whose stance foot would need a pulling normal force (min Fn ≤ 0) fails as
    ``stance_liftoff`` — the unilateral-contact conditions of Westervelt et al. (ch. 3), as
    `WalkerOptions(check_liftoff=True)` does in the Drake walker. The rest of the model's
    failure set is the map's (`FastStepMap.apply_failures`).
    """
    r = step_map(model, controller_set).step_batch(X, controllers, slopes_deg, check_liftoff=check_liftoff or None)
    return r.columns(RESULT_FIELDS + ("peak_torque",))


def _single_thread():
    os.environ["NUMBA_NUM_THREADS"] = "1"


class SerialExecutor:
    """In this process (the compiled map still uses every core through its own threads)."""

    name = "serial"

    def run(self, tasks, fn=None):
        fn = fn or step_rows
        for key, args in tasks:
            yield key, fn(*args)

    def close(self, now: bool = False):
        pass


class ProcessExecutor:
    """A local pool of `workers` single-threaded processes (spawned, so numba starts clean)."""

    name = "process"

    def __init__(self, workers: int | None = None):
        self.workers = workers or os.cpu_count() or 1
        self.pool = self._pool()

    def _pool(self):
        return cf.ProcessPoolExecutor(self.workers, mp_context=mp.get_context("spawn"), initializer=_single_thread)

    def run(self, tasks, fn=None):
        fn = fn or step_rows
        tasks = list(tasks)
        for attempt in range(2):
            with children_spared_sigint():  # the workers are started by the first submits
                futures = {self.pool.submit(fn, *args): key for key, args in tasks}
            done = set()
            try:
                for fut in cf.as_completed(futures):
                    yield futures[fut], fut.result()
                    done.add(futures[fut])
                return
            except cf.process.BrokenProcessPool:
                if attempt:
                    raise
                self.pool = self._pool()
                tasks = [(k, a) for k, a in tasks if k not in done]

    def close(self, now: bool = False):
        """Shut the pool down: after the running tasks (now=False), or at once (now=True: the
        workers are terminated, SIGTERM, and joined for up to 3 s each, then the pool shut)."""
        if not now:
            self.pool.shutdown(cancel_futures=True)
            return
        workers = list((getattr(self.pool, "_processes", None) or {}).values())
        for proc in workers:
            proc.terminate()
        for proc in workers:
            proc.join(3)
        self.pool.shutdown(cancel_futures=True)  # the workers gone, its thread ends and frees the queues


class DaskExecutor:
    """A Dask cluster: the scheduler at `address`, or a LocalCluster of `workers` processes.
    ``workers``: the cluster's worker threads when asked (at least 1: a remote cluster's workers
    may join late), which `montecarlo.simulate_many` sizes its chunks by."""

    name = "dask"

    @property
    def workers(self) -> int:
        info = self.client.scheduler_info().get("workers", {})
        return max(1, sum(int(w.get("nthreads", 1)) for w in info.values()))

    def __init__(self, address: str | None = None, workers: int | None = None):
        from dask.distributed import Client, LocalCluster
        self.cluster = None
        if address is None:
            n = workers or os.cpu_count() or 1
            self.cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True,
                                        dashboard_address=None, env={"NUMBA_NUM_THREADS": "1"})
            address = self.cluster
        self.client = Client(address)

    def run(self, tasks, fn=None):
        from dask.distributed import as_completed
        fn = fn or step_rows
        futures = {}
        for key, args in tasks:
            fut = self.client.submit(fn, *args, key=f"fivelink-{fn.__name__}-{key}", pure=False, retries=3)
            futures[fut] = key
        for fut in as_completed(list(futures)):
            yield futures[fut], fut.result()

    def close(self, now: bool = False):
        self.client.close()
        if self.cluster is not None:
            self.cluster.close()


def make_executor(kind: str = "process", workers: int | None = None, scheduler: str | None = None):
    if kind == "serial":
        return SerialExecutor()
    if kind == "process":
        return ProcessExecutor(workers)
    if kind == "dask":
        return DaskExecutor(scheduler, workers)
    raise UserError(f"unknown executor {kind!r}: choose serial, process or dask")
