"""Thread pinning for the numerical libraries (BLAS, LAPACK, OpenMP) of every command.

auvctl's matrices are small (tens of states): a multi-threaded BLAS gains
nothing on them and loses a lot on a busy machine, where its threads spin
against other processes (measured on the 2-core development machine at load
1.5: ``design mu`` 9.7 s with OpenBLAS's default threads vs 4.9 s single-threaded;
SLICOT SB10AD 554 of 650 s in one loaded run). Every command therefore runs its
numerical work with one thread per process; parallelism comes from processes
(campaign workers), not from BLAS threads.

Override: ``AUVCTL_THREADS=N`` (N >= 1 threads per library, or ``0`` to leave the
libraries' own defaults). The limit is applied twice: as the environment
variables the libraries read when they load (``OPENBLAS_NUM_THREADS``,
``OMP_NUM_THREADS``, ``MKL_NUM_THREADS``, ...; inherited by worker processes), and
through threadpoolctl for libraries already loaded. A variable the user set
explicitly is kept.
"""

from __future__ import annotations

import os

__all__ = ["THREAD_VARIABLES", "configured_threads", "pin_threads"]

#: Environment variables of the thread pools numpy, scipy and slycot may load.
THREAD_VARIABLES = ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS", "BLIS_NUM_THREADS",
                    "VECLIB_MAXIMUM_THREADS", "NUMBA_NUM_THREADS")


def configured_threads() -> int | None:
    """Threads per library from ``AUVCTL_THREADS`` (default 1); None means the libraries' defaults."""
    text = os.environ.get("AUVCTL_THREADS", "1").strip()
    try:
        n = int(text)
    except ValueError:
        raise ValueError(f"AUVCTL_THREADS must be a whole number >= 0, got {text!r}") from None
    if n < 0:
        raise ValueError(f"AUVCTL_THREADS must be a whole number >= 0, got {text!r}")
    return None if n == 0 else n


def pin_threads() -> int | None:
    """Apply :func:`configured_threads` to the environment and to loaded thread pools; return it."""
    n = configured_threads()
    if n is None:
        return None
    for var in THREAD_VARIABLES:
        if var == "NUMBA_NUM_THREADS":
            continue  # numba's pool is not used (no parallel=True) and must not be set below its import value
        os.environ.setdefault(var, str(n))
    try:
        from threadpoolctl import threadpool_limits
    except ImportError:  # pragma: no cover - threadpoolctl is a dependency
        return n
    threadpool_limits(limits=n)
    return n
