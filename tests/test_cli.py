"""The ``auv-track run`` contract, through a subprocess (as a user runs it).

Exit codes 0 completed / 2 bad input / 3 run failed (results still saved);
``--json`` prints exactly one JSON object with the documented keys and no
NaN; bad input and failures never print a traceback.  Runs are 0.5 s.
"""

from __future__ import annotations

import errno
import io
import json
import os

import numpy as np
import pytest
from conftest import REPAIRED, parse_strict_json

SHORT = ("--set", "simulation.duration=0.5")
KEYS = {
    "completed",
    "failure",
    "samples",
    "mean_abs_error",
    "max_abs_error_after_tc",
    "settling_time",
    "bound_violations",
    "triggers",
    "saved",
    "saturated_fraction",
    "reverse_fraction_after_tc",
    "net_yaw_turns",
    "distance_to_reference",
    "wall_time_s",
}


def sets(*overrides):
    out = []
    for o in overrides:
        out += ["--set", o]
    return out


def one_json_object(stdout: str):
    """The whole of stdout is exactly one JSON object (no NaN/Infinity)."""
    obj, end = json.JSONDecoder().raw_decode(stdout.strip())
    assert stdout.strip()[end:].strip() == "", "stdout holds more than one JSON object"
    assert isinstance(obj, dict)
    return parse_strict_json(stdout)


def check_schema(s):
    assert KEYS <= s.keys(), KEYS - s.keys()
    assert isinstance(s["completed"], bool) and isinstance(s["samples"], int)
    for key in ("mean_abs_error", "max_abs_error_after_tc", "settling_time"):
        assert set(s[key]) == {"rho", "theta", "phi"}
    for key in ("triggers", "saved", "saturated_fraction"):
        assert set(s[key]) == {"u", "q", "r"}
    assert all(isinstance(v, int) for v in s["triggers"].values())
    assert set(s["distance_to_reference"]) == {"mean", "mean_after_tc", "max_after_tc", "settling_time"}
    if s["failure"] is not None:
        assert set(s["failure"]) == {"time", "channel", "reason"}


def test_completed_run_json(run_cli, tmp_path, repaired):
    out = tmp_path / "ok"
    p = run_cli("run", "--json", "--out", str(out), *sets(*REPAIRED), *SHORT)
    assert p.returncode == 0, p.stderr
    s = one_json_object(p.stdout)
    check_schema(s)
    n = int(round(0.5 / repaired.simulation.dt)) + 1  # t = 0 ... 0.5 s inclusive
    assert s["completed"] is True and s["failure"] is None and s["samples"] == n
    assert all(0 <= s["saved"][c] <= 1 for c in "uqr")
    assert s["max_abs_error_after_tc"]["rho"] is None  # 0.5 s < T_c: nothing after T_c, null not NaN
    for f in ("results.npz", "scenario.toml", "summary.json"):
        assert (out / f).exists()
    with np.load(out / "results.npz") as data:
        assert data["time"].shape == (n,)
        assert np.array_equal(data["triggered"].sum(axis=0), [s["triggers"][c] for c in "uqr"])
    assert "Traceback" not in p.stderr


def test_text_summary_and_saved_json_agree(run_cli, tmp_path):
    out = tmp_path / "txt"
    p = run_cli("run", "--no-progress", "--out", str(out), *sets(*REPAIRED), *SHORT)
    assert p.returncode == 0, p.stderr
    assert "completed" in p.stdout and str(out) in p.stdout
    saved = parse_strict_json((out / "summary.json").read_text())
    check_schema(saved)
    assert saved["completed"] is True


@pytest.mark.parametrize("json_flag", [True, False], ids=["json", "text"])
def test_literal_paper_configuration_fails_cleanly(run_cli, tmp_path, json_flag):
    # The literal reading of the paper does not survive its own scenario (models/paper-literal.toml):
    # exit 3, a failure naming the channel and the reason, no traceback, results written.
    out = tmp_path / "literal"
    args = ["run", "--scenario", "paper-literal", "--out", str(out), "--no-progress"] + (
        ["--json"] if json_flag else []
    )
    p = run_cli(*args, timeout=120)
    assert p.returncode == 3, (p.returncode, p.stderr[-2000:])
    assert "Traceback" not in p.stderr and "Traceback" not in p.stdout
    saved = parse_strict_json((out / "summary.json").read_text())
    failure = saved["failure"]
    assert saved["completed"] is False and failure["channel"] in ("u", "q", "r", "plant")
    assert failure["reason"] and failure["time"] >= 0
    if json_flag:
        s = one_json_object(p.stdout)
        check_schema(s)
        assert s["failure"] == failure
    else:
        assert "FAILED" in p.stdout and f"channel {failure['channel']}" in p.stdout
        assert failure["reason"] in p.stdout
    with np.load(out / "results.npz") as data:
        assert data["time"].shape[0] == saved["samples"]
        # the log stops at the last completed sample, before the failure time
        assert saved["samples"] == 0 or data["time"][-1] <= failure["time"] + 1e-12


