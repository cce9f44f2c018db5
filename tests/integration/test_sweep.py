"""Sweeps end to end: rows = independent `simulate()` calls, executors agree, resume after kill -9,
the store refuses another spec, an unreachable scheduler is a clean error, the report's numbers.

Short horizons (t_end of a few seconds) keep every test small; the Dask test starts a LocalCluster with
2 workers on 127.0.0.1 only.
"""

from __future__ import annotations

import dataclasses
import json
import os
import signal
import socket
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

pa = pytest.importorskip("pyarrow")
pc = pytest.importorskip("pyarrow.compute")

from velscale.cli import main  # noqa: E402
from velscale.scaling import ScalingLimits  # noqa: E402
from velscale.sim import paper_simulation, simulate  # noqa: E402
from velscale.sweep import Store, load_spec, parse_spec, run_sweep  # noqa: E402
from velscale.sweep.report import QUANTILES  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]

SPEC = """\
name = "small"
methods = ["I", "II", "saturation"]
windows = [[1.0, 3.0], [2.0, 3.0]]
samples = 2
seed = 3
task_size = 4

[scenario]
base = "paper-simulation"
controller = {{ t_start = 1.0 }}
time = {{ t_end = {t_end} }}

[[vary]]
path = "eta0[0]"
values = [-6.0, -3.0]

[[vary]]
path = "adr_gains.omega_o"
dist = "uniform"
low = 20.0
high = 34.0

[[vary]]
path = "limits.a_max[1]"
dist = "log-uniform"
low = 0.5
high = 2.0
"""


def write_spec(path: Path, t_end: float = 3.0, text: str = SPEC) -> Path:
    path.write_text(text.format(t_end=t_end))
    return path


def rows_without_wall(table):
    """The rows without the wall and CPU times, NaN as None (so that equal rows compare equal)."""
    cols = [c for c in table.column_names if c not in ("wall_s", "cpu_s")]
    rows = table.select(cols).sort_by("run_id").to_pylist()
    return [
        {k: (None if isinstance(v, float) and v != v else v) for k, v in r.items()} for r in rows
    ]


def test_rows_equal_independent_simulate_calls(tmp_path):
    spec = load_spec(write_spec(tmp_path / "s.toml"))
    summary = run_sweep(spec, tmp_path / "store", workers=1)
    assert summary.n_done == 12
    assert summary.status_counts == {"ok": 12}
    rows = Store(tmp_path / "store").read().to_pylist()
    assert len(rows) == 12
    assert len({r["run_id"] for r in rows}) == 12
    for row in rows[::3]:  # the scenario rebuilt through the Python API, not the TOML form
        base = paper_simulation(row["method"], t_start=1.0, t_end=3.0)
        eta0 = np.array(base.eta0)
        eta0[0] = row["eta0[0]"]
        a_max = np.array(base.limits.a_max)
        a_max[1] = row["limits.a_max[1]"]
        sc = base.replace(
            eta0=eta0,
            adr_gains=dataclasses.replace(base.adr_gains, omega_o=row["adr_gains.omega_o"]),
            limits=ScalingLimits(nu_max=base.limits.nu_max, a_max=a_max),
        )
        res = simulate(sc)
        for lo, hi in ((1.0, 3.0), (2.0, 3.0)):
            m = res.metrics(lo, hi)
            lab = f"{lo:g}_{hi:g}"
            assert row[f"J_p_{lab}"] == pytest.approx(m.J_p, rel=1e-9, abs=1e-12)
            assert row[f"J_o_{lab}"] == pytest.approx(m.J_o, rel=1e-9, abs=1e-12)
            assert row[f"J_tau_{lab}"] == pytest.approx(m.J_tau, rel=1e-9, abs=1e-12)
        assert row["tau_peak"] == pytest.approx(res.tau_peak, rel=1e-9)
        act = res.t >= sc.t_start
        assert row["amp_ratio"] == pytest.approx(
            float((np.abs(res.nubar_s[act]) / sc.limits.nu_max).max()), rel=1e-9
        )
        e_p, _ = res.errors()
        assert row["e_p_final"] == pytest.approx(float(np.linalg.norm(e_p[-1])), rel=1e-9)
        if row["method"] != "saturation":  # the rate limit (eq. 12) holds for I and II
            assert row["rate_ratio"] <= 1.0 + 1e-9
        else:
            assert row["rate_ratio"] > 1.0


