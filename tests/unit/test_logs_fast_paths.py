"""The fast paths of ``velscale scale`` against their plain formulations: the report's compiled
kernels against numpy (same numbers, bit for bit), the background helpers (errors handed on, state
restored)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from velscale.logs import _preload
from velscale.logs.whatif import _counts, _longest_run, rate_use


def _reference_counts(v, x0, dt, lim, tol):  # type: ignore[no-untyped-def]
    """The report's per-axis figures written with numpy (the formulation before the kernel)."""
    vmax, vmin, a, d = lim
    slack = tol * 1e-9 * max(vmax, -vmin)
    stepped = np.isfinite(dt)
    use, braking = rate_use(v, x0, dt, a, d)
    over = use > 1.0 + tol * 1e-9
    prev = np.concatenate([[x0], v[:-1]])
    with np.errstate(invalid="ignore"):
        rates = np.abs(v - prev) / dt
    return (
        int(np.count_nonzero(v > vmax + slack)),
        int(np.count_nonzero(v < vmin - slack)),
        int(np.count_nonzero(over[stepped])),
        int(np.count_nonzero((over & braking)[stepped])),
        float(np.abs(v).max()),
        float(rates[stepped].max()) if stepped.any() else 0.0,
    )


@settings(max_examples=200, deadline=None, derandomize=True)
@given(
    st.integers(1, 80),
    st.integers(0, 2**32 - 1),
    st.sampled_from([0.0, 1.0]),
    st.sampled_from(["C", "F"]),
)
def test_axis_counts_equal_the_numpy_formulation(n: int, seed: int, tol: float, order: str) -> None:
    rng = np.random.default_rng(seed)
    v2 = np.asarray(rng.normal(scale=2.0, size=(n, 3)), order=order)
    v2[rng.random((n, 3)) < 0.2] = 0.0  # zeros: steps to, from and through zero
    v = v2[:, 1]
    dt = rng.choice([np.nan, 0.01, 0.02, 1e-4], size=n)
    lim = (1.0, -float(rng.choice([0.5, 1.0])), 2.0, float(rng.choice([2.0, 3.0])))
    x0 = float(rng.choice([0.0, -0.7, 0.4]))
    assert tuple(_counts(v, x0, dt, lim, tol)) == _reference_counts(v, x0, dt, lim, tol)


def _reference_longest(flags: np.ndarray, weights: np.ndarray) -> tuple[float, int]:
    if not flags.any():
        return 0.0, -1
    c = np.concatenate([[0.0], np.cumsum(np.where(flags, weights, 0.0))])
    edges = np.diff(np.concatenate([[0], flags.astype(np.int8), [0]]))
    begin, end = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)
    lengths = c[end] - c[begin]
    j = int(np.argmax(lengths))
    return float(lengths[j]), int(begin[j])


@settings(max_examples=200, deadline=None, derandomize=True)
@given(st.integers(1, 120), st.integers(0, 2**32 - 1))
def test_longest_run_equals_the_cumsum_formulation(n: int, seed: int) -> None:
    rng = np.random.default_rng(seed)
    flags = rng.random(n) < rng.choice([0.0, 0.3, 0.8, 1.0])
    weights = rng.choice([0.0, 0.01, 0.013, 0.7], size=n)
    assert _longest_run(flags, weights) == _reference_longest(flags, weights)


def test_background_hands_on_the_value_and_the_error() -> None:
    assert _preload.Background(sum, [1, 2, 3]).result() == 6
    failing = _preload.Background(int, "not a number")
    failing.wait()  # waiting does not raise
    with pytest.raises(ValueError, match="not a number"):
        failing.result()


def test_preload_never_raises_on_a_bad_method() -> None:
    _preload.start("no such law").join()  # the real call names the problem


def test_preload_for_a_python_reader_runs_at_join_in_the_callers_thread() -> None:
    preload = _preload.start("I", "ulog")
    assert preload._thread is None  # nothing started while the ULog is parsed
    preload.join()
    preload.join()  # a second join is a no-op
    background = _preload.start("I", "csv")
    assert background._thread is not None
    background.join()


