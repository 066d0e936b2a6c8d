"""switchtwin: a simulation twin of railway track switches."""

import hashlib
import os
import shutil
from pathlib import Path

__version__ = "0.1.0"


def _kernel_cache() -> str:
    """Numba's on-disk cache for this package, one folder per version of its source.

    Numba invalidates a cached function only when its own file changes, not when a
    function it calls (and has compiled into itself) does: the fast path's integrator
    would keep a stale copy of an edited part.  Keying the folder by a hash of every
    source file of the package makes any edit a fresh compile, and a cache of the same
    source (a second clone, CI) loads.
    """
    root = Path(__file__).resolve().parent
    digest = hashlib.sha256()
    for path in sorted(root.rglob("*.py")):
        digest.update(path.relative_to(root).as_posix().encode())
        digest.update(path.read_bytes())
    base = root / "__pycache__"
    folder = base / f"kernels-{digest.hexdigest()[:16]}"
    if base.is_dir():
        for old in base.glob("kernels-*"):
            if old != folder:
                shutil.rmtree(old, ignore_errors=True)
    return str(folder)


if "NUMBA_CACHE_DIR" not in os.environ:
    os.environ["NUMBA_CACHE_DIR"] = _kernel_cache()
    try:                               # numba imported before switchtwin: set it there too
        import sys

        if "numba" in sys.modules:
            sys.modules["numba"].config.CACHE_DIR = os.environ["NUMBA_CACHE_DIR"]
    except AttributeError:
        pass