def test_exit_code_is_3_for_a_failed_run_whatever_the_controller(run_cli, tmp_path):
    # theta(0) = 1.5 rad pitching up at 10 rad/s crosses pi/2 (Assumption 4) after 7.1 ms whatever
    # the controller commands: a failed run, so exit 3 and completed false, JSON valid.
    p = run_cli(
        "run",
        "--json",
        "--out",
        str(tmp_path / "fails"),
        *SHORT,
        *sets("initial.eta=[1.5, 9.5, 9.5, 1.5, 0]", "initial.nu=[0, 0, 0, 10, 0]"),
    )
    assert p.returncode == 3, p.stderr
    s = one_json_object(p.stdout)
    check_schema(s)
    assert s["completed"] is False and s["failure"]["channel"] == "plant"


BAD = [
    (["--set", "controller.lambda1=[0.5, 1.5, 0.85]"], "controller.lambda1"),
    (["--set", "controller.varphi=1"], "controller.varphi"),
    (["--set", "trigger.mu0=1"], "trigger.mu0"),
    (["--set", "simulation.duration=0.0015"], "simulation.duration"),
    (["--set", "simulation.duration=inf"], "simulation.duration"),
    (["--set", "initial.eta=[0, 0, 0, 2, 0]"], "initial.eta[3]"),
    (["--set", "controller.Tcc=2"], "did you mean 'Tc'"),
    (["--set", "nosuch.key=1"], "nosuch.key"),
    (["--set", "controller.Tc"], "--set"),
    (["--scenario", "/nonexistent.toml"], "--scenario"),
    (["--plant", "nosuch"], "argument --plant: invalid choice"),
    (["--frobnicate"], "unrecognized arguments"),
]


@pytest.mark.parametrize("args,named", BAD, ids=[" ".join(a) for a, _ in BAD])
def test_bad_input_exits_2_without_traceback(run_cli, tmp_path, args, named):
    p = run_cli("run", "--json", "--out", str(tmp_path / "bad"), *args)
    assert p.returncode == 2, (p.returncode, p.stderr)
    assert named in p.stderr, p.stderr
    assert "Traceback" not in p.stderr
    assert p.stdout.strip() == ""  # nothing simulated, no JSON
    assert not (tmp_path / "bad").exists()


def test_malformed_toml_file_exits_2_naming_the_line(run_cli, tmp_path):
    f = tmp_path / "broken.toml"
    f.write_text('extends = "paper"\n[controller]\nTc = 5\nbroken = [1, 2\n')
    p = run_cli("run", "--scenario", str(f), "--out", str(tmp_path / "x"))
    assert p.returncode == 2 and "line 4" in p.stderr and "Traceback" not in p.stderr, p.stderr


def test_out_path_that_is_a_file_is_bad_input(run_cli, tmp_path):
    # used to simulate, then die in results.save with FileExistsError (a traceback, exit 1)
    f = tmp_path / "taken"
    f.write_text("not a directory")
    p = run_cli("run", "--json", "--out", str(f), *SHORT)
    assert p.returncode == 2 and "--out" in p.stderr and "Traceback" not in p.stderr, p.stderr
    assert f.read_text() == "not a directory"


def test_start_on_the_los_target_is_refused_before_simulating(run_cli, tmp_path):
    # exactly on the reference with the paper's LOS: rho_e = 0, the LOS angles are undefined
    out = tmp_path / "zero"
    p = run_cli(
        "run", "--json", "--scenario", "paper-literal", "--set", "initial.eta=[0, 10, 10, 0, 0]", "--out", str(out)
    )
    assert p.returncode == 2 and "initial.eta" in p.stderr and "Traceback" not in p.stderr, p.stderr
    assert not out.exists()