def test_process_pool_gives_the_same_store_as_in_process(tmp_path):
    spec = load_spec(write_spec(tmp_path / "s.toml"))
    run_sweep(spec, tmp_path / "a", workers=1)
    s = run_sweep(spec, tmp_path / "b", workers=2, task_size=2)
    assert s.executor == "process-pool"
    assert s.n_workers == 2
    a, b = Store(tmp_path / "a").read(), Store(tmp_path / "b").read()
    assert rows_without_wall(a) == rows_without_wall(b)


@pytest.mark.parametrize("method", ["fork", "forkserver"])
def test_pool_start_methods_give_the_rows_of_in_process(tmp_path, method):
    import multiprocessing

    from velscale.sweep import make_tasks
    from velscale.sweep.executors import InProcess, ProcessPool

    if method not in multiprocessing.get_all_start_methods():
        pytest.skip(f"no {method} start method here")
    spec = load_spec(write_spec(tmp_path / "s.toml"))
    tasks = make_tasks(spec, spec.runs(), task_size=2, n_workers=2)
    rows: dict[str, list] = {"in": [], "pool": []}
    InProcess().run(tasks, lambda res: rows["in"].extend(res["rows"]))
    pool = ProcessPool(2, start_method=method)
    try:
        assert pool.start_method == method
        pool.run(tasks, lambda res: rows["pool"].extend(res["rows"]))
    finally:
        pool.close()

    def plain(rs):
        out = [{k: v for k, v in r.items() if k not in ("wall_s", "cpu_s")} for r in rs]
        return json.dumps(sorted(out, key=lambda r: r["run_id"]), sort_keys=True)  # NaN == NaN

    assert len(rows["pool"]) == 12
    assert plain(rows["pool"]) == plain(rows["in"])


def test_fork_is_refused_while_another_python_thread_runs():
    import threading

    from velscale.sweep.executors import fork_is_safe

    stop = threading.Event()
    t = threading.Thread(target=stop.wait)
    t.start()
    try:
        assert not fork_is_safe()
    finally:
        stop.set()
        t.join()


@pytest.mark.slow
def test_dask_local_cluster_with_two_workers(tmp_path):
    pytest.importorskip("distributed")
    text = SPEC.replace("samples = 2", "samples = 5").replace(
        'methods = ["I", "II", "saturation"]', 'methods = ["I", "saturation"]'
    )
    spec = load_spec(write_spec(tmp_path / "s.toml", text=text))
    assert len(spec.runs()) == 20
    s = run_sweep(spec, tmp_path / "dask", dask_local=2)
    assert s.n_done == 20
    assert s.n_workers == 2
    assert s.executor.startswith("dask")
    run_sweep(spec, tmp_path / "local", workers=1)
    assert rows_without_wall(Store(tmp_path / "dask").read()) == rows_without_wall(
        Store(tmp_path / "local").read()
    )


KILL_SPEC = """\
name = "kill"
methods = ["I", "II"]
windows = [[1.0, 3.0]]
task_size = 1

[scenario]
base = "paper-simulation"
controller = {{ t_start = 1.0 }}
time = {{ t_end = 3.0 }}

[[vary]]
path = "t_end"
values = [3.0, 3.5, 4.0, 4.5, 1000.0]  # the two 1000-s runs come last and take ~0.3 s each
"""


def test_resume_after_kill_gives_the_rows_of_an_uninterrupted_sweep(tmp_path):
    spec_path = write_spec(tmp_path / "k.toml", text=KILL_SPEC)
    store = tmp_path / "killed"
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    cmd = [sys.executable, "-m", "velscale", "sweep", str(spec_path), "--out", str(store),
           "--workers", "1", "--progress", "plain", "--progress-every", "0"]  # fmt: skip
    proc = subprocess.Popen(cmd, stderr=subprocess.PIPE, stdout=subprocess.DEVNULL, text=True,
                            env=env)  # fmt: skip
    seen = 0
    assert proc.stderr is not None
    for line in proc.stderr:  # one line per finished task
        if line.startswith("sweep: "):
            seen += 1
        if seen == 3:
            proc.send_signal(signal.SIGKILL)
            break
    proc.wait(timeout=60)
    proc.stderr.close()
    assert proc.returncode == -signal.SIGKILL
    partial = Store(store).read()
    assert 3 <= partial.num_rows < 10
    code = main(["sweep", str(spec_path), "--out", str(store), "--resume", "--workers", "1",
                 "--progress", "none"])  # fmt: skip
    assert code == 0
    resumed = Store(store).read()
    ids = resumed.column("run_id").to_pylist()
    assert len(ids) == len(set(ids)) == 10
    main(["sweep", str(spec_path), "--out", str(tmp_path / "whole"), "--workers", "1",
          "--progress", "none"])  # fmt: skip
    assert rows_without_wall(resumed) == rows_without_wall(Store(tmp_path / "whole").read())
    assert not list(store.rglob(".*"))  # no temporary file left behind


