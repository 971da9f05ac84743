"""Issue 31, classes 3, 5 and 6: hostile plugins, a damaged compile cache, work too large, lost workers.

Each test is built from its class, not from one example:

* plugins (class 3): a Hypothesis strategy draws hostile controller, trigger and plant plugins (a module that
  raises or calls ``sys.exit`` on import, a missing or non-class object, a malformed entry point, no
  ``Params``, a wrong ``__init__``, answers of ``None``, the wrong length, strings, NaN or complex numbers,
  and faults that start mid-run), each installed as a user's plugin would be (a dist-info on ``sys.path``,
  the technique of ``test_compiled_plugins``).  ``auv-track run`` must exit 2 naming the plugin, its entry
  point and what is wrong before simulating (no results written), or, for a mid-run fault, exit 3 naming the
  component; never a traceback, never the plugin's own exit code.  And a broken plugin leaves the commands
  that do not use it working (``auv-track params`` lists the rest and a line for it);
* the compile cache (class 5): a cache file cut short or overwritten gives a warning and the right answer,
  and the cache is repaired for the next process; the cache is in the user's cache folder, never in the
  package;
* work size (class 6): every named limit (``auv_mujoco.base.limits``) refuses what is over it with exit 2
  before anything runs, and its environment variable raises it; a study's logs are checked against memory
  as a run's are; deeply nested TOML and bad numba variables are bad input;
* lost workers (class 6): a worker process that dies mid-study (fault injection: ``os._exit`` in a chunk)
  stops the study with WorkLost, keeping every finished chunk, and the same call then finishes it without
  recomputing them; a dask cluster without workers fails its futures instead of waiting forever.
"""

from __future__ import annotations

import itertools
import os
import subprocess
import sys
import textwrap
from concurrent.futures import Future, ProcessPoolExecutor
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from auv_mujoco.base import limits, registry
from auv_mujoco.base.errors import ScenarioError, WorkLost
from auv_mujoco.cli.main import main as cli

ROOT = Path(__file__).resolve().parents[1]
GROUP = {"controllers": "auv_mujoco.controllers", "triggers": "auv_mujoco.triggers", "plants": "auv_mujoco.plants"}
SECTION = {"controllers": "controller", "triggers": "trigger", "plants": "plant"}
BASES = {  # a working component to break: a subclass with a new Python method runs on the Python loop
    "controllers": ("auv_mujoco.controllers.versions", "PaperV1Controller", "compute"),
    "triggers": ("auv_mujoco.controllers.triggers", "PeriodicTrigger", "update"),
    "plants": ("auv_mujoco.components.plants.ode", "AnalyticPlant", "advance"),
}
MID_RUN_SAMPLE = 20  # a mid-run fault starts at this sample (the run has 31)
RUN = ["--set", "simulation.duration=0.03", "--set", 'trigger.name="periodic"']

# the answer a broken method gives, by kind: what the method returns instead of its parent's answer
WRONG_ANSWERS = {
    "controllers": {
        "None": "None",
        "short": "type(out)(out.command[:2], out.velocity_error, out.diagnostics, out.target)",
        "strings": "type(out)(('a', 'b', 'c'), out.velocity_error, out.diagnostics, out.target)",
        "nan": "type(out)((float('nan'), 0.0, 0.0), out.velocity_error, out.diagnostics, out.target)",
        "complex": "type(out)((1j, 0.0, 0.0), out.velocity_error, out.diagnostics, out.target)",
        "a list": "list(out.command)",
    },
    "triggers": {
        "None": "None",
        "short": "(out[0][:2], out[1], out[2])",
        "strings": "(('x', 'y', 'z'), out[1], out[2])",
        "nan": "((float('nan'), 0.0, 0.0), out[1], out[2])",
        "two parts": "(out[0], out[1])",
    },
    "plants": {
        "None": "None",
        "short": "type(out)(out.t, out.eta[:3], out.nu)",
        "strings": "type(out)(out.t, ('a',) * 5, out.nu)",
        "nan": "type(out)(out.t, (float('nan'),) * 5, out.nu)",
    },
}
LOAD_FAULTS = ("import raises", "import exits", "missing attribute", "not a class", "malformed entry point")
BUILD_FAULTS = ("no Params", "Params not a dataclass", "wrong __init__", "__init__ raises")


