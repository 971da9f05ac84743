"""Issue 11's classes, one regression test (or a few) each; every one failed on the main it was written against.

* data lost: an interrupted save, two concurrent runs to one folder, a failed summary, stale figures,
  an interrupted render, files written outside --out;
* crashes and hangs: damaged run folders, impossible sizes, degenerate masses, bad output paths;
* silently wrong: angles and phases beyond float resolution, an empty --out, out-of-range options,
  station keeping;
* floors and habits: the registry's built-in table against pyproject's entry points, the generated blocks
  quoted in the README and docs pages against docs/update_readme.py.
"""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
import tomllib
from pathlib import Path

import numpy as np
import pytest

from auv_mujoco.base import atomic, registry
from auv_mujoco.engine import results as results_module
from auv_mujoco.engine.results import Results
from auv_mujoco.io.render import demo_results

ROOT = Path(__file__).resolve().parents[1]
SHORT = ("--set", "simulation.duration=0.05")


def consistent(folder: Path) -> Results:
    """The folder loads, and its summary, archive and scenario describe one run."""
    r = Results.load(folder)
    summary = json.loads((folder / "summary.json").read_text())
    assert summary["samples"] == r.samples
    duration = r.scenario["simulation"]["duration"]
    if r.completed and r.plant != "synthetic":  # demo_results keeps the paper scenario's dt and duration
        assert r.samples == round(duration / r.scenario["simulation"]["dt"]) + 1
    return r


# --------------------------------------------------------------------------- data lost
def test_interrupting_a_save_leaves_the_old_result_loadable(tmp_path, monkeypatch):
    out = tmp_path / "run"
    old = demo_results(0.1, dt=0.01)
    old.save(out)

    def interrupted(path, arrays, **kw):  # half an archive written, then Ctrl-C
        Path(path).write_bytes(b"PK\x03\x04" + b"\x00" * 100)
        raise KeyboardInterrupt

    monkeypatch.setattr(results_module, "write_npz", interrupted)  # what Results.save writes with
    with pytest.raises(KeyboardInterrupt):
        demo_results(0.2, dt=0.01).save(out)
    monkeypatch.undo()
    assert consistent(out).samples == old.samples
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run"]  # no temporary folder left behind


def test_a_failure_after_the_archive_leaves_no_mix(tmp_path, monkeypatch):
    # was: the new results.npz beside the old summary.json when writing the summary failed
    out = tmp_path / "run"
    old = demo_results(0.1, dt=0.01)
    old.save(out)
    real = Path.write_text

    def failing(self, text, *a, **k):
        if self.name == "summary.json":
            raise OSError(28, "No space left on device")
        return real(self, text, *a, **k)

    monkeypatch.setattr(Path, "write_text", failing)
    with pytest.raises(OSError):
        demo_results(0.2, dt=0.01).save(out)
    monkeypatch.undo()
    assert consistent(out).samples == old.samples


def test_two_concurrent_runs_to_one_folder_leave_one_consistent_result(tmp_path):
    env = dict(os.environ, PYTHONWARNINGS="ignore")
    for attempt in range(3):
        procs = [
            subprocess.Popen(
                [
                    sys.executable,
                    "-m",
                    "auv_mujoco.cli",
                    "run",
                    "--no-progress",
                    "--out",
                    "r",
                    "--set",
                    f"simulation.duration={d}",
                ],
                cwd=tmp_path,
                env=env,
                stdout=subprocess.DEVNULL,
                stderr=subprocess.PIPE,
                text=True,
            )
            for d in (0.3, 0.31)
        ]
        for p in procs:
            _, err = p.communicate(timeout=120)
            assert p.returncode in (0, 3) and "Traceback" not in err, err
        r = consistent(tmp_path / "r")
        assert r.scenario["simulation"]["duration"] in (0.3, 0.31)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["r"]


