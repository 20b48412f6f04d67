import numba

import sfm_env
import sfm_env.kernels.time_loop
from sfm_env import _numba_cache


def test_kernel_cache_is_keyed_by_the_package_source():
    """Numba only checks the defining file of a cached function; a folder keyed by the hash of
    every package file makes an edit of force_law.py invalidate time_loop.py's cache too."""
    assert numba.config.CACHE_DIR == _numba_cache.CACHE_DIR
    assert _numba_cache.CACHE_DIR.endswith(_numba_cache.source_hash())
    assert len(_numba_cache.source_hash()) == 16
    assert sfm_env.kernels.time_loop.advance._cache._cache_path.startswith(_numba_cache.CACHE_DIR)
