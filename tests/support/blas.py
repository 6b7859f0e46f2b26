"""One BLAS thread for the stability tests, where threadpoolctl is installed.

The tests' matrices are small (tens of rows, some 500 for the delayed-loop
check) and the machines that run them are shared: OpenBLAS's extra threads
then spin for CPU time they do not save.  Measured on the stability tests'
files: about a fifth of their CPU time.  Without threadpoolctl nothing
changes.
"""

from __future__ import annotations

from contextlib import nullcontext


def one_blas_thread():
    """A context manager limiting BLAS to one thread (a no-op without threadpoolctl)."""
    try:
        from threadpoolctl import threadpool_limits
    except ImportError:
        return nullcontext()
    return threadpool_limits(limits=1, user_api="blas")
