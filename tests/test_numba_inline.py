"""The repair of numba's inliner (quakedrive.numba_inline): the same machine code, less work.

Each check compiles a small function with nested ``inline="always"`` calls (the shape of the
model's evaluate -> loop_iteration -> tyre_eval_full -> vecmath) in fresh interpreters, once
with numba as it is and once repaired, and compares what numba produced.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

SRC = str(Path(__file__).resolve().parents[1] / "src")

PROBE = """
import json, math, sys, time
repair = sys.argv[1] == "1"
if repair:
    from quakedrive import numba_inline
    applied = numba_inline.apply()
else:
    applied = False
from numba import njit
from numba.core import inline_closurecall as ic

copies = [0]
orig = ic.InlineWorker.inline_ir
def counting(self, *a, **k):
    copies[0] += 1
    return orig(self, *a, **k)
ic.InlineWorker.inline_ir = counting

@njit(inline="always")
def leaf(x):
    y = 0.0
    for i in range(3):
        if x > i:
            y += math.atan(x - i)
        else:
            y -= x * i
    return y

@njit(inline="always")
def middle(a, b):
    s = leaf(a) + leaf(b)
    if s > 1.0:
        s = leaf(s)
    return s, a * b

@njit
def top(x):
    t = 0.0
    for k in range(4):
        s, q = middle(x + k, x - k)
        t += s * q if s > 0 else middle(q, s)[0]
    return t

t0 = time.perf_counter()
v = top(0.7)
print(json.dumps({"applied": applied, "value": v.hex(), "inlined": copies[0],
                  "asm": next(iter(top.inspect_asm().values())),
                  "llvm": next(iter(top.inspect_llvm().values()))}))
"""


def _run(repair: bool) -> dict:
    env = {**os.environ, "PYTHONPATH": SRC, "NUMBA_DISABLE_JIT": "0"}
    done = subprocess.run(
        [sys.executable, "-c", textwrap.dedent(PROBE), "1" if repair else "0"],
        env=env,
        capture_output=True,
        text=True,
        check=False,
    )
    assert done.returncode == 0, done.stderr[-2000:]
    return json.loads(done.stdout.strip().splitlines()[-1])


def test_repaired_inliner_gives_the_same_code():
    plain, repaired = _run(False), _run(True)
    if not repaired["applied"]:
        pytest.skip("this numba's inliner is not the one quakedrive.numba_inline repairs")
    assert repaired["inlined"] == plain["inlined"] > 0  # every call site still inlined
    assert repaired["value"] == plain["value"]
    assert repaired["llvm"] == plain["llvm"]
    assert repaired["asm"] == plain["asm"]


def test_apply_is_idempotent_and_flags_the_method():
    from numba.core import inline_closurecall as ic

    from quakedrive import numba_inline

    first = numba_inline.apply()
    assert numba_inline.apply() is first
    assert getattr(ic.InlineWorker.inline_ir, "_quakedrive_shared_memo", False) is first


def test_an_unexpected_source_is_left_alone(monkeypatch):
    """A numba whose inline_ir differs (fixed upstream, rewritten) is not touched."""
    import inspect

    from numba.core import inline_closurecall as ic

    from quakedrive import numba_inline

    before = ic.InlineWorker.inline_ir
    monkeypatch.setattr(ic.InlineWorker, "inline_ir", lambda self, *a, **k: None)
    monkeypatch.setattr(inspect, "getsource", lambda f: "def inline_ir(self):\n    pass\n")
    assert numba_inline.apply() is False
    assert ic.InlineWorker.inline_ir is not before
    assert not getattr(ic.InlineWorker.inline_ir, "_quakedrive_shared_memo", False)
