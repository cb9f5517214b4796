"""The documentation cannot rot: docs/equations.md names only code and tests that exist, covers
every equation of the paper, and the docs' links and ARCHITECTURE.md's columns match the code.

Nothing here runs the simulator: the names are resolved by import + getattr, the tests and the
summary columns are read from the source with ``ast``.
"""

from __future__ import annotations

import ast
import importlib
import re
from functools import cache
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
SRC = ROOT / "src" / "quakedrive"
EQUATIONS = DOCS / "equations.md"

#: Every equation label of Maruyama & Yamazaki (2002), typed from the paper (eqs. 1a-21b).
PAPER_LABELS = (
    ["1a", "1b", "2", "3", "4", "5", "6a", "6b", "7a", "7b", "8a", "8b", "8c"]
    + [f"9{c}" for c in "abcd"]
    + [f"10{c}" for c in "abcd"]
    + ["11a", "11b", "12a", "12b", "13a", "13b"]
    + [f"14{c}" for c in "abcd"]
    + ["15", "16", "17"]
    + [f"18{c}" for c in "abcd"]
    + ["19a", "19b", "20a", "20b", "21a", "21b"]
)
#: MODEL.md's readings that the index must cover (first words of the row labels R1-R14).
READINGS = {
    "R1": "axes",
    "R2": "kgf",
    "R3": "trail",
    "R4": "absolute load transfer",
    "R5": "loops",
    "R8": "RK4",
    "R9": "ground motion",
    "R10": "JMA",
    "R11": "SI",
    "R12": "Nigam",
    "R13": "Fig. 9",
}

TEST_REF = re.compile(r"^(tests/[\w/]+\.py)::(\w+)$")
API_REF = re.compile(r"^[A-Za-z_]\w*(\.[A-Za-z_]\w*)+$")


# -- parsing ------------------------------------------------------------------------------
def split_row(line: str) -> list[str]:
    """Cells of a Markdown table row (pipes inside backticks or escaped do not split)."""
    cells, cur, in_code, i = [], [], False, 0
    body = line.strip()[1:]
    if body.endswith("|") and not body.endswith("\\|"):
        body = body[:-1]
    while i < len(body):
        ch = body[i]
        if ch == "\\" and i + 1 < len(body) and body[i + 1] == "|":
            cur.append("|")
            i += 2
            continue
        if ch == "`":
            in_code = not in_code
        if ch == "|" and not in_code:
            cells.append("".join(cur).strip())
            cur = []
        else:
            cur.append(ch)
        i += 1
    cells.append("".join(cur).strip())
    return cells


@cache
def table_rows(path: Path = EQUATIONS) -> tuple[tuple[str, ...], ...]:
    """Data rows of every table of a Markdown file (header and separator rows dropped)."""
    rows, lines = [], path.read_text(encoding="utf-8").splitlines()
    for k, line in enumerate(lines):
        if not line.lstrip().startswith("|"):
            continue
        nxt = lines[k + 1] if k + 1 < len(lines) else ""
        if re.match(r"^\s*\|[\s:|-]+\|\s*$", line):  # separator
            continue
        if re.match(r"^\s*\|[\s:|-]+\|\s*$", nxt):  # header (followed by a separator)
            continue
        rows.append(tuple(split_row(line)))
    return tuple(rows)


def code_spans(text: str) -> list[str]:
    return re.findall(r"`([^`]+)`", text)


def row_refs(row: tuple[str, ...]) -> list[str]:
    return [tok for cell in row for tok in code_spans(cell)]


def paper_rows():
    return [r for r in table_rows() if r[0].startswith("(") or r[0] == "Table I"]


def reading_rows():
    return [r for r in table_rows() if re.match(r"^R\d+\b", r[0])]


def all_refs() -> list[str]:
    return sorted({tok for row in table_rows() for tok in row_refs(row)})


def api_refs() -> list[str]:
    return [t for t in all_refs() if API_REF.match(t)]


def referenced_tests() -> list[str]:
    return [t for t in all_refs() if TEST_REF.match(t)]


def literal_refs() -> list[str]:
    return [t for t in all_refs() if not API_REF.match(t) and not TEST_REF.match(t)]