def test_building_the_cli_parser_imports_no_numba_scipy_or_matplotlib() -> None:
    """Every command builds the whole parser first: a heavy import there (the slow-zone option's
    default once imported `velscale.sim`, hence Numba and SciPy) delays ``velscale scale``'s
    background load of the block and every ``--help``."""
    import subprocess
    import sys

    code = (
        "import sys; from velscale.cli import build_parser; build_parser(); "
        "print(sorted({'numba', 'scipy', 'matplotlib', 'velscale.sim'} & set(sys.modules)))"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, timeout=60, check=True
    )
    assert out.stdout.strip() == "[]"


def test_the_scale_command_loads_its_kernels_without_numbas_compiler_scipy_or_cffi(
    tmp_path: Path,
) -> None:
    """With the kernels in Numba's cache, a fresh ``velscale scale`` loads them without Numba's
    compiler registries (`velscale._jit.cached_code_only`: no ``numba.np.arraymath``) and without
    SciPy or cffi (`_preload.UNUSED_BY_KERNELS`), writes the same bytes as a run in this process
    (whose Numba loaded everything), and SciPy and cffi import normally afterwards."""
    import subprocess
    import sys

    from velscale.cli import main

    log = tmp_path / "log.csv"
    log.write_text("t,u,p,q,r\n0.01,0,0,0,0\n0.02,1,1,1,1\n0.03,2,-2,0,1\n", encoding="utf-8")
    here, there = tmp_path / "here.csv", tmp_path / "there.csv"
    argv = ["scale", str(log), "--nu-max", "1", "--a-max", "2", "--group", "u,p:1.2:3"]
    assert main([*argv, "-o", str(here)]) == 0  # the kernels are in the cache from here on
    code = (
        "import sys; from velscale.cli import main; "
        f"code = main({[*argv, '-o', str(there)]!r}); "
        "loaded = sorted({'scipy', 'cffi', 'numba.np.arraymath'} & set(sys.modules)); "
        "import scipy.linalg, cffi; "
        "print(code, loaded)"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, timeout=120, check=True
    )
    assert out.stdout.strip().splitlines()[-1] == "0 []"
    assert there.read_bytes() == here.read_bytes()


@pytest.mark.parametrize("entry", [True, False])
def test_only_a_cli_process_freezes_the_gc_for_its_exit(entry: bool, tmp_path: Path) -> None:
    """`velscale.cli.main` without argv (the console script, ``python -m velscale``) moves the
    objects into the GC's permanent generation when it ends (the shutdown then skips Numba's
    object graph); called with argv (a program, a test) it leaves the GC alone."""
    import subprocess
    import sys

    log = tmp_path / "log.csv"
    log.write_text("t,u,p,q,r\n0.01,0,0,0,0\n0.02,1,1,1,1\n", encoding="utf-8")
    argv = ["scale", str(log), "--nu-max", "1", "--a-max", "2", "-o", str(tmp_path / "o.csv")]
    call = "main()" if entry else f"main({argv!r})"
    code = (
        f"import gc, sys; sys.argv = ['velscale', *{argv!r}]; from velscale.cli import main; "
        f"code = {call}; print(code, gc.get_freeze_count() > 0)"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, timeout=120, check=True
    )
    assert out.stdout.strip().splitlines()[-1] == f"0 {entry}"
    assert (tmp_path / "o.csv").read_text(encoding="utf-8").startswith("t,u,p,q,r,s_v,")


