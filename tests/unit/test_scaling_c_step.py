"""The C call path of `VelocityScaler.step` (`velscale.scaling._cstep`, issue 8's step target).

It must give the same bits as the Numba call path it replaces (the same compiled `scaler_fast`
behind a ``@cfunc``) on any sequence, valid or not, hand every input it does not take back to that
path, and the block must fall back to the Numba path when the extension is missing or switched off.
"""

from __future__ import annotations

import math
import struct
import sys

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from velscale.errors import ValidationError
from velscale.scaling import NormGroup, ScalingLimits, ScalingStep, VelocityScaler
from velscale.scaling import _entries as E

try:
    from velscale.scaling import _cstep
except ImportError:  # pragma: no cover - an install without a C compiler
    _cstep = None

needs_c = pytest.mark.skipif(
    _cstep is None or E.c_step() is None,
    reason="velscale.scaling._cstep not built (no C compiler at install), NUMBA_DISABLE_JIT=1 or "
    f"{E.NO_C_STEP_ENV} set",
)

PLAIN = ScalingLimits(nu_max=[1.0, 0.5, 0.5, 0.5], a_max=[1.0, 2.0, 2.0, 2.0])
RICH = ScalingLimits(  # asymmetric box, deceleration limit, deadband, one norm group
    nu_max=[1.0, 0.5, 0.5, 0.5],
    a_max=[1.0, 2.0, 2.0, 2.0],
    nu_min=[-2.0, -0.5, -0.4, -0.5],
    a_decel=[3.0, 2.0, 1.0, 2.0],
    deadband=[0.01, 0.0, 0.02, 0.0],
    groups=(NormGroup(("p", "q"), 0.6, 2.5),),
)


def _pair(
    limits: ScalingLimits, method: str, **kw: object
) -> tuple[VelocityScaler, VelocityScaler]:
    """(block on the C path, block forced onto the Numba path)."""
    c, numba = VelocityScaler(limits, method, **kw), VelocityScaler(limits, method, **kw)  # type: ignore[arg-type]
    numba._cstep = None
    return c, numba


def _bits(x: object) -> object:
    """A value as its exact bits (floats and arrays), so that -0.0 ≠ 0.0 and NaN == NaN."""
    if isinstance(x, np.ndarray):
        return (x.dtype.str, x.shape, x.tobytes())
    if isinstance(x, float):
        return struct.pack("<d", x)
    return x


def _record(r: ScalingStep) -> tuple[object, ...]:
    return (*(_bits(v) for v in r), type(r.s_v), type(r.amp_mask), type(r.dt))


def _outcome(block: VelocityScaler, t: object, c: object) -> tuple[object, ...]:
    try:
        r = block.step(t, c)  # type: ignore[arg-type]
    except ValidationError as exc:
        out: tuple[object, ...] = ("error", str(exc))
    else:
        assert type(r) is ScalingStep
        out = _record(r)
    return (*out, _bits(block._state.copy()), block.faults, block.t)


def _command(draw: st.DrawFn) -> object:
    x = np.array(draw(st.lists(st.floats(-3.0, 3.0), min_size=4, max_size=4)))
    kind = draw(st.sampled_from(["plain"] * 6 + ["nan", "inf", "six", "f32", "strided", "list"]))
    if kind in ("nan", "inf"):
        x[draw(st.integers(0, 3))] = math.nan if kind == "nan" else -math.inf
    if kind == "six":
        return np.insert(x, 1, [0.0, draw(st.sampled_from([0.0, 0.3, math.nan]))])
    if kind == "f32":
        return x.astype(np.float32)
    if kind == "strided":
        return np.repeat(x, 2)[::2]
    return x.tolist() if kind == "list" else x


@st.composite
def sequences(draw: st.DrawFn) -> list[tuple[object, object]]:
    """Samples with varying dt, incl. repeated or backward times, NaN times, bad commands."""
    t, out = 0.0, []
    for _ in range(draw(st.integers(1, 25))):
        gap = draw(st.sampled_from([0.01, 0.002, 0.05, 0.3, 0.0, -0.01, math.nan, 1e-9]))
        t_k = t + gap
        if math.isfinite(t_k):
            t = max(t, t_k)
        kind = draw(st.sampled_from(["float"] * 5 + ["f64", "int"]))
        tk: object = np.float64(t_k) if kind == "f64" else t_k
        if kind == "int" and math.isfinite(t_k):
            tk = math.ceil(t_k)
            t = max(t, float(tk))
        out.append((tk, _command(draw)))
    return out


