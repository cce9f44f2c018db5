"""Names of the scaling methods: the one alias table of velscale and the kernel code of each method.

Every place that takes a method name (`VelocityScaler`, the scenarios of `velscale.sim`, the cascade
of `velscale.control`, the CLI) should go through `canonical_method`, so that they accept the same
spellings and give the same message for an unknown one.
"""

from __future__ import annotations

from typing import Any, Literal

from velscale.errors import ValidationError
from velscale.scaling import _kernels as K

__all__ = ["METHOD_ALIASES", "METHOD_CODES", "METHOD_NAMES", "MethodName", "canonical_method"]

MethodName = Literal["I", "II", "saturation", "none"]

#: The canonical method names, in the paper's order (none last: it is for debugging).
METHOD_NAMES: tuple[MethodName, ...] = ("I", "II", "saturation", "none")

#: Kernel code (`velscale.scaling._kernels.METHOD_*`) of each canonical name.
METHOD_CODES: dict[str, int] = {
    "I": K.METHOD_ONE,
    "II": K.METHOD_TWO,
    "saturation": K.METHOD_SATURATION,
    "none": K.METHOD_NONE,
}

#: Accepted spellings (compared after ``str.strip().lower()``) and the canonical name of each.
METHOD_ALIASES: dict[str, MethodName] = {
    "i": "I",
    "1": "I",
    "one": "I",
    "method-i": "I",
    "ii": "II",
    "2": "II",
    "two": "II",
    "method-ii": "II",
    "saturation": "saturation",
    "sat": "saturation",
    "none": "none",
}


def canonical_method(method: Any) -> MethodName:
    """The canonical name "I", "II", "saturation" or "none" of a method name or alias.

    Parameters
    ----------
    method : str or int
        A name of `METHOD_ALIASES`, case-insensitive, surrounding spaces ignored ("I", "ii", "2",
        "two", "method-II", "Sat", ...); the integers 1 and 2 stand for methods I and II.

    Returns
    -------
    str
        One of `METHOD_NAMES`.

    Raises
    ------
    velscale.errors.ValidationError
        Unknown name, or a value that is not a str or an int (bools are rejected), e.g.
        ``method = 'III' must be one of 'I', 'II', 'saturation', 'none' (aliases: ...)``.
    """
    if isinstance(method, str) or (isinstance(method, int) and not isinstance(method, bool)):
        name = METHOD_ALIASES.get(str(method).strip().lower())
        if name is not None:
            return name
    names = ", ".join(repr(m) for m in METHOD_NAMES)
    aliases = ", ".join(a for a in METHOD_ALIASES if a not in ("i", "ii", "saturation", "none"))
    raise ValidationError(
        f"method = {method!r} must be one of {names} (case-insensitive; aliases: {aliases})"
    )