def test_the_warm_up_at_join_hides_them_too_and_restores_sys_meta_path() -> None:
    """The ULog and MAVLink readers' warm-up runs at `Preload.join`, in the caller's thread."""
    import subprocess
    import sys

    code = (
        "import sys; before = list(sys.meta_path); from velscale.logs import _preload; "
        "pre = _preload.start('II', 'ulog'); pre.join(); from numba.core.caching import Cache; "
        "light = Cache.load_overload.__qualname__; pre.close(); "
        "print(sorted({'scipy', 'cffi'} & set(sys.modules)), sys.meta_path == before, "
        "'velscale.scaling' in sys.modules, light.startswith('cached_code_only'), "
        "Cache.load_overload.__qualname__ == 'Cache.load_overload')"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, timeout=120, check=True
    )
    assert out.stdout.strip().splitlines()[-1] == "[] True True True True"


def test_the_hidden_packages_fail_to_import_only_while_hidden() -> None:
    import importlib
    import sys

    finder = _preload._Unused(["velscale_no_such_package_either", "json"])
    sys.meta_path.insert(0, finder)
    try:
        with pytest.raises(ModuleNotFoundError, match="velscale loads its compiled kernels"):
            importlib.import_module("json.nothing_here")
        importlib.import_module("csv")  # another name: found as usual
    finally:
        _preload._show(finder)
    assert finder not in sys.meta_path
    _preload._show(finder)  # removing it twice is a no-op
    assert importlib.import_module("json.decoder").__name__ == "json.decoder"


