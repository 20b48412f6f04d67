"""Put the package's compiled-kernel cache in a folder keyed by a hash of its own source.

Numba's on-disk cache (``cache=True``) is invalidated only when the *defining* file of a
function changes: a kernel in ``stepper.py`` that inlines ``interaction_force`` from
``interactions.py`` would silently keep running the old physics after an edit or an upgrade.
Keying the cache folder by a hash of every source file of the package makes any change of the
package start a fresh cache. The base folder is ``$NUMBA_CACHE_DIR`` if set, else
``$XDG_CACHE_HOME/sfm_env/numba`` (``~/.cache/sfm_env/numba``). Numba reads the folder when a
function is decorated, so this runs before any kernel module is imported.
"""
from __future__ import annotations

import hashlib
import os
import shutil
from pathlib import Path

import numba

PACKAGE_DIR = Path(__file__).resolve().parent


def source_hash() -> str:
    """SHA-256 (first 16 hex digits) of every .py file of the package, names included."""
    digest = hashlib.sha256()
    for path in sorted(PACKAGE_DIR.rglob("*.py")):
        digest.update(str(path.relative_to(PACKAGE_DIR)).encode())
        digest.update(path.read_bytes())
    return digest.hexdigest()[:16]


KEEP = 8  # cache folders of other source versions kept (the most recently used)


def configure_cache_dir() -> str:
    """Point numba's cache at ``<base>/<source hash>`` and return that folder (older source
    versions' folders beyond the ``KEEP`` most recent are deleted)."""
    base = os.environ.get("NUMBA_CACHE_DIR") or os.path.join(
        os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache"), "sfm_env", "numba")
    folder = os.path.join(base, source_hash())
    numba.config.CACHE_DIR = folder
    _prune(Path(base), keep=Path(folder))
    return folder


def _prune(base: Path, *, keep: Path) -> None:
    try:
        others = sorted((p for p in base.iterdir() if p.is_dir() and p != keep),
                        key=lambda p: p.stat().st_mtime, reverse=True)
        for old in others[KEEP:]:
            shutil.rmtree(old, ignore_errors=True)
    except OSError:  # no cache folder yet, or not ours to clean
        pass


CACHE_DIR = configure_cache_dir()