def resolve(name: str):
    """``module.attr[.attr...]`` relative to the quakedrive package -> the object."""
    parts = name.split(".")
    for i in range(len(parts), 0, -1):
        modname = "quakedrive." + ".".join(parts[:i])
        try:
            obj = importlib.import_module(modname)
        except ModuleNotFoundError as err:
            if err.name is not None and not modname.startswith(err.name):
                raise  # the module exists but one of its imports is missing
            continue
        for attr in parts[i:]:
            obj = getattr(obj, attr)  # AttributeError names the missing attribute
        return obj
    raise ModuleNotFoundError(f"no module quakedrive.{parts[0]}")


@cache
def functions_in(relpath: str) -> frozenset[str]:
    """Names of the test functions (module level or in classes) of a test file."""
    tree = ast.parse((ROOT / relpath).read_text(encoding="utf-8"))
    names = set()
    for node in ast.walk(tree):
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
            names.add(node.name)
    return frozenset(names)


@cache
def source_strings() -> frozenset[str]:
    """Every string constant in the package's source."""
    out = set()
    for f in SRC.rglob("*.py"):
        for node in ast.walk(ast.parse(f.read_text(encoding="utf-8"))):
            if isinstance(node, ast.Constant) and isinstance(node.value, str):
                out.add(node.value)
    return frozenset(out)


# -- the equation index --------------------------------------------------------------------
def test_the_parser_finds_the_tables():
    """Guard against a parser that silently finds nothing (every other test would pass)."""
    assert len(paper_rows()) >= len(PAPER_LABELS) and len(reading_rows()) >= len(READINGS)
    assert len(api_refs()) > 50 and len(referenced_tests()) > 50
    row = split_row("| (1) | a `x|y` b \\| c | `m.f` |")
    assert row == ["(1)", "a `x|y` b | c", "`m.f`"]


def test_every_paper_equation_has_a_row():
    labels = []
    for row in paper_rows():
        labels += re.findall(r"\((\d+[a-d]?)\)", row[0])
    missing = [lab for lab in PAPER_LABELS if lab not in labels]
    assert not missing, f"equations without a row in docs/equations.md: {missing}"
    unknown = sorted(set(labels) - set(PAPER_LABELS))
    assert not unknown, f"labels that are not equations of the paper: {unknown}"
    assert len(labels) == len(set(labels)), "an equation has two rows"
    assert any(r[0] == "Table I" for r in paper_rows()), "Table I has no row"


def test_every_equation_numbered_one_to_twenty_one_is_covered():
    numbers = {
        int(re.match(r"\d+", lab).group())
        for r in paper_rows()
        for lab in re.findall(r"\((\d+[a-d]?)\)", r[0])
    }
    assert numbers == set(range(1, 22))


def test_the_readings_of_model_md_have_rows():
    rows = {r[0].split()[0]: r[0] for r in reading_rows()}
    for label, words in READINGS.items():
        assert label in rows, f"no row {label} ({words})"
        assert words.lower() in rows[label].lower(), (label, rows[label])


def test_every_row_names_code_and_a_test():
    for row in paper_rows() + reading_rows():
        assert len(row) == 6, f"row {row[0]!r} has {len(row)} cells, expected 6"
        impl = [t for t in code_spans(row[2]) if API_REF.match(t)]
        tests = [t for t in code_spans(row[5]) if TEST_REF.match(t)]
        assert impl, f"row {row[0]!r} names no implementing function"
        assert tests, f"row {row[0]!r} names no test"
        assert all(TEST_REF.match(t) for t in code_spans(row[5])), row[0]


@pytest.mark.parametrize("name", api_refs())
def test_referenced_code_exists(name):
    resolve(name)


@pytest.mark.parametrize("ref", referenced_tests())
def test_referenced_test_exists(ref):
    relpath, func = TEST_REF.match(ref).groups()
    assert (ROOT / relpath).is_file(), f"{relpath} does not exist"
    assert func.startswith("test_"), f"{func} is not a test"
    assert func in functions_in(relpath), f"{relpath} has no function {func}"


@pytest.mark.parametrize("literal", literal_refs())
def test_referenced_names_exist_in_the_code(literal):
    """Other names in backticks (history variables, columns, event types) are strings the code
    uses."""
    assert literal in source_strings(), f"{literal!r} is not a string of the package's source"


