"""The registry of scaling laws: a law is a value, found by name.

Each entry (`Law`) holds the law's compiled row kernel, its memory and the limit fields it reads;
every caller that takes a method name looks laws up here (`get_law`, aliases of `canonical_method`).
The built-in laws ("I", "II", "saturation", "none") carry an integer code for
`velscale.scaling._kernels.apply_law` (cached on disk; the compiled cascade passes
``get_law(name).code``). A law added with `register_law` has no code: its row kernel is passed to the
compiled entries, which Numba compiles once per process.

A row kernel is ``row(c, prev, lim, dt, out) -> (s_v, s_a, amp_mask, rate_mask)``: `c`, `prev`,
`out` (4,) arrays [u, p, q, r] ((n,) for ``any_axes=True``, n = len(lim.nu_max)), `lim` a
`velscale.scaling._kernels.KernelLimits`, `dt` = τ_s in s. Inputs are validated before the call
(finite; with memory, `prev` in D_ν and dt valid); the kernel writes ν̄_s into `out`
(``docs/extending.md``).

*Memory.* `Law.memory_fields` names the 4-vectors the block keeps after t_prev: ``("nu_s",)`` for
the row signature above, ``("nu_s", "a_s")`` for "I-jerk" (issue 11), state [t_prev, *fields]. A law
whose memory is more than ν̄_s brings its own block entries (`LawBlock`) and pure form (e.g.
`velscale.scaling.jerk.scale_jerk`); it has no `code`, and the compiled cascade runs it when its
block has a `LawBlock.cascade_code`.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, NamedTuple

from velscale.errors import ValidationError
from velscale.scaling import _jerk as JK
from velscale.scaling import _jerk_support as JS
from velscale.scaling import _kernels as K

__all__ = ["Law", "LawBlock", "canonical_method", "get_law", "law_names", "register_law"]


class LawBlock(NamedTuple):
    """The stateful block's entries of a law whose memory is more than ν̄_s (e.g. "I-jerk"); the
    block supports the memory ``("nu_s", "a_s")`` (state [t_prev, ν̄_s, a_s]).

    Attributes
    ----------
    step : numba dispatcher
        ``step(law, lim, state, c, t, hold, out) -> (status, s_v, s_a, amp, rate, dt)``, the argument
        list and statuses of `velscale.scaling._entries.scaler_step` (`law` is not read; `state` has
        ``1 + 4 len(Law.memory_fields)`` entries).
    run : numba dispatcher
        ``run(law, lim, state, c, t, hold, out, diag, status, dt) -> int``, as
        `velscale.scaling._entries.scaler_run`.
    limits : callable
        ``limits(scaling_limits) -> lim``: checks that the law can use the `ScalingLimits` (a
        `ValidationError` naming the missing or unsupported field) and returns what the entries take.
    check_memory : callable
        ``check_memory(scaling_limits, nu_s, a_s, names)``: rejects a memory the law cannot continue
        from (`reset`, `set_limits`), naming the entry, the rule and the unit.
    dt_message : callable
        ``dt_message(label, dt, scaling_limits) -> str | None``: the interval rule's message.
    pure : str
        The law's own pure form (``scale_law`` cannot take the memory), for messages.
    cascade_code : int or None
        The law's code in the compiled cascade's scale stage (`velscale.control._kernels.scale`,
        which then keeps the memory and reads ``limits(scaling_limits)``); None: the cascade
        cannot run the law.
    """

    step: Any
    run: Any
    limits: Callable[[Any], Any]
    check_memory: Callable[..., None]
    dt_message: Callable[[str, float, Any], str | None]
    pure: str
    cascade_code: int | None = None


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class Law:
    """One registered scaling law.

    Attributes
    ----------
    name : str
        Canonical name.
    row : numba dispatcher
        The compiled row kernel (signature in the module notes).
    memory : bool
        True for a rate law (uses the previous output, which must lie in D_ν, and dt, which must
        satisfy the interval rule); False: both are ignored.
    limit_fields : tuple of str
        The `ScalingLimits` fields the law reads (documentation and checks of callers).
    aliases : tuple of str
        Other accepted spellings (compared after ``str.strip().lower()``).
    code : int or None
        Code of a built-in law for `velscale.scaling._kernels.apply_law`; None for a user's law and
        for a law with a `block`.
    memory_fields : tuple of str
        The block's memory after the time (module notes): ``("nu_s",)`` or ``("nu_s", "a_s")``.
    block : LawBlock or None
        The law's own block entries (memory beyond ν̄_s); None: the common entries with `row`/`code`.
    any_axes : bool
        A user's row kernel that reads n = len(c) axes (issue 8); False: limits of n ≠ 4 axes are
        refused for it.
    """

    name: str
    row: Any
    memory: bool
    limit_fields: tuple[str, ...]
    aliases: tuple[str, ...] = ()
    code: int | None = None
    memory_fields: tuple[str, ...] = ("nu_s",)
    block: LawBlock | None = None
    any_axes: bool = False

    @property
    def state_size(self) -> int:
        """Length of the stateful block's state vector [t_prev, *memory_fields]."""
        return 1 + 4 * len(self.memory_fields)

    @property
    def kernel_arg(self) -> Any:
        """What the compiled entry points take for this law: the built-in code, else the row kernel."""
        return self.row if self.code is None else self.code


_LAWS: dict[str, Law] = {}
_ALIASES: dict[str, str] = {}


def _add(law: Law) -> Law:
    keys = [law.name.strip().lower(), *(a.strip().lower() for a in law.aliases)]
    for key in keys:
        if key in _ALIASES:
            raise ValidationError(
                f"law name or alias {key!r} is taken by the registered law {_ALIASES[key]!r}"
            )
    _LAWS[law.name] = law
    for key in keys:
        _ALIASES[key] = law.name
    return law


