"""Issue 7: the shape of the house outside the scaling package (which has its own rules)."""

from __future__ import annotations

import ast
import re
from pathlib import Path

SRC = Path(__file__).resolve().parents[2] / "src" / "velscale"
MODULES = [p for p in SRC.rglob("*.py") if "scaling" not in p.relative_to(SRC).parts]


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


def test_one_call_of_the_scaling_kernel_in_the_compiled_cascade() -> None:
    text = (SRC / "control" / "_kernels.py").read_text(encoding="utf-8")
    assert len(re.findall(r"\bscale_row\(", text)) == 1
    assert "saturation_row" not in text
    # a method name becomes a kernel code in at most one place outside the scaling package
    codes = [p for p in MODULES if "METHOD_CODES[" in p.read_text(encoding="utf-8")]
    assert len(codes) <= 1, [str(p.relative_to(SRC)) for p in codes]
