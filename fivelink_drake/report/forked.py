"""Independent jobs on a loaded mesh in forked processes (the report's four σ of Fig. 9).

A forked child shares the parent's loaded mesh (copy-on-write: nothing is pickled but the
answers), so two independent sequential computations run at once on two cores (the report
computes its other sections meanwhile). The numbers are the ones a serial run gives: each child
runs the same code on the same inputs, and every simulated life draws from its own generator.

GNU OpenMP (numba's threading layer here) cannot survive a fork once it has started
("fork() called from a process already using GNU OpenMP"), so the pool is forked before this
process has run any parallel kernel; if it already has, or fork is unavailable, or one worker is
asked for, the jobs run here, one after the other, with the same results (BLAS on one thread
either way, `_one_blas_thread`).

The children are forked with SIGINT blocked (`errors.children_spared_sigint`): a Ctrl-C reaches
the parent only, which ends them (`Jobs.close`, SIGTERM) before it reports the interrupt.
"""
from __future__ import annotations

import contextlib
import multiprocessing as mp
import os

from ..errors import children_spared_sigint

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


def forks(workers: int | None, jobs: int) -> bool:
    """Whether `Jobs` of this many jobs and `workers` (None: `default_workers`) runs them in
    forked children (else here, one after the other)."""
    workers = default_workers() if workers is None else int(workers)
    return workers > 1 and jobs > 1 and can_fork()


def _share_cores(workers: int):
    """A child's numba threads: the cores shared out between the workers (two children with two
    threads each on two cores would oversubscribe them; rows are independent, so the numbers do
    not depend on the thread count)."""
    try:
        import numba
    except ImportError:
        return
    numba.set_num_threads(max(1, min(numba.config.NUMBA_NUM_THREADS, (os.cpu_count() or 1) // workers)))


def _call(item):
    return item, _one_blas_thread(_JOB, item)


def _one_blas_thread(fn, item):
    """fn(item) with BLAS on one thread: OpenBLAS's idle threads spin, and two children with two
    threads each on two cores ran Fig. 9 4x slower than one process; the same in the parent, so
    that a sum (ARPACK's dot products) is split the same way for any number of workers."""
    from threadpoolctl import threadpool_limits
    with threadpool_limits(limits=1, user_api="blas"):
        return fn(item)


@contextlib.contextmanager
def one_thread():
    """This process's numba and BLAS on one thread (restored after): for the work a parent does
    while its forked children keep every core busy, whose idle threads would spin on the cores
    the children need. Rows and sums are independent of numba's thread count; BLAS sums are then
    split as in the children."""
    import numba
    from threadpoolctl import threadpool_limits
    before = numba.get_num_threads()
    numba.set_num_threads(1)
    try:
        with threadpool_limits(limits=1, user_api="blas"):
            yield
    finally:
        numba.set_num_threads(before)


class Jobs:
    """``Jobs(fn, workers, jobs)`` forks `workers` children now (when `forks`: before this
    process runs a parallel kernel; `jobs` how many items will come, if known) that run
    ``fn(item)``; ``run(items)`` then yields (item, fn(item)) for each item — in the items'
    order, or with ``ordered=False`` as each is done — computed in the children, or here one
    after the other when the pool was not forked; ``close()`` ends the children. The items may be
    chosen after the fork (with work of this process that a fork would not survive; the
    children do not see it)."""

    def __init__(self, fn, workers: int | None = None, jobs: int = 2):
        global _JOB
        self.fn, self.pool, self.workers = fn, None, 1
        if forks(workers, jobs):
            _JOB = fn
            self.workers = min(default_workers() if workers is None else int(workers), jobs)
            with children_spared_sigint():
                self.pool = mp.get_context("fork").Pool(self.workers, initializer=_share_cores,
                                                        initargs=(self.workers,))

    @property
    def parallel(self) -> bool:
        return self.pool is not None

    def run(self, items, ordered: bool = True):
        """Start the items now (in the children) and return the iterator of their (item, result)."""
        items = list(items)
        if self.pool is None:
            return ((item, _one_blas_thread(self.fn, item)) for item in items)
        return (self.pool.imap if ordered else self.pool.imap_unordered)(_call, items)

    def close(self):
        """End the children now (SIGTERM; their unfinished jobs are dropped) and wait for them."""
        if self.pool is not None:
            self.pool.terminate()
            self.pool.join()
            self.pool = None
