"""Wall time of the README's main job, ``quakedrive paper --out paper-out``, as a process.

The command runs as users run it (a fresh interpreter: imports, numba cache, study, figures,
CSVs, summary.json, report.html), on the embedded synthetic suite (5 records x 10 PGA levels x
2 speeds = 100 cases, Fig. 12 histories, Fig. 4 transfer function, Fig. 9 harmonic runs,
Fig. 11 spectra).  Two cases take turns in every round:

- warm: numba's on-disk cache holds every compiled function (one untimed run fills it);
- cold: a fresh, empty ``NUMBA_CACHE_DIR`` (numba then compiles everything the run needs;
  quakedrive's own cache housekeeping, :mod:`quakedrive.numba_cache`, honours the variable too).

Goals (issue 14): warm <= 4 s, cold <= 20 s.  With ``--records-dir`` holding the real records
(``../shared/records``), a warm run on ``examples/records.toml`` takes turns too, and so does
``quakedrive run`` on the JMA Kobe record (one record read and one case: the command's fixed
costs, imports first; with ``--baseline-src`` the other tree's too).  The stage
times printed are the last warm and cold runs' own ``timings_s`` (the cold run's
``compile_wait`` is the time the study waited for the kernel's compilation in its child).

Usage::

    python benchmarks/bench_paper.py [--repeat 3] [--quick] [--skip-real] [--baseline-src DIR]

``--quick``: ``--duration-scale 0.3`` (shorter synthetic motions; same figures) and one repeat
unless ``--repeat`` is given.  ``--baseline-src DIR``: also time the command from another
source tree (e.g. ``git archive main | tar -x -C /tmp/base``, then ``/tmp/base/src``), warm and
cold, in the same rounds: the before/after ratio then comes from one side-by-side run.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _bench import interleaved, machine, run_process, table, timing_note  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
GOALS_S = {"warm": 4.0, "cold": 20.0}


def _claims_table(summary: dict) -> str:
    rows = []
    for c in summary["claims"]:
        nums = ", ".join(
            f"{k}={v:.3g}" if isinstance(v, float) else f"{k}={v}"
            for k, v in c["numbers"].items()
            if isinstance(v, (int, float, str)) and not isinstance(v, bool)
        )
        rows.append(
            (c["figure"], c["id"], {True: "yes", False: "**no**", None: "n/a"}[c["holds"]], nums)
        )
    return table(("Fig.", "claim id", "holds", "deciding numbers"), rows)


def _command(out: Path, extra: list[str]) -> list[str]:
    return [sys.executable, "-m", "quakedrive.cli", "paper", "--out", str(out), "--json",
            "--no-progress", *extra]  # fmt: skip


def _warm_and_cold(tmp: Path, extra: list[str], env: dict, tag: str = "") -> dict:
    """The warm and the cold case of one source tree (``env`` names its PYTHONPATH)."""
    sub = tag.replace(", ", "-")
    warm_cache = tmp / f"numba-warm{sub}"
    cold_root = tmp / f"numba-cold{sub}"
    cold_root.mkdir()
    env = {**env, "NUMBA_CACHE_DIR": str(warm_cache), "MPLBACKEND": "Agg"}
    count = iter(range(10**6))

    def cold():
        fresh = cold_root / f"run{next(count)}"  # a new empty cache every time: truly cold
        return run_process(
            _command(tmp / f"cold{sub}", extra), {**env, "NUMBA_CACHE_DIR": str(fresh)}
        )()

    return {
        f"warm{tag}": run_process(_command(tmp / f"warm{sub}", extra), env),
        f"cold{tag}": cold,
    }


def _cases(tmp: Path, extra: list[str], records_dir: Path | None, baseline: Path | None) -> dict:
    cases = _warm_and_cold(tmp, extra, {})
    env = {"NUMBA_CACHE_DIR": str(tmp / "numba-warm"), "MPLBACKEND": "Agg"}
    if baseline is not None:
        cases.update(_warm_and_cold(tmp, extra, {"PYTHONPATH": str(baseline)}, ", baseline"))
    if records_dir is not None:
        manifest = tmp / "records.toml"
        text = (ROOT / "examples" / "records.toml").read_text()
        manifest.write_text(text.replace("../../shared/records", str(records_dir.resolve())))
        cases["warm, real records"] = run_process(
            _command(tmp / "real", ["--records", str(manifest)]), env
        )
        kobe = [str(records_dir / "01_kobe_1995_JMA_Kobe" / f"RSN1106_KOBE_KJM{c}.AT2")
                for c in ("000", "090", "-UP")]  # fmt: skip
        run_cmd = [sys.executable, "-m", "quakedrive.cli", "run", *kobe, "--pga", "800", "--json"]
        cases["warm, run Kobe"] = run_process(run_cmd, env)  # one record read, one case
        if baseline is not None:
            cases["warm, run Kobe, baseline"] = run_process(
                run_cmd, {**env, "PYTHONPATH": str(baseline)}
            )
    return cases


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=None, help="rounds (default 3; 1 with --quick)")
    ap.add_argument("--quick", action="store_true", help="--duration-scale 0.3 (and 1 repeat)")
    ap.add_argument("--baseline-src", type=Path, default=None, help="another tree's src folder")
    ap.add_argument(
        "--records-dir",
        default=os.environ.get("QUAKEDRIVE_RECORDS", str(ROOT.parent / "shared" / "records")),
    )
    ap.add_argument("--skip-real", action="store_true")
    args = ap.parse_args()
    repeat = args.repeat if args.repeat is not None else (1 if args.quick else 3)
    extra = ["--duration-scale", "0.3"] if args.quick else []
    rec = Path(args.records_dir)
    records_dir = rec if rec.is_dir() and not args.skip_real else None
    print(machine())
    print(f"command: quakedrive paper --out OUT --json {' '.join(extra)}".rstrip())
    with tempfile.TemporaryDirectory() as tmp:
        cases = _cases(Path(tmp), extra, records_dir, args.baseline_src)
        for name, run in cases.items():  # untimed warm-up: fills the warm caches
            if not name.startswith("cold"):
                run()
        timings, results = interleaved(cases, repeat, warmup=False)
    rows = []
    for name, t in timings.items():
        goal = GOALS_S.get(name)
        verdict = "-" if goal is None else ("met" if t.median <= goal else "NOT met")
        rows.append((name, f"{t.min:.2f}", f"{t.median:.2f}", goal or "-", verdict))
    print()
    print(table(("run", "min [s]", "median [s]", "goal [s]", "goal (median)"), rows))
    print(timing_note(repeat, warmup="one untimed run that filled the warm cache"))
    ratio = timings["cold"].median / timings["warm"].median
    print(f"cold / warm (medians, side by side): {ratio:.1f}")
    for k in ("warm", "cold", "warm, run Kobe"):
        if f"{k}, baseline" in timings:
            r = timings[f"{k}, baseline"].median / timings[k].median
            print(f"{k}: baseline / this tree (medians, side by side): {r:.2f}")
    summary = json.loads(results["warm"])
    stages = summary["timings_s"]
    cold_stages = json.loads(results["cold"])["timings_s"]  # compile_wait: the child's compile
    print("\nstages of the last warm and cold runs (in-process, their summary.json):")
    print(
        table(
            ("stage", "warm [s]", "cold [s]"),
            [
                (k.removesuffix("_s"), f"{v:.2f}", f"{cold_stages.get(k, float('nan')):.2f}")
                for k, v in stages.items()
            ],
        )
    )
    ranking = ", ".join(
        f"{d['index']} {d['dispersion_ln_combined']:.3f}"
        for d in summary["im_ranking"]
        if d["dispersion_ln_combined"] is not None
    )
    print(f"\nIndex dispersion (ln, best first): {ranking}\n")
    print(_claims_table(summary))
    if "warm, real records" in results:
        real = json.loads(results["warm, real records"])
        print(f"\nreal records: {real['cases']['n']} cases; stages "
              f"{ {k: round(v, 2) for k, v in real['timings_s'].items()} }")  # fmt: skip


if __name__ == "__main__":
    main()
