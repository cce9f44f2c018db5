"""Issue 12: TOML with a UTF-8 byte-order mark is accepted (CSV with one already is)."""

from __future__ import annotations

from pathlib import Path

from velscale.sim import load_scenario


def test_toml_with_a_utf8_bom_is_accepted(tmp_path: Path) -> None:
    text = 'base = "paper-simulation"\nmethod = "II"\n[time]\nt_end = 7.0\n'
    plain = tmp_path / "plain.toml"
    bom = tmp_path / "bom.toml"
    plain.write_text(text, encoding="utf-8")
    bom.write_bytes(b"\xef\xbb\xbf" + text.encode("utf-8"))
    a, b = load_scenario(plain), load_scenario(bom)
    assert b.method == "II"
    assert b.t_end == 7.0
    assert a.to_dict() == b.to_dict()
