"""Issue 12, "Nothing lost": output paths, interrupts, results folders, memory — one test per case.

Signals are sent to a real ``python -m velscale`` subprocess at a known moment: a test-only
``sitecustomize`` (written into the test's folder and put on PYTHONPATH) prints a marker on stderr
and blocks when the process imports a given module or opens a given file for writing; the test reads
the marker, sends the signal and waits with a timeout. Every subprocess runs in the test's folder
with TMPDIR (and matplotlib's cache) inside it.
"""

from __future__ import annotations

import json
import os
import queue
import signal
import stat
import subprocess
import sys
import threading
from pathlib import Path
from typing import Any

import pytest

from velscale.cli import main

LIMITS = ["--nu-max", "0.5", "--a-max", "1"]
LOG = "t,u,p,q,r\n0,0.1,0,0,0\n0.1,0.5,0,0,0\n0.2,0.9,0.1,0,0\n"
#: s, an upper bound for any wait here (a cold numba cache is slow)
TIMEOUT = float(os.environ.get("VELSCALE_TEST_TIMEOUT", "120"))
_SPAWNED: list[subprocess.Popen[str]] = []

_HOOK = """
import os, sys, time

_import = os.environ.get("VELSCALE_TEST_BLOCK_IMPORT")
_open = os.environ.get("VELSCALE_TEST_BLOCK_OPEN")
_done = []


def _block(what):
    _done.append(what)
    sys.stderr.write("velscale-test: blocked at " + what + "\\n")
    sys.stderr.flush()
    time.sleep(600)  # the test sends its signal now


class _Finder:
    def find_spec(self, name, path=None, target=None):
        if name == _import and not _done:
            _block("import " + name)
        return None


def _audit(event, args):
    if event == "open" and _open and not _done and args and isinstance(args[1], str) and "w" in args[1]:
        if os.path.basename(os.fspath(args[0])).startswith(_open):
            _block("open " + os.path.basename(os.fspath(args[0])))


if _import:
    sys.meta_path.insert(0, _Finder())
if _open:
    sys.addaudithook(_audit)
"""


@pytest.fixture(autouse=True)
def _no_process_left() -> Any:
    """Kill what a failed test left running (e.g. a ``loop`` of 600 s that never showed its marker)."""
    yield
    while _SPAWNED:
        proc = _SPAWNED.pop()
        if proc.poll() is None:
            proc.kill()
            proc.wait(timeout=TIMEOUT)


