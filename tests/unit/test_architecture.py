"""Issue 7: the shape of the house, every module of `src/velscale` (the scaling package included)."""

from __future__ import annotations

import ast
import re
from pathlib import Path

SRC = Path(__file__).resolve().parents[2] / "src" / "velscale"
MODULES = sorted(SRC.rglob("*.py"))
#: Outside the scaling package (whose own modules turn a law's name into its code).
OUTSIDE_SCALING = [p for p in MODULES if "scaling" not in p.relative_to(SRC).parts]


def test_no_function_takes_more_than_12_parameters() -> None:
    worst = []
    for path in MODULES:
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef):
                a = node.args
                n = len(a.posonlyargs) + len(a.args) + len(a.kwonlyargs)
                n += (a.vararg is not None) + (a.kwarg is not None)
                if n > 12:
                    worst.append(f"{path.relative_to(SRC)}:{node.name} ({n})")
    assert not worst


def test_no_positional_index_tables() -> None:
    table = re.compile(r"^(ARG|VFO|ADR)_[A-Z_]+ = \d+$", re.M)
    hits = [str(p.relative_to(SRC)) for p in MODULES if table.search(p.read_text(encoding="utf-8"))]
    assert not hits


def test_no_module_over_500_lines() -> None:
    big = [
        f"{p.relative_to(SRC)} ({n})"
        for p in MODULES
        if (n := p.read_text(encoding="utf-8").count("\n")) > 500
    ]
    assert not big


def _reads_law_code(path: Path) -> bool:
    """True when the module reads ``.code`` of a registry `Law` (``get_law(...).code``, ``law.code``)."""
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Attribute) and node.attr == "code":
            v = node.value
            if isinstance(v, ast.Name) and "law" in v.id.lower():
                return True
            if (
                isinstance(v, ast.Call)
                and getattr(v.func, "id", getattr(v.func, "attr", "")) == "get_law"
            ):
                return True
    return False


def test_one_call_of_the_scaling_kernel_in_the_compiled_cascade() -> None:
    text = (SRC / "control" / "_kernels.py").read_text(encoding="utf-8")
    assert len(re.findall(r"\bapply_law\(", text)) == 1
    assert "scale_row" not in text
    assert "saturation_row" not in text
    # a method name becomes a law's code (``get_law(name).code``) in at most one place outside the
    # scaling package
    codes = [str(p.relative_to(SRC)) for p in OUTSIDE_SCALING if _reads_law_code(p)]
    assert len(codes) <= 1, codes
    # and no table of integer method codes is left anywhere (the registry holds them)
    every = list(SRC.rglob("*.py"))
    pattern = re.compile(r"METHOD_(CODES|NONE|ONE|TWO|SATURATION)\b")
    tables = [str(p.relative_to(SRC)) for p in every if pattern.search(p.read_text("utf-8"))]
    assert not tables, tables


def _names(node: ast.AST) -> set[str]:
    return {n.id for n in ast.walk(node) if isinstance(n, ast.Name)}


def _is_tiny(node: ast.AST) -> bool:
    return (isinstance(node, ast.Name) and node.id == "TINY") or (
        isinstance(node, ast.Attribute) and node.attr == "TINY"
    )


def _interval_rule_sites() -> list[str]:
    """Functions that compare a sampling interval (a name with ``dt`` or ``interval`` in it) with
    `TINY`: where the interval rule of eq. (13) is stated."""
    sites = []
    for path in MODULES:
        tree = ast.parse(path.read_text(encoding="utf-8"))
        for fn in ast.walk(tree):
            if not isinstance(fn, ast.FunctionDef):
                continue
            for node in ast.walk(fn):
                compares_tiny = isinstance(node, ast.Compare) and any(
                    map(_is_tiny, [node.left, *node.comparators])
                )
                if compares_tiny and any("dt" in n or "interval" in n for n in _names(node)):
                    sites.append(f"{path.relative_to(SRC).as_posix()}:{fn.name}")
                    break
    return sorted(set(sites))


def test_one_sampling_interval_rule() -> None:
    # the compiled predicate (which decides) and the message builder (which words the part broken)
    assert _interval_rule_sites() == [
        "scaling/_checks.py:dt_message",
        "scaling/_kernel_base.py:interval_ok",
    ]


def test_one_reduced_index_map() -> None:
    """The positions (0, 3, 4, 5) of [u, p, q, r] in ν are written once, as `REDUCED_INDEX`."""
    sites = []
    for path in MODULES:
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.Tuple | ast.List) and [
                getattr(e, "value", None) for e in node.elts
            ] == [0, 3, 4, 5]:
                sites.append(path.relative_to(SRC).as_posix())
    assert sites == ["scaling/_kernel_base.py"]
