"""Housekeeping of numba's on-disk cache of the compiled model (not part of the model).

numba keys a cached function on its own source file only; the kernel inlines the functions of
``model`` and ``tyre``, so :func:`drop_stale_cache` removes a module's cache when a module it
inlines is newer.  ``model`` and ``kernel`` call it when they are imported.
:func:`is_cached` tells a cold cache; :class:`CompileAhead` fills it from a child process
while this one works on (the paper study's cold run).
"""

from __future__ import annotations

import os
from pathlib import Path


def _cache_dirs(module: Path) -> list[Path]:
    """The folders numba may keep ``module``'s cache in, as numba's own locators find them:
    ``NUMBA_CACHE_DIR``'s subfolder for the module's folder (``<folder name>_<sha1 of its
    path>``) when that is set, the in-tree ``__pycache__``, the user-wide cache."""
    try:
        from numba.core import caching, config

        kinds = [caching.InTreeCacheLocator, caching.UserWideCacheLocator]
        if config.CACHE_DIR:
            kinds.insert(0, caching.UserProvidedCacheLocator)
        # a locator reads only the first line number of the function it is given
        return [Path(k(_cache_dirs, str(module)).get_cache_path()) for k in kinds]
    except (ImportError, AttributeError, TypeError):  # another numba: the in-tree folder
        return [module.parent / "__pycache__"]


def drop_stale_cache(module_file: str, depends_on: tuple[str, ...]) -> None:
    """Delete this module's numba cache if a module it inlines is newer than the cache.

    numba keys a cached function on its own file only; the kernel inlines the functions of
    ``model`` and ``tyre``, so an edit there would otherwise run stale compiled code.  Every
    folder numba may cache in is looked at (:func:`_cache_dirs`): with ``NUMBA_CACHE_DIR``
    set, numba writes to a subfolder of it, which a look at that folder itself missed (until
    2026-12-22: an edit of ``vecmath`` then ran the old kernel from such a cache).

    Safe when several processes import quakedrive at once (Dask workers): numba writes every
    cache file to a temporary name and renames it into place (atomic), and treats an index or
    data file that has vanished as a cache miss (it recompiles).  So a deletion racing with
    another process's load or save costs at most one extra compilation, never a broken load;
    files already gone are skipped, and any other OS error (read-only install) leaves the
    cache to numba.
    """
    here = Path(module_file).resolve()
    try:
        newest_dep = max((here.parent / d).stat().st_mtime for d in depends_on)
    except OSError:
        return
    for cache_dir in _cache_dirs(here):
        try:
            stamps = []
            for f in cache_dir.glob(f"{here.stem}.*.nbi"):
                try:
                    stamps.append(f.stat().st_mtime)
                except FileNotFoundError:  # removed by another process meanwhile
                    pass
            if stamps and newest_dep > min(stamps):
                for f in cache_dir.glob(f"{here.stem}.*.nb[ic]"):
                    f.unlink(missing_ok=True)
        except OSError:  # read-only or missing: numba then recompiles or uses its own cache
            pass


def is_cached(dispatcher) -> bool:
    """Whether numba's on-disk cache holds a compilation of ``dispatcher`` (an ``@njit(cache=
    True)`` function) for its current source, in any signature.

    Reads the cache's index the way numba does before it compiles (a missing index, another
    numba version or a changed source file count as empty).  The variants of a closure factory
    (``lanes.block_kernel``) share one index file, in which numba keys every entry by the
    hashes of the bytecode and of the closure's cell contents (``numba.core.caching``'s
    ``_index_key``) and by the machine: only entries with this variant's key count.  When that
    cannot be told (numba's cache internals changed, ``NUMBA_DISABLE_JIT``), the answer is True:
    callers only do extra work when they know the cache is cold.
    """
    try:
        cache = dispatcher._cache
        index = cache._cache_file._load_index()
        if dispatcher.py_func.__closure__ is None:
            return bool(index)
        want = cache._index_key(None, dispatcher.targetctx.codegen())[1:]
        return any(tuple(key[1:]) == tuple(want) for key in index)
    except Exception:  # noqa: BLE001 - numba's private cache API: any change means "cannot tell"
        return True


class CompileAhead:
    """A fresh interpreter that runs ``code`` to fill numba's on-disk cache meanwhile (None:
    nothing is started).

    On a cold cache the kernel's compilation is one serial task of 15-20 s; run in a child
    process, it takes the second core while this process does the work that does not need
    the kernel (records, filters, spectra and their own compilation).  :meth:`wait` before
    the first call of the compiled function: numba then loads it from the cache.  A child that
    fails or is stopped only costs the compilation in this process, as without it.  Nothing is
    started with fewer than 2 usable cores.  The child imports the same ``quakedrive`` (its
    folder first on ``PYTHONPATH``) with this process's environment (``NUMBA_CACHE_DIR``).
    """

    def __init__(self, code: str | None) -> None:
        import subprocess
        import sys

        self.proc = None
        if code is None:  # nothing to compile: a no-op, so callers need no branch
            return
        from quakedrive.resources import usable_cores

        if usable_cores() < 2:
            return
        src = str(Path(__file__).resolve().parents[1])
        env = dict(os.environ)
        env["PYTHONPATH"] = os.pathsep.join(p for p in (src, env.get("PYTHONPATH")) if p)
        try:
            self.proc = subprocess.Popen(
                [sys.executable, "-c", code],
                env=env,
                stdin=subprocess.DEVNULL,
                stdout=subprocess.DEVNULL,
                stderr=subprocess.DEVNULL,
            )
        except OSError:  # cannot start a process: compile here, as without it
            self.proc = None

    @property
    def started(self) -> bool:
        """Whether a child was started (a cold cache and 2 usable cores)."""
        return self.proc is not None

    def wait(self, timeout: float = 600.0) -> bool:
        """Wait for the child (at most ``timeout`` [s], then stop it); True if it succeeded."""
        if self.proc is None:
            return False
        import subprocess

        try:
            return self.proc.wait(timeout) == 0
        except subprocess.TimeoutExpired:
            self.close()
            return False

    def close(self) -> None:
        """Stop the child if it still runs (an interrupted study leaves no process behind)."""
        if self.proc is not None and self.proc.poll() is None:
            self.proc.kill()
            self.proc.wait()

    def __enter__(self) -> CompileAhead:
        return self

    def __exit__(self, *exc) -> None:
        self.close()
