"""Speed-related parts: BLAS and numba thread limits apply inside a frame and lift after, and
the heights do not depend on them; the overlay's depth colouring (percentiles from a
subsample)."""

from __future__ import annotations

import numba
import numpy as np
import pytest
from threadpoolctl import threadpool_info

from cropsight.errors import ConfigError
from cropsight.greenhouse import GreenhouseConfig, process
from cropsight.threads import threads_limit


def _blas_threads() -> list[int]:
    return [i["num_threads"] for i in threadpool_info() if i["user_api"] == "blas"]


def test_limits_hold_inside_and_lift_after():
    blas, kernels = _blas_threads(), numba.get_num_threads()
    with threads_limit(1, 1):
        assert _blas_threads() and all(n == 1 for n in _blas_threads())
        assert numba.get_num_threads() == 1
    assert _blas_threads() == blas and numba.get_num_threads() == kernels
    with threads_limit(None, None):  # None leaves the libraries alone
        assert _blas_threads() == blas and numba.get_num_threads() == kernels
    with threads_limit(None, 10_000):  # capped at numba's pool
        assert numba.get_num_threads() == numba.config.NUMBA_NUM_THREADS
    assert numba.get_num_threads() == kernels


def test_heights_do_not_depend_on_threads(tilted_bench):
    one = process(tilted_bench.frame)
    free = process(tilted_bench.frame,
                   config=GreenhouseConfig(blas_threads=None, kernel_threads=None))
    assert one.ok and free.ok and len(one.plants) == len(free.plants) == 6
    np.testing.assert_allclose([p.height_m for p in one.plants],
                               [p.height_m for p in free.plants], atol=1e-5)


@pytest.mark.parametrize("field", ["blas_threads", "kernel_threads"])
def test_bad_thread_count_is_a_config_error(field):
    with pytest.raises(ConfigError, match=field):
        GreenhouseConfig.from_dict({field: 0})


def test_colourise_depth_spans_the_percentiles_and_blacks_out_nan():
    import cv2

    from cropsight.greenhouse import colourise_depth

    depth = np.tile(np.linspace(0.5, 1.5, 400, dtype=np.float32), (40, 1))
    depth[:, :10] = np.nan
    rgb = colourise_depth(depth)
    assert rgb.shape == (40, 400, 3) and rgb.dtype == np.uint8
    assert not rgb[:, :10].any()  # NaN black
    turbo = cv2.cvtColor(cv2.applyColorMap(np.array([[0, 255]], np.uint8), cv2.COLORMAP_TURBO),
                         cv2.COLOR_BGR2RGB)[0]
    np.testing.assert_array_equal(rgb[20, 10], turbo[0])  # below the 2nd percentile: lowest
    np.testing.assert_array_equal(rgb[20, -1], turbo[1])  # above the 98th: highest
    assert not colourise_depth(np.full((8, 8), np.nan, np.float32)).any()  # all NaN: black
