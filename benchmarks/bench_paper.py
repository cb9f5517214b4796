"""Wall time of the whole paper study (``quakedrive paper``) and the claims it gives.

The default study: 5 records x 10 PGA levels x 2 speeds (100 cases, one simulate_batch call per
record), Fig. 12 histories, Fig. 4 transfer function, Fig. 9 harmonic runs, Fig. 11 spectra, all
figures, CSVs, summary.json and report.html.  Goal: <= 60 s on this machine.  Run on the
embedded synthetic suite and, when ``../shared/records`` exists, on the real records of
``examples/records.toml`` (4 records: Chiba is not available).

Usage::

    python benchmarks/bench_paper.py [--records-dir ../shared/records] [--skip-real]

The first call of the compiled kernel may include numba's compilation if the on-disk cache is
cold; a warm-up run (1 level, 1 speed, short synthetic motions) is done first and timed apart.
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
GOAL_S = 60.0


def _claims_table(summary: dict) -> str:
    lines = ["| Fig. | claim id | holds | deciding numbers |", "|---|---|---|---|"]
    for c in summary["claims"]:
        nums = ", ".join(
            f"{k}={v:.3g}" if isinstance(v, float) else f"{k}={v}"
            for k, v in c["numbers"].items()
            if isinstance(v, (int, float, str)) and not isinstance(v, bool)
        )
        word = {True: "yes", False: "**no**", None: "n/a"}[c["holds"]]
        lines.append(f"| {c['figure']} | {c['id']} | {word} | {nums} |")
    return "\n".join(lines)


def _ranking(summary: dict) -> str:
    return ", ".join(
        f"{d['index']} {d['dispersion_ln_combined']:.3f}"
        for d in summary["im_ranking"]
        if d["dispersion_ln_combined"] is not None
    )


def _timed(label: str, records, out: Path) -> dict:
    from quakedrive.studies.paper import run_paper

    t0 = time.perf_counter()
    summary = run_paper(records, out, progress=False)
    wall = time.perf_counter() - t0
    t = summary["timings_s"]
    print(f"\n## {label}: {summary['cases']['n']} cases, wall {wall:.1f} s")
    print("| stage | time [s] |\n|---|---|")
    for k, v in t.items():
        print(f"| {k.removesuffix('_s')} | {v:.2f} |")
    print(f"| **whole study (wall)** | **{wall:.2f}** |")
    verdict = "met" if wall <= GOAL_S else "NOT met"
    print(f"\nwall / goal ({GOAL_S:.0f} s) = {wall / GOAL_S:.2f}  ->  goal {verdict}")
    print(f"\nIndex dispersion (ln, best first): {_ranking(summary)}\n")
    print(_claims_table(summary))
    return summary


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument(
        "--records-dir",
        default=os.environ.get("QUAKEDRIVE_RECORDS", str(ROOT.parent / "shared" / "records")),
    )
    ap.add_argument("--skip-real", action="store_true")
    args = ap.parse_args()
    from quakedrive.studies.paper import run_paper

    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        t0 = time.perf_counter()
        run_paper(
            None,
            tmp / "warm",
            pga_levels=(500.0,),
            speeds=(100.0,),
            progress=False,
            duration_scale=0.1,
            harmonic_freqs=(1.0,),
            report=False,
        )
        print(f"warm-up (imports, numba cache load/compile): {time.perf_counter() - t0:.1f} s")
        print(
            f"machine: {os.cpu_count()} cores, NUMBA_NUM_THREADS="
            f"{os.environ.get('NUMBA_NUM_THREADS', 'default')}"
        )
        _timed("synthetic default suite (5 records x 10 levels x 2 speeds)", None, tmp / "syn")
        rec = Path(args.records_dir)
        if not args.skip_real and rec.is_dir():
            manifest = tmp / "records.toml"
            text = (ROOT / "examples" / "records.toml").read_text()
            manifest.write_text(text.replace("../../shared/records", str(rec.resolve())))
            _timed(
                "real records (examples/records.toml: 4 records x 10 levels x 2 speeds)",
                manifest,
                tmp / "real",
            )
        elif not args.skip_real:
            print(f"\n(real records not found at {rec}: skipped)")


if __name__ == "__main__":
    main()