# -- links, paths, ARCHITECTURE.md --------------------------------------------------------
def github_slug(heading: str) -> str:
    s = heading.strip().lower()
    s = re.sub(r"[^\w\- ]", "", s)
    return s.replace(" ", "-")


def anchors(path: Path) -> set[str]:
    text = re.sub(r"```.*?```", "", path.read_text(encoding="utf-8"), flags=re.S)
    return {github_slug(m) for m in re.findall(r"^#{1,6}\s+(.*)$", text, flags=re.M)}


OWN_DOCS = ("index.md", "equations.md", "ARCHITECTURE.md")


@pytest.mark.parametrize("doc", OWN_DOCS)
def test_links_resolve(doc):
    text = (DOCS / doc).read_text(encoding="utf-8")
    links = re.findall(r"\]\(([^)\s]+)\)", text)
    assert links or doc == "equations.md"
    for link in links:
        if re.match(r"^[a-z]+://", link):
            continue
        target, _, anchor = link.partition("#")
        path = (DOCS / target) if target else DOCS / doc
        assert path.is_file(), f"{doc}: broken link {link}"
        if anchor:
            assert anchor in anchors(path), f"{doc}: no heading for #{anchor} in {path.name}"


@pytest.mark.parametrize("doc", OWN_DOCS)
def test_docs_do_not_point_outside_the_clone(doc):
    text = (DOCS / doc).read_text(encoding="utf-8")
    for bad in ("../shared", "/work/", "MODEL.md]("):
        assert bad not in text, f"{doc} refers to {bad!r}, which a user's clone does not have"


def _summary_keys() -> list[str]:
    """The keys of the summary row ``simulation._summary_row`` returns, read from its source."""
    tree = ast.parse((SRC / "simulation.py").read_text(encoding="utf-8"))
    fn = next(n for n in tree.body if isinstance(n, ast.FunctionDef) and n.name == "_summary_row")
    ret = [n for n in ast.walk(fn) if isinstance(n, ast.Return)][-1]
    assert isinstance(ret.value, ast.Dict)
    return [k.value for k in ret.value.keys]


def _event_types() -> set[str]:
    tree = ast.parse((SRC / "simulation.py").read_text(encoding="utf-8"))
    fn = next(n for n in tree.body if isinstance(n, ast.FunctionDef) and n.name == "_events")
    types = set()
    for d in ast.walk(fn):
        if isinstance(d, ast.Dict):
            for k, v in zip(d.keys, d.values, strict=True):
                if isinstance(k, ast.Constant) and k.value == "type":
                    types.add(v.value)
    return types


def _architecture_columns() -> list[str]:
    text = (DOCS / "ARCHITECTURE.md").read_text(encoding="utf-8")
    section = text.split("## Summary columns", 1)[1].split("\n## ", 1)[0]
    cols = []
    for line in section.splitlines():
        if line.startswith("|") and not re.match(r"^\|[\s:|-]+\|$", line):
            cols += code_spans(split_row(line)[0])
    return [c for c in cols if c != "column"]


def test_architecture_lists_the_summary_columns_simulate_returns():
    keys = _summary_keys()
    assert len(keys) > 20
    doc = _architecture_columns()
    assert sorted(set(doc) - set(keys)) == [], "documented columns the code does not return"
    assert sorted(set(keys) - set(doc)) == [], "returned columns ARCHITECTURE.md does not list"


def test_architecture_lists_the_event_types_and_the_sweep_contract():
    from quakedrive.sweep import store

    text = (DOCS / "ARCHITECTURE.md").read_text(encoding="utf-8")
    types = _event_types()
    assert {"lift-off", "saturation", "spin-out", "loop-nonconvergence"} <= types
    for t in types:
        assert f'"{t}"' in text, f"event type {t!r} is not in ARCHITECTURE.md"
    for name in (store.MANIFEST_NAME, store.SPEC_NAME, store.SCHEMA_NAME, store.PART_PREFIX):
        assert name in text, name
    doc = set(_architecture_columns())
    stored = [n for n, _ in store.SUMMARY_COLUMNS]
    assert set(stored) <= doc, sorted(set(stored) - doc)
    for col in store.COLUMNS:
        assert f"`{col}`" in text, f"sweep column {col} is not in ARCHITECTURE.md"
