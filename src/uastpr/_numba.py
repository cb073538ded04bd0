"""The Numba options of every kernel, in one place: ``njit`` and ``jit(**extra)`` apply them."""

from __future__ import annotations

import numba

#: Options shared by every kernel (njit is always nopython): cached on disk, GIL released.
JIT_OPTIONS = dict(cache=True, nogil=True, fastmath=False, error_model="numpy")

njit = numba.njit(**JIT_OPTIONS)


def jit(**extra):
    """``numba.njit`` with the shared options plus ``extra`` (e.g. ``parallel=True``)."""
    return numba.njit(**{**JIT_OPTIONS, **extra})


def set_threads(n: int) -> int:
    """Set the Numba thread count (Snakemake's ``threads:`` does not reach Numba by itself).

    Only through ``numba.set_num_threads``: writing ``NUMBA_NUM_THREADS`` into the environment
    once the thread pool runs makes the next compilation fail ("Cannot set NUMBA_NUM_THREADS to
    a different value once the threads have been launched") whenever ``n`` is below the
    machine's default, e.g. ``snakemake --cores 1`` or a 2-thread job on a 16-core node.
    """
    n = max(1, min(int(n), numba.config.NUMBA_NUM_THREADS))
    numba.set_num_threads(n)
    return n
