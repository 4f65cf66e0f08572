"""Where a command's work runs: ``--executor``/``--workers``/``--scheduler`` (mesh, validate,
montecarlo) and ``--workers`` (report's forked Fig. 9), and the executor's lifetime.

`executor_of` closes the executor after the work; when the work ends by an exception (a Ctrl-C,
a bad input found late, a bug) its workers are ended at once (`close(now=True)`), so that no
worker is left computing for a parent that has gone.
"""
from __future__ import annotations

import contextlib

from .options import positive_int


def add_executor(parser, default: str, help: str):
    parser.add_argument("--executor", default=default, choices=["serial", "process", "dask"], help=help)
    parser.add_argument("--workers", type=positive_int, default=None,
                        help="processes of --executor process/dask (default: all cores)")
    parser.add_argument("--scheduler", default=None, metavar="ADDRESS",
                        help="Dask scheduler address, e.g. tcp://HOST:8786 (--executor dask only)")


def add_workers(parser, what: str):
    """``--workers N``: `what` in N forked processes (`report.forked`; default 2 on two
    or more cores, 1: all in this process); the results are the same for any N."""
    parser.add_argument("--workers", type=positive_int, default=None,
                        help=f"processes for {what} (default: 2 on two or more cores; 1: all in this process; "
                             "the results are the same)")


@contextlib.contextmanager
def executor_of(args, serial=True):
    """The executor of --executor/--workers/--scheduler (`analysis.mesh.executors`) for the block
    (None for --executor serial when `serial` is False), closed after it: normally, or at once
    when the block raises (its workers terminated)."""
    if not serial and args.executor == "serial":
        yield None
        return
    from ..analysis.mesh.executors import make_executor
    executor = make_executor(args.executor, args.workers, args.scheduler)
    try:
        yield executor
    except BaseException:
        executor.close(now=True)
        raise
    executor.close()
