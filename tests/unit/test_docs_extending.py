"""docs/extending.md: every ``python`` block runs as printed, in order (issue 7 item 6)."""

from __future__ import annotations

import re
import sys
import types
from pathlib import Path

import pytest

from velscale.sim import TRAJECTORY_KINDS

DOC = Path(__file__).resolve().parents[2] / "docs" / "extending.md"


def _blocks(lang: str) -> list[str]:
    return re.findall(rf"```{lang}\n(.*?)```", DOC.read_text(encoding="utf-8"), flags=re.S)


@pytest.fixture
def kinds_restored():  # type: ignore[no-untyped-def]
    before = dict(TRAJECTORY_KINDS)
    yield
    TRAJECTORY_KINDS.clear()
    TRAJECTORY_KINDS.update(before)


def test_the_python_examples_run(
    kinds_restored: None, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    blocks = _blocks("python")
    assert len(blocks) == 3
    mod = types.ModuleType("extending_doc")  # dataclasses look their module up in sys.modules
    monkeypatch.setitem(sys.modules, mod.__name__, mod)
    for code in blocks:
        exec(compile(code, str(DOC), "exec"), mod.__dict__)
    assert "lemniscate" in TRAJECTORY_KINDS
    assert capsys.readouterr().out.count("Metrics(") == 2


def test_the_toml_trajectory_snippets_load(tmp_path: Path) -> None:
    import tomllib

    from velscale.sim import load_scenario, simulate

    snippets = [b for b in _blocks("toml") if b.lstrip().startswith("[trajectory]")]
    assert len(snippets) == 3
    (tmp_path / "reference.csv").write_text("t,x,y,z\n0,-6,-6,-2\n10,0,-4,-2\n25,4,0,-1\n")
    for text in snippets:
        tomllib.loads(text)
        p = tmp_path / "s.toml"
        body = text.replace('"reference.csv"', repr(str(tmp_path / "reference.csv")))
        p.write_text('base = "paper-simulation"\n[time]\nt_end = 6.0\n' + body)
        assert simulate(load_scenario(p)).n > 0


def test_the_vehicle_snippet_is_the_example_file() -> None:
    example = (DOC.parents[1] / "examples" / "custom_vehicle.toml").read_text(encoding="utf-8")
    snippet = _blocks("toml")[0]
    for line in snippet.strip().splitlines():
        assert line in example
