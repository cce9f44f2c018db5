"""The size of the house (issue 7's closing figures): lines per package, largest module, most parameters.

An ast walk over ``src/velscale`` of this checkout and, with ``--base DIR``, of a base checkout beside
it. Lines are counted as the architecture test counts them (newlines per file); a package is the
first folder below ``velscale`` (modules directly in it count as ``velscale``). Parameters are those
of a ``def`` (positional-only, positional, keyword-only, ``*args``, ``**kwargs``), as in
``tests/unit/test_architecture.py``.

Run: ``.venv/bin/python benchmarks/sizes.py --base /tmp/base-x [--json]``. It reads files only.
"""

from __future__ import annotations

import argparse
import ast
import json
from dataclasses import dataclass, field
from pathlib import Path

from _base import HERE


@dataclass
class Sizes:
    """The figures of one checkout."""

    packages: dict[str, int] = field(default_factory=dict)  #: lines per package
    total: int = 0  #: lines of every module
    modules: int = 0  #: number of modules
    largest: tuple[str, int] = ("", 0)  #: (module, lines)
    over_500: list[str] = field(default_factory=list)  #: modules over 500 lines
    most_params: tuple[str, int] = ("", 0)  #: (module:function, parameters)


def parameters(node: ast.FunctionDef | ast.AsyncFunctionDef) -> int:
    """The number of parameters of a ``def``."""
    a = node.args
    return (
        len(a.posonlyargs)
        + len(a.args)
        + len(a.kwonlyargs)
        + (a.vararg is not None)
        + (a.kwarg is not None)
    )


def measure(tree: Path) -> Sizes:
    """The `Sizes` of ``tree/src/velscale``."""
    src = tree / "src" / "velscale"
    out = Sizes()
    for path in sorted(src.rglob("*.py")):
        rel = path.relative_to(src)
        text = path.read_text(encoding="utf-8")
        n = text.count("\n")
        package = rel.parts[0] if len(rel.parts) > 1 else "velscale"
        out.packages[package] = out.packages.get(package, 0) + n
        out.total += n
        out.modules += 1
        if n > out.largest[1]:
            out.largest = (str(rel), n)
        if n > 500:
            out.over_500.append(f"{rel} ({n})")
        for node in ast.walk(ast.parse(text)):
            if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef):
                k = parameters(node)
                if k > out.most_params[1]:
                    out.most_params = (f"{rel}:{node.name}", k)
    return out


def table(sides: dict[str, Sizes]) -> str:
    """A markdown table, one column per checkout."""
    names = list(sides)
    packages = sorted({p for s in sides.values() for p in s.packages})
    lines = ["| | " + " | ".join(names) + " |", "|---|" + "---:|" * len(names)]

    def row(label: str, cells: list[str]) -> None:
        lines.append(f"| {label} | " + " | ".join(cells) + " |")

    for p in packages:
        row(p, [str(s.packages.get(p, 0)) for s in sides.values()])
    row("total lines", [str(s.total) for s in sides.values()])
    row("modules", [str(s.modules) for s in sides.values()])
    row("largest module", [f"{s.largest[0]} ({s.largest[1]})" for s in sides.values()])
    row("modules over 500 lines", [", ".join(s.over_500) or "none" for s in sides.values()])
    row("most parameters", [f"{s.most_params[0]} ({s.most_params[1]})" for s in sides.values()])
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--base", type=Path, default=None, help="a base checkout to measure beside")
    ap.add_argument("--json", action="store_true", help="print the figures as JSON")
    args = ap.parse_args(argv)
    sides = {} if args.base is None else {"base": measure(args.base.resolve())}
    sides["this checkout"] = measure(HERE)
    if args.json:
        print(json.dumps({k: vars(v) for k, v in sides.items()}, indent=1))
    else:
        print(table(sides))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
