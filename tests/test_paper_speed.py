"""What keeps ``quakedrive paper`` fast (issue 14): lazy imports, the numba cache check, the
kernel compiled ahead on a cold cache, the CLI's garbage-collector settings.

No timings here (the machine is shared): each test checks the mechanism itself.
"""

from __future__ import annotations

import gc
import json
import os
import subprocess
import sys
import textwrap
from pathlib import Path

from quakedrive.cli import main
from quakedrive.cli.common import GC_THRESHOLDS
from quakedrive.numba_cache import CompileAhead

SRC = str(Path(__file__).resolve().parents[1] / "src")


def _python(code: str, env: dict | None = None) -> str:
    """Run ``code`` in a fresh interpreter importing this tree's quakedrive; its stdout."""
    full = {**os.environ, "PYTHONPATH": SRC, "MPLBACKEND": "Agg", **(env or {})}
    done = subprocess.run(
        [sys.executable, "-c", textwrap.dedent(code)],
        env=full,
        capture_output=True,
        text=True,
        check=False,
    )
    assert done.returncode == 0, done.stderr[-2000:]
    return done.stdout


HEAVY = ("scipy.integrate", "scipy.signal", "matplotlib", "quakedrive.reference", "dask")


def test_cli_and_study_modules_import_nothing_heavy():
    """Importing the CLI, its paper command and the study costs no scipy.integrate/signal,
    matplotlib, reference solver or dask: they come when a step needs them."""
    out = _python(
        f"""
        import json, sys
        import quakedrive.cli, quakedrive.cli.paper, quakedrive.studies.paper
        print(json.dumps([m for m in {HEAVY!r} if m in sys.modules]))
        """
    )
    assert json.loads(out) == []


def test_paper_run_never_imports_the_reference_solver_or_dask(tmp_path):
    """A whole (small) study loads neither ``quakedrive.reference`` (solve_ivp) nor dask,
    nor scipy.signal, scipy.integrate, scipy.optimize (~1.3 s of imports together: the
    band-pass is :mod:`quakedrive.iir`, the SI trapezoid and the Fig. 4 peak are the
    project's own)."""
    out = _python(
        f"""
        import json, sys
        from quakedrive.cli import main
        code = main(["paper", "--out", {str(tmp_path / "out")!r}, "--pga-levels", "400",
                     "--speeds", "100", "--duration-scale", "0.1", "--json", "--no-progress"])
        print(json.dumps({{"code": code,
                          "loaded": [m for m in ("quakedrive.reference", "dask", "distributed",
                                                 "scipy.signal", "scipy.integrate",
                                                 "scipy.optimize")
                                     if m in sys.modules]}}))
        """
    )
    last = json.loads(out.strip().splitlines()[-1])
    assert last == {"code": 0, "loaded": []}


def test_one_run_imports_neither_pandas_nor_scipy_signal_or_ndimage(tmp_path):
    """``quakedrive run`` on one record (summary as JSON) builds no table: pandas (0.24 s),
    scipy.signal (~1 s) and scipy.ndimage (0.18 s) stay unloaded."""
    import numpy as np

    t = np.arange(0.0, 20.0, 0.01)
    a = 100 * np.sin(2 * np.pi * 1.5 * t) * np.exp(-(((t - 10) / 5) ** 2))
    rec = tmp_path / "rec.txt"
    np.savetxt(rec, np.c_[t, a, 0.8 * a, 0.3 * a], fmt="%.6f")
    out = _python(
        f"""
        import json, sys
        from quakedrive.cli import main
        code = main(["run", {str(rec)!r}, "--columns", "time,NS,EW,UD", "--units", "gal",
                     "--json"])
        loaded = [m for m in ("pandas", "scipy.signal", "scipy.ndimage") if m in sys.modules]
        print(json.dumps({{"code": code, "loaded": loaded}}))
        """
    )
    last = json.loads(out.strip().splitlines()[-1])
    assert last == {"code": 0, "loaded": []}


def test_is_cached_follows_numba_index(tmp_path):
    """False before the first compilation, True after it and in the next process, False
    again once the source changes (numba would recompile)."""
    mod = tmp_path / "qd_cache_probe.py"
    mod.write_text("from numba import njit\n\n@njit(cache=True)\ndef f(x):\n    return x + 1.0\n")
    env = {"NUMBA_CACHE_DIR": str(tmp_path / "cache"), "PYTHONPATH": f"{SRC}:{tmp_path}"}
    probe = """
        import json
        import qd_cache_probe as m
        from quakedrive.numba_cache import is_cached
        before = is_cached(m.f)
        m.f(1.0)
        print(json.dumps([before, is_cached(m.f)]))
        """
    assert json.loads(_python(probe, env)) == [False, True]
    assert json.loads(_python(probe, env)) == [True, True]
    mod.write_text(mod.read_text().replace("1.0", "2.0") + "\n")
    assert json.loads(_python(probe, env)) == [False, True]


