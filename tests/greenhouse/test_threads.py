"""BLAS threads while a frame is processed: the limit applies inside and lifts after, and the
heights do not depend on it."""

from __future__ import annotations

import numpy as np
import pytest
from threadpoolctl import threadpool_info

from cropsight.errors import ConfigError
from cropsight.greenhouse import GreenhouseConfig, process
from cropsight.greenhouse.process import blas_threads_limit


def _blas_threads() -> list[int]:
    return [i["num_threads"] for i in threadpool_info() if i["user_api"] == "blas"]


def test_limit_holds_inside_and_lifts_after():
    before = _blas_threads()
    with blas_threads_limit(1):
        assert _blas_threads() and all(n == 1 for n in _blas_threads())
    assert _blas_threads() == before
    with blas_threads_limit(None):  # None leaves the library alone
        assert _blas_threads() == before


def test_heights_do_not_depend_on_blas_threads(tilted_bench):
    one = process(tilted_bench.frame)
    free = process(tilted_bench.frame, config=GreenhouseConfig(blas_threads=None))
    assert one.ok and free.ok and len(one.plants) == len(free.plants) == 6
    np.testing.assert_allclose([p.height_m for p in one.plants],
                               [p.height_m for p in free.plants], atol=1e-5)


def test_bad_thread_count_is_a_config_error():
    with pytest.raises(ConfigError, match="blas_threads"):
        GreenhouseConfig.from_dict({"blas_threads": 0})
