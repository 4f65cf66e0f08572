"""Independent parts of the report computed in forked processes while this one writes the others.

A forked child shares the parent's loaded mesh (copy-on-write: nothing is pickled but the
answers), so the four σ of Fig. 9 — each one sequential computation, `questions.sweeps.sigma_curves`
— run two at a time on two cores, while the parent draws Figs. 4–8 and Table V. The numbers are
the ones a serial run gives: each child runs the same code on the same inputs.

GNU OpenMP (numba's threading layer here) cannot survive a fork once it has started
("fork() called from a process already using GNU OpenMP"), so the pool is forked before this
process has run any parallel kernel; if it already has, or fork is unavailable, or one worker is
asked for, the jobs run here, one after the other, with the same results (BLAS on one thread
either way, `_one_blas_thread`).
"""
from __future__ import annotations

import multiprocessing as mp
import os

_JOB = None  # the function the children run, inherited through the fork (never pickled)


def default_workers() -> int:
    return max(1, min(2, os.cpu_count() or 1))


def can_fork() -> bool:
    """Whether a fork is safe now: available here, and numba's threads not yet started."""
    if "fork" not in mp.get_all_start_methods():
        return False
    try:
        import numba
        numba.threading_layer()  # raises ValueError until a parallel kernel has run
    except ValueError:
        return True
    except ImportError:
        return True
    return False


def _call(item):
    return _one_blas_thread(_JOB, item)


def _one_blas_thread(fn, item):
    """fn(item) with BLAS on one thread: OpenBLAS's idle threads spin, and two children with two
    threads each on two cores ran Fig. 9 4x slower than one process; the same in the parent, so
    that a sum (ARPACK's dot products) is split the same way for any number of workers."""
    from threadpoolctl import threadpool_limits
    with threadpool_limits(limits=1, user_api="blas"):
        return fn(item)


class Jobs:
    """``Jobs(fn, items, workers)`` starts fn(item) for every item (in forked children when
    `can_fork`); iterating yields (item, fn(item)) in the items' order, each as it is done."""

    def __init__(self, fn, items, workers: int | None = None):
        global _JOB
        self.fn, self.items = fn, list(items)
        workers = default_workers() if workers is None else int(workers)
        self.pool, self.workers = None, 1
        if workers > 1 and len(self.items) > 1 and can_fork():
            _JOB = fn
            self.workers = min(workers, len(self.items))
            self.pool = mp.get_context("fork").Pool(self.workers)
            self.results = self.pool.imap(_call, self.items)

    @property
    def parallel(self) -> bool:
        return self.pool is not None

    def __iter__(self):
        try:
            for item in self.items:
                yield item, (next(self.results) if self.pool else _one_blas_thread(self.fn, item))
        finally:
            self.close()

    def close(self):
        if self.pool is not None:
            self.pool.terminate()
            self.pool.join()
            self.pool = None
