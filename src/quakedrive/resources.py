"""Resource guards: a memory estimate before a large allocation, refused with the number; the
cores this process may use.

An array sized by a user's parameter (``paper --duration-scale 1e6`` asked numpy for 22 GiB and
the machine's OOM killer ended it) is checked here first: the estimate of what the computation
will hold is compared with the memory the machine has available, and an impossible request is a
:class:`~quakedrive.errors.ParameterError` naming the parameter and both numbers.
"""

from __future__ import annotations

import os

from quakedrive.errors import ParameterError

#: Fraction of the available memory one computation may plan to use.
MAX_MEMORY_FRACTION = 0.5
#: Used when the available memory cannot be read [bytes] (4 GiB).
FALLBACK_AVAILABLE_BYTES = 4 * 1024**3


def usable_cores() -> int:
    """The cores this process may run on (its CPU affinity where the OS tells it, else the
    machine's count; at least 1)."""
    if hasattr(os, "sched_getaffinity"):
        return max(1, len(os.sched_getaffinity(0)))
    return os.cpu_count() or 1


def available_memory_bytes() -> int:
    """Memory the machine can give now [bytes]: ``MemAvailable`` of /proc/meminfo (Linux), else
    the physical memory (``os.sysconf``), else :data:`FALLBACK_AVAILABLE_BYTES`."""
    try:
        with open("/proc/meminfo", encoding="ascii") as f:
            for line in f:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    try:
        return int(os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES"))
    except (ValueError, OSError, AttributeError):
        return FALLBACK_AVAILABLE_BYTES


def _gib(nbytes: float) -> str:
    return f"{nbytes / 1024**3:.3g} GiB"


def check_memory(name: str, nbytes: float, what: str) -> None:
    """Refuse a computation whose estimated footprint ``nbytes`` exceeds
    :data:`MAX_MEMORY_FRACTION` of :func:`available_memory_bytes`.

    Parameters
    ----------
    name : str
        The parameter that sets the size (for the message).
    nbytes : float
        Estimated bytes the computation will hold.
    what : str
        What is being sized, e.g. "5 synthetic motions of 1.2e+10 samples".

    Raises
    ------
    ParameterError
        With the estimate and the available memory.
    """
    avail = available_memory_bytes()
    if nbytes > MAX_MEMORY_FRACTION * avail:
        raise ParameterError(
            name,
            f"{what} need about {_gib(nbytes)} of memory, more than "
            f"{MAX_MEMORY_FRACTION:g} x the {_gib(avail)} available: choose a smaller value",
        )