def test_an_earlier_run_is_replaced_whole_with_a_message(run_cli, tmp_path):
    out = tmp_path / "r"
    assert run_cli("run", "--out", str(out), *SHORT).returncode in (0, 3)
    assert run_cli("figures", str(out), "--format", "png").returncode == 0  # the run's own figures/
    assert (out / "figures" / "manifest.json").is_file()
    p = run_cli("run", "--out", str(out), *SHORT)
    assert p.returncode in (0, 3)
    assert "replaced" in p.stderr and "figures" in p.stderr
    assert not (out / "figures").exists()
    consistent(out)


def test_a_folder_with_other_files_is_not_replaced(run_cli, tmp_path):
    out = tmp_path / "mine"
    out.mkdir()
    (out / "thesis.tex").write_text("precious")
    p = run_cli("run", "--out", str(out), *SHORT)
    assert p.returncode == 2 and "thesis.tex" in p.stderr
    assert (out / "thesis.tex").read_text() == "precious"


def test_atomic_file_write_interrupted_keeps_the_old_file(tmp_path):
    target = tmp_path / "v.mp4"
    target.write_bytes(b"good video")
    with pytest.raises(KeyboardInterrupt):
        with atomic.replacing(target) as tmp:
            assert tmp.parent == target.parent and tmp.suffix == ".mp4"  # ffmpeg picks the format by suffix
            tmp.write_bytes(b"partial")
            raise KeyboardInterrupt
    assert target.read_bytes() == b"good video"
    assert [p.name for p in tmp_path.iterdir()] == ["v.mp4"]


def test_an_interrupted_figure_save_keeps_the_old_figure(tmp_path, monkeypatch):
    from auv_mujoco.base import figures

    r = demo_results(0.5, dt=0.01)
    figures.write_study_figures({"proposed": r}, tmp_path, formats=("png",))
    before = {p.name: p.read_bytes() for p in tmp_path.glob("*.png")}
    from matplotlib.figure import Figure

    def interrupted(self, fname, **kw):
        Path(fname).write_bytes(b"half")
        raise KeyboardInterrupt

    monkeypatch.setattr(Figure, "savefig", interrupted)
    with pytest.raises(KeyboardInterrupt):
        figures.write_study_figures({"proposed": r}, tmp_path, formats=("png",))
    monkeypatch.undo()
    assert {p.name: p.read_bytes() for p in tmp_path.glob("*.png")} == before


def test_render_model_text_file_writes_nothing_outside_out(run_cli, tmp_path):
    demo_results(0.1, dt=0.01).save(tmp_path / "run")
    (tmp_path / "m.txt").write_text("not a model")
    (tmp_path / "m.xml").write_text("<robot/>")
    for model in ("m.txt", "m.xml"):
        p = run_cli("render", "run", "--still", "out/s.png", "--model", model)
        assert p.returncode == 2 and "--model" in p.stderr and "Traceback" not in p.stderr, p.stderr
    assert not (tmp_path / "MUJOCO_LOG.TXT").exists()
    assert not (tmp_path / "out").exists()


def test_extends_reads_only_scenario_files_and_names_a_cycle(run_cli, tmp_path):
    (tmp_path / "a.toml").write_text('extends = "b.toml"\n')
    (tmp_path / "b.toml").write_text('extends = "a.toml"\n')
    (tmp_path / "c.toml").write_text('extends = "/etc/passwd"\n')
    p = run_cli("run", "--scenario", "a.toml", "--out", "o", *SHORT)
    assert p.returncode == 2 and "cycle" in p.stderr and "a.toml -> " in p.stderr
    p = run_cli("run", "--scenario", "c.toml", "--out", "o", *SHORT)
    assert p.returncode == 2 and ".toml" in p.stderr and "root:" not in p.stderr