def test_is_cached_tells_the_variants_of_a_closure_factory_apart(tmp_path):
    """Two closures of one factory (as lanes.block_kernel's variants) share numba's index
    file: compiling one does not make the other count as cached, in this process or the
    next."""
    mod = tmp_path / "qd_cache_closures.py"
    mod.write_text(
        "from numba import njit\n\n"
        "def make(flag):\n"
        "    @njit(cache=True)\n"
        "    def f(x):\n"
        "        return x + 1.0 if flag else x - 1.0\n"
        "    return f\n\n"
        "a, b = make(True), make(False)\n"
    )
    env = {"NUMBA_CACHE_DIR": str(tmp_path / "cache"), "PYTHONPATH": f"{SRC}:{tmp_path}"}
    probe = """
        import json
        import qd_cache_closures as m
        from quakedrive.numba_cache import is_cached
        before = [is_cached(m.a), is_cached(m.b)]
        m.a(1.0)
        print(json.dumps(before + [is_cached(m.a), is_cached(m.b)]))
        """
    assert json.loads(_python(probe, env)) == [False, False, True, False]
    assert json.loads(_python(probe, env)) == [True, False, True, False]


def test_is_cached_cannot_tell_means_true():
    """A plain function (NUMBA_DISABLE_JIT, or numba's internals changed): no extra work."""
    from quakedrive.numba_cache import is_cached

    assert is_cached(lambda x: x) is True


def test_compile_ahead_runs_the_code_and_reports_failure(tmp_path):
    mark = tmp_path / "ran"
    ok = CompileAhead(f"open({str(mark)!r}, 'w').write('x')")
    assert ok.wait() is True and mark.read_text() == "x"
    assert CompileAhead("raise SystemExit(4)").wait() is False
    nothing = CompileAhead(None)
    assert nothing.proc is None and nothing.wait() is False


def test_compile_ahead_stops_its_child():
    """Leaving the block (an interrupted study) or a timeout kills a child still running."""
    with CompileAhead("import time; time.sleep(60)") as ahead:
        assert ahead.proc.poll() is None
    assert ahead.proc.returncode is not None
    slow = CompileAhead("import time; time.sleep(60)")
    assert slow.wait(timeout=0.5) is False and slow.proc.returncode is not None


def test_study_compiles_ahead_only_on_a_cold_cache(monkeypatch):
    import quakedrive.numba_cache as nc
    from quakedrive.studies import paper

    started = []
    monkeypatch.setattr(nc, "CompileAhead", lambda code: started.append(code) or code)
    monkeypatch.setattr(nc, "is_cached", lambda d: True)
    assert paper.kernel_compiled_ahead() is None
    monkeypatch.setattr(nc, "is_cached", lambda d: False)
    assert paper.kernel_compiled_ahead() == paper._KERNEL_WARMUP
    assert started == [None, paper._KERNEL_WARMUP]


def test_the_child_compiles_the_tyre_form_of_the_studys_vehicle(monkeypatch):
    """The lane kernel's variant depends on the tyre (E = 0: the flat form): a study of a
    vehicle with a fitted E != 0 compiles ahead with a vehicle of that form, and asks the
    cache about that variant."""
    import quakedrive.numba_cache as nc
    from quakedrive import lanes
    from quakedrive.studies import paper

    asked = []
    monkeypatch.setattr(nc, "CompileAhead", lambda code: code)
    monkeypatch.setattr(nc, "is_cached", lambda d: asked.append(d) or False)
    assert paper.kernel_compiled_ahead("compact") == paper._KERNEL_WARMUP
    code = paper.kernel_compiled_ahead("suv")
    assert 'vehicle="sedan"' in code and code != paper._KERNEL_WARMUP
    assert asked == [lanes.block_kernel(False, True), lanes.block_kernel(False, False)]
    assert paper.kernel_compiled_ahead({"no": "such key"}) is None


def test_warmup_code_runs_today_simulate_batch():
    """The child's code is valid against today's simulate_batch (a stale copy would only
    fail in the child, silently, and leave the compilation to the study), and it loads no
    scipy.signal/integrate: the child's imports are on a cold run's critical path."""
    from quakedrive.studies.paper import _KERNEL_WARMUP

    probe = "\nimport json, sys\nprint(json.dumps([m for m in ('scipy.signal', 'scipy.integrate')"
    probe += " if m in sys.modules]))\n"
    out = _python(_KERNEL_WARMUP + probe)
    assert json.loads(out.strip().splitlines()[-1]) == []


def test_cli_sets_and_restores_gc_thresholds(monkeypatch):
    seen = []
    import quakedrive.cli.common as common

    real = common._run_main
    monkeypatch.setattr(
        common, "_run_main", lambda g, a: seen.append(gc.get_threshold()) or real(g, a)
    )
    before = gc.get_threshold()
    assert main(["vehicles", "--json"]) == 0
    assert seen == [GC_THRESHOLDS]
    assert gc.get_threshold() == before