@needs_c
@settings(max_examples=60, deadline=None)
@given(
    seq=sequences(),
    limits=st.sampled_from([PLAIN, RICH]),
    method=st.sampled_from(["I", "II", "saturation", "none"]),
    on_invalid=st.sampled_from(["raise", "hold"]),
    timeout=st.sampled_from([None, 0.05]),
)
def test_the_c_step_gives_the_numba_steps_bits_on_any_sequence(
    seq: list[tuple[object, object]],
    limits: ScalingLimits,
    method: str,
    on_invalid: str,
    timeout: float | None,
) -> None:
    fast, ref = _pair(limits, method, on_invalid=on_invalid, timeout=timeout)
    assert fast._cstep is not None
    for k, (t, c) in enumerate(seq):
        a = _outcome(fast, t, c.copy() if isinstance(c, np.ndarray) else c)
        b = _outcome(ref, t, c)
        assert a == b, f"sample {k}: t = {t!r}, c = {c!r}"
        if timeout is not None and k % 3 == 2 and isinstance(t, float) and math.isfinite(t):
            ta = fast.tick(fast.t + 0.07)
            tb = ref.tick(ref.t + 0.07)
            assert _record(ta) == _record(tb)


@needs_c
def test_the_c_step_equals_the_numba_step_on_a_long_random_run() -> None:
    rng = np.random.default_rng(8)
    n = 5000
    c = rng.normal(scale=1.5, size=(n, 4))
    c[rng.random(n) < 0.02, 1] = np.nan  # invalid samples: held
    t = np.cumsum(rng.choice([0.01, 0.02, 0.005], size=n))
    t[rng.random(n) < 0.01] = 0.0  # times that go back: held, the clock stays
    for limits in (PLAIN, RICH):
        for method in ("I", "II"):
            fast, ref = _pair(limits, method, on_invalid="hold")
            for k in range(n):
                ck = np.ascontiguousarray(c[k])
                assert _record(fast.step(float(t[k]), ck)) == _record(ref.step(float(t[k]), ck))
            assert fast.faults == ref.faults > 0
            assert _bits(fast._state.copy()) == _bits(ref._state.copy())


@needs_c
def test_the_c_step_makes_a_new_record_and_array_and_keeps_the_caller_s_command() -> None:
    block = VelocityScaler(PLAIN, "I")
    assert block._cstep is E.c_step()
    c = np.array([2.0, -0.3, 0.7, 0.1])
    c.flags.writeable = False  # read-only input is read, never written
    a, b = block.step(0.01, c), block.step(0.02, c)
    assert type(a) is ScalingStep
    assert a is not b
    assert a.nu_s is not b.nu_s
    assert a.nu_s.flags.owndata
    assert a.nu_s.flags.writeable
    assert not np.shares_memory(a.nu_s, block._ws)
    ref = VelocityScaler(PLAIN, "I")
    ref._cstep = None
    assert _record(a) == _record(ref.step(0.01, c))
    np.testing.assert_allclose(a.nu_s, [0.01, -0.0015, 0.0035, 0.0005], rtol=1e-12)  # along c (19)
    np.testing.assert_array_equal(c, [2.0, -0.3, 0.7, 0.1])
    assert (a.held, a.faults, a.timed_out) == (False, 0, False)


@needs_c
def test_the_extension_hands_back_what_it_does_not_take() -> None:
    block = VelocityScaler(PLAIN, "I")
    ws, c = block._ws, np.array([0.5, 0.1, 0.0, 0.0])
    state = ws.copy()
    for t, cmd in [
        (1, c),  # an int time
        (np.float32(1.0), c),
        (True, c),
        (0.01, c.astype(np.float32)),
        (0.01, c.tolist()),
        (0.01, np.repeat(c, 2)[::2]),  # strided
        (0.01, c.astype(">f8")),  # byte-swapped
        (0.01, np.insert(c, 1, [0.0, 0.0])),  # a 6-vector
        (0.01, c[:3].copy()),
        (0.01, c.reshape(2, 2)),
        (0.01, np.ma.masked_array(c)),  # a subclass
    ]:
        assert _cstep.step(ws, cmd, t, 0) is None, (t, cmd)
    np.testing.assert_array_equal(ws, state)  # nothing was changed
    st_, out, dt = _cstep.step(ws, np.array([np.nan, 0.0, 0.0, 0.0]), 0.01, 0)
    assert (st_, dt) == (E.axis_status(0, 0), 0.01)
    assert out.shape == (4,)
    with pytest.raises(TypeError, match="takes 4 arguments"):
        _cstep.step(ws, c, 0.01)
    with pytest.raises(TypeError, match="workspace"):
        _cstep.step(ws.astype(np.float32), c, 0.01, 0)
    with pytest.raises(TypeError, match="header"):
        _cstep.step(ws[:-1].copy(), c, 0.01, 0)


