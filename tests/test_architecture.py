"""The tree keeps its shape: ARCHITECTURE.md's module table lists exactly the modules there are,
no module outgrows ~600 lines (the numba model and kernel and the test oracle excepted) and no
function ~80 lines of code (numba-compiled functions excepted; a function's docstring does not
count: numpydoc parameters must never be cut to fit)."""

from __future__ import annotations

import ast
import re
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).parent))
from test_docs import split_row  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
SRC = ROOT / "src" / "quakedrive"
ARCH = ROOT / "docs" / "ARCHITECTURE.md"
CODE = re.compile(r"`([^`]+)`")

MAX_MODULE_LINES = 630  # "about 600"
#: modules allowed to be longer: the compiled kernels and their model (numba), the test oracle
LONG_MODULES = {"model.py", "kernel.py", "lanes.py", "reference.py"}
MAX_FUNCTION_LINES = 80
#: functions still longer than the limit, with who owns them (issue 9 left them to their
#: owners: the readers of io/ and the test oracle); a new entry needs a reason here
LONG_FUNCTIONS = {
    "io/jma_csv.py:read_jma_csv": "reader (io owner)",
    "io/knet.py:read_knet": "reader (io owner)",
    "io/peer_at2.py:read_peer_at2": "reader (io owner)",
    "io/text.py:read_text": "reader (io owner)",
    "reference.py:forces": "test oracle, written apart from the kernel",
    "lanes.py:_make_run_block": "closure factory: its body is the numba kernel run_block",
}


def code_lines(node: ast.FunctionDef) -> int:
    """Lines of the function from ``def`` to its end, its docstring left out."""
    n = node.end_lineno - node.lineno + 1
    body = node.body
    if body and isinstance(body[0], ast.Expr) and isinstance(body[0].value, ast.Constant):
        if isinstance(body[0].value.value, str):
            n -= body[0].end_lineno - body[0].lineno + 1
    return n


def _modules() -> set[str]:
    """Every module of the package as ``name`` or ``folder/name`` (no __init__)."""
    out = set()
    for p in SRC.rglob("*.py"):
        rel = p.relative_to(SRC).with_suffix("").as_posix()
        if p.name != "__init__.py":
            out.add(rel)
    return out


def _table() -> list[list[str]]:
    rows, in_table = [], False
    for line in ARCH.read_text().splitlines():
        if line.startswith("| module |"):
            in_table = True
            continue
        if in_table and line.startswith("|---"):
            continue
        if in_table and line.startswith("|"):
            rows.append(split_row(line))
        elif in_table:
            break
    return rows


def test_architecture_lists_every_module_and_only_modules_that_exist():
    modules = _modules()
    listed = set()
    for cells in _table():
        names = CODE.findall(cells[0])
        for name in names:
            if name.endswith("/"):  # a folder row names its modules in the 'what' column
                folder = name.rstrip("/")
                assert (SRC / folder).is_dir(), f"ARCHITECTURE.md names a missing folder {name}"
                for stem in CODE.findall(cells[1]):
                    stem = stem.split(".")[0].split("/")[-1]
                    if (SRC / folder / f"{stem}.py").is_file():
                        listed.add(f"{folder}/{stem}")
            else:
                assert name in modules, f"ARCHITECTURE.md names a missing module {name}"
                listed.add(name)
    missing = sorted(m for m in modules - listed if not m.split("/")[-1].startswith("_"))
    assert not missing, f"modules not in ARCHITECTURE.md's table: {missing}"


def _is_numba(node: ast.AST) -> bool:
    for d in getattr(node, "decorator_list", []):
        name = ast.unparse(d)
        if "njit" in name or "jit(" in name or name.endswith("jit"):
            return True
    return False


def test_no_module_over_600_lines():
    long = {
        p.relative_to(SRC).as_posix(): n
        for p in SRC.rglob("*.py")
        if (n := len(p.read_text().splitlines())) > MAX_MODULE_LINES
        and p.relative_to(SRC).as_posix() not in LONG_MODULES
    }
    assert not long, f"modules over {MAX_MODULE_LINES} lines: {long}"


def test_no_function_over_80_lines_outside_numba():
    long = {}
    for p in sorted(SRC.rglob("*.py")):
        rel = p.relative_to(SRC).as_posix()
        for node in ast.walk(ast.parse(p.read_text())):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)) and not _is_numba(node):
                n = code_lines(node)
                key = f"{rel}:{node.name}"
                if n > MAX_FUNCTION_LINES and key not in LONG_FUNCTIONS:
                    long[key] = n
    assert not long, f"functions over {MAX_FUNCTION_LINES} lines: {long}"


@pytest.mark.parametrize("key", sorted(LONG_FUNCTIONS))
def test_the_exceptions_still_exist(key):
    """An exception that was shortened or removed leaves the list (it must not hide a new one)."""
    rel, name = key.split(":")
    tree = ast.parse((SRC / rel).read_text())
    lengths = [
        code_lines(n) for n in ast.walk(tree) if isinstance(n, ast.FunctionDef) and n.name == name
    ]
    assert lengths and max(lengths) > MAX_FUNCTION_LINES, f"{key} is short now: drop it"


#: the two small functions numba still inlines itself: called from a ``fastmath`` loop and
#: from parallel loops, their callers' numbers moved in the 15th digit with ``forceinline``
#: (measured 2026-12-15), so they keep ``inline="always"`` (cheap: a few lines each)
NUMBA_INLINED = {"spectra.py:_hermite_peak", "rotated.py:_pair_step"}


def test_numba_functions_are_inlined_by_llvm_not_by_numba():
    """No ``inline="always"`` in the model: numba copies such a function's IR into every call
    site before typing, which made the lane kernel's cold compile 2-3x longer than LLVM's
    inlining of the same functions (``forceinline=True``: the same machine code;
    docs/performance.md, "Compilation")."""
    found = set()
    for p in sorted(SRC.rglob("*.py")):
        lines = p.read_text().splitlines()
        for n, line in enumerate(lines):
            if re.search(r"inline\s*=\s*[\"']always[\"']", line):
                name = re.match(r"def (\w+)", lines[n + 1])
                found.add(f"{p.relative_to(SRC)}:{name.group(1) if name else n + 1}")
    assert found == NUMBA_INLINED