def test_an_interrupted_join_still_shows_the_hidden_packages_and_restores_the_interval(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    import sys

    def hide() -> _preload._Unused:
        finder = _preload._Unused(["velscale_no_such_package"])
        sys.meta_path.insert(0, finder)
        return finder

    def interrupted(self: _preload.Preload) -> None:
        raise KeyboardInterrupt

    monkeypatch.setattr(_preload, "_hide_unused", hide)
    monkeypatch.setattr(_preload.Preload, "_run", interrupted)
    before = sys.getswitchinterval()
    pre = _preload.Preload("I", background=False)
    with pytest.raises(KeyboardInterrupt):
        pre.join()
    assert not any(isinstance(f, _preload._Unused) for f in sys.meta_path)
    assert sys.getswitchinterval() == before


def test_nothing_is_hidden_once_numba_started_its_code_generator() -> None:
    import sys

    import numba.np.arraymath  # noqa: F401  (this test process: Numba is up)

    before = list(sys.meta_path)
    pre = _preload.Preload("I", background=True)
    pre.join()
    assert sys.meta_path == before


def test_the_slow_zone_help_states_the_resume_bound_it_uses() -> None:
    from velscale.cli import _slow_zone
    from velscale.sim.slow_zone import RESUME_BOUND

    assert float(_slow_zone._RESUME_BOUND_HELP) == RESUME_BOUND


def _table(n: int):  # type: ignore[no-untyped-def]
    import pyarrow as pa

    rng = np.random.default_rng(3)
    x = rng.normal(size=n) * 10.0 ** rng.integers(-300, 300, n)
    x[:3] = [0.0, -0.0, 5e-324]
    return pa.table(
        {
            "t": np.cumsum(rng.uniform(0.001, 0.02, n)),
            "x": x,
            "mask": rng.integers(0, 256, n).astype(np.uint8),
        }
    )


@pytest.mark.parametrize("rows", [1, 7, 64, 1000])
def test_the_csv_written_in_blocks_is_the_one_pass_text(
    rows: int, monkeypatch: pytest.MonkeyPatch
) -> None:
    import io

    import pyarrow.csv as pcsv

    from velscale.logs import output

    monkeypatch.setattr(output, "CSV_ROWS", rows)
    monkeypatch.setattr(output, "CSV_AHEAD", 2)
    table = _table(300)
    one = io.BytesIO()
    pcsv.write_csv(table, one, pcsv.WriteOptions(include_header=False, quoting_style="needed"))
    blocks = io.BytesIO()
    output._write_csv_rows(blocks, table)
    assert blocks.getvalue() == one.getvalue()


def test_a_failing_csv_write_stops_the_formatting_and_raises(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    from velscale.logs import output

    monkeypatch.setattr(output, "CSV_ROWS", 10)

    class Full:
        calls = 0

        def write(self, data: bytes) -> int:
            self.calls += 1
            if self.calls == 3:
                raise OSError(28, "No space left on device")
            return len(data)

    sink = Full()
    with pytest.raises(OSError, match="No space left"):
        output._write_csv_rows(sink, _table(1000))  # type: ignore[arg-type]
    assert sink.calls == 3


def test_a_csv_block_wider_than_its_buffer_is_formatted_again(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    import io

    import pyarrow as pa
    import pyarrow.csv as pcsv

    from velscale.logs import output

    monkeypatch.setattr(output, "CSV_ROWS", 16)
    monkeypatch.setattr(output, "_text_width", lambda pa, dtype: 1)  # buffers far too small
    table = _table(100).append_column("name", pa.array([f"row {k}" for k in range(100)]))
    one = io.BytesIO()
    pcsv.write_csv(table, one, pcsv.WriteOptions(include_header=False, quoting_style="needed"))
    blocks = io.BytesIO()
    output._write_csv_rows(blocks, table)
    assert blocks.getvalue() == one.getvalue()


def test_the_background_warm_up_shortens_the_switch_interval_until_join() -> None:
    import sys

    before = sys.getswitchinterval()
    pre = _preload.Preload("I", background=True)
    assert sys.getswitchinterval() == min(before, _preload.SWITCH_INTERVAL)
    pre.join()
    assert sys.getswitchinterval() == before
    pre.join()  # a second join changes nothing
    assert sys.getswitchinterval() == before
    _preload.Preload("I", background=False).join()
    assert sys.getswitchinterval() == before


@pytest.mark.parametrize(
    ("environ", "modules", "made"),
    [
        ({}, {}, True),
        ({"OPENBLAS_NUM_THREADS": "4"}, {}, False),  # the user's choice stands
        ({"OMP_NUM_THREADS": "2"}, {}, False),
        ({}, {"numpy": object()}, False),  # too late: OpenBLAS read its settings at import
    ],
)
def test_the_cli_runs_blas_on_one_thread_unless_told_otherwise(
    environ: dict[str, str], modules: dict[str, object], made: bool
) -> None:
    from velscale.cli import single_thread_blas

    before = dict(environ)
    assert single_thread_blas(environ, modules) is made
    assert environ == ({**before, "OPENBLAS_NUM_THREADS": "1"} if made else before)


def test_the_console_script_sets_one_blas_thread_before_numpy_and_a_call_with_argv_does_not(
    tmp_path: Path,
) -> None:
    import os
    import subprocess
    import sys

    log = tmp_path / "log.csv"
    log.write_text("t,u,p,q,r\n0.01,0,0,0,0\n0.02,1,1,1,1\n", encoding="utf-8")
    argv = ["scale", str(log), "--nu-max", "1", "--a-max", "2", "-o", str(tmp_path / "o.csv")]
    env = {
        k: v for k, v in os.environ.items() if k not in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS")
    }
    for call, expected in (("main()", "0 1"), (f"main({argv!r})", "0 None")):
        code = (
            f"import os, sys; sys.argv = ['velscale', *{argv!r}]; from velscale.cli import main; "
            f"code = {call}; print(code, os.environ.get('OPENBLAS_NUM_THREADS'))"
        )
        out = subprocess.run(
            [sys.executable, "-c", code],
            capture_output=True,
            text=True,
            timeout=120,
            check=True,
            env=env,
        )
        assert out.stdout.strip().splitlines()[-1] == expected


@pytest.mark.parametrize("enabled", [True, False])
def test_the_gc_pause_restores_the_collectors_state(enabled: bool) -> None:
    import gc

    (gc.enable if enabled else gc.disable)()
    try:
        with _preload.gc_paused():
            assert not gc.isenabled()
        assert gc.isenabled() is enabled
        with pytest.raises(ValueError, match="x"), _preload.gc_paused():
            raise ValueError("x")
        assert gc.isenabled() is enabled
    finally:
        gc.enable()