def register_law(
    name: str,
    row: Any,
    *,
    memory: bool = True,
    limit_fields: tuple[str, ...] = ("nu_max", "a_max"),
    aliases: tuple[str, ...] = (),
    any_axes: bool = False,
) -> Law:
    """Register a scaling law under `name`; it is then accepted wherever a method name is.

    Parameters
    ----------
    name : str
        The law's name (case-insensitive in look-ups; must not be taken).
    row : numba dispatcher
        The compiled row kernel ``row(c, prev, lim, dt, out) -> (s_v, s_a, amp_mask, rate_mask)``
        (module notes), e.g. decorated with ``velscale._jit.njit``.
    memory : bool
        Whether the law uses the previous output and dt (see `Law.memory`).
    limit_fields : tuple of str
        The `ScalingLimits` fields the law reads.
    aliases : tuple of str
        Other spellings.
    any_axes : bool
        True when `row` loops over ``len(c)`` axes, not 4: it then runs with limits of named axes
        ((n,) arrays, an n-column `lim`). Default False: the paper's 4 axes only.

    Returns
    -------
    Law
        The registry entry.

    Raises
    ------
    velscale.errors.ValidationError
        A name that is empty or taken, or a `row` that is not a compiled function.
    """
    if not isinstance(name, str) or not name.strip():
        raise ValidationError(f"law name = {name!r} must be a non-empty str")
    if not hasattr(row, "py_func") and not _jit_disabled():
        raise ValidationError(
            f"row of law {name!r} must be a compiled kernel (numba.njit), got {type(row).__name__}"
        )
    return _add(
        Law(
            name=name,
            row=row,
            memory=bool(memory),
            limit_fields=tuple(limit_fields),
            aliases=tuple(aliases),
            any_axes=bool(any_axes),
        )
    )


def four_axes_only(law: Law, limits: Any) -> str | None:
    """The message refusing `limits` of n ≠ 4 axes for a user's law that reads 4 axes only; None
    when the law can run on them (a built-in law, a law with its own block, ``any_axes=True``)."""
    if law.code is not None or law.block is not None or law.any_axes or limits.n == 4:
        return None
    return (
        f"method = {law.name!r} is a user-registered law, whose row kernel takes 4 axes; the "
        f"limits have {limits.n} ({', '.join(limits.axes)}): use a built-in law, or register a "
        "kernel that loops over len(c) axes with register_law(..., any_axes=True)"
    )


def _jit_disabled() -> bool:
    from numba.core import config

    return bool(getattr(config, "DISABLE_JIT", False))


def unregister_law(name: str) -> None:
    """Remove a user's law (built-in laws stay); for tests and interactive sessions."""
    law = get_law(name)
    if law.code is not None or law.name in _BUILT_IN:
        raise ValidationError(f"the built-in law {law.name!r} cannot be removed")
    del _LAWS[law.name]
    for key in [k for k, v in _ALIASES.items() if v == law.name]:
        del _ALIASES[key]


def get_law(method: Any) -> Law:
    """The registered law of a name or alias (case-insensitive; the ints 1 and 2 mean I and II).

    Raises
    ------
    velscale.errors.ValidationError
        Unknown name, or a value that is not a str or an int (bools are rejected), e.g.
        ``method = 'III' must be one of 'I', 'II', 'saturation', 'none' (aliases: ...)``.
    """
    if type(method) is Law:
        return method
    if isinstance(method, str) or (isinstance(method, int) and not isinstance(method, bool)):
        name = _ALIASES.get(str(method).strip().lower())
        if name is not None:
            return _LAWS[name]
    names = ", ".join(repr(m) for m in _LAWS)
    aliases = ", ".join(a for a, n in _ALIASES.items() if a != n.lower())
    raise ValidationError(
        f"method = {method!r} must be one of {names} (case-insensitive; aliases: {aliases})"
    )


def canonical_method(method: Any) -> str:
    """The canonical name of a registered law's name or alias ("ii", "2", "Sat" → "II", ...)."""
    return get_law(method).name


def law_names() -> tuple[str, ...]:
    """The names of the registered laws, built-in ones first."""
    return tuple(_LAWS)


_BUILT_IN = frozenset({"I", "II", "saturation", "none", "I-jerk"})

for _name, _row, _memory, _fields, _aliases in (
    ("I", K.method_one, True, ("nu_max", "a_max"), ("1", "one", "method-i")),
    ("II", K.method_two, True, ("nu_max", "a_max"), ("2", "two", "method-ii")),
    ("saturation", K.saturation, False, ("nu_max",), ("sat",)),
    ("none", K.no_scaling, False, ("nu_max",), ()),
):
    _add(
        Law(
            name=_name,
            row=_row,
            memory=_memory,
            limit_fields=_fields,
            aliases=_aliases,
            code=K.BUILTIN_CODES[_name],
        )
    )

#: "I-jerk" (issue 11; not in the paper): method I's direction plus a jerk bound, memory (ν̄_s, a_s);
#: `row` is `_jerk.jerk_row` (its own signature), the pure form `velscale.scaling.jerk.scale_jerk`.
_add(
    Law(
        name="I-jerk",
        row=JK.jerk_row,
        memory=True,
        limit_fields=("nu_max", "a_max", "j_max"),
        aliases=("jerk",),
        memory_fields=("nu_s", "a_s"),
        block=LawBlock(
            step=JK.block_step,
            run=JK.block_run,
            limits=JS.block_limits,
            check_memory=JS.check_memory,
            dt_message=JS.dt_message,
            pure="velscale.scaling.scale_jerk",
            cascade_code=JK.CASCADE_CODE,
        ),
    )
)