class Hostile:
    """One hostile plugin: its kind, fault and the source of its module."""

    counter = itertools.count()

    def __init__(self, kind, fault, answer=None, error="RuntimeError", exit_code=7):
        self.kind, self.fault, self.answer, self.error, self.exit_code = kind, fault, answer, error, exit_code
        n = next(self.counter)
        self.module = f"hostile_plugin_{os.getpid()}_{n}"
        self.name = f"hostile-{n}"
        self.value = f"{self.module}:Broken"
        if fault == "missing attribute":
            self.value = f"{self.module}:Absent"
        elif fault == "not a class":
            self.value = f"{self.module}:NOT_A_CLASS"
        elif fault == "malformed entry point":
            self.value = f"{self.module}::Broken"

    @property
    def mid_run(self) -> bool:
        return self.fault.startswith("mid-run")

    def source(self) -> str:
        module, cls, method = BASES[self.kind]
        body = {
            "controllers": "def compute(self, t, eta, nu, reference, saturated):\n"
            "    out = super().compute(t, eta, nu, reference, saturated)\n",
            "triggers": "def update(self, k, t, output):\n    out = super().update(k, t, output)\n",
            "plants": "def advance(self, tau, delta):\n    out = super().advance(tau, delta)\n",
        }[self.kind]
        late = {"controllers": "t", "triggers": "t", "plants": "self.state.t"}[self.kind]
        bad_answer = WRONG_ANSWERS[self.kind].get(self.answer, "out")
        lines = [f"from {module} import {cls} as Base", "import dataclasses", "NOT_A_CLASS = 42"]
        if self.fault == "import raises":
            lines.append(f"raise {self.error}('the plugin breaks on import')")
        if self.fault == "import exits":
            lines.append(f"raise SystemExit({self.exit_code})")
        init = ""
        if self.fault == "wrong __init__":
            init = "def __init__(self):\n    pass\n"
        elif self.fault == "__init__ raises":
            init = f"def __init__(self, *args):\n    raise {self.error}('the plugin breaks when built')\n"
        params = ""
        if self.fault == "no Params":
            params = "Params = None\n"
        elif self.fault == "Params not a dataclass":
            params = "Params = dict\n"
        if self.fault == "wrong answer":
            body += f"    return {bad_answer}\n"
        elif self.fault == "mid-run raises":
            body += f"    if {late} >= {MID_RUN_SAMPLE} * 0.001 - 1e-9:\n        raise {self.error}('broke mid-run')\n"
            body += "    return out\n"
        elif self.fault == "mid-run exits":
            body += f"    if {late} >= {MID_RUN_SAMPLE} * 0.001 - 1e-9:\n        raise SystemExit({self.exit_code})\n"
            body += "    return out\n"
        elif self.fault == "mid-run wrong answer":
            body += f"    if {late} >= {MID_RUN_SAMPLE} * 0.001 - 1e-9:\n        return {bad_answer}\n"
            body += "    return out\n"
        else:
            body += "    return out\n"
        cls_text = "class Broken(Base):\n" + textwrap.indent(params + init + body, "    ")
        return "\n".join(lines) + "\n\n\n" + cls_text

    def install(self, site: Path) -> None:
        info = site / f"{self.module}-1.0.dist-info"
        info.mkdir(parents=True)
        (info / "METADATA").write_text(f"Metadata-Version: 2.1\nName: {self.module}\nVersion: 1.0\n")
        (info / "entry_points.txt").write_text(f"[{GROUP[self.kind]}]\n{self.name} = {self.value}\n")
        (site / f"{self.module}.py").write_text(self.source())

    def args(self, out: Path) -> list:
        return ["run", "--no-progress", "--out", str(out), *RUN, "--set", f'{SECTION[self.kind]}.name="{self.name}"']

    def __repr__(self):
        return f"Hostile({self.kind}, {self.fault}, {self.answer}, {self.error})"