@pytest.fixture(scope="module")
def mpl_cache(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return tmp_path_factory.mktemp("mplconfig")


def _env(tmp_path: Path, mpl_cache: Path, **extra: str) -> dict[str, str]:
    hook = tmp_path / "_hook"
    hook.mkdir(exist_ok=True)
    (hook / "sitecustomize.py").write_text(_HOOK, encoding="utf-8")
    (tmp_path / "_tmp").mkdir(exist_ok=True)
    env = dict(os.environ)
    env.update(
        PYTHONPATH=os.pathsep.join([str(hook), *filter(None, [os.environ.get("PYTHONPATH")])]),
        TMPDIR=str(tmp_path / "_tmp"),
        MPLBACKEND="Agg",
        MPLCONFIGDIR=str(mpl_cache),
        **extra,
    )
    return env


def _spawn(tmp_path: Path, env: dict[str, str], *args: str, **kw: Any) -> subprocess.Popen[str]:
    proc = subprocess.Popen(
        [sys.executable, "-m", "velscale", *args],
        cwd=tmp_path,
        env=env,
        stdout=kw.pop("stdout", subprocess.PIPE),
        stderr=subprocess.PIPE,
        text=True,
        **kw,
    )
    _SPAWNED.append(proc)
    return proc


class _Lines:
    """The stderr lines of a process, read in a thread; `wait_for` blocks until a marker (bounded)."""

    def __init__(self, proc: subprocess.Popen[str]) -> None:
        self.q: queue.Queue[str | None] = queue.Queue()
        self.lines: list[str] = []
        assert proc.stderr is not None
        stream = proc.stderr

        def pump() -> None:
            for line in stream:
                self.q.put(line)
            self.q.put(None)

        self.thread = threading.Thread(target=pump, daemon=True)
        self.thread.start()

    def wait_for(self, marker: str) -> None:
        while True:
            try:
                line = self.q.get(timeout=TIMEOUT)
            except queue.Empty:
                pytest.fail(f"no {marker!r} on stderr within {TIMEOUT} s: {self.lines}")
            if line is None:
                pytest.fail(f"the process ended before {marker!r}: {''.join(self.lines)}")
            self.lines.append(line)
            if marker in line:
                return

    def rest(self) -> str:
        self.thread.join(timeout=TIMEOUT)
        while not self.q.empty():
            line = self.q.get()
            if line is not None:
                self.lines.append(line)
        return "".join(self.lines)


def _interrupt(
    proc: subprocess.Popen[str], lines: _Lines, marker: str, signum: int
) -> tuple[int, str, str]:
    lines.wait_for(marker)
    proc.send_signal(signum)
    return _finish(proc, lines)


def _finish(proc: subprocess.Popen[str], lines: _Lines) -> tuple[int, str, str]:
    """Wait for the process (bounded); its exit code, stdout and the whole stderr."""
    try:
        proc.wait(timeout=TIMEOUT)
    except subprocess.TimeoutExpired:
        proc.kill()
        raise
    out = proc.stdout.read() if proc.stdout is not None else ""  # small: read after the exit
    return proc.returncode, out, lines.rest()


def _main(args: list[str]) -> int:
    """`main` with argparse's own exits (usage errors) turned into the exit code."""
    try:
        return main(args)
    except SystemExit as exc:
        return int(exc.code or 0)


def _hidden(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.rglob(".*"))


def _log(tmp_path: Path) -> Path:
    src = tmp_path / "in.csv"
    src.write_text(LOG, encoding="utf-8")
    return src


# ---------------------------------------------------------------------------- 1. output paths
@pytest.mark.parametrize("alias", ["same", "symlink", "hardlink"])
def test_scale_output_same_file_as_input_is_refused(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch, alias: str
) -> None:
    """``scale in.csv -o in.csv`` exited 0 and replaced the log; also through a symlink/hard link."""
    monkeypatch.chdir(tmp_path)
    _log(tmp_path)
    out = {"same": "in.csv", "symlink": "link.csv", "hardlink": "hard.csv"}[alias]
    if alias == "symlink":
        os.symlink("in.csv", "link.csv")
    if alias == "hardlink":
        os.link("in.csv", "hard.csv")
    assert main(["scale", "in.csv", "-o", out, *LIMITS]) == 2
    err = capsys.readouterr().err
    assert f"output '{out}' is the same file as input 'in.csv'" in err
    assert len(err.strip().splitlines()) == 1
    assert (tmp_path / "in.csv").read_text(encoding="utf-8") == LOG


def test_scale_input_through_symlink_onto_itself_is_refused(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.chdir(tmp_path)
    _log(tmp_path)
    os.symlink("in.csv", "link.csv")
    assert main(["scale", "link.csv", "-o", "in.csv", *LIMITS]) == 2
    assert "'in.csv' is the same file as input 'link.csv'" in capsys.readouterr().err
    assert (tmp_path / "in.csv").read_text(encoding="utf-8") == LOG


def test_simulate_output_over_its_config_is_refused(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """An output inside --out DIR that is the run's own input (here its config) is refused too."""
    out = tmp_path / "o"
    out.mkdir()
    cfg = out / "cfg_I.json"  # a TOML file named like the summary the run will write
    text = 'base = "paper-simulation"\nname = "cfg"\nmethod = "I"\n[time]\nt_end = 6.0\n'
    cfg.write_text(text, encoding="utf-8")
    code = main(["simulate", "--config", str(cfg), "--out", str(out), "--no-plot", "--overwrite"])
    err = capsys.readouterr().err
    assert code == 2, err
    assert f"output '{out / 'cfg_I.json'}' is the same file as input '{cfg}'" in err
    assert cfg.read_text(encoding="utf-8") == text


def test_symlinked_output_is_written_through(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    monkeypatch.chdir(tmp_path)
    _log(tmp_path)
    (tmp_path / "keep").mkdir()
    os.symlink("keep/target.csv", "out.csv")
    assert main(["scale", "in.csv", "-o", "out.csv", *LIMITS]) == 0
    assert os.path.islink("out.csv")
    assert os.readlink("out.csv") == "keep/target.csv"
    assert (
        (tmp_path / "keep" / "target.csv").read_text(encoding="utf-8").startswith("t,u,p,q,r,s_v")
    )


def test_fifo_output_is_written_in_place(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    """The atomic rename put a regular file where a FIFO was."""
    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr("tempfile.tempdir", str(tmp_path))
    _log(tmp_path)
    os.mkfifo("out.fifo")
    reader = os.open("out.fifo", os.O_RDONLY | os.O_NONBLOCK)
    try:
        assert main(["scale", "in.csv", "-o", "out.fifo", *LIMITS]) == 0
        try:
            data = os.read(reader, 1 << 16)
        except BlockingIOError:
            data = b""
    finally:
        os.close(reader)
    assert stat.S_ISFIFO(os.lstat("out.fifo").st_mode)
    assert data.startswith(b"t,u,p,q,r,s_v,s_a,amp_mask,rate_mask\n0,0.1,")
    assert _hidden(tmp_path) == []


def test_dash_output_writes_stdout_and_messages_go_to_stderr(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    monkeypatch.chdir(tmp_path)
    _log(tmp_path)
    assert main(["scale", "in.csv", "-o", "-", *LIMITS, "--json"]) == 0
    cap = capsys.readouterr()
    assert cap.out.startswith("t,u,p,q,r,s_v,s_a,amp_mask,rate_mask\n0,0.1,")
    assert json.loads(cap.err)["rows"] == 3
    assert not (tmp_path / "-").exists()


@pytest.mark.parametrize("how", ["link-to-dev-stdout", "dev-stdout"])
def test_dev_stdout_output_prints_and_is_not_replaced(
    tmp_path: Path, mpl_cache: Path, how: str
) -> None:
    """``-o /dev/stdout`` printed nothing and the path became a file (a link to it, too)."""
    _log(tmp_path)
    target = "/dev/stdout"
    if how == "link-to-dev-stdout":
        os.symlink("/dev/stdout", tmp_path / "stdout-link")
        target = "stdout-link"
    proc = _spawn(tmp_path, _env(tmp_path, mpl_cache), "scale", "in.csv", "-o", target, *LIMITS)
    out, err = proc.communicate(timeout=TIMEOUT)
    assert proc.returncode == 0, err
    assert out.startswith("t,u,p,q,r,s_v,s_a,amp_mask,rate_mask\n")
    assert "wrote" in err
    assert "wrote" not in out
    if how == "link-to-dev-stdout":
        assert os.readlink(tmp_path / "stdout-link") == "/dev/stdout"
    assert _hidden(tmp_path) == []


def test_output_folder_error_names_the_users_path(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    """``-o odir`` said ``Is a directory: '…/.odir.jdc7ohw7' -> 'odir'``."""
    monkeypatch.chdir(tmp_path)
    _log(tmp_path)
    (tmp_path / "odir").mkdir()
    assert _main(["scale", "in.csv", "-o", "odir", *LIMITS]) == 2
    err = capsys.readouterr().err
    assert "'odir' is a folder" in err
    assert ".odir." not in err
    assert list((tmp_path / "odir").iterdir()) == []


def test_output_below_a_file_error_names_the_users_path(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    monkeypatch.chdir(tmp_path)
    _log(tmp_path)
    (tmp_path / "afile").write_text("x", encoding="utf-8")
    assert main(["scale", "in.csv", "-o", "afile/out.csv", *LIMITS]) == 2
    err = capsys.readouterr().err
    assert "'afile/out.csv'" in err
    assert "/." not in err


@pytest.mark.skipif(os.geteuid() == 0, reason="root ignores folder permissions")
def test_read_only_folder_error_names_the_users_path(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """A read-only folder gave ``Permission denied: …/.x.npz.xxxx``."""
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o500)
    try:
        assert main(["simulate", "--t-end", "6", "--no-plot", "--out", str(ro)]) == 1
    finally:
        ro.chmod(0o700)
    err = capsys.readouterr().err
    assert "Permission denied" in err
    assert "/.paper" not in err


# ---------------------------------------------------------------------------- 2. interrupts
@pytest.mark.parametrize(("signum", "code"), [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_interrupt_during_numba_import_exits_cleanly(
    tmp_path: Path, mpl_cache: Path, signum: int, code: int
) -> None:
    """Ctrl-C while numba imports printed a 40-70-line traceback and exited −2."""
    env = _env(tmp_path, mpl_cache, VELSCALE_TEST_BLOCK_IMPORT="numba")
    proc = _spawn(tmp_path, env, "simulate", "--t-end", "6", "--out", "o")
    rc, _out, err = _interrupt(proc, _Lines(proc), "blocked at import numba", signum)
    assert rc == code, err
    assert "Traceback" not in err
    last = err.strip().splitlines()[-1]
    name = signal.Signals(signum).name
    # numba is imported by the command (not while the parser is built): either prefix
    assert last.startswith(
        (f"velscale: interrupted by {name}", f"velscale simulate: interrupted by {name}")
    )
    assert "nothing written" in last
    assert not (tmp_path / "o").exists()


def test_sigterm_during_experiment_compare_leaves_no_temporaries(
    tmp_path: Path, mpl_cache: Path
) -> None:
    """SIGTERM left ``.experiment_I.png.xxxx.png`` behind and printed nothing."""
    env = _env(tmp_path, mpl_cache, VELSCALE_TEST_BLOCK_OPEN=".experiment_I.png.")
    proc = _spawn(tmp_path, env, "experiment", "--compare", "--t-end", "8", "--out", "exp")
    rc, _out, err = _interrupt(
        proc, _Lines(proc), "blocked at open .experiment_I.png.", signal.SIGTERM
    )
    assert rc == 143, err
    assert "Traceback" not in err
    exp = tmp_path / "exp"
    assert _hidden(exp) == []
    assert _hidden(tmp_path / "_tmp") == []
    manifest = json.loads((exp / "velscale-run.json").read_text(encoding="utf-8"))
    assert manifest["state"] == "interrupted"
    assert manifest["files"] == ["experiment_I.npz"]
    assert sorted(p.name for p in exp.iterdir()) == ["experiment_I.npz", "velscale-run.json"]
    last = err.strip().splitlines()[-1]
    assert last.startswith("velscale experiment: interrupted by SIGTERM; kept 1 file(s) in exp")
    assert "experiment_I.npz" in last


@pytest.mark.parametrize(("signum", "code"), [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_interrupted_loop_reports_the_statistics_so_far(
    tmp_path: Path, mpl_cache: Path, signum: int, code: int
) -> None:
    """Ctrl-C on ``loop`` discarded the measurements gathered so far."""
    proc = _spawn(tmp_path, _env(tmp_path, mpl_cache), "loop", "--rate", "100", "--duration",
                  "600", "--json")  # fmt: skip
    rc, out, err = _interrupt(proc, _Lines(proc), "running at 100 Hz", signum)
    assert rc == code, err
    assert "Traceback" not in err
    report = json.loads(out)
    assert report["interrupted"] is True
    assert report["steps"] >= 0
    assert report["duration_s"] == 600
    assert (
        err.strip()
        .splitlines()[-1]
        .startswith(
            f"velscale loop: interrupted by {signal.Signals(signum).name}; the report above covers"
        )
    )


@pytest.mark.parametrize(
    "args", [["scale", "in.csv", "-o", "out.csv", *LIMITS], ["scale", "in.csv", "-o", "-", *LIMITS]]
)
def test_closed_stdout_exits_quietly(tmp_path: Path, mpl_cache: Path, args: list[str]) -> None:
    """``velscale ... | head -0`` reported ``[Errno 32] Broken pipe`` with exit 1."""
    _log(tmp_path)
    r, w = os.pipe()
    os.close(r)  # the reader is gone before the first write (like head -0)
    try:
        proc = _spawn(tmp_path, _env(tmp_path, mpl_cache), *args, stdout=w)
    finally:
        os.close(w)
    _, err = proc.communicate(timeout=TIMEOUT)
    assert proc.returncode == 141
    assert err == ""
    if "out.csv" in args:  # the file was complete before the summary line failed
        assert (tmp_path / "out.csv").read_text(encoding="utf-8").startswith("t,u,p,q,r,s_v")
    else:
        assert not (tmp_path / "-").exists()
    assert _hidden(tmp_path / "_tmp") == []


# ---------------------------------------------------------------------------- 3. results folders
def test_two_concurrent_simulate_runs_into_one_folder(tmp_path: Path, mpl_cache: Path) -> None:
    """Two runs into one folder interleaved (a JSON of t_end 10 beside an NPZ of 20)."""
    env = _env(tmp_path, mpl_cache, VELSCALE_TEST_BLOCK_OPEN=".paper-simulation_I.npz.")
    first = _spawn(tmp_path, env, "simulate", "--t-end", "10", "--no-plot", "--out", "d")
    lines = _Lines(first)
    lines.wait_for("blocked at open .paper-simulation_I.npz.")  # it holds the folder, mid-write
    second = _spawn(tmp_path, _env(tmp_path, mpl_cache), "simulate", "--t-end", "20", "--no-plot",
                    "--out", "d")  # fmt: skip
    _, err2 = second.communicate(timeout=TIMEOUT)
    assert second.returncode == 1, err2
    assert "another velscale run is writing into this folder" in err2
    assert f"pid {first.pid}" in err2
    assert len(err2.strip().splitlines()) == 1
    first.send_signal(signal.SIGINT)
    assert _finish(first, lines)[0] == 130
    # neither run left a file: the first was stopped before its first file, the second refused
    assert not (tmp_path / "d").exists()


def test_rerun_into_a_folder_of_another_run_is_refused_without_overwrite(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "d"
    assert main(["simulate", "--t-end", "6", "--no-plot", "--out", str(out)]) == 0
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    capsys.readouterr()
    assert main(["simulate", "--t-end", "7", "--no-plot", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "holds the outputs of another run" in err
    assert "--overwrite" in err
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before


def test_overwrite_removes_exactly_the_files_the_manifest_lists(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "d"
    assert main(["simulate", "--t-end", "6", "--no-plot", "--out", str(out)]) == 0
    (out / "notes.txt").write_text("the user's notes", encoding="utf-8")
    assert main(["simulate", "--method", "II", "--t-end", "6", "--no-plot", "--out", str(out),
                 "--overwrite"]) == 0  # fmt: skip
    names = sorted(p.name for p in out.iterdir())
    assert names == ["notes.txt", "paper-simulation_II.json", "paper-simulation_II.npz",
                     "velscale-run.json"]  # fmt: skip
    manifest = json.loads((out / "velscale-run.json").read_text(encoding="utf-8"))
    assert manifest["state"] == "complete"
    assert manifest["files"] == ["paper-simulation_II.npz", "paper-simulation_II.json"]
    assert manifest["command"][:2] == ["velscale", "simulate"]
    assert "--overwrite" in manifest["command"]
    assert manifest["started"] <= manifest["ended"]


def test_existing_file_in_a_folder_without_manifest_is_not_replaced(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "d"
    out.mkdir()
    (out / "paper-simulation_I.json").write_text("mine", encoding="utf-8")
    assert main(["simulate", "--t-end", "6", "--no-plot", "--out", str(out)]) == 2
    assert "exists and was not written by this run" in capsys.readouterr().err
    assert (out / "paper-simulation_I.json").read_text(encoding="utf-8") == "mine"
    assert json.loads((out / "velscale-run.json").read_text(encoding="utf-8"))["state"] == "failed"


def test_interrupted_rerun_marks_the_folder_and_loading_warns(
    tmp_path: Path, mpl_cache: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """An interrupted re-run left seed-0 and seed-7 outputs side by side, nothing marked."""
    from velscale.io import IncompleteRunWarning
    from velscale.sim import SimResult

    exp = tmp_path / "exp"
    assert main(["experiment", "--t-end", "8", "--seed", "0", "--out", str(exp)]) == 0
    env = _env(tmp_path, mpl_cache, VELSCALE_TEST_BLOCK_OPEN=".experiment_I.png.")
    proc = _spawn(tmp_path, env, "experiment", "--t-end", "8", "--seed", "7", "--out", "exp",
                  "--overwrite")  # fmt: skip
    rc, _, err = _interrupt(
        proc, _Lines(proc), "blocked at open .experiment_I.png.", signal.SIGTERM
    )
    assert rc == 143, err
    # the seed-0 files are gone (removed before the first write): no mix of two runs
    assert sorted(p.name for p in exp.iterdir()) == ["experiment_I.npz", "velscale-run.json"]
    manifest = json.loads((exp / "velscale-run.json").read_text(encoding="utf-8"))
    assert manifest["state"] == "interrupted"
    assert "7" in manifest["command"]
    with pytest.warns(IncompleteRunWarning, match="interrupted"):
        r = SimResult.load(exp / "experiment_I.npz")
    assert r.scenario.seed == 7


# ---------------------------------------------------------------------------- 4. memory
def test_memory_guard_refuses_a_run_larger_than_available(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    """The sample-count guard accepted a run needing ≈26 GB on a 23 GB machine."""
    monkeypatch.setenv("VELSCALE_MEMORY_AVAILABLE", "10e6")  # 10 MB; the run needs ≈100 MB
    out = tmp_path / "o"
    assert main(["simulate", "--t-end", "1562", "--no-plot", "--out", str(out)]) == 1
    err = capsys.readouterr().err
    assert "needs about 100 MB of memory but only 10 MB is available" in err
    assert len(err.strip().splitlines()) == 1
    assert not out.exists()


def test_memory_guard_uses_the_memory_the_os_reports(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    """The issue's case: a run of 1.2 × MemAvailable (≈26 GB on a 23 GB machine), refused at once."""
    from velscale import _memory
    from velscale.sim.scenario import BYTES_PER_SAMPLE, MAX_SAMPLES

    monkeypatch.delenv("VELSCALE_MEMORY_AVAILABLE", raising=False)
    avail = _memory.available_bytes()
    if avail is None:
        pytest.skip("the OS does not report the memory available")
    n = int(1.2 * avail / BYTES_PER_SAMPLE)
    if n > MAX_SAMPLES:
        pytest.skip("this machine has more memory than the sample-count guard allows a run")
    t_end = n * 0.01  # paper-simulation: dt = 0.01 s
    assert (
        main(["simulate", "--t-end", f"{t_end:.2f}", "--no-plot", "--out", str(tmp_path / "o")])
        == 1
    )
    err = capsys.readouterr().err
    assert "GB of memory but only" in err
    assert "memory available on this machine" in err


def test_table3_memory_is_checked_before_allocating(
    capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    # 4 variants (I, II, I-blocks, II-qp) x 10^6 iterations x ~100 B
    monkeypatch.setenv("VELSCALE_MEMORY_AVAILABLE", "1e6")
    assert main(["table3", "--iterations", "1000000"]) == 1
    assert "needs about 400 MB of memory but only 1 MB is available" in capsys.readouterr().err


def test_cli_entry_imports_nothing_heavy_before_the_signal_handlers(tmp_path: Path) -> None:
    """The window before `main` installs its handlers holds only light imports (no numpy, numba)."""
    code = "import sys, velscale.cli; print(sorted({'numpy', 'numba', 'matplotlib'} & set(sys.modules)))"
    out = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, capture_output=True, text=True,
                         timeout=TIMEOUT, check=True).stdout  # fmt: skip
    assert out.strip() == "[]"


def test_cli_simulation_runs_in_chunks_so_that_signals_act_between_them(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """Without a terminal the whole horizon ran in one compiled call: a signal waited for its end."""
    import velscale.sim
    from velscale.cli import simulation_cmds
    from velscale.sim import paper_simulation

    seen: list[object] = []
    real = velscale.sim.simulate

    def spy(scenario: Any, progress: Any = None) -> Any:
        seen.append(progress)
        return real(scenario, progress=progress)

    monkeypatch.setattr(velscale.sim, "simulate", spy)
    result, _ = simulation_cmds._run(paper_simulation().replace(t_end=6.0), "test")
    assert len(seen) == 1
    assert seen[0] is not None  # chunked: the loop returns to Python about every 1 s
    import numpy as np

    one_call = real(paper_simulation().replace(t_end=6.0))
    assert np.array_equal(result.eta, one_call.eta)  # the same result bit for bit