def test_kill_9_of_a_pool_sweep_leaves_no_worker_behind(tmp_path):
    psutil = pytest.importorskip("psutil")
    spec_path = write_spec(tmp_path / "k.toml", text=KILL_SPEC)
    cmd = [sys.executable, "-m", "velscale", "sweep", str(spec_path), "--out", str(tmp_path / "st"),
           "--workers", "2", "--progress", "plain", "--progress-every", "0"]  # fmt: skip
    proc = subprocess.Popen(cmd, stderr=subprocess.PIPE, stdout=subprocess.DEVNULL, text=True,
                            env={**os.environ, "PYTHONUNBUFFERED": "1"})  # fmt: skip
    assert proc.stderr is not None
    for line in proc.stderr:
        if line.startswith("sweep: "):  # a task is written: the workers are up
            break
    workers = psutil.Process(proc.pid).children(recursive=True)
    proc.send_signal(signal.SIGKILL)
    proc.wait(timeout=60)
    proc.stderr.close()
    assert workers
    _, alive = psutil.wait_procs(workers, timeout=30)
    assert [p for p in alive if p.status() != psutil.STATUS_ZOMBIE] == []


def test_store_of_another_spec_is_refused(tmp_path, capsys):
    a = write_spec(tmp_path / "a.toml")
    b = write_spec(tmp_path / "b.toml", t_end=3.5)
    assert main(["sweep", str(a), "--out", str(tmp_path / "st"), "--workers", "1",
                 "--progress", "none"]) == 0  # fmt: skip
    capsys.readouterr()
    before = sorted(p.name for p in (tmp_path / "st").rglob("*"))
    assert main(["sweep", str(b), "--out", str(tmp_path / "st"), "--resume"]) == 2
    err = capsys.readouterr().err.strip()
    assert "holds a sweep of another spec" in err
    assert "\n" not in err
    assert main(["sweep", str(a), "--out", str(tmp_path / "st")]) == 2  # same spec, no --resume
    assert "pass --resume" in capsys.readouterr().err
    assert sorted(p.name for p in (tmp_path / "st").rglob("*")) == before


def test_unreachable_scheduler_is_a_clean_error_and_writes_nothing(tmp_path, capsys):
    pytest.importorskip("distributed")
    with socket.socket() as s:  # a port nobody listens on
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    spec = write_spec(tmp_path / "s.toml")
    out = tmp_path / "never"
    code = main(["sweep", str(spec), "--out", str(out), "--scheduler", f"tcp://127.0.0.1:{port}",
                 "--scheduler-timeout", "1"])  # fmt: skip
    err = capsys.readouterr().err.strip()
    assert code == 2
    assert f"cannot reach the Dask scheduler at tcp://127.0.0.1:{port}" in err
    assert "\n" not in err
    assert not out.exists()
    assert main(["sweep", str(spec), "--out", str(out), "--scheduler", "127.0.0.1"]) == 2
    err = capsys.readouterr().err.strip()
    assert "scheduler = '127.0.0.1' is not a scheduler address tcp://HOST:PORT" in err
    assert not out.exists()


