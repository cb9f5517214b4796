"""A compile-time repair of numba's inliner (not part of the model; changes no result).

numba inlines an ``inline="always"`` function by copying the callee's IR
(``numba.core.inline_closurecall.InlineWorker.inline_ir``) block by block, each block with a
``copy.deepcopy`` of its own.  Every variable's copy deep-copies its scope, which holds every
variable of the function, and with a fresh memo per block the scope is copied once per block:
the copy costs blocks x variables.  The model's functions nest inline functions three deep
(``evaluate`` -> ``loop_iteration`` -> ``tyre_eval_full`` -> ``vecmath``), and in a profile of
a cold compilation of the lane kernel 67 % of the time was in these copies (numba issues
#8989, #9204).  :func:`apply` makes the blocks of one copy share one memo, so the scope is
copied once, as the IR has it: one scope for all blocks of a function (``inline_ir`` asserts
exactly that).  The IR that comes out is the same, and so is the machine code.

The repair is a one-line edit of numba's own source of ``inline_ir``, made only when that
source contains the expected statement exactly once; any other numba leaves the method as it
is (:func:`apply` returns False), so a numba that changes or fixes it is never broken by this.
"""

from __future__ import annotations

import inspect
import textwrap

_OLD = "new_block = copy.deepcopy(the_ir.blocks[block_label])"
_NEW = "new_block = copy.deepcopy(the_ir.blocks[block_label], _qd_memo)"
_OLD_LOOP = "for block_label, block in the_ir.blocks.items():"
_FLAG = "_quakedrive_shared_memo"


def apply() -> bool:
    """Give the blocks of each IR copy in numba's inliner one shared deepcopy memo.

    Returns True when ``InlineWorker.inline_ir`` is (now) the repaired one, False when this
    numba's source is not the one expected (nothing is changed then).
    """
    try:
        from numba.core import inline_closurecall as ic
    except ImportError:  # pragma: no cover - numba is a dependency
        return False
    worker = ic.InlineWorker
    if getattr(worker.inline_ir, _FLAG, False):
        return True
    try:
        src = textwrap.dedent(inspect.getsource(worker.inline_ir))
    except (OSError, TypeError):  # no source (frozen install): leave numba as it is
        return False
    if src.count(_OLD) != 1 or src.count(_OLD_LOOP) != 1:
        return False
    lines = src.splitlines()
    for n, line in enumerate(lines):
        if line.strip() == _OLD_LOOP:
            indent = line[: len(line) - len(line.lstrip())]
            lines.insert(n, indent + "_qd_memo = {}")
            break
    new_src = "\n".join(lines).replace(_OLD, _NEW) + "\n"
    namespace: dict = {}
    exec(compile(new_src, ic.__file__, "exec"), ic.__dict__, namespace)  # noqa: S102
    repaired = namespace["inline_ir"]
    repaired.__qualname__ = worker.inline_ir.__qualname__
    setattr(repaired, _FLAG, True)
    worker.inline_ir = repaired
    return True