@st.composite
def hostile_plugins(draw):
    """A hostile controller, trigger or plant plugin (:class:`Hostile`)."""
    kind = draw(st.sampled_from(sorted(BASES)))
    fault = draw(
        st.sampled_from(
            LOAD_FAULTS + BUILD_FAULTS + ("wrong answer", "mid-run raises", "mid-run exits", "mid-run wrong answer")
        )
    )
    if kind == "plants" and fault in ("no Params", "Params not a dataclass"):
        fault = "wrong __init__"  # a plant has no Params table (it is built as Plant(scenario))
    answer = draw(st.sampled_from(sorted(WRONG_ANSWERS[kind])))
    error = draw(st.sampled_from(["RuntimeError", "ZeroDivisionError", "KeyError", "AttributeError", "TypeError"]))
    return Hostile(kind, fault, answer, error, draw(st.integers(0, 255)))


class Site:
    """A folder of installed plugins on ``sys.path`` for the block."""

    def __init__(self, path: Path):
        self.path = path

    def __enter__(self):
        self.path.mkdir(parents=True, exist_ok=True)
        sys.path.insert(0, str(self.path))
        registry._installed.cache_clear()
        return self

    def __exit__(self, *exc):
        sys.path.remove(str(self.path))
        registry._installed.cache_clear()


@settings(
    max_examples=int(os.environ.get("HOSTILE_EXAMPLES", "20")),
    deadline=None,
    suppress_health_check=[HealthCheck.function_scoped_fixture],
)
@given(plugin=hostile_plugins())
def test_a_hostile_plugin_is_named_never_a_traceback(plugin, tmp_path_factory, capsys):
    base = tmp_path_factory.mktemp("hostile")
    out = base / "out"
    from auv_mujoco.engine.results import Results

    with Site(base / "site"):
        plugin.install(base / "site")
        code = cli(plugin.args(out))
        res = Results.load(out) if plugin.mid_run and code == 3 else None
    err = capsys.readouterr().err
    assert "Traceback" not in err
    if plugin.mid_run:
        assert code == 3 and res is not None, (plugin, err)
        assert res.failure["channel"] == SECTION[plugin.kind], res.failure
        assert plugin.name in res.failure["reason"] and plugin.value in res.failure["reason"]
        # it ran up to the fault: the samples before it are there (a plant fails as it advances past one)
        assert MID_RUN_SAMPLE - 1 <= res.samples <= MID_RUN_SAMPLE + 1, res.samples
    else:
        assert code == 2, (plugin, err)
        assert not out.exists()  # refused before anything was simulated or written
        assert plugin.name in err and plugin.value in err, err
        what = {
            "import raises": plugin.error,
            "import exits": "SystemExit",
            "missing attribute": "no attribute",
            "not a class": "not a class",
            "malformed entry point": "malformed",
            "no Params": "Params",
            "Params not a dataclass": "Params",
            "wrong __init__": "TypeError",
            "__init__ raises": plugin.error,
            "wrong answer": "probe",
        }[plugin.fault]
        assert what in err, (plugin, err)


def test_a_broken_plugin_leaves_the_others_working(tmp_path, capsys):
    broken = Hostile("controllers", "import raises")
    with Site(tmp_path / "site"):
        broken.install(tmp_path / "site")
        assert cli(["params"]) == 0
        text = capsys.readouterr().out
        # the good ones are listed, and a line for the broken one says what is wrong
        assert '[controller] name = "fixed-time"' in text and "### [controller.guidance]" in text
        assert f'name = "{broken.name}"' in text and "Not usable" in text and broken.value in text
        # a command that does not use it runs
        assert cli(["run", "--no-progress", "--out", str(tmp_path / "o"), *RUN]) == 0
        assert broken.name in registry.broken("controllers")


def test_the_compile_cache_is_in_the_users_cache_folder(monkeypatch, tmp_path):
    from auv_mujoco.core import jit

    monkeypatch.delenv("NUMBA_CACHE_DIR", raising=False)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))  # platformdirs' Linux cache folder
    folder = jit.cache_directory()
    assert folder is not None and folder.is_relative_to(tmp_path / "xdg")
    assert not folder.is_relative_to(jit.PACKAGE)  # pip uninstall leaves nothing in site-packages
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path / "mine"))  # the override
    assert jit.cache_directory().parent == tmp_path / "mine"


