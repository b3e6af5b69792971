"""Thread limits for one frame's work: BLAS and the compiled (numba) kernels.

A frame's matrix products are small ((N, 3) points by a few planes, superpixel features)
and its kernels short: on a 2-core machine, extra BLAS threads spend more on waking and
spinning than they save, and a parallel region waits for its slowest thread. Measured on
the 2-core CPU machine (load ~2.5), threaded vs single-threaded BLAS: harvest step with
disparity given 58 → 43 ms; weeding 512×424 frame 152 → 103 ms; greenhouse MSAC scoring
8000 points × 64 planes 8 → 0.16 ms CPU. Applications run ``process`` inside
:func:`threads_limit` with the limits of their config (:class:`ThreadLimits`).
"""

from __future__ import annotations

import contextlib
import functools
from collections.abc import Iterator

from pydantic import Field

from cropsight.config import StageConfig

__all__ = ["ThreadLimits", "threads_limit"]


class ThreadLimits(StageConfig):
    """Threads a frame's work may use (a base of the applications' configs)."""

    blas_threads: int | None = Field(
        1,
        ge=1,
        description="BLAS threads while a frame is processed (its matrix products are small: "
        "extra threads only spin); None = leave the BLAS library's own setting",
    )
    kernel_threads: int | None = Field(
        1,
        ge=1,
        description="numba threads of the compiled kernels while a frame is processed "
        "(capped at NUMBA_NUM_THREADS; 1: no parallel region waiting on a busy core); "
        "None = numba's setting",
    )


@functools.cache
def _blas_controller():
    """threadpoolctl's controller of the loaded BLAS libraries (built once: it scans them)."""
    from threadpoolctl import ThreadpoolController  # scikit-learn's dependency

    return ThreadpoolController()


@contextlib.contextmanager
def threads_limit(blas_threads: int | None, kernel_threads: int | None) -> Iterator[None]:
    """Context that runs BLAS on at most ``blas_threads`` threads and this thread's numba
    parallel kernels on at most ``kernel_threads`` (None: unchanged); both are restored on
    exit. Entering and leaving costs about 0.3 ms."""
    with contextlib.ExitStack() as stack:
        if blas_threads is not None:
            stack.enter_context(_blas_controller().limit(limits=blas_threads, user_api="blas"))
        if kernel_threads is not None:
            import numba

            before = numba.get_num_threads()
            numba.set_num_threads(min(kernel_threads, numba.config.NUMBA_NUM_THREADS))
            stack.callback(numba.set_num_threads, before)
        yield