def test_without_the_extension_the_block_takes_the_numba_path(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """An install without a C compiler (the import fails) or ``VELSCALE_NO_C_STEP`` set: the Numba
    call path, with the same results."""
    monkeypatch.setattr(E, "_C_STEP", ...)
    monkeypatch.setitem(sys.modules, "velscale.scaling._cstep", None)  # ImportError on import
    no_ext = VelocityScaler(PLAIN, "I")
    assert no_ext._cstep is None
    monkeypatch.setattr(E, "_C_STEP", ...)
    monkeypatch.delitem(sys.modules, "velscale.scaling._cstep")
    monkeypatch.setenv(E.NO_C_STEP_ENV, "1")
    switched_off = VelocityScaler(PLAIN, "I")
    assert switched_off._cstep is None
    monkeypatch.setattr(E, "_C_STEP", ...)
    monkeypatch.delenv(E.NO_C_STEP_ENV)
    default = VelocityScaler(PLAIN, "I")
    assert (default._cstep is None) == (_cstep is None or E.fast_step() is None)
    c = np.array([2.0, -0.3, 0.7, 0.1])
    for k in range(1, 20):
        a = no_ext.step(0.01 * k, c * k / 10)
        b = default.step(0.01 * k, c * k / 10)
        assert _record(a) == _record(b)
        assert _record(switched_off.step(0.01 * k, c * k / 10)) == _record(a)
    with pytest.raises(ValidationError, match=r"nubar_c\[1\] = nan"):
        no_ext.step(1.0, np.array([0.0, np.nan, 0.0, 0.0]))


@pytest.mark.parametrize("copier", ["deepcopy", "pickle"])
def test_a_copied_block_keeps_its_state_in_its_workspace(copier: str) -> None:
    """The state is a view of the lean call's workspace; a copy must keep it one (a deep copy
    used to split them, so that `reset` no longer reached the step)."""
    import copy
    import pickle

    block = VelocityScaler(PLAIN, "I")
    block.step(0.5, np.array([2.0, 0.5, 0.0, 0.0]))
    twin = copy.deepcopy(block) if copier == "deepcopy" else pickle.loads(pickle.dumps(block))
    assert twin._state is not block._state
    if block._ws is not None:  # the lean call's workspace (none without the JIT)
        assert twin._ws is not block._ws
        assert np.shares_memory(twin._state, twin._ws)
    twin.reset(0.0)
    assert twin.step(0.1, np.array([2.0, 0.5, 0.0, 0.0])).dt == 0.1
    assert block.t == 0.5
    assert block.step(0.6, np.array([2.0, 0.5, 0.0, 0.0])).dt == pytest.approx(0.1)
    jerk = VelocityScaler(ScalingLimits(PLAIN.nu_max, PLAIN.a_max, j_max=10.0), "I-jerk")
    jerk.step(0.5, np.array([2.0, 0.5, 0.0, 0.0]))
    other = copy.deepcopy(jerk) if copier == "deepcopy" else pickle.loads(pickle.dumps(jerk))
    np.testing.assert_array_equal(other.rate_s, jerk.rate_s)


@needs_c
def test_bind_refuses_a_record_of_another_shape() -> None:
    from typing import NamedTuple

    class Short(NamedTuple):
        nu_s: object
        s_v: object

    with pytest.raises(TypeError, match="9 fields"):
        _cstep.bind(1, Short)
    with pytest.raises(TypeError, match="tuple subclass"):
        _cstep.bind(1, dict)
    assert type(VelocityScaler(PLAIN, "I").step(0.01, np.zeros(4))) is ScalingStep  # still bound
