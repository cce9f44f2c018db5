"""Deprecated: the method names now live in `velscale.scaling.registry` (kept until the callers move).

`METHOD_CODES` gives the cascade's kernel the registry's code of each built-in law.
"""

from __future__ import annotations

from velscale.scaling.registry import _ALIASES, _LAWS, canonical_method

METHOD_NAMES = ("I", "II", "saturation", "none")
METHOD_CODES: dict[str, int] = {
    name: code for name in METHOD_NAMES if (code := _LAWS[name].code) is not None
}
METHOD_ALIASES = dict(_ALIASES)

__all__ = ["METHOD_ALIASES", "METHOD_CODES", "METHOD_NAMES", "canonical_method"]