def test_cli_errors_are_one_line(tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text(SPEC.format(t_end=3.0).replace('path = "eta0[0]"', 'path = "eta[0]"'))
    assert main(["sweep", str(bad), "--out", str(tmp_path / "x")]) == 2
    err = capsys.readouterr().err.strip()
    assert "vary[0].path = 'eta[0]' is not a field of the base scenario" in err
    assert "did you mean 'eta0[0]'?" in err
    assert "\n" not in err
    assert not (tmp_path / "x").exists()
    assert main(["sweep", str(tmp_path / "missing.toml"), "--out", str(tmp_path / "x")]) == 2
    assert "not found" in capsys.readouterr().err


def test_dry_run_and_json_summary(tmp_path, capsys):
    spec = write_spec(tmp_path / "s.toml")
    assert main(["sweep", str(spec), "--out", str(tmp_path / "st"), "--dry-run", "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    assert info["n_runs"] == 12
    assert info["n_setups"] == 4
    assert not (tmp_path / "st").exists()
    assert main(["sweep", str(spec), "--out", str(tmp_path / "st"), "--workers", "1", "--json",
                 "--progress", "none", "--keep-traces", "0.5"]) == 0  # fmt: skip
    summary = json.loads(capsys.readouterr().out)
    assert summary["n_done"] == 12
    assert summary["n_tasks"] == 3
    traces = sorted((tmp_path / "st" / "traces").glob("*.npz"))
    assert len(traces) == 3
    with np.load(traces[0]) as z:
        t = [k for k in z.files if k.endswith("/t")]
        assert len(t) == 4
        np.testing.assert_allclose(z[t[0]], np.arange(7) * 0.5, atol=1e-12)


def test_diverged_and_invalid_runs_are_rows_not_crashes(tmp_path):
    spec = parse_spec({
        "scenario": {"base": "paper-simulation", "controller": {"t_start": 1.0},
                     "time": {"t_end": 3.0}},
        "windows": [[1.0, 3.0]],
        "vary": [{"path": "eta0[4]", "values": [0.0, 2.0]},     # 2 rad is past the pitch guard
                 {"path": "gains.omega_c", "values": [7.0, 1e6]}],  # a huge gain diverges
    })  # fmt: skip
    run_sweep(spec, tmp_path / "st", workers=1)
    rows = {
        (r["eta0[4]"], r["gains.omega_c"]): r for r in Store(tmp_path / "st").read().to_pylist()
    }
    assert rows[(0.0, 7.0)]["status"] == "ok"
    bad = rows[(2.0, 7.0)]
    assert bad["status"] == "error"
    assert "eta0[4]" in bad["message"]
    assert np.isnan(bad["J_p_1_3"])
    div = rows[(0.0, 1e6)]
    assert div["status"] == "diverged", div["message"]
    assert 1.0 <= div["t_diverged"] <= 3.0
    assert "diverged" in div["message"]


def test_report_numbers_match_a_direct_pyarrow_computation(tmp_path, capsys):
    spec = write_spec(tmp_path / "s.toml")
    main(["sweep", str(spec), "--out", str(tmp_path / "st"), "--workers", "1", "--progress",
          "none"])  # fmt: skip
    capsys.readouterr()
    assert main(["sweep-report", str(tmp_path / "st"), "--out", str(tmp_path / "rep"),
                 "--json"]) == 0  # fmt: skip
    rep = json.loads(capsys.readouterr().out)
    table = Store(tmp_path / "st").read()
    for method in ("I", "II", "saturation"):
        sel = table.filter(pc.and_(pc.equal(table["method"], method),
                                   pc.equal(table["status"], "ok")))  # fmt: skip
        for metric in ("J_p_1_3", "J_tau_1_3", "tau_peak"):
            want = pc.quantile(sel[metric], q=list(QUANTILES), interpolation="linear").to_pylist()
            got = [rep["quantiles"][method][metric][f"q{q:g}"] for q in QUANTILES]
            assert got == pytest.approx(want, rel=1e-12)
    # relations from plain Python over the rows
    by_setup: dict[str, dict[str, dict]] = {}
    for r in table.to_pylist():
        by_setup.setdefault(r["setup_id"], {})[r["method"]] = r
    n = len(by_setup)
    chain = sum(d["saturation"]["J_p_1_3"] < d["II"]["J_p_1_3"] < d["I"]["J_p_1_3"]
                for d in by_setup.values())  # fmt: skip
    peak = sum(d["saturation"]["tau_peak"] > max(d["I"]["tau_peak"], d["II"]["tau_peak"])
               for d in by_setup.values())  # fmt: skip
    ss = 0
    for d in by_setup.values():
        v = [d[m]["J_p_2_3"] for m in ("I", "II", "saturation")]
        ss += (max(v) - min(v) <= 1e-3) or (max(v) / min(v) - 1 <= 0.25)
    rel = rep["relations"]
    assert rel["J_p: Sat < II < I"] == {"holds": chain, "n": n, "share": chain / n}
    assert rel["tau_peak: Sat > I, II"]["holds"] == peak
    assert rel["J_p steady state equal"]["holds"] == ss
    for f in rep["files"]:
        assert Path(f).stat().st_size > 0
    assert (tmp_path / "rep" / "distributions.png").read_bytes()[:4] == b"\x89PNG"


@pytest.mark.parametrize("workers", ["1", "2", "dask"])
def test_ctrl_c_stops_cleanly_after_flushing_finished_tasks(tmp_path, workers):
    spec_path = write_spec(tmp_path / "k.toml", text=KILL_SPEC)
    store = tmp_path / "st"
    where = ["--dask-local", "2"] if workers == "dask" else ["--workers", workers]
    cmd = [sys.executable, "-m", "velscale", "sweep", str(spec_path), "--out", str(store),
           *where, "--progress", "plain", "--progress-every", "0"]  # fmt: skip
    proc = subprocess.Popen(cmd, stderr=subprocess.PIPE, stdout=subprocess.DEVNULL, text=True,
                            env={**os.environ, "PYTHONUNBUFFERED": "1"})  # fmt: skip
    assert proc.stderr is not None
    seen = 0
    for line in proc.stderr:
        seen += line.startswith("sweep: ")
        if seen == 2:
            proc.send_signal(signal.SIGINT)
            break
    rest = proc.stderr.read()
    proc.wait(timeout=60)
    proc.stderr.close()
    assert proc.returncode == 130, rest
    assert "interrupted" in rest
    assert rest.strip().splitlines()[-1].startswith("velscale sweep: interrupted by SIGINT; kept")
    n = Store(store).read().num_rows
    assert 2 <= n < 10
    assert not list(store.rglob(".*"))  # no temporary file left behind
    assert main(["sweep", str(spec_path), "--out", str(store), "--resume", "--workers", "1",
                 "--progress", "none"]) == 0  # fmt: skip
    assert Store(store).read().num_rows == 10


@pytest.mark.slow
def test_existing_scheduler_on_localhost(tmp_path, capsys):
    distributed = pytest.importorskip("distributed")
    import logging

    spec = write_spec(tmp_path / "s.toml")
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=True,
                                  host="127.0.0.1", dashboard_address="127.0.0.1:0",
                                  silence_logs=logging.ERROR) as cluster:  # fmt: skip
        code = main(["sweep", str(spec), "--out", str(tmp_path / "st"), "--scheduler",
                     cluster.scheduler_address, "--progress", "none", "--json"])  # fmt: skip
    assert code == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["n_done"] == 12
    assert summary["executor"].startswith("dask (tcp://127.0.0.1:")
    run_sweep(load_spec(spec), tmp_path / "local", workers=1)
    assert rows_without_wall(Store(tmp_path / "st").read()) == rows_without_wall(
        Store(tmp_path / "local").read()
    )


@pytest.mark.parametrize(
    "example", sorted(p.name for p in (ROOT / "examples" / "sweeps").glob("*.toml"))
)
def test_every_example_sweep_runs(tmp_path, capsys, example):
    path = ROOT / "examples" / "sweeps" / example
    spec = load_spec(path)
    extra = ["--samples", "1"] if spec.samples is not None else []
    store = tmp_path / "st"
    assert main(["sweep", str(path), "--out", str(store), "--workers", "1", "--progress", "none",
                 *extra]) == 0  # fmt: skip
    n = Store(store).read().num_rows
    assert n == (3 if extra else len(spec.runs()))
    assert main(["sweep-report", str(store), "--out", str(tmp_path / "rep"), "--no-plot",
                 "--closest-to-table1", "3"]) == 0  # fmt: skip
    assert "Sat < II < I" in capsys.readouterr().out


def test_string_and_bool_values_are_typed_columns(tmp_path):
    spec = parse_spec({
        "scenario": {"base": "paper-simulation", "controller": {"t_start": 1.0},
                     "time": {"t_end": 2.0}},
        "windows": [[1.0, 2.0]],
        "samples": 4,
        "vary": [{"path": "jitter.kind", "dist": "choice", "values": ["none", "uniform"]},
                 {"path": "bumpless", "values": [False, True]}],
    })  # fmt: skip
    run_sweep(spec, tmp_path / "st", workers=1)
    table = Store(tmp_path / "st").read()
    assert table.schema.field("jitter.kind").type == pa.string()
    assert table.schema.field("bumpless").type == pa.bool_()
    assert set(table.column("jitter.kind").to_pylist()) <= {"none", "uniform"}
    assert set(table.column("status").to_pylist()) == {"ok"}


@pytest.mark.slow
def test_scheduler_without_workers_is_a_clean_error(tmp_path, capsys):
    distributed = pytest.importorskip("distributed")
    import logging

    spec = write_spec(tmp_path / "s.toml")
    out = tmp_path / "never"
    with distributed.LocalCluster(n_workers=0, host="127.0.0.1", dashboard_address="127.0.0.1:0",
                                  silence_logs=logging.ERROR) as cluster:  # fmt: skip
        code = main(["sweep", str(spec), "--out", str(out), "--scheduler",
                     cluster.scheduler_address, "--scheduler-timeout", "1"])  # fmt: skip
    assert code == 2
    assert "has no workers (waited 1 s)" in capsys.readouterr().err
    assert not out.exists()
