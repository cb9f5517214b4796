"""What every benchmark here shares: the machine, interleaved repeats, min/median, tables.

Rules the benchmarks follow (issue 14):

- every timed case runs ``repeat`` times, the cases taking turns in each round (a changing load
  on a shared machine then hits all of them alike); each reports its min and median;
- a ratio is only formed between cases timed side by side in one such loop;
- a parallel speed-up is reported with its thread/worker counts and is never above them (a
  bigger ratio means a handicapped baseline, see :func:`speedup`);
- the output starts with :func:`machine` (CPU model, cores, SIMD flags, load, date).
"""

from __future__ import annotations

import datetime as _dt
import os
import platform
import statistics
import subprocess
import sys
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

#: SIMD flags of /proc/cpuinfo worth naming (the rest do not change these timings)
SIMD_FLAGS = ("sse4_2", "avx", "avx2", "fma", "avx512f", "avx512dq", "avx512bw", "avx512vl")


def _cpuinfo() -> dict[str, str]:
    info: dict[str, str] = {}
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            key, _, value = line.partition(":")
            info.setdefault(key.strip(), value.strip())
    except OSError:
        pass
    return info


def machine() -> str:
    """One paragraph: CPU model, cores, SIMD flags, load average, date (UTC), versions."""
    info = _cpuinfo()
    flags = set(info.get("flags", "").split())
    simd = " ".join(f for f in SIMD_FLAGS if f in flags) or "unknown"
    from quakedrive.resources import usable_cores

    usable = usable_cores()
    load = " ".join(f"{x:.2f}" for x in os.getloadavg())
    now = _dt.datetime.now(_dt.timezone.utc).strftime("%Y-%m-%d %H:%M UTC")
    versions = [f"Python {platform.python_version()}"]
    for mod in ("numpy", "numba", "scipy", "matplotlib"):
        if mod in sys.modules:
            versions.append(f"{mod} {sys.modules[mod].__version__}")
    return (
        f"machine: {info.get('model name', platform.processor() or 'unknown CPU')}, "
        f"{os.cpu_count()} logical cores ({usable} usable, {info.get('cpu cores', '?')} per "
        f"socket), SIMD {simd}; load average {load} (1/5/15 min); {now}; {', '.join(versions)}"
    )


@dataclass
class Timing:
    """The times [s] of one case over the repeats."""

    times: list[float] = field(default_factory=list)

    @property
    def min(self) -> float:
        return min(self.times)

    @property
    def median(self) -> float:
        return statistics.median(self.times)

    def __str__(self) -> str:
        return f"{fmt_s(self.min)} / {fmt_s(self.median)}"


def fmt_s(t: float) -> str:
    """A time [s]: 3 significant digits below 1 s, else 2 decimals (0 from 100 s)."""
    return f"{t:.3g}" if t < 1 else f"{t:.2f}" if t < 100 else f"{t:.0f}"


def interleaved(
    cases: Mapping[str, Callable[[], object]],
    repeat: int,
    *,
    warmup: bool = True,
    clock: Callable[[], float] = time.perf_counter,
) -> tuple[dict[str, Timing], dict[str, object]]:
    """Time every case ``repeat`` times, the cases taking turns in each round.

    Returns the :class:`Timing` of each case and its last result.  ``warmup`` runs each once,
    untimed, first (numba compilation or cache load; the first result is kept if
    ``repeat`` is 0).  ``clock``: wall time by default; ``time.process_time`` for CPU time.
    """
    results = {k: f() for k, f in cases.items()} if warmup else {}
    timings = {k: Timing() for k in cases}
    for _ in range(repeat):
        for k, f in cases.items():
            t0 = clock()
            results[k] = f()
            timings[k].times.append(clock() - t0)
    return timings, results


def run_process(argv: Sequence[str], env: Mapping[str, str] | None = None) -> Callable[[], str]:
    """A case for :func:`interleaved`: run a command, fail loudly, return its stdout."""

    def run() -> str:
        full_env = {**os.environ, **(env or {})}
        done = subprocess.run(argv, env=full_env, capture_output=True, text=True, check=False)
        if done.returncode != 0:
            raise RuntimeError(f"{' '.join(argv)} exited {done.returncode}:\n{done.stderr[-2000:]}")
        return done.stdout

    return run


def speedup(serial: Timing, parallel: Timing, workers: int) -> str:
    """The parallel speed-up of two side-by-side timings (median over median), checked.

    A ratio above ``workers`` cannot come from the parallelism alone; it is flagged instead of
    being reported as a speed-up.
    """
    r = serial.median / parallel.median
    flag = "" if r <= workers * 1.05 else f" (ABOVE {workers}: the baseline is handicapped)"
    return f"{r:.2f}x on {workers}{flag}"


def table(headers: Sequence[str], rows: Sequence[Sequence[object]]) -> str:
    """A Markdown table (numbers right-aligned)."""
    out = ["| " + " | ".join(headers) + " |"]
    out.append("|" + "|".join("---:" if i else "---" for i in range(len(headers))) + "|")
    out += ["| " + " | ".join(str(c) for c in r) + " |" for r in rows]
    return "\n".join(out)


def timing_note(
    repeat: int, clock: str = "wall", warmup: str = "one untimed warm-up run of each case"
) -> str:
    """The sentence under every timing table."""
    return f"(times: min / median of {repeat} interleaved repeats, {clock} time, after {warmup})"