def test_failure_at_the_first_sample_still_gives_valid_json_and_files(run_cli, tmp_path):
    # A surge of 1e300 m/s overflows the H-infinity law at t = 0, before any sample is logged;
    # the summary must still be strict JSON with nulls, and the folder must load again.
    from auv_mujoco.engine.results import Results

    out = tmp_path / "zero"
    p = run_cli(
        "run", "--json", "--scenario", "paper-literal", "--set", "initial.nu=[1e300, 0, 0, 0, 0]", "--out", str(out)
    )
    assert p.returncode == 3, p.stderr
    assert Results.load(out).samples == 0  # was: "cannot reshape array of size 0"
    s = one_json_object(p.stdout)
    check_schema(s)
    assert s["samples"] == 0 and s["failure"]["time"] == 0.0 and s["failure"]["channel"] == "u"
    assert s["mean_abs_error"]["rho"] is None
    with np.load(out / "results.npz") as data:
        assert data["time"].shape == (0,)


def test_a_disk_that_fills_while_writing_exits_5_and_leaves_the_earlier_results(tmp_path, monkeypatch, capsys):
    from auv_mujoco.cli import main as cli

    out = tmp_path / "mc"
    args = ["montecarlo", "--runs", "2", "--workers", "1", "--no-progress", "--log-every", "100"]
    args += [*SHORT, "--out", str(out)]
    assert cli.main(args) == 0
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    capsys.readouterr()

    def full(path, *a, **k):
        raise OSError(errno.ENOSPC, "No space left on device", str(path))

    monkeypatch.setattr(np, "savez_compressed", full)
    assert cli.main(args + ["--seed", "5"]) == 5
    err = capsys.readouterr().err
    assert "No space left on device" in err and "logs.npz" in err and "Traceback" not in err
    # the earlier study is still there, whole, and no temporary sibling is left beside it
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["mc"]


# A disk that fills while run, openloop and robustness save what they simulated: not bad input (exit 2 promises
# that nothing was simulated) but an operating-system error, exit 5 from cli.main's general handler, the
# earlier results left byte for byte and no temporary sibling left.  write(2) reports a full disk naming no
# file: the writers must name the target themselves.
def _fills_the_disk(*args, **kwargs):
    raise OSError(errno.ENOSPC, "No space left on device")


def _snapshot(folder):
    return {p.name: p.read_bytes() for p in folder.iterdir()}


def _exits_5_naming(capsys, args, target):
    from auv_mujoco.cli import main as cli

    assert cli.main(args) == 5
    err = capsys.readouterr().err
    assert "operating-system error: No space left on device" in err and str(target) in err, err
    assert "Traceback" not in err and "bad input:" not in err, err


def test_run_on_a_disk_that_fills_exits_5_and_leaves_the_earlier_run(tmp_path, monkeypatch, capsys):
    from auv_mujoco.cli import main as cli

    out = tmp_path / "run"
    assert cli.main(["run", "--no-progress", *SHORT, "--out", str(out)]) == 0
    before = _snapshot(out)
    capsys.readouterr()
    from auv_mujoco.engine import results

    monkeypatch.setattr(results, "write_npz", _fills_the_disk)  # what Results.save writes results.npz with
    args = ["run", "--no-progress", "--set", "simulation.duration=0.4", "--out", str(out)]
    _exits_5_naming(capsys, args, out)  # the folder is written as a unit: the full disk names it
    assert _snapshot(out) == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run"]


def test_openloop_on_a_disk_that_fills_exits_5_and_leaves_the_earlier_trajectory(tmp_path, monkeypatch, capsys):
    from pathlib import Path

    from auv_mujoco.cli import main as cli

    out, inputs = tmp_path / "o", tmp_path / "in.csv"
    args = ["openloop", "--scenario", "paper", "--inputs", str(inputs), "--out", str(out)]
    inputs.write_text("t,tau_u,tau_q,tau_r\n0,60,0,0\n0.5,0,0,0\n")
    assert cli.main(args) == 0
    before = _snapshot(out)
    capsys.readouterr()
    inputs.write_text("t,tau_u,tau_q,tau_r\n0,30,0,0\n0.5,0,0,0\n")  # another trajectory
    real_open = Path.open

    def open_on_a_full_disk(self, mode="r", *a, **k):
        f = real_open(self, mode, *a, **k)
        if "w" in mode and self.parent == out:
            f.write = _fills_the_disk
        return f

    monkeypatch.setattr(Path, "open", open_on_a_full_disk)
    _exits_5_naming(capsys, args, out / "trajectory.csv")
    assert _snapshot(out) == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["in.csv", "o"]