# --------------------------------------------------------------------------- crashes and hangs
def _damage(kind, d: Path):
    npz = d / "results.npz"
    if kind == "truncated":
        data = npz.read_bytes()
        npz.write_bytes(data[: len(data) // 2])
    elif kind == "empty":
        npz.write_bytes(b"")
    elif kind == "missing series":
        with np.load(npz) as z:
            arrays = {k: z[k] for k in z.files if k != "eta"}
        np.savez(npz, **arrays)
    elif kind == "bad scenario.toml":
        (d / "scenario.toml").write_text("[simulation\n")
    elif kind == "invalid scenario":
        (d / "scenario.toml").write_text('[simulation]\nduration = "long"\n')


@pytest.mark.parametrize("kind", ["truncated", "empty", "missing series", "bad scenario.toml", "invalid scenario"])
def test_damaged_run_folder_is_named_not_a_traceback(run_cli, tmp_path, kind):
    demo_results(0.1, dt=0.01).save(tmp_path / "run")
    _damage(kind, tmp_path / "run")
    for args in (("figures", "run", "--out", "figs", "--format", "png"), ("render", "run", "--still", "s.png")):
        p = run_cli(*args)
        assert p.returncode == 2 and "Traceback" not in p.stderr, p.stderr
        assert ("results.npz" in p.stderr) or ("scenario.toml" in p.stderr), p.stderr


def test_impossible_sizes_are_refused_with_what_they_need(run_cli):
    p = run_cli("run", "--out", "o", "--set", "simulation.duration=1e5")
    assert p.returncode == 2 and "GiB" in p.stderr
    p = run_cli("run", "--out", "o", "--set", "simulation.substeps=1000000000", timeout=30)
    assert p.returncode == 2 and "plant steps" in p.stderr
    p = run_cli("montecarlo", "--out", "o", "--runs", "100000000", timeout=30)
    assert p.returncode == 2 and "--runs" in p.stderr


def test_degenerate_mass_is_refused_before_mujoco(run_cli):
    p = run_cli(
        "run", "--plant", "mujoco", "--out", "o", "--set", "vehicle.m=[1e-20, 17.5, 30, 22.5, 15]", *SHORT, timeout=30
    )
    assert p.returncode == 2 and "vehicle.m" in p.stderr


@pytest.mark.parametrize(
    "args",
    [
        ("montecarlo", "--seed", "-1", "--runs", "1", "--workers", "1"),
        ("montecarlo", "--out", "f.txt", "--runs", "1", "--workers", "1"),
        ("sweep", "--out", "f.txt", "--grid", "controller.Tc=[2]"),
        ("pt-study", "--out", "f.txt", "--runs", "1"),
        ("reproduce", "--out", "f.txt", "--only", "proposed", "--workers", "1"),
        ("figures", "run", "--out", "f.txt"),
        ("params", "--out", "adir"),
        ("render", "run", "--out", "x.txt"),
        ("render", "run", "--out", "noext"),
        ("render", "run", "--out", "adir"),
        ("render", "run", "--still", "s.txt"),
        ("render", "--still", "s.png", "--save-run", "f.txt"),
        ("acceptance", "--out", "adir"),
        ("repairs", "--out", "adir"),
    ],
)
def test_bad_output_paths_are_refused_before_any_work(run_cli, tmp_path, args):
    demo_results(0.1, dt=0.01).save(tmp_path / "run")
    (tmp_path / "f.txt").write_text("a file")
    (tmp_path / "adir").mkdir()
    p = run_cli(*args, *SHORT, timeout=60) if args[0] not in ("figures", "params") else run_cli(*args)
    assert p.returncode == 2 and "Traceback" not in p.stderr, p.stderr
    assert (tmp_path / "f.txt").read_text() == "a file" and not any((tmp_path / "adir").iterdir())


def test_params_out_creates_missing_parents(run_cli, tmp_path):
    p = run_cli("params", "--out", "missing/parent/p.md")
    assert p.returncode == 0 and (tmp_path / "missing/parent/p.md").read_text().startswith("# Scenario parameters")


def test_a_zero_sample_run_reopens(tmp_path):
    r = demo_results(0.1, dt=0.01)
    empty = Results(
        log=r.log[:0], layout=r.layout, scenario=r.scenario, failure={"time": 0.0, "channel": "u", "reason": "test"}
    )
    empty.save(tmp_path / "z")
    assert Results.load(tmp_path / "z").samples == 0


# --------------------------------------------------------------------------- silently wrong
@pytest.mark.parametrize(
    "override, field",
    [
        ("initial.eta=[1.5, 9.5, 9.5, 0, 1e300]", "initial.eta[4]"),
        ("disturbance.phase=1e300", "disturbance.phase"),
        ("reference.x.terms=[[1, 0.04, 1e300]]", "reference.x.terms[0]"),
        ("reference.x.terms=[[1e308, 1e308, 0]]", "reference.x.terms[0]"),
    ],
)
def test_values_beyond_float_resolution_are_refused(run_cli, override, field):
    p = run_cli("run", "--out", "o", *SHORT, "--set", override)
    assert p.returncode == 2 and field in p.stderr, p.stderr


@pytest.mark.parametrize(
    "args, field",
    [
        (("render", "run", "--still", "s.png", "--still-time", "1e9"), "--still-time"),
        (("render", "run", "--still", "s.png", "--still-time", "nan"), "--still-time"),
        (("acceptance", "--per-reference", "0"), "--per-reference"),
        (("acceptance", "--per-reference", "-3"), "--per-reference"),
        (("repairs", "--varied", "-1"), "--varied"),
        (("run", "--out", ""), "--out"),
    ],
)
def test_out_of_range_options_are_refused(run_cli, tmp_path, args, field):
    demo_results(0.1, dt=0.01).save(tmp_path / "run")
    p = run_cli(*args, timeout=60)
    assert p.returncode == 2 and field in p.stderr, p.stderr
    assert not (tmp_path / "runs").exists()


def test_station_keeping_is_refused_with_the_reason(run_cli):
    fixed = [f"reference.{ax}.{k}={v}" for ax in "xyz" for k, v in (("terms", "[]"), ("rate", "0"))]
    p = run_cli("run", "--out", "o", *SHORT, *sum((["--set", f] for f in fixed), []))
    assert p.returncode == 2 and "station keeping" in p.stderr and "Traceback" not in p.stderr


# --------------------------------------------------------------------------- floors and habits
def test_builtin_registry_agrees_with_pyproject_entry_points():
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["entry-points"]
    for kind, group in registry.GROUPS.items():
        assert registry.BUILTIN[kind] == project[group], kind


def test_readme_generated_blocks_match_update_readme():
    """Every quoted block between generated markers (README, docs pages) is what docs/update_readme.py writes."""
    proc = subprocess.run(
        [sys.executable, str(ROOT / "docs" / "update_readme.py"), "--check"], cwd=ROOT, capture_output=True, text=True
    )
    assert proc.returncode == 0, proc.stdout + proc.stderr


def _anchors(markdown: str) -> set:
    """GitHub's heading anchors of a Markdown text: lower case, punctuation dropped, spaces to hyphens."""
    heads = re.findall(r"^#+ (.+)$", re.sub(r"```.*?```", "", markdown, flags=re.S), re.M)
    return {re.sub(r"[^\w\- ]", "", h.strip().lower()).replace(" ", "-") for h in heads}


def test_readme_and_docs_links_resolve():
    """Every relative link (and #anchor) of the README and of docs/*.md names a file (and heading) that exists."""
    broken = []
    for page in [ROOT / "README.md", ROOT / "CHANGELOG.md", *sorted((ROOT / "docs").glob("*.md"))]:
        text = page.read_text()
        for target in re.findall(r"\]\(([^)\s]+)\)", re.sub(r"```.*?```", "", text, flags=re.S)):
            if re.match(r"[a-z]+:", target):  # https:, mailto: ...
                continue
            path, _, anchor = target.partition("#")
            file = (page.parent / path).resolve() if path else page
            if not file.exists():
                broken.append(f"{page.relative_to(ROOT)}: {target}")
            elif anchor and file.suffix == ".md" and anchor not in _anchors(file.read_text()):
                broken.append(f"{page.relative_to(ROOT)}: {target} (no such heading)")
    assert not broken, broken


RENDER_INTERRUPTED = """
import sys
from pathlib import Path
from auv_mujoco.io.render import RenderOptions, demo_results, render_video

out = Path(sys.argv[1])
def interrupt(done, total):
    if done == 3:
        raise KeyboardInterrupt
try:
    render_video(demo_results(1.0, dt=0.01), out, RenderOptions(width=64, height=48, fps=30, panel=False),
                 progress=interrupt)
except KeyboardInterrupt:
    print("interrupted")
"""


def test_an_interrupted_render_keeps_the_earlier_video(tmp_path):
    from test_render import _REASON

    if _REASON is not None:
        pytest.skip(str(_REASON))
    video = tmp_path / "v.mp4"
    video.write_bytes(b"the earlier, complete video")
    p = subprocess.run(
        [sys.executable, "-c", RENDER_INTERRUPTED, str(video)],
        capture_output=True,
        text=True,
        env=dict(os.environ, MUJOCO_GL=os.environ.get("MUJOCO_GL", "egl")),
        timeout=300,
    )
    assert "interrupted" in p.stdout, p.stderr[-2000:]
    assert video.read_bytes() == b"the earlier, complete video"  # was: replaced by a partial one
    assert [q.name for q in tmp_path.iterdir()] == ["v.mp4"]


def test_errors_survive_a_process_boundary():
    # raised in a montecarlo worker, they must reach the CLI as themselves (exit 2 / 3), not as a broken pool
    import pickle

    from auv_mujoco.base.errors import ScenarioError, SimulationFailure

    err = pickle.loads(
        pickle.dumps(ScenarioError("controller.guidance.turn_window", [1.0, 9.0], "0 <= h < pi", "x.toml"))
    )
    assert (err.field, err.value, err.allowed, err.source) == (
        "controller.guidance.turn_window",
        [1.0, 9.0],
        "0 <= h < pi",
        "x.toml",
    )
    assert str(err) == "controller.guidance.turn_window = [1.0, 9.0] in x.toml: 0 <= h < pi"
    fail = pickle.loads(pickle.dumps(SimulationFailure("q", "transform (24) singular", 2.5)))
    assert (fail.channel, fail.reason, fail.time) == ("q", "transform (24) singular", 2.5)


def test_the_process_pools_race_on_cancelled_futures_prints_no_traceback():
    """CPython 3.11's process pool (gh-107219, fixed in 3.12): a worker that dies while futures are cancelled
    makes the pool's manager thread raise InvalidStateError, which threading.excepthook prints as a traceback
    after the command has reported what it kept. The CLI's hook drops exactly that one: the same error from any
    other thread, and any other error from the manager thread, still reach the previous hook; and main()
    leaves threading.excepthook as it found it."""
    import threading
    from concurrent.futures import InvalidStateError
    from types import SimpleNamespace

    from auv_mujoco.cli.main import main, pool_race_hook

    class _ExecutorManagerThread(threading.Thread):  # the name of concurrent.futures.process's thread class
        pass

    seen = []
    hook = pool_race_hook(seen.append)
    manager, other = _ExecutorManagerThread(), threading.Thread()
    race = SimpleNamespace(exc_type=InvalidStateError, exc_value=InvalidStateError("CANCELLED"), thread=manager)
    hook(race)
    assert seen == []
    for args in (
        SimpleNamespace(exc_type=InvalidStateError, exc_value=InvalidStateError("x"), thread=other),
        SimpleNamespace(exc_type=ValueError, exc_value=ValueError("x"), thread=manager),
    ):
        hook(args)
    assert len(seen) == 2
    before = threading.excepthook
    with pytest.raises(SystemExit):  # argparse's --version exits; the hook is put back on the way out
        main(["--version"])
    assert threading.excepthook is before
