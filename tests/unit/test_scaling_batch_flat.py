"""The flat, vectorised batch of methods I and II (`velscale.scaling._flat.law_batch_flat`).

It restates the row kernels for the common batch (the paper's limits, one dt, C-contiguous rows), so
it must equal the row loop of `_entries.law_batch` bit for bit, for any finite input (the rare branch
included), and name the same first bad row.
"""

from __future__ import annotations

import numpy as np
import pytest

from velscale.errors import ValidationError
from velscale.scaling import ScalingLimits, scale_method_one, scale_method_two
from velscale.scaling import _entries as E
from velscale.scaling import _kernels as K
from velscale.scaling import laws as L
from velscale.scaling._flat import law_batch_flat
from velscale.scaling.registry import get_law

LIM = ScalingLimits(nu_max=[1.0, 0.5, 0.5, 0.5], a_max=[1.0, 2.0, 2.0, 2.0])
LAWS = {"I": scale_method_one, "II": scale_method_two}


def _inputs(n: int, seed: int, lim: ScalingLimits) -> tuple[np.ndarray, np.ndarray]:
    """Commands and previous outputs with magnitudes from 1e-320 to 1e308 (rare branch rows too)."""
    rng = np.random.default_rng(seed)
    c = rng.normal(scale=1.2, size=(n, 4)) * np.minimum(lim.nu_max, 1.0)
    prev = rng.uniform(-1.0, 1.0, size=(n, 4)) * lim.nu_max
    c[: n // 4] *= 10.0 ** rng.integers(-320, 308, size=(n // 4, 1))
    c = np.clip(c, -1.7e308, 1.7e308)  # finite
    c[n // 4 : n // 4 + 5] = np.sign(c[n // 4 : n // 4 + 5]) * 1.7e308
    prev[n // 2 : n // 2 + 10] = 0.0
    return c, prev


def _both(name: str, c, prev, lim, dt, checks=K.MEMORY):  # type: ignore[no-untyped-def]
    """(flat result, row-loop result) as tuples of arrays, and their (k, status)."""
    code = get_law(name).code
    n = c.shape[0]

    def bufs():  # type: ignore[no-untyped-def]
        return np.empty((n, 4)), E.RowDiagnostics(
            np.empty(n), np.empty(n), np.empty(n, np.uint8), np.empty(n, np.uint8)
        )

    out_f, diag_f = bufs()
    ks_f = law_batch_flat(code, checks, c.reshape(-1), prev.reshape(-1), lim.kernel, dt,
                          out_f.reshape(-1), diag_f)  # fmt: skip
    out_r, diag_r = bufs()
    ks_r = E.law_batch(code, checks, c, prev, lim.kernel, np.full(n, dt), out_r, diag_r)
    return (out_f, *diag_f), ks_f, (out_r, *diag_r), ks_r


@pytest.mark.parametrize("name", sorted(LAWS))
@pytest.mark.parametrize("dt", [0.01, 1e-300, 3.7, 1e300])
def test_flat_batch_equals_the_row_loop_bit_for_bit(name: str, dt: float) -> None:
    for lim in (LIM, ScalingLimits(1e308, [1.0, 1e300, 1e-3, 1.0])):
        c, prev = _inputs(4000, 7, lim)
        flat, ks_f, rows, ks_r = _both(name, c, prev, lim, dt)
        assert ks_f == ks_r == (-1, 0)
        for a, b in zip(flat, rows, strict=True):
            np.testing.assert_array_equal(a, b)
        assert (flat[1] != 1.0).any()  # some rows were scaled


@pytest.mark.parametrize("name", sorted(LAWS))
def test_flat_batch_ramps_from_outside_the_box_like_the_row_loop(name: str) -> None:
    c, prev = _inputs(1000, 3, LIM)
    prev = prev * 3.0  # outside D_ν: accepted with PREV_DT (ramp)
    flat, ks_f, rows, ks_r = _both(name, c, prev, LIM, 0.01, checks=K.PREV_DT)
    assert ks_f == ks_r == (-1, 0)
    for a, b in zip(flat, rows, strict=True):
        np.testing.assert_array_equal(a, b)


@pytest.mark.parametrize("name", sorted(LAWS))
def test_flat_batch_names_the_first_bad_row_as_the_row_loop(name: str) -> None:
    c, prev = _inputs(500, 5, LIM)
    c[300, 2] = np.nan
    prev[120, 1] = 0.75  # outside the box: the first bad row
    _, ks_f, _, ks_r = _both(name, c, prev, LIM, 0.01)
    assert ks_f == ks_r
    assert ks_f[0] == 120
    for dt in (0.0, -1.0, np.inf, np.nan, 1e-310):
        _, ks_f, _, ks_r = _both(name, c[:100], prev[:100], LIM, dt)
        assert ks_f == ks_r == (0, K.BAD_DT)


@pytest.mark.parametrize("name", sorted(LAWS))
def test_the_public_batch_takes_the_flat_loop_only_where_it_applies(name: str) -> None:
    c, prev = _inputs(50, 1, LIM)
    law = LAWS[name]
    b = L.prepare(get_law(name), c, prev, LIM, 0.01)
    _, cf, pf, _ = b.flat()
    assert L._flat_batch(b, LIM.kernel, cf, pf)
    b = L.prepare(get_law(name), c, prev, LIM, np.full(50, 0.01))  # one dt per row
    assert not L._flat_batch(b, LIM.kernel, *b.flat()[1:3])
    b = L.prepare(get_law(name), c, prev[0], LIM, 0.01)  # a shared, broadcast previous output
    assert not L._flat_batch(b, LIM.kernel, *b.flat()[1:3])
    rich = ScalingLimits(LIM.nu_max, LIM.a_max, nu_min=-0.5 * LIM.nu_max)
    b = L.prepare(get_law(name), c, prev * 0.5, rich, 0.01)
    assert not L._flat_batch(b, rich.kernel, *b.flat()[1:3])
    # whichever loop runs, the public result is that of the rows
    for dt in (0.01, np.full(50, 0.01)):
        got = law(c, prev, LIM, dt)
        for k in range(50):
            row = law(c[k], prev[k], LIM, 0.01)
            np.testing.assert_array_equal(got.nu_s[k], row.nu_s)
            assert (got.s_v[k], got.s_a[k]) == (row.s_v, row.s_a)
    bad = c.copy()
    bad[7, 3] = np.inf
    with pytest.raises(ValidationError, match=r"nubar_c\[7, 3\]"):
        law(bad, prev, LIM, 0.01)