CACHED = """
from auv_mujoco.core.jit import compiled

@compiled
def affine(x):
    return 2.0 * x + 1.0

@compiled
def square(x):
    return x * x

@compiled
def cube(x):
    return x * x * x

print(affine(3.0), square(3.0), cube(3.0))
"""
DAMAGE = {  # block -> (cache file suffix, what is done to it): each way a file can be unreadable, once
    "affine": (".nbc", lambda data: data[: len(data) // 2]),  # cut short (a full disk, a killed writer)
    "square": (".nbc", lambda data: b"\x80\x04not a pickle" + data[:8]),  # overwritten
    "cube": (".nbi", lambda data: data[: len(data) // 2]),  # the index cut short
}


def test_a_damaged_cache_file_is_compiled_anew_with_a_warning(tmp_path):
    (tmp_path / "blk.py").write_text(CACHED)
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path / "cache"), PYTHONPATH=str(ROOT), PYTHONWARNINGS="default")

    def run():
        p = subprocess.run([sys.executable, "blk.py"], cwd=tmp_path, env=env, capture_output=True, text=True)
        assert p.returncode == 0, p.stderr
        assert p.stdout.split() == ["7.0", "9.0", "27.0"]  # the right answers, whatever the cache held
        return p.stderr

    assert "CacheWarning" not in run()  # compiled and cached
    for block, (suffix, damage) in DAMAGE.items():
        (file,) = [p for p in (tmp_path / "cache").rglob(f"*{suffix}") if f".{block}-" in p.name]
        file.write_bytes(damage(file.read_bytes()))
    warned = run()
    assert "Traceback" not in warned
    for block in DAMAGE:  # one warning per damaged block, naming it
        assert f"file for {block} is damaged" in warned, warned
    assert "CacheWarning" not in run()  # repaired: the next process loads every block again


def write_inputs(path: Path, t_last: float):
    path.write_text(f"t,tau_u,tau_q,tau_r\n0,1,0,0\n{t_last:g},0,0,0\n")


@pytest.mark.parametrize("t_last", [1e5, 2e4])
def test_an_openloop_input_over_the_limit_is_refused(tmp_path, monkeypatch, t_last):
    from auv_mujoco.schema.scenario import load_scenario
    from auv_mujoco.studies.openloop import read_inputs

    path = tmp_path / "in.csv"
    write_inputs(path, t_last)
    scenario = load_scenario("paper")
    periods = round(t_last / scenario.simulation.dt)  # computed here, not read back from the code
    assert periods > limits.OPENLOOP_STEPS.default
    with pytest.raises(ScenarioError, match="--inputs") as err:
        read_inputs(path, scenario)
    assert "AUV_MUJOCO_OPENLOOP_STEPS" in str(err.value) and f"{periods:.4g}" in str(err.value)
    monkeypatch.setenv("AUV_MUJOCO_OPENLOOP_STEPS", str(periods))  # the override admits exactly this size
    assert read_inputs(path, scenario).steps.sum() == periods


def test_each_named_limit_refuses_over_and_admits_at(monkeypatch):
    from auv_mujoco.schema.scenario import load_scenario
    from auv_mujoco.studies.sweep import GridAxis, points

    # the grid's size is counted before its product is built: 1000 x 1000 points are refused at once
    big = [GridAxis("controller.Tc", tuple(range(1, 1001))), GridAxis("simulation.seed", tuple(range(1000)))]
    with pytest.raises(ScenarioError, match="grid points"):
        points(big)
    monkeypatch.setenv("AUV_MUJOCO_GRID_POINTS", "6")
    assert len(points([GridAxis("controller.Tc", (1, 2, 3)), GridAxis("simulation.seed", (0, 1))])) == 6
    with pytest.raises(ScenarioError, match="7"):
        points([GridAxis("controller.Tc", tuple(range(1, 8)))])
    # REMUS 100's strips
    with pytest.raises(ScenarioError, match="remus100.crossflow_strips"):
        load_scenario("remus100", ["remus100.crossflow_strips=1000000000"])
    assert load_scenario("remus100", ["remus100.crossflow_strips=10000"]).remus100.crossflow_strips == 10000
    # a limit's variable must be a positive integer
    monkeypatch.setenv("AUV_MUJOCO_GRID_POINTS", "0")
    with pytest.raises(ScenarioError, match="AUV_MUJOCO_GRID_POINTS"):
        limits.GRID_POINTS.value()


@pytest.mark.parametrize(("runs", "log_every"), [(3000, 1), (3000, 100), (10, 1)])
def test_a_studys_logs_are_checked_against_memory(monkeypatch, runs, log_every):
    from auv_mujoco.core.layout import column_layout
    from auv_mujoco.schema import scenario as schema
    from auv_mujoco.studies.montecarlo import run_montecarlo

    memory = 8 * 2**30
    monkeypatch.setattr(schema, "_physical_memory", lambda: memory)
    sc = schema.load_scenario("paper")
    width = column_layout(registry.load("controllers", "paper").DIAGNOSTICS).width
    need = 2 * runs * (sc.simulation.n_steps // log_every + 1) * width * 8  # the chunks' and the gathered copy
    refused = need > schema.LOG_MEMORY_SHARE * memory

    class Ran(Exception):
        pass

    def drawn(*args, **kwargs):  # past the check: the study would run (stopped here, its size is all we check)
        raise Ran

    monkeypatch.setattr("auv_mujoco.studies.montecarlo.draw_runs", drawn)
    try:
        run_montecarlo(sc, runs, log_every=log_every)
    except ScenarioError as err:
        assert refused and err.field == "--log-every", err
    except Ran:
        assert not refused
    else:
        raise AssertionError("neither refused nor run")


@pytest.mark.parametrize("depth", [400, 3000])
def test_deeply_nested_toml_is_bad_input(tmp_path, depth):
    from auv_mujoco.schema.scenario import load_scenario

    path = tmp_path / "deep.toml"
    path.write_text("[controller]\nname = " + "[" * depth + "]" * depth + "\n")
    with pytest.raises(ScenarioError):
        load_scenario(str(path))
    with pytest.raises(ScenarioError, match="--set|controller"):
        load_scenario("paper", ["controller.Tc=" + "[" * depth + "]" * depth])


@pytest.mark.parametrize(
    ("variable", "value"), [("NUMBA_NUM_THREADS", "0"), ("NUMBA_NUM_THREADS", "-3"), ("NUMBA_DISABLE_JIT", "yes")]
)
def test_bad_numba_variables_are_bad_input(monkeypatch, capsys, variable, value):
    monkeypatch.setenv(variable, value)
    assert cli(["run", "--no-progress", "--out", "never"]) == 2
    assert variable in capsys.readouterr().err and not Path("never").exists()


def test_output_in_an_ascii_terminal(monkeypatch):
    # what PYTHONIOENCODING=ascii gives the CLI: ASCII stdout and stderr (in this process: no interpreter start)
    import io

    out, err = io.BytesIO(), io.BytesIO()
    monkeypatch.setattr(sys, "stdout", io.TextIOWrapper(out, encoding="ascii"))
    monkeypatch.setattr(sys, "stderr", io.TextIOWrapper(err, encoding="ascii"))
    assert cli(["params"]) == 0
    sys.stdout.flush()
    text = out.getvalue().decode("ascii")
    assert "# Scenario parameters" in text and "\\u" in text  # the non-ASCII characters, escaped


@pytest.mark.parametrize("address", ["127.0.0.1", "not a url", "inproc://", "tls://10.0.0.1:8786", "tcp://h:99999"])
def test_malformed_dask_addresses_are_bad_input(address):
    from auv_mujoco.io.executors import open_executor

    pytest.importorskip("distributed")
    with pytest.raises(ScenarioError, match="--executor"), open_executor(f"dask={address}"):
        pass


# ---------------------------------------------------------------- a worker that dies
def flaky_chunk(task, progress=None):
    """A chunk that kills its worker process the first time it runs task ``die`` (fault injection)."""
    folder = Path(task["folder"])
    with open(folder / "calls.txt", "a") as f:
        f.write(f"{task['id']}\n")
    marker = folder / "died"
    if task["id"] == task["die"] and not marker.exists():
        marker.write_text("")
        os._exit(1)  # the worker is gone, as one the OOM killer took
    return {"id": task["id"], "value": np.arange(3.0) * task["id"], "summaries": [{"x": task["id"] / 3}]}


def test_a_study_whose_worker_dies_keeps_what_it_finished(tmp_path):
    from auv_mujoco.studies.montecarlo import execute

    tasks = [{"id": i, "die": 2, "folder": str(tmp_path), "runs": {"seed": [i]}} for i in range(5)]
    resume = tmp_path / "out" / ".resume"
    with ProcessPoolExecutor(max_workers=1) as pool, pytest.raises(WorkLost) as lost:  # one worker: in order
        execute(tasks, pool, work=flaky_chunk, resume=resume)
    assert lost.value.done == 2 and lost.value.total == 5 and lost.value.folder == resume
    assert "rerun the same command" in str(lost.value)
    with ProcessPoolExecutor(max_workers=1) as pool:
        results = execute(tasks, pool, work=flaky_chunk, resume=resume)
    calls = [int(x) for x in (tmp_path / "calls.txt").read_text().split()]
    assert calls.count(0) == 1 and calls.count(1) == 1  # the finished chunks were not redone
    assert sorted(set(calls)) == [0, 1, 2, 3, 4]
    for i, r in enumerate(results):  # every result, the kept ones too, is the chunk's own
        np.testing.assert_array_equal(r["value"], np.arange(3.0) * i)
        assert r["summaries"] == [{"x": i / 3}]
    # a different study (other tasks) finds nothing of this one's
    other = [dict(t, die=-1, extra=1) for t in tasks]
    execute(other, None, workers=1, work=flaky_chunk, resume=resume)
    assert len((tmp_path / "calls.txt").read_text().split()) == len(calls) + 5


class _NeverDone:
    """An executor whose tasks never finish (a dask cluster whose only worker was killed)."""

    def submit(self, fn, *args, **kwargs):
        return Future()

    def shutdown(self, wait=True):
        pass


class _WorkerlessClient:
    status = "running"

    def get_executor(self):
        return _NeverDone()

    def scheduler_info(self, n_workers=-1):
        return {"workers": {}}


def test_a_cluster_without_workers_fails_instead_of_waiting_forever(tmp_path):
    from auv_mujoco.io.executors import WatchedExecutor
    from auv_mujoco.studies.montecarlo import execute

    executor = WatchedExecutor(_WorkerlessClient(), patience=0.5)
    executor.POLL_SECONDS = 0.1
    tasks = [{"id": i, "die": -1, "folder": str(tmp_path), "runs": {"seed": [i]}} for i in range(3)]
    try:
        with pytest.raises(WorkLost, match="no worker left"):
            execute(tasks, executor, work=flaky_chunk, resume=tmp_path / ".resume")
    finally:
        executor.shutdown()


def test_a_kept_chunk_reads_back_as_it_was_kept(tmp_path):
    # the CLI's studies always pass their chunks through the store (Store.keep), so a resumed study's
    # tables are those of one that ran through exactly when what keep() returns is what load() reads back
    from auv_mujoco.schema.scenario import load_scenario
    from auv_mujoco.studies import montecarlo as mc
    from auv_mujoco.studies.resume import Store

    sc = load_scenario("paper", ["simulation.duration=0.2"])
    runs = mc.draw_runs(sc, 3, mc.DrawRanges(position=1.0), seed=3)
    store = Store(tmp_path / ".resume")
    for task in mc.make_tasks(sc, runs, 2, log_every=10):  # a batch of two and a single run
        fresh = mc.run_chunk(task)
        kept = store.keep(task, fresh)
        loaded = store.load(task)
        assert loaded is not None and sorted(loaded) == sorted(fresh)
        for key, value in fresh.items():
            if isinstance(value, np.ndarray):
                np.testing.assert_array_equal(loaded[key], value)
                assert loaded[key].dtype == value.dtype
            else:
                assert loaded[key] == kept[key]
        assert mc.rows(runs.take(slice(0, len(kept["summaries"]))), kept["summaries"]) == mc.rows(
            runs.take(slice(0, len(loaded["summaries"]))), loaded["summaries"]
        )
        assert mc.rows(runs.take(slice(0, len(fresh["summaries"]))), fresh["summaries"]) == mc.rows(
            runs.take(slice(0, len(kept["summaries"]))), kept["summaries"]
        )
