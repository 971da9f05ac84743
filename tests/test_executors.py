"""``--executor``: the same study on every executor.

montecarlo on the process pool, on a dask LocalCluster and on a dask
scheduler started the way a multi-machine run starts one (``dask scheduler``
plus ``dask worker`` processes, ``--executor dask=tcp://...``) must give the
same ``runs.csv`` byte for byte: a chunk's result does not depend on where it
ran.  sweep, pt-study and reproduce take the option too (checked on the
thread pool, which costs no start-up).  Ray is tested where it is installed.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time

import pytest

from auv_mujoco.base.errors import ScenarioError
from auv_mujoco.io.executors import ExecutorSpec, open_executor, parse_executor

MC = (
    "montecarlo",
    "--runs",
    "6",
    "--chunk",
    "2",
    "--workers",
    "2",
    "--set",
    "simulation.duration=0.4",
    "--no-progress",
    "--no-figures",  # the figures are montecarlo's own business (test_montecarlo); ~2 s of CPU a run
)


@pytest.mark.parametrize(
    "text, spec",
    [
        (None, ExecutorSpec("process")),
        ("process", ExecutorSpec("process")),
        ("thread", ExecutorSpec("thread")),
        ("dask", ExecutorSpec("dask")),
        ("dask=tcp://10.0.0.5:8786", ExecutorSpec("dask", "tcp://10.0.0.5:8786")),
        ("ray=auto", ExecutorSpec("ray", "auto")),
    ],
)
def test_parse_executor(text, spec):
    assert parse_executor(text) == spec


@pytest.mark.parametrize("text", ["mpi", "dask=", "process=tcp://x:1", "thread=here", ""])
def test_parse_executor_rejects(text):
    with pytest.raises(ScenarioError, match="--executor"):
        parse_executor(text)


def test_bad_executor_is_bad_input_before_running(run_cli, tmp_path):
    proc = run_cli(*MC, "--executor", "mpi", "--out", "x", timeout=300)
    assert proc.returncode == 2 and "--executor" in proc.stderr and "Traceback" not in proc.stderr
    assert not (tmp_path / "x").exists()


def test_missing_dask_names_the_extra(monkeypatch):
    monkeypatch.setitem(sys.modules, "distributed", None)  # import distributed -> ImportError
    with pytest.raises(ScenarioError, match=r"auv-mujoco\[dask\]"):
        with open_executor("dask"):
            pass


def _csv(run_cli, tmp_path, name, *extra):
    proc = run_cli(*MC, "--out", name, *extra, timeout=300)
    assert proc.returncode == 0, proc.stderr
    assert not list((tmp_path / name).glob("*.png"))  # --no-figures
    return (tmp_path / name / "runs.csv").read_bytes()


@pytest.fixture
def dask_scheduler(tmp_path):
    """A scheduler and one worker as separate processes (as on a cluster)."""
    pytest.importorskip("distributed", reason="dask.distributed is not installed (extra [dask]; ./test installs it)")
    dask = [sys.executable, "-m", "dask"]  # the `dask` command, from this interpreter
    file = tmp_path / "scheduler.json"
    env = dict(os.environ, DASK_DISTRIBUTED__WORKER__DAEMON="False")
    scheduler = subprocess.Popen(
        [*dask, "scheduler", "--host", "127.0.0.1", "--port", "0", "--no-dashboard", "--scheduler-file", str(file)],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        env=env,
    )
    worker = None
    try:
        deadline = time.monotonic() + 60
        while not file.exists() and time.monotonic() < deadline:
            time.sleep(0.2)
        address = json.loads(file.read_text())["address"]
        worker = subprocess.Popen(
            [*dask, "worker", address, "--nworkers", "1", "--nthreads", "1", "--no-dashboard"],
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
            cwd=tmp_path,
            env=env,
        )
        yield address
    finally:
        for proc in (worker, scheduler):
            if proc is not None:
                proc.terminate()
                try:
                    proc.wait(timeout=20)
                except subprocess.TimeoutExpired:
                    proc.kill()


def test_montecarlo_identical_on_process_pool_and_dask(run_cli, tmp_path, dask_scheduler):
    process = _csv(run_cli, tmp_path, "process")
    assert process.count(b"\n") == 7  # header and six runs
    assert _csv(run_cli, tmp_path, "local", "--executor", "dask") == process  # a LocalCluster
    assert _csv(run_cli, tmp_path, "remote", "--executor", f"dask={dask_scheduler}") == process
    stats = json.loads((tmp_path / "remote" / "summary.json").read_text())
    assert stats["study"]["executor"] == f"dask={dask_scheduler}"


def test_unreachable_dask_scheduler_is_bad_input(run_cli, tmp_path):
    pytest.importorskip("distributed", reason="dask.distributed is not installed (extra [dask])")
    proc = run_cli(*MC, "--executor", "dask=tcp://127.0.0.1:9", "--out", "x", timeout=300)
    assert proc.returncode == 2, proc.stderr
    assert "reachable dask scheduler" in proc.stderr and "Traceback" not in proc.stderr


def test_sweep_and_pt_study_on_threads_equal_the_pool(run_cli, tmp_path):
    sweep = (
        "sweep",
        "--grid",
        "controller.Tc=[2, 5]",
        "--runs",
        "2",
        "--set",
        "simulation.duration=0.3",
        "--no-progress",
        "--workers",
        "2",
    )
    for name, extra in (("sw-proc", ()), ("sw-thread", ("--executor", "thread"))):
        assert run_cli(*sweep, "--out", name, *extra, timeout=300).returncode == 0
    assert (tmp_path / "sw-proc" / "runs.csv").read_bytes() == (tmp_path / "sw-thread" / "runs.csv").read_bytes()
    pt = ("pt-study", "--tc", "[2]", "--runs", "2", "--set", "simulation.duration=0.3", "--no-progress", "--no-figures")
    for name, extra in (("pt-proc", ()), ("pt-thread", ("--executor", "thread"))):
        assert run_cli(*pt, "--out", name, *extra, timeout=300).returncode == 0
    assert (tmp_path / "pt-proc" / "runs.csv").read_bytes() == (tmp_path / "pt-thread" / "runs.csv").read_bytes()


def test_reproduce_on_an_executor(run_cli, tmp_path):
    args = ("reproduce", "--only", "proposed", "--set", "simulation.duration=0.3", "--no-figures", "--no-progress")
    assert run_cli(*args, "--out", "pool", timeout=300).returncode == 0
    proc = run_cli(*args, "--out", "thread", "--executor", "thread", timeout=300)
    assert proc.returncode == 0, proc.stderr
    pool = json.loads((tmp_path / "pool" / "runs" / "proposed" / "summary.json").read_text())
    thread = json.loads((tmp_path / "thread" / "runs" / "proposed" / "summary.json").read_text())
    pool.pop("wall_time_s"), thread.pop("wall_time_s")
    assert pool == thread


def test_ray():
    pytest.importorskip(
        "ray",
        reason="ray is not installed: it is the optional extra [ray], which CI does not "
        "install (a large download, and dask already covers the distributed path)",
    )
    from auv_mujoco.schema.scenario import load_scenario
    from auv_mujoco.studies import montecarlo as mc

    scenario = load_scenario(None, ["simulation.duration=0.3"])
    expected = mc.run_montecarlo(scenario, 4, chunk_size=2, workers=1).summaries
    with open_executor("ray", workers=2) as executor:
        got = mc.run_montecarlo(scenario, 4, chunk_size=2, executor=executor).summaries
    for a, b in zip(expected, got):
        a, b = dict(a), dict(b)
        a.pop("wall_time_s"), b.pop("wall_time_s")
        assert a == b
