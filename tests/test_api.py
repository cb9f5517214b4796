"""The top-level API (``quakedrive.read/prepare/simulate/simulate_batch``) in a fresh interpreter.

The package functions must keep working whatever was imported before them: a submodule named
like one of them would replace the function on the package the first time it is imported
(this happened: ``quakedrive.simulate`` was once both, and ``qd.prepare(...)`` then broke
``qd.simulate(...)``).
"""

from __future__ import annotations

import subprocess
import sys
import textwrap

import quakedrive


def _fresh(code: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-c", textwrap.dedent(code)], capture_output=True, text=True, timeout=300
    )


def test_no_submodule_shadows_a_package_function():
    import pkgutil

    modules = {m.name for m in pkgutil.iter_modules(quakedrive.__path__)}
    functions = {"read", "prepare", "simulate", "simulate_batch"}
    assert not modules & functions, modules & functions


def test_quickstart_works_in_any_import_order():
    res = _fresh(
        """
        import numpy as np
        import quakedrive as qd
        import quakedrive.simulation, quakedrive.io, quakedrive.studies.paper  # noqa: F401
        t = np.arange(0, 20, 0.01)
        a = 100 * np.sin(2 * np.pi * 1.0 * t) * np.sin(np.pi * t / 20) ** 2
        gm = qd.GroundMotion.from_arrays(0.01, NS=a, EW=0.5 * a, UD=0.2 * a)
        motion = qd.prepare(gm, pga=300.0, transverse="NS")
        res = qd.simulate(motion, speed_kmh=100)
        df = qd.simulate_batch(motion, scales=[1.0, 2.0], speeds_kmh=[100.0])
        s = res.summary()
        assert abs(s["pga_transverse_cm_s2"] - 300.0) < 1e-9, s["pga_transverse_cm_s2"]
        assert abs(df["max_yaw_rate_rad_s"].iloc[0] - s["max_yaw_rate_rad_s"]) < 1e-12
        assert callable(qd.simulate) and callable(qd.prepare) and callable(qd.read)
        print("ok")
        """
    )
    assert res.returncode == 0 and res.stdout.strip() == "ok", res.stderr[-2000:]


def test_main_job_runs_in_a_fresh_interpreter(tmp_path):
    """The README's main job, ``quakedrive paper``, started as a user starts it (new process),
    on a reduced grid: it exits 0, prints one JSON object and writes its figures."""
    import json

    out = tmp_path / "paper-out"
    argv = ["paper", "--out", str(out), "--pga-levels", "200,800", "--speeds", "100"]
    argv += ["--duration-scale", "0.3", "--no-progress", "--json"]
    res = _fresh(f"from quakedrive.cli import main; raise SystemExit(main({argv!r}))")
    assert res.returncode == 0, res.stderr[-2000:]
    summary = json.loads(res.stdout)
    assert summary["synthetic"] is True and summary["claims"]
    assert (out / "report.html").stat().st_size > 0
    assert len(list(out.glob("fig*.png"))) >= 10
