"""numba_cache.drop_stale_cache: a module's numba cache is dropped when a module it inlines
is newer, wherever numba keeps it (in-tree ``__pycache__`` or a ``NUMBA_CACHE_DIR``)."""

from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

import quakedrive

SRC = str(Path(quakedrive.__file__).resolve().parents[1])

MOD = """
from numba import njit

@njit(cache=True)
def f(x):
    return x + 1.0
"""


def _run(code: str, pkg: Path, cache_dir: Path | None) -> None:
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"}
    env["PYTHONPATH"] = os.pathsep.join([str(pkg), SRC])
    if cache_dir is not None:
        env["NUMBA_CACHE_DIR"] = str(cache_dir)
    subprocess.run([sys.executable, "-c", code], env=env, check=True, timeout=120)


@pytest.mark.parametrize("user_dir", [False, True], ids=["in-tree", "NUMBA_CACHE_DIR"])
def test_a_stale_cache_is_dropped_where_numba_keeps_it(tmp_path, user_dir):
    pkg = tmp_path / "pkg"
    pkg.mkdir()
    (pkg / "mod.py").write_text(MOD)
    (pkg / "dep.py").write_text("# a module mod.py inlines\n")
    cache_dir = tmp_path / "numba-cache" if user_dir else None
    root = cache_dir if user_dir else pkg / "__pycache__"
    _run("import mod; mod.f(1.0)", pkg, cache_dir)  # compiles and writes the cache
    index = list(root.rglob("mod.f-*.nbi"))
    assert index, f"numba wrote no cache under {root}"
    if user_dir:  # numba keeps it in a subfolder for the module's folder, not at the top
        assert all(p.parent != root for p in index)
    drop = (
        "from quakedrive.numba_cache import drop_stale_cache; "
        f"drop_stale_cache({str(pkg / 'mod.py')!r}, ('dep.py',))"
    )
    _run(drop, pkg, cache_dir)  # the dependency is older: the cache stays
    assert list(root.rglob("mod.f-*.nbi")) == index
    future = time.time() + 60.0
    os.utime(pkg / "dep.py", (future, future))
    _run(drop, pkg, cache_dir)  # newer: dropped (index and data)
    assert not list(root.rglob("mod.f-*.nb[ic]"))