def test_robustness_on_a_disk_that_fills_exits_5_and_leaves_all_earlier_files(tmp_path, monkeypatch, capsys):
    import matplotlib.figure

    from auv_mujoco.cli import main as cli

    out = tmp_path / "rob"
    args = ["robustness", "--starts", "1", "--vehicles", "remus100", "--no-progress", "--out", str(out)]
    assert cli.main([*args, "--duration", "remus100=0.5"]) == 0
    before = _snapshot(out)
    capsys.readouterr()
    # the last of the three files: the table and the CSV are written by then, and must not replace the
    # earlier ones on their own (a table beside a CSV and figure of another study)
    monkeypatch.setattr(matplotlib.figure.Figure, "savefig", _fills_the_disk)
    _exits_5_naming(capsys, [*args, "--duration", "remus100=0.4"], out / "robustness.png")
    assert _snapshot(out) == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["rob"]


@pytest.mark.parametrize("command", ["openloop", "robustness"])
def test_an_out_below_a_file_is_refused_before_simulating(tmp_path, monkeypatch, capsys, command):
    from auv_mujoco.cli import main as cli
    from auv_mujoco.engine import simulation
    from auv_mujoco.studies import openloop

    def never(*a, **k):
        raise AssertionError("simulated before refusing --out")

    monkeypatch.setattr(simulation, "simulate", never)
    monkeypatch.setattr(openloop, "run_openloop", never)
    (tmp_path / "f.txt").write_text("a file")
    (tmp_path / "in.csv").write_text("t,tau_u,tau_q,tau_r\n0,60,0,0\n0.5,0,0,0\n")
    args = {
        "openloop": ["openloop", "--scenario", "paper", "--inputs", str(tmp_path / "in.csv")],
        "robustness": ["robustness", "--starts", "1", "--vehicles", "remus100", "--no-progress"],
    }[command]
    assert cli.main([*args, "--out", str(tmp_path / "f.txt" / "sub")]) == 2
    err = capsys.readouterr().err
    assert "bad input: --out" in err and "is a file" in err and "Traceback" not in err, err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["f.txt", "in.csv"]


def _dies(*args, **kwargs):
    os._exit(9)  # what a worker killed by the kernel's out-of-memory killer looks like to the pool


def test_a_worker_that_dies_exits_3_without_a_traceback_or_outputs(tmp_path, monkeypatch, capsys):
    # a study whose workers die stops part-way: exit 3 (issue 31; it was 5), keeping what finished (nothing
    # here: every chunk dies, so no output folder; tests/test_robust.py keeps and resumes finished chunks)
    from auv_mujoco.cli import main as cli
    from auv_mujoco.studies import montecarlo

    out = tmp_path / "mc"
    monkeypatch.setattr(montecarlo, "run_chunk", _dies)  # the pool's workers are forked with it
    args = ["montecarlo", "--runs", "2", "--workers", "2", "--chunk", "1", "--no-progress", *SHORT, "--out", str(out)]
    assert cli.main(args) == 3
    err = capsys.readouterr().err
    assert "a worker was lost" in err and "Traceback" not in err and "bad input:" not in err, err
    assert not out.exists()


def test_help_names_no_docs_page():
    """The wheel ships no docs/ folder: no --help may send a user there."""
    import argparse

    from auv_mujoco.cli import main as cli

    parser = cli.build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    texts = {"auv-track": parser.format_help()} | {name: p.format_help() for name, p in sub.choices.items()}
    assert [name for name, text in texts.items() if "docs/" in text] == []


class _Terminal(io.StringIO):
    def isatty(self):
        return True


def test_progress_is_a_line_per_tenth_off_a_terminal_and_a_bar_on_one():
    from auv_mujoco.cli.commands._common import ProgressBar

    log = io.StringIO()
    bar = ProgressBar("montecarlo", stream=log)
    for k in range(0, 251):
        bar(k, 250, f"{k} runs")
    lines = log.getvalue().splitlines()
    assert len(lines) == 10 and "\r" not in log.getvalue()  # a line per 25 of 250, nothing redrawn
    for i, line in enumerate(lines, 1):
        assert line.startswith("montecarlo") and f"{25 * i}/250" in line and "it/s" in line, line
    assert "100%" in lines[-1] and "250 runs" in lines[-1]
    for k in range(0, 11):  # a second loop on the same bar starts its lines anew
        bar(k, 10)
    assert len(log.getvalue().splitlines()) == 20

    quiet = io.StringIO()
    off = ProgressBar("x", enabled=False, stream=quiet)
    for k in range(11):
        off(k, 10)
    assert quiet.getvalue() == ""

    term = _Terminal()
    drawn = ProgressBar("run", stream=term)
    for k in range(0, 101):
        drawn(k, 100)
    assert "\r" in term.getvalue() and "100/100" in term.getvalue() and term.getvalue().endswith("\n")
