"""Throw bad and edge inputs at every ``auv-track`` command, as a new user would.

Each case runs ``python -m auv_mujoco.cli ARGS`` in a fresh temporary working
directory (with a timeout) and is classified:

* ``crash``: a traceback on stderr, or an exit code other than 0, 2, 3, 4, 5, 130;
* ``hang``: no exit within the timeout;
* ``wrong``: the exit code is not the one the case expects (e.g. 0 for a
  negative seed, which should be refused with exit 2);
* ``outside``: a file written in the working directory outside ``--out``;
* ``lost``: a data-loss probe (interrupted save, concurrent runs) left an
  unloadable or mixed result;
* ``ok``: none of these.

Issue 31's classes 1 (output folders), 2 (writers' close), 4 (damaged data) and 8 (contracts) are
probes of their own (``output_folder_probes`` ... ``contract_probes``): each sets a folder up, runs a
command and judges what it left (``bad``: a problem it names).

Usage: ``python benchmarks/probe_cli.py [--jobs 2] [--timeout 40] [--only SUBSTR] [--group G] [--json FILE]``;
``--group plugins|resources|robust`` (or a part of a probe group's name, e.g. ``31.1``): issue 31's classes 3 and 6 alone (hostile plugins; work over a limit,
the environment, TOML, dask addresses) and its probes of the numba cache, dask (killed worker, killed
scheduler, Ctrl-C) and interrupts while the MuJoCo callback compiles.
Prints one line per case that is not ``ok`` and the counts per class.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

Q = ["--set", "simulation.duration=0.05"]  # every simulated case is short
OK, BAD, FAIL = {0}, {2}, {3}
ANY = {0, 2, 3}
REPAIRED = [
    'controller.guidance.los_sign="target-ahead"',
    "controller.guidance.lookahead=3.0",
    "controller.guidance.rho_d=3.0",
    "controller.virtual_control.alpha_limits=[3,3,3]",
    'controller.bound.release="decay"',
    'controller.bound.bound_rate="transient"',
    'controller.bound.bound_init="scaled"',
]


def sets(*items):
    out = []
    for i in items:
        out += ["--set", i]
    return out


def run_dir_setup(mutate=None):
    """A saved short run in ./good, optionally damaged by ``mutate(path)``."""

    def setup(cwd: Path):
        subprocess.run(
            [sys.executable, "-m", "auv_mujoco.cli", "run", "--no-progress", "--out", "good", *Q],
            cwd=cwd,
            capture_output=True,
            timeout=120,
            env=_env(),
        )
        if mutate:
            mutate(cwd / "good")

    return setup


def _truncate(d):
    data = (d / "results.npz").read_bytes()
    (d / "results.npz").write_bytes(data[: len(data) // 2])


def _empty(d):
    (d / "results.npz").write_bytes(b"")


def _garbage(d):
    (d / "results.npz").write_bytes(b"PK\x03\x04" + os.urandom(400))


def _corrupt_member(d):
    data = bytearray((d / "results.npz").read_bytes())
    mid = len(data) // 2
    data[mid : mid + 64] = os.urandom(64)
    (d / "results.npz").write_bytes(bytes(data))


def _missing_key(d):
    import numpy as np

    with np.load(d / "results.npz") as z:
        arrays = {k: z[k] for k in z.files if k != "eta"}
    np.savez(d / "results.npz", **arrays)


def _bad_meta(d):
    import numpy as np

    with np.load(d / "results.npz") as z:
        arrays = {k: z[k] for k in z.files}
    arrays["_meta"] = np.array("{not json")
    np.savez(d / "results.npz", **arrays)


def _bad_toml(d):
    (d / "scenario.toml").write_text("[simulation\nduration = ")


def _bad_scenario_values(d):
    (d / "scenario.toml").write_text('[simulation]\nduration = "long"\n')


def _no_scenario(d):
    (d / "scenario.toml").unlink()


def _dir_npz(d):
    (d / "results.npz").unlink()
    (d / "results.npz").mkdir()


def file_setup(name, text):
    def setup(cwd: Path):
        p = cwd / name
        p.parent.mkdir(parents=True, exist_ok=True)
        p.write_text(text)

    return setup


def chain(*setups):
    def setup(cwd):
        for s in setups:
            s(cwd)

    return setup


def cases():
    c = []

    def add(klass, args, expect, setup=None, out=("out",), timeout=None):
        c.append(case(klass, args, expect, setup, out, timeout))

    run = ["run", "--no-progress", "--out", "out"]
    # values that are legal input: any clean exit (0 completed, 2 refused, 3 failed and saved) is right
    LEGAL = {
        "simulation.duration=0.0005",
        "initial.eta=[1e300,0,0,0,0]",
        "initial.nu=[1e300,0,0,0,0]",
        "disturbance.scale=1e300",
        "vehicle.d=[1e300,30,30,20,20]",
        "vehicle.restoring=1e300",
        "actuators.limits=[1e300,1e300,1e300]",
        "reference.x.terms=[[1e308,1e308,0]]",
        "reference.x.rate=1e300",
        "reference.x.offset=1e300",
        "controller.Tc=1e300",
        "simulation.seed=1e30",
    }
    # ---- run: scenario values that are bad input (exit 2) ----
    for s in [
        "simulation.duration=1e5",
        "simulation.substeps=1000000000",
        "simulation.duration=-1",
        "simulation.dt=0",
        "simulation.dt=nan",
        "simulation.duration=inf",
        "simulation.seed=-1",
        "simulation.seed=1e30",
        "simulation.substeps=0",
        "simulation.dt=1e-9",
        "simulation.duration=0.0005",
        "simulation.dt=0.0003",
        "initial.eta=[0,0,0,0,1e300]",
        "initial.eta=[0,0,0,0,nan]",
        "initial.eta=[0,0,0,0,inf]",
        "initial.eta=[1e300,0,0,0,0]",
        "initial.eta=[0,0,0,1.6,0]",
        "initial.eta=[0,0]",
        "initial.nu=[1e300,0,0,0,0]",
        "initial.nu=[0,0,0,0,nan]",
        "disturbance.phase=1e300",
        "disturbance.phase=nan",
        "disturbance.scale=1e300",
        "disturbance.scale=-1",
        "vehicle.m=[1e-300,17.5,30,22.5,15]",
        "vehicle.m=[0,17.5,30,22.5,15]",
        "vehicle.m=[-1,1,1,1,1]",
        "vehicle.d=[1e300,30,30,20,20]",
        "vehicle.restoring=1e300",
        "vehicle.m=[1e300,1,1,1,1]",
        "uncertainty.delta=-1",
        "uncertainty.delta=nan",
        'uncertainty.mode="wild"',
        "actuators.limits=[0,1,1]",
        "actuators.limits=[1e300,1e300,1e300]",
        "actuators.limits=[nan,1,1]",
        "reference.x.terms=[[1e308,1e308,0]]",
        "reference.x.terms=[[1,1e300,0]]",
        "reference.x.rate=1e300",
        "reference.x.offset=1e300",
        "reference.x.terms=[[1,1,1e300]]",
        'reference.x.terms="abc"',
        "reference.x.terms=[[1,2]]",
        "reference.q.offset=1",
        "controller.Tc=0",
        "controller.Tc=-1",
        "controller.Tc=nan",
        "controller.Tc=1e300",
        'controller.name="nope"',
        'trigger.name="nope"',
        'plant.name="nope"',
        'plant.model="nope"',
        "metrics.settle_band=[0,0,0]",
        "metrics.settle_band=[nan,1,1]",
        "nosuch.key=1",
        "simulation=1",
        "simulation.nokey=1",
        "simulation.duration",
        "=1",
        "simulation.=1",
        "simulation.duration=[1,2]",
        "simulation.duration=true",
        'simulation.duration="1"',
        "plant.m44=0",
        "simulation.duration={a=1}",
    ]:
        # Q first: the case's own --set comes last and wins
        add("run --set", run + Q + sets(s), BAD if s not in LEGAL else ANY, timeout=60)
    # static / station-keeping references: supported (0/3) or refused (2), never a traceback
    for s in [
        [
            "reference.x.terms=[]",
            "reference.y.terms=[]",
            "reference.z.terms=[]",
            "reference.x.rate=0",
            "reference.y.rate=0",
            "reference.z.rate=0",
        ],
        [
            "reference.x.terms=[]",
            "reference.y.terms=[]",
            "reference.z.terms=[]",
            "reference.x.offset=1.5",
            "reference.y.offset=9.5",
            "reference.z.offset=9.5",
        ],
        [
            "initial.eta=[0,0,0,0,0]",
            "reference.x.terms=[]",
            "reference.y.terms=[]",
            "reference.z.terms=[]",
            "reference.x.offset=0",
            "reference.y.offset=0",
            "reference.z.offset=0",
        ],
    ]:
        add("run static", run + sets(*s) + Q, ANY)
    add(
        "run --plant mujoco m",
        run + ["--plant", "mujoco"] + sets("vehicle.m=[1e-300,1e-300,1e-300,1e-300,1e-300]") + Q,
        BAD,
        timeout=60,
    )
    add(
        "run --plant mujoco m2",
        run + ["--plant", "mujoco"] + sets("vehicle.m=[1e-20,17.5,30,22.5,15]") + Q,
        BAD,
        timeout=60,
    )
    add(
        "run --plant mujoco d", run + ["--plant", "mujoco"] + sets("vehicle.d=[1e300,30,30,20,20]") + Q, ANY, timeout=60
    )
    add(
        "run 200k terms",
        ["run", "--no-progress", "--out", "out", "--scenario", "big.toml"] + Q,
        BAD,
        setup=file_setup(
            "big.toml", 'extends = "paper"\n[reference.x]\nterms = [' + ",".join(["[0.001,1,0]"] * 200000) + "]\n"
        ),
        out=("out", "big.toml"),
        timeout=60,
    )
    add("run --out ''", ["run", "--no-progress", "--out", ""] + Q, BAD, out=())
    add(
        "run --out file",
        ["run", "--no-progress", "--out", "f.txt"] + Q,
        BAD,
        setup=file_setup("f.txt", "x"),
        out=("f.txt",),
    )
    add("run --out unwritable", ["run", "--no-progress", "--out", "/proc/auv-probe"] + Q, BAD, out=())
    add(
        "run --out under file",
        ["run", "--no-progress", "--out", "f.txt/sub"] + Q,
        BAD,
        setup=file_setup("f.txt", "x"),
        out=("f.txt",),
    )
    add("run --plant bad", ["run", "--plant", "nope"] + Q, BAD, out=())
    # ---- scenario files ----
    scen = ["run", "--no-progress", "--out", "out", "--scenario"]
    add("scenario missing", scen + ["nope.toml"] + Q, BAD)
    add("scenario dir", scen + ["d"] + Q, BAD, setup=lambda cwd: (cwd / "d").mkdir(), out=("out", "d"))
    add("scenario empty", scen + ["e.toml"] + Q, BAD, setup=file_setup("e.toml", ""), out=("out", "e.toml"))
    add(
        "scenario binary",
        scen + ["b.toml"] + Q,
        BAD,
        setup=lambda cwd: (cwd / "b.toml").write_bytes(b"\xff\xfe\x00"),
        out=("out", "b.toml"),
    )
    add(
        "scenario malformed",
        scen + ["m.toml"] + Q,
        BAD,
        setup=file_setup("m.toml", "[simulation\n"),
        out=("out", "m.toml"),
    )
    add(
        "extends cycle",
        scen + ["a.toml"] + Q,
        BAD,
        setup=chain(file_setup("a.toml", 'extends = "b.toml"\n'), file_setup("b.toml", 'extends = "a.toml"\n')),
        out=("out", "a.toml", "b.toml"),
    )
    add(
        "extends self",
        scen + ["a.toml"] + Q,
        BAD,
        setup=file_setup("a.toml", 'extends = "a.toml"\n'),
        out=("out", "a.toml"),
    )
    add(
        "extends passwd",
        scen + ["a.toml"] + Q,
        BAD,
        setup=file_setup("a.toml", 'extends = "/etc/passwd"\n'),
        out=("out", "a.toml"),
    )
    add(
        "extends missing",
        scen + ["a.toml"] + Q,
        BAD,
        setup=file_setup("a.toml", 'extends = "zz.toml"\n'),
        out=("out", "a.toml"),
    )
    add("extends int", scen + ["a.toml"] + Q, BAD, setup=file_setup("a.toml", "extends = 3\n"), out=("out", "a.toml"))
    add(
        "extends dir",
        scen + ["a.toml"] + Q,
        BAD,
        setup=chain(file_setup("a.toml", 'extends = "sub"\n'), lambda cwd: (cwd / "sub").mkdir()),
        out=("out", "a.toml", "sub"),
    )
    add(
        "scenario top-level scalar",
        scen + ["a.toml"] + Q,
        BAD,
        setup=file_setup("a.toml", "simulation = 3\n"),
        out=("out", "a.toml"),
    )
    add(
        "scenario reference scalar",
        scen + ["a.toml"] + Q,
        BAD,
        setup=file_setup("a.toml", 'extends = "paper"\nreference = 3\n'),
        out=("out", "a.toml"),
    )
    add(
        "scenario controller scalar",
        scen + ["a.toml"] + Q,
        BAD,
        setup=file_setup("a.toml", 'extends = "paper"\ncontroller = 3\n'),
        out=("out", "a.toml"),
    )
    add(
        "scenario trigger list",
        scen + ["a.toml"] + Q,
        BAD,
        setup=file_setup("a.toml", 'extends = "paper"\ntrigger = [1]\n'),
        out=("out", "a.toml"),
    )
    add(
        "scenario controller name int",
        scen + ["a.toml"] + Q,
        BAD,
        setup=file_setup("a.toml", 'extends = "paper"\n[controller]\nname = 3\n'),
        out=("out", "a.toml"),
    )
    add(
        "scenario date",
        scen + ["a.toml"] + Q,
        BAD,
        setup=file_setup("a.toml", 'extends = "paper"\n[controller]\nTc = 1979-05-27\n'),
        out=("out", "a.toml"),
    )
    # ---- figures / render on damaged run folders ----
    for label, mut in [
        ("truncated", _truncate),
        ("empty", _empty),
        ("garbage", _garbage),
        ("corrupt member", _corrupt_member),
        ("missing key", _missing_key),
        ("bad meta", _bad_meta),
        ("bad toml", _bad_toml),
        ("bad scenario values", _bad_scenario_values),
        ("no scenario", _no_scenario),
        ("npz dir", _dir_npz),
    ]:
        add(
            f"figures {label}",
            ["figures", "good", "--out", "out", "--format", "png"],
            BAD,
            setup=run_dir_setup(mut),
            out=("out", "good"),
        )
        add(
            f"render still {label}",
            ["render", "good", "--still", "out/s.png"],
            BAD | {4},
            setup=run_dir_setup(mut),
            out=("out", "good"),
        )
    add(
        "figures zero-sample run",
        ["figures", "z", "--out", "out", "--format", "png"],
        OK | BAD,
        setup=lambda cwd: subprocess.run(
            [
                sys.executable,
                "-m",
                "auv_mujoco.cli",
                "run",
                "--out",
                "z",
                "--no-progress",
                *sets("reference.x.terms=[[1e308,1e308,0]]"),
                *Q,
            ],
            cwd=cwd,
            capture_output=True,
            env=_env(),
        ),
        out=("out", "z"),
    )
    add("figures missing dir", ["figures", "nope", "--out", "out"], BAD)
    add(
        "figures --out file",
        ["figures", "good", "--out", "f.txt", "--format", "png"],
        BAD,
        setup=chain(run_dir_setup(), file_setup("f.txt", "x")),
        out=("f.txt", "good"),
    )
    add(
        "figures --primary bad",
        ["figures", "good", "--out", "out", "--primary", "zz"],
        BAD,
        setup=run_dir_setup(),
        out=("out", "good"),
    )
    add(
        "figures label count",
        ["figures", "good", "--out", "out", "--label", "a", "--label", "b"],
        BAD,
        setup=run_dir_setup(),
        out=("out", "good"),
    )
    # ---- render ----
    for o in ["x.txt", "noext", "outdir", "out/x.gif"]:
        add(
            f"render --out {o}",
            ["render", "good", "--out", o],
            BAD | OK | {4},
            setup=chain(run_dir_setup(), lambda cwd: (cwd / "outdir").mkdir()),
            out=(o.split("/")[0], "good", "outdir"),
        )
    add(
        "render --still s.txt",
        ["render", "good", "--still", "s.txt"],
        BAD | {4},
        setup=run_dir_setup(),
        out=("s.txt", "good"),
    )
    add(
        "render --still-time 1e9",
        ["render", "good", "--still", "out/s.png", "--still-time", "1e9"],
        BAD | {4},
        setup=run_dir_setup(),
        out=("out", "good"),
    )
    add(
        "render --still-time nan",
        ["render", "good", "--still", "out/s.png", "--still-time", "nan"],
        BAD | {4},
        setup=run_dir_setup(),
        out=("out", "good"),
    )
    add(
        "render --still-time -1",
        ["render", "good", "--still", "out/s.png", "--still-time", "-1"],
        BAD | {4},
        setup=run_dir_setup(),
        out=("out", "good"),
    )
    add(
        "render --model txt",
        ["render", "good", "--still", "out/s.png", "--model", "m.txt"],
        BAD | {4},
        setup=chain(run_dir_setup(), file_setup("m.txt", "hello")),
        out=("out", "good", "m.txt"),
    )
    add(
        "render --model bad xml",
        ["render", "good", "--still", "out/s.png", "--model", "m.xml"],
        BAD | {4},
        setup=chain(
            run_dir_setup(), file_setup("m.xml", "<mujoco><worldbody><geom type='nope'/></worldbody></mujoco>")
        ),
        out=("out", "good", "m.xml"),
    )
    add(
        "render --model missing",
        ["render", "good", "--still", "out/s.png", "--model", "zz.xml"],
        BAD | {4},
        setup=run_dir_setup(),
        out=("out", "good"),
    )
    add(
        "render --width 0",
        ["render", "good", "--still", "out/s.png", "--width", "0"],
        BAD,
        setup=run_dir_setup(),
        out=("out", "good"),
    )
    add(
        "render --fps -1",
        ["render", "good", "--out", "out/v.mp4", "--fps", "-1"],
        BAD,
        setup=run_dir_setup(),
        out=("out", "good"),
    )
    add(
        "render --fps nan",
        ["render", "good", "--out", "out/v.mp4", "--fps", "nan"],
        BAD,
        setup=run_dir_setup(),
        out=("out", "good"),
    )
    add(
        "render --crf 99",
        ["render", "good", "--out", "out/v.mp4", "--crf", "99"],
        BAD,
        setup=run_dir_setup(),
        out=("out", "good"),
    )
    add(
        "render --width 100000",
        ["render", "good", "--still", "out/s.png", "--width", "100000"],
        BAD,
        setup=run_dir_setup(),
        out=("out", "good"),
    )
    add(
        "render run+scenario",
        ["render", "good", "--scenario", "paper", "--still", "out/s.png"],
        BAD,
        setup=run_dir_setup(),
        out=("out", "good"),
    )
    add("render missing run", ["render", "nope", "--still", "out/s.png"], BAD)
    add(
        "render --save-run file",
        ["render", "--still", "out/s.png", "--save-run", "f.txt"] + Q,
        BAD,
        setup=file_setup("f.txt", "x"),
        out=("out", "f.txt"),
    )
    # ---- montecarlo / sweep / pt-study ----
    mc = ["montecarlo", "--no-progress", "--out", "out", "--workers", "1", "--runs", "2"] + Q
    add("montecarlo big seed", mc + ["--seed", "99999999999999999999999"], ANY)
    for extra in [
        ["--seed", "-1"],
        ["--runs", "0"],
        ["--runs", "-5"],
        ["--workers", "0"],
        ["--chunk", "0"],
        ["--log-every", "-1"],
        ["--draw", "position=-1"],
        ["--draw", "nope=1"],
        ["--draw", "position"],
        ["--draw", "position=nan"],
        ["--draw", "position=1e300"],
        ["--draw", "phase=inf"],
        ["--runs", "100000000"],
    ]:
        add(f"montecarlo {' '.join(extra)}", mc + extra, BAD, timeout=60)
    add(
        "montecarlo --out file",
        ["montecarlo", "--no-progress", "--out", "f.txt", "--workers", "1", "--runs", "2"] + Q,
        BAD,
        setup=file_setup("f.txt", "x"),
        out=("f.txt",),
    )
    add(
        "montecarlo --out ''",
        ["montecarlo", "--no-progress", "--out", "", "--workers", "1", "--runs", "2"] + Q,
        BAD,
        out=(),
    )
    sw = ["sweep", "--no-progress", "--out", "out", "--workers", "1"] + Q
    for extra in [
        [],
        ["--grid", "controller.Tc"],
        ["--grid", "controller.Tc=[]"],
        ["--grid", "controller.Tc=[0]"],
        ["--grid", "nope.x=[1]"],
        ["--grid", "controller.Tc=[nan]"],
        ["--grid", "controller.Tc=[1,2]", "--seed", "-1"],
        ["--grid", "simulation.duration=[1e5]"],
    ]:
        add(f"sweep {' '.join(extra)}", sw + extra, BAD, timeout=60)
    add(
        "sweep --out file",
        ["sweep", "--no-progress", "--out", "f.txt", "--grid", "controller.Tc=[2]"] + Q,
        BAD,
        setup=file_setup("f.txt", "x"),
        out=("f.txt",),
    )
    pt = ["pt-study", "--no-progress", "--out", "out", "--workers", "1", "--runs", "1"] + Q
    for extra in [
        ["--tc", "[]"],
        ["--tc", "abc"],
        ["--tc", "[0]"],
        ["--tc", "[nan]"],
        ["--tc", "[inf]"],
        ["--seed", "-1"],
    ]:
        add(f"pt-study {' '.join(extra)}", pt + extra, BAD, timeout=60)
    add(
        "pt-study --out file",
        ["pt-study", "--no-progress", "--out", "f.txt", "--runs", "1", "--workers", "1"] + Q,
        BAD,
        setup=file_setup("f.txt", "x"),
        out=("f.txt",),
    )
    # ---- reproduce ----
    rp = ["reproduce", "--no-progress", "--no-figures", "--out", "out", "--workers", "1"] + Q
    add("reproduce --only bad", rp + ["--only", "zz"], BAD)
    add("reproduce --workers 0", rp + ["--workers", "0"], BAD)
    add("reproduce --set bad", rp + sets("simulation.duration=-1"), BAD)
    add(
        "reproduce --out file",
        ["reproduce", "--no-progress", "--no-figures", "--out", "f.txt", "--workers", "1", "--only", "proposed"] + Q,
        BAD,
        setup=file_setup("f.txt", "x"),
        out=("f.txt",),
    )
    add(
        "reproduce --out ''",
        ["reproduce", "--no-progress", "--no-figures", "--out", "", "--workers", "1", "--only", "proposed"] + Q,
        BAD,
        out=(),
    )
    # ---- acceptance / repairs ----
    for extra in [
        ["--per-reference", "0"],
        ["--per-reference", "-3"],
        ["--workers", "0"],
        ["--seed", "-1"],
        ["--set", "nope"],
        ["--set", "simulation.duration=-1"],
    ]:
        add(f"acceptance {' '.join(extra)}", ["acceptance", "--out", "out/a.md"] + extra, BAD, timeout=60)
    add(
        "acceptance --out dir",
        ["acceptance", "--per-reference", "1", "--out", "d"] + sets("simulation.duration=0.05"),
        BAD,
        setup=lambda cwd: (cwd / "d").mkdir(),
        out=("d",),
        timeout=120,
    )
    for extra in [["--varied", "-1"], ["--workers", "0"], ["--set", "nope"], ["--set", "simulation.duration=-1"]]:
        add(f"repairs {' '.join(extra)}", ["repairs", "--out", "out/r.md"] + extra, BAD, timeout=60)
    add(
        "repairs --out dir",
        ["repairs", "--out", "d"] + sets("simulation.duration=0.05"),
        BAD,
        setup=lambda cwd: (cwd / "d").mkdir(),
        out=("d",),
        timeout=120,
    )
    add(
        "repairs --figures file",
        ["repairs", "--figures", "f.txt"] + sets("simulation.duration=0.05"),
        BAD,
        setup=file_setup("f.txt", "x"),
        out=("f.txt",),
        timeout=120,
    )
    # ---- params ----
    add("params --out dir", ["params", "--out", "d"], BAD, setup=lambda cwd: (cwd / "d").mkdir(), out=("d",))
    add("params --out missing parent", ["params", "--out", "missing/parent/p.md"], OK | BAD, out=("missing",))
    add("params --out ''", ["params", "--out", ""], BAD, out=())
    # ---- crossval ----
    add("crossval --set bad", ["crossval", "--no-closed-loop"] + sets("simulation.duration=-1"), BAD, out=())
    add(
        "crossval m tiny",
        ["crossval", "--no-closed-loop"] + sets("vehicle.m=[1e-300,1,1,1,1]") + Q,
        BAD,
        out=(),
        timeout=60,
    )
    # ---- argparse ----
    add("no command", [], BAD, out=())
    add("unknown command", ["nope"], BAD, out=())
    add("run unknown flag", ["run", "--nope"], BAD, out=())
    return c


# ---------------------------------------------------------------- issue 31, classes 3, 5, 6
def case(klass, args, expect, setup=None, out=("out",), timeout=None, env=None):
    """One case as ``cases()`` builds them; ``env``: extra environment variables ({cwd}: the case's folder)."""
    return {
        "klass": klass,
        "args": list(args),
        "expect": set(expect),
        "setup": setup,
        "out": list(out),
        "timeout": timeout,
        "env": dict(env or {}),
    }


PLUGIN_BASES = {
    "controllers": ("auv_mujoco.controllers.versions", "PaperV1Controller", "compute", "controller"),
    "triggers": ("auv_mujoco.controllers.triggers", "PeriodicTrigger", "update", "trigger"),
    "plants": ("auv_mujoco.components.plants.ode", "AnalyticPlant", "advance", "plant"),
}
PLUGIN_FAULTS = {  # fault -> (module text, class body, entry-point attribute, expected exit)
    "raises on import": ("raise RuntimeError('broken on import')", "", "Broken", BAD),
    "sys.exit(7) on import": ("raise SystemExit(7)", "", "Broken", BAD),
    "no such attribute": ("", "", "Absent", BAD),
    "not a class": ("", "", "NOT_A_CLASS", BAD),
    "malformed entry point": ("", "", ":Broken", BAD),
    "no Params": ("", "    Params = None\n", "Broken", BAD),
    "wrong __init__": ("", "    def __init__(self):\n        pass\n", "Broken", BAD),
    "answers None": ("", "ANSWER None", "Broken", BAD),
    "answers strings": ("", "ANSWER STRINGS", "Broken", BAD),
    "answers NaN": ("", "ANSWER NAN", "Broken", BAD),
    "raises mid-run": ("", "LATE raise ZeroDivisionError('mid-run')", "Broken", FAIL),
    "sys.exit(7) mid-run": ("", "LATE raise SystemExit(7)", "Broken", FAIL),
}
ANSWERS = {
    "controllers": {
        "None": "None",
        "STRINGS": "type(out)(('a', 'b', 'c'), out.velocity_error, out.diagnostics, out.target)",
        "NAN": "type(out)((float('nan'),) * 3, out.velocity_error, out.diagnostics, out.target)",
    },
    "triggers": {
        "None": "None",
        "STRINGS": "(('a',) * 3, out[1], out[2])",
        "NAN": "((float('nan'),) * 3, out[1], out[2])",
    },
    "plants": {
        "None": "None",
        "STRINGS": "type(out)(out.t, ('a',) * 5, out.nu)",
        "NAN": "type(out)(out.t, (float('nan'),) * 5, out.nu)",
    },
}


def plugin_source(kind, fault) -> str:
    module, base, method, _ = PLUGIN_BASES[kind]
    top, body, _, _ = PLUGIN_FAULTS[fault]
    sig = {"compute": "t, eta, nu, reference, saturated", "update": "k, t, output", "advance": "tau, delta"}[method]
    now = "self.state.t" if kind == "plants" else "t"
    call = f"    def {method}(self, {sig}):\n        out = super().{method}({sig})\n"
    if body.startswith("ANSWER"):
        body = call + f"        return {ANSWERS[kind][body.split()[1]]}\n"
    elif body.startswith("LATE"):
        body = call + f"        if {now} >= 0.02 - 1e-9:\n            {body[5:]}\n        return out\n"
    return (
        f"from {module} import {base} as Base\nNOT_A_CLASS = 42\n{top}\n\n\nclass Broken(Base):\n{body or '    pass'}\n"
    )


def install_plugin(kind, fault, name="hostile"):
    """A setup that installs one hostile plugin as ``name`` into ./site (a dist-info and its module)."""

    def setup(cwd: Path):
        site = cwd / "site"
        module = f"hostile_{kind}"
        info = site / f"{module}-1.0.dist-info"
        info.mkdir(parents=True, exist_ok=True)
        (info / "METADATA").write_text(f"Metadata-Version: 2.1\nName: {module}\nVersion: 1.0\n")
        group = "auv_mujoco." + kind
        attr = PLUGIN_FAULTS[fault][2]
        target = f"{module}:{attr}" if not attr.startswith(":") else f"{module}:{attr}"
        (info / "entry_points.txt").write_text(f"[{group}]\n{name} = {target}\n")
        (site / f"{module}.py").write_text(plugin_source(kind, fault))

    return setup


def plugin_cases():
    """Class 3: each hostile plugin of each kind, used (exit 2 before simulating, or 3 mid-run), and not used."""
    c = []
    short = sets("simulation.duration=0.03", 'trigger.name="periodic"')
    site = {"PYTHONPATH": "{cwd}/site"}
    for kind, (_, _, _, section) in PLUGIN_BASES.items():
        for fault, (_, _, _, expect) in PLUGIN_FAULTS.items():
            if kind == "plants" and fault == "no Params":
                continue
            args = ["run", "--no-progress", "--out", "out", *short, "--set", f'{section}.name="hostile"']
            c.append(case(f"plugin {section} {fault}", args, expect, install_plugin(kind, fault), env=site))
        # a broken plugin never takes down what does not use it
        broken = install_plugin(kind, "raises on import")
        c.append(case(f"params with a broken {section}", ["params"], OK, broken, out=(), env=site))
        c.append(
            case(
                f"run beside a broken {section}", ["run", "--no-progress", "--out", "out", *short], OK, broken, env=site
            )
        )
    return c


def _inputs_csv(t_last):
    return file_setup("in.csv", f"t,tau_u,tau_q,tau_r\n0,1,0,0\n{t_last:g},0,0,0\n")


def resource_cases():
    """Class 6: work over a named limit, logs over memory, and the other tracebacks (environment, TOML)."""
    c = []
    grid = "[" + ",".join(str(i + 1) for i in range(1000)) + "]"
    seeds = "[" + ",".join(str(i) for i in range(1000)) + "]"
    c.append(case("openloop 1e5 s CSV", ["openloop", "--inputs", "in.csv", "--out", "out"], BAD, _inputs_csv(1e5)))
    c.append(
        case(
            "remus100 crossflow_strips 1e9",
            ["run", "--no-progress", "--scenario", "remus100", "--out", "out"]
            + sets("remus100.crossflow_strips=1000000000"),
            BAD,
        )
    )
    c.append(
        case(
            "sweep 1e6 grid",
            [
                "sweep",
                "--no-progress",
                "--out",
                "out",
                "--grid",
                f"controller.Tc={grid}",
                "--grid",
                f"simulation.seed={seeds}",
            ],
            BAD,
            timeout=60,
        )
    )
    c.append(
        case(
            "montecarlo 3000 runs log every 1",
            ["montecarlo", "--no-progress", "--runs", "3000", "--log-every", "1", "--out", "out"],
            BAD,
        )
    )
    c.append(
        case(
            "sweep logs over memory",
            [
                "sweep",
                "--no-progress",
                "--out",
                "out",
                "--runs",
                "1500",
                "--log-every",
                "1",
                "--grid",
                "controller.Tc=[2,5]",
            ],
            BAD,
        )
    )
    deep = "[" * 3000 + "]" * 3000
    c.append(
        case(
            "deeply nested TOML file",
            ["run", "--no-progress", "--scenario", "deep.toml", "--out", "out"],
            BAD,
            file_setup("deep.toml", f"[controller]\nname = {deep}\n"),
        )
    )
    c.append(
        case("deeply nested --set", ["run", "--no-progress", "--out", "out", "--set", f"controller.Tc={deep}"], BAD)
    )
    c.append(
        case(
            "MUJOCO_GL=bogus --plant mujoco",
            ["run", "--no-progress", "--plant", "mujoco", "--out", "out", *Q],
            BAD,
            env={"MUJOCO_GL": "bogus"},
        )
    )
    c.append(
        case("NUMBA_NUM_THREADS=0", ["run", "--no-progress", "--out", "out", *Q], BAD, env={"NUMBA_NUM_THREADS": "0"})
    )
    c.append(
        case(
            "NUMBA_DISABLE_JIT=yes", ["run", "--no-progress", "--out", "out", *Q], BAD, env={"NUMBA_DISABLE_JIT": "yes"}
        )
    )
    c.append(case("PYTHONIOENCODING=ascii params", ["params"], OK, out=(), env={"PYTHONIOENCODING": "ascii"}))
    c.append(
        case(
            "limit variable 0",
            ["openloop", "--inputs", "in.csv", "--out", "out"],
            BAD,
            _inputs_csv(1.0),
            env={"AUV_MUJOCO_OPENLOOP_STEPS": "0"},
        )
    )
    for address in ("127.0.0.1", "not a url", "inproc://", "tls://", "tls://10.0.0.1:8786", "tcp://:8786"):
        c.append(
            case(
                f"dask address {address!r}",
                ["montecarlo", "--no-progress", "--runs", "2", "--executor", f"dask={address}", "--out", "out", *Q],
                BAD,
                timeout=60,
            )
        )
    return c


def _env():
    return dict(os.environ, MUJOCO_GL=os.environ.get("MUJOCO_GL", "egl"), PYTHONWARNINGS="ignore")


def snapshot(root: Path) -> dict:
    files = {}
    for p in root.rglob("*"):
        try:
            if p.is_file():
                st = p.stat()
                files[str(p.relative_to(root))] = (st.st_size, st.st_mtime_ns)
        except OSError:
            pass
    return files


def outside(before: dict, after: dict, allowed) -> list[str]:
    out = []
    for name, meta in after.items():
        if before.get(name) == meta:
            continue
        if any(name == a or name.startswith(a.rstrip("/") + "/") for a in allowed):
            continue
        out.append(name)
    return sorted(out)


def run_case(case, timeout):
    cwd = Path(tempfile.mkdtemp(prefix="probe-"))
    try:
        if case["setup"]:
            case["setup"](cwd)
        before = snapshot(cwd)
        t0 = time.perf_counter()
        cmd = [sys.executable, "-m", "auv_mujoco.cli", *case["args"]]
        env = dict(_env(), **{k: v.replace("{cwd}", str(cwd)) for k, v in case.get("env", {}).items()})
        proc = subprocess.Popen(
            cmd, cwd=cwd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env, start_new_session=True
        )
        try:
            stdout, stderr = proc.communicate(timeout=case["timeout"] or timeout)
            rc = proc.returncode
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            stdout, stderr = proc.communicate()
            rc = None
        wall = time.perf_counter() - t0
        wrote = outside(before, snapshot(cwd), case["out"])
        if rc is None:
            klass = "hang"
        elif "Traceback (most recent call last)" in stderr or rc not in (0, 2, 3, 4, 5, 130):
            klass = "crash"
        elif rc not in case["expect"]:
            klass = "wrong"
        elif wrong_output(case, cwd):
            klass = "wrong"
        elif wrote:
            klass = "outside"
        else:
            klass = "ok"
        last = [ln for ln in stderr.strip().splitlines() if ln.strip()][-1:] or [""]
        return {
            "case": case["klass"],
            "args": case["args"][:12],
            "rc": rc,
            "class": klass,
            "wall": round(wall, 1),
            "outside": wrote,
            "stderr_tail": last[0][:300],
        }
    finally:
        for p in cwd.rglob("*"):
            try:
                os.chmod(p, 0o755)
            except OSError:
                pass
        shutil.rmtree(cwd, ignore_errors=True)


def wrong_output(case, cwd) -> bool:
    return False


# ---------------------------------------------------------------- data-loss probes
def _load_ok(d: Path) -> tuple[bool, str]:
    code = (
        "import sys, json; from auv_mujoco.engine.results import Results; r = Results.load(sys.argv[1]); "
        "s = json.load(open(sys.argv[1] + '/summary.json')); "
        "assert s['samples'] == r.samples, ('summary/npz mismatch', s['samples'], r.samples)"
    )
    p = subprocess.run([sys.executable, "-c", code, str(d)], capture_output=True, text=True, env=_env())
    return p.returncode == 0, p.stderr.strip().splitlines()[-1:] if p.returncode else ""


def lost_cases():
    """(name, function(cwd) -> problem or None)."""

    def interrupted_save(cwd):
        base = [sys.executable, "-m", "auv_mujoco.cli", "run", "--no-progress", "--out", "r"]
        subprocess.run(base + ["--set", "simulation.duration=0.05"], cwd=cwd, capture_output=True, env=_env())
        problems = []
        for delay in (0.3, 0.6, 0.9, 1.2, 1.5):
            p = subprocess.Popen(
                base + ["--set", "simulation.duration=2"],
                cwd=cwd,
                stdout=subprocess.DEVNULL,
                stderr=subprocess.DEVNULL,
                env=_env(),
            )
            # interrupt while saving: wait until the process is past simulating (a 2 s run), roughly
            time.sleep(delay + 1.0)
            p.send_signal(signal.SIGINT)
            p.wait()
            ok, why = _load_ok(cwd / "r")
            if not ok:
                problems.append(f"after SIGINT at +{delay + 1.0:.1f}s: {why}")
        return "; ".join(problems) or None

    def concurrent(cwd):
        base = [sys.executable, "-m", "auv_mujoco.cli", "run", "--no-progress", "--out", "r"]
        problems = []
        for i in range(3):
            ps = [
                subprocess.Popen(
                    base + ["--set", f"simulation.duration={d}"],
                    cwd=cwd,
                    stdout=subprocess.DEVNULL,
                    stderr=subprocess.DEVNULL,
                    env=_env(),
                )
                for d in (0.5, 0.5)
            ]
            for p in ps:
                p.wait()
            ok, why = _load_ok(cwd / "r")
            if not ok:
                problems.append(f"try {i}: {why}")
        return "; ".join(problems) or None

    def unwritable_summary(cwd):
        base = [sys.executable, "-m", "auv_mujoco.cli", "run", "--no-progress", "--out", "r"]
        subprocess.run(base + ["--set", "simulation.duration=0.05"], cwd=cwd, capture_output=True, env=_env())
        (cwd / "r" / "summary.json").unlink()
        (cwd / "r" / "summary.json").mkdir()
        p = subprocess.run(
            base + ["--set", "simulation.duration=0.1"], cwd=cwd, capture_output=True, text=True, env=_env()
        )
        if "Traceback" in p.stderr:
            return "traceback"
        import numpy as np

        try:
            with np.load(cwd / "r" / "results.npz") as z:
                n = z["time"].shape[0]
        except Exception as err:  # noqa: BLE001
            return f"results.npz unloadable: {err}"
        if n != 51 and (cwd / "r" / "summary.json").is_dir():
            return f"new results.npz ({n} samples) beside the old (unwritable) summary"
        return None

    def stale_figures(cwd):
        base = [sys.executable, "-m", "auv_mujoco.cli"]
        subprocess.run(base + ["run", "--no-progress", "--out", "r", *Q], cwd=cwd, capture_output=True, env=_env())
        # the run's own figures (auv-track figures: named in the run's manifest) go with the run
        subprocess.run(base + ["figures", "r", "--format", "png"], cwd=cwd, capture_output=True, env=_env())
        subprocess.run(base + ["run", "--no-progress", "--out", "r", *Q], cwd=cwd, capture_output=True, env=_env())
        if (cwd / "r" / "figures").exists():
            return "stale figures/ of the earlier run kept beside the new results"
        return None

    def render_interrupt(cwd):
        base = [sys.executable, "-m", "auv_mujoco.cli"]
        subprocess.run(
            base + ["run", "--no-progress", "--out", "r", "--set", "simulation.duration=5"],
            cwd=cwd,
            capture_output=True,
            env=_env(),
        )
        p = subprocess.run(
            base + ["render", "r", "--out", "v.mp4", "--width", "64", "--height", "48", "--no-panel"],
            cwd=cwd,
            capture_output=True,
            env=_env(),
        )
        if p.returncode != 0:
            return None  # no GL here: nothing to probe
        good = (cwd / "v.mp4").read_bytes()
        p = subprocess.Popen(
            base + ["render", "r", "--out", "v.mp4", "--width", "320", "--height", "240", "--fps", "200"],
            cwd=cwd,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
            env=_env(),
        )
        time.sleep(4.0)
        p.send_signal(signal.SIGINT)
        p.wait()
        if p.returncode == 0:
            return None  # the render finished before the interrupt: nothing to judge
        if (cwd / "v.mp4").read_bytes() != good:
            return "SIGINT during render replaced the good video"
        return None

    return [
        ("interrupted save", interrupted_save),
        ("concurrent runs", concurrent),
        ("unwritable summary", unwritable_summary),
        ("stale figures", stale_figures),
        ("render interrupt", render_interrupt),
    ]


# ---------------------------------------------------------------- issue 31, classes 1, 2, 4 and 8
# Each group is a function returning (name, probe) pairs; a probe(cwd) returns a problem (text) or None.
# They run in a fresh temporary folder each, like the data-loss probes; main() counts them by class.
CLI = [sys.executable, "-m", "auv_mujoco.cli"]


def _cli(cwd, *args, timeout=180):
    return subprocess.run([*CLI, *args], cwd=cwd, capture_output=True, text=True, env=_env(), timeout=timeout)


def _py(cwd, code, *args, timeout=180):
    return subprocess.run(
        [sys.executable, "-c", code, *args], cwd=cwd, capture_output=True, text=True, env=_env(), timeout=timeout
    )


def _tree(d: Path) -> dict:
    """Every entry under d: bytes for files, the target for links."""
    out = {}
    for p in sorted(d.rglob("*")):
        rel = p.relative_to(d).as_posix()
        out[rel] = ("link", os.readlink(p)) if p.is_symlink() else "dir" if p.is_dir() else p.read_bytes()
    return out


def _refused_untouched(cwd, d: Path, args, expect=2) -> str | None:
    """Run args against folder d: exit ``expect``, no traceback, d byte for byte as it was, no partial."""
    before = _tree(d) if d.exists() else None
    partials = {q for q in d.parent.rglob("*") if ".partial-" in q.name}  # the user's own, if any
    p = _cli(cwd, *args)
    if "Traceback" in p.stderr:
        return "traceback: " + p.stderr.strip().splitlines()[-1][:200]
    if p.returncode != expect:
        return f"exit {p.returncode}, expected {expect}: {(p.stderr.strip().splitlines() or [''])[-1][:200]}"
    if before is not None and _tree(d) != before:
        return f"{d.name} changed"
    partial = [q.name for q in d.parent.rglob("*") if ".partial-" in q.name and q not in partials]
    if partial:
        return f"left {partial[:2]}"
    return None


SHORT = [*Q, "--no-progress"]
# every folder-writing command, with arguments that would do real work if the folder check came late
FOLDER_COMMANDS = {
    "run": ["run", *SHORT, "--out"],
    "montecarlo": ["montecarlo", "--runs", "2", "--workers", "1", *SHORT, "--out"],
    "sweep": ["sweep", "--grid", "controller.Tc=[2,3]", "--runs", "1", "--workers", "1", *SHORT, "--out"],
    "pt-study": ["pt-study", "--runs", "1", "--workers", "1", *SHORT, "--out"],
    "reach": ["reach", "--runs", "1", "--workers", "1", *SHORT, "--out"],
    "hinf": ["hinf", "--quick", "--workers", "1", "--no-progress", "--out"],
    "triggers": ["triggers", "--quick", "--workers", "1", "--no-progress", "--out"],
    "reproduce": ["reproduce", "--only", "proposed", "--workers", "1", *SHORT, "--out"],
    "robustness": ["robustness", "--starts", "1", "--no-progress", "--out"],
    "render --save-run": ["render", *Q, "--no-progress", "--still", "s.png", "--save-run"],
    "repairs --figures": ["repairs", "--workers", "1", "--json", "--figures"],
}
FOREIGN = ["figures/chapter3.tex", "holiday.mp4", ".notes.partial-1", "notes.md", "manifest.json"]


def output_folder_probes():
    """Class 1: a folder holding anything the command did not write is refused (exit 2) before work,
    untouched, whoever writes it (each command, reproduce's run folders, the library's save())."""
    probes = []
    for command, args in FOLDER_COMMANDS.items():
        for foreign in FOREIGN:

            def probe(cwd, args=args, foreign=foreign):
                d = cwd / "D"
                (d / foreign).parent.mkdir(parents=True, exist_ok=True)
                (d / foreign).write_text("the user's own")
                return _refused_untouched(cwd, d, [*args, "D"])

            probes.append((f"foreign {foreign} in {command}'s folder", probe))

    def another_commands(cwd):  # montecarlo's folder is refused by every other command
        if _cli(cwd, *FOLDER_COMMANDS["montecarlo"], "D").returncode != 0:
            return "montecarlo did not run"
        problems = [
            f"{c}: {why}"
            for c, a in FOLDER_COMMANDS.items()
            if c != "montecarlo" and (why := _refused_untouched(cwd, cwd / "D", [*a, "D"]))
        ]
        return "; ".join(problems) or None

    def reproduce_subfolder(cwd):
        if _cli(cwd, *FOLDER_COMMANDS["reproduce"], "D", "--no-figures").returncode != 0:
            return "reproduce did not run"
        (cwd / "D" / "runs" / "proposed" / "notes.md").write_text("mine")
        return _refused_untouched(cwd, cwd / "D", [*FOLDER_COMMANDS["reproduce"], "D"])

    def library_save(cwd):  # the Gymnasium env's episode_results().save and Results.save
        (cwd / "D").mkdir()
        (cwd / "D" / "thesis.tex").write_text("mine")
        code = (
            "import sys\nfrom auv_mujoco.base.errors import OutputFolderError\nfrom auv_mujoco.envs.tracking import TrackingEnv\n"
            "env = TrackingEnv(record=True)\nenv.reset(seed=1)\nenv.step(env.action_space.sample())\n"
            "try:\n    env.episode_results().save('D')\nexcept OutputFolderError as err:\n    print('refused', err)\n"
        )
        p = _py(cwd, code)
        if "refused" not in p.stdout:
            return f"not refused: {p.stdout[-200:]} {p.stderr.strip()[-200:]}"
        return None if (cwd / "D" / "thesis.tex").read_text() == "mine" else "thesis.tex changed"

    def symlinked_out(cwd):
        (cwd / "real").mkdir()
        (cwd / "link").symlink_to("real")
        for _ in range(2):
            if _cli(cwd, *FOLDER_COMMANDS["run"], "link").returncode not in (0, 3):
                return "run through a link failed"
        if not (cwd / "link").is_symlink() or not (cwd / "real" / "results.npz").is_file():
            return "the link was replaced"
        left = [q.name for q in cwd.iterdir() if ".partial-" in q.name]
        return f"left {left}" if left else None

    def dangling(cwd):
        (cwd / "dangling").symlink_to("nowhere")
        return _refused_untouched(cwd, cwd / "dangling", [*FOLDER_COMMANDS["run"], "dangling"])

    def too_long(cwd):
        return _refused_untouched(cwd, cwd / ("n" * 250), [*FOLDER_COMMANDS["run"], "n" * 250]) or _refused_untouched(
            cwd, cwd / "x", [*FOLDER_COMMANDS["run"], "/".join(["d" * 100] * 45)]
        )

    def read_only(cwd):
        if os.geteuid() == 0:
            return None  # root writes into read-only folders: nothing to probe
        (cwd / "ro").mkdir()
        (cwd / "ro").chmod(0o555)
        return _refused_untouched(cwd, cwd / "ro", [*FOLDER_COMMANDS["run"], "ro/run"])

    probes += [
        ("another command's folder", another_commands),
        ("reproduce's run folder with a note", reproduce_subfolder),
        ("the library's save()", library_save),
        ("symlinked --out", symlinked_out),
        ("dangling symlink --out", dangling),
        ("too-long --out names", too_long),
        ("read-only --out", read_only),
    ]
    return probes


FAILING_WRITER = r"""
import errno, sys
from pathlib import Path
import auv_mujoco.io.render as render
from auv_mujoco.cli.main import main
how = sys.argv[1]
real = render._writer
def trailer_fails(path, *a, **k):
    w = real(path, *a, **k)
    class Writer:
        def send(self, frame):
            return w.send(frame)
        def close(self):  # ffmpeg: "No space left on device" writing the moov atom; close() returns anyway
            w.close()
            data = Path(path).read_bytes()
            Path(path).write_bytes(data[: len(data) // 3])
    return Writer()
def no_space(*a, **k):
    raise OSError(errno.ENOSPC, "No space left on device")
if how == "video":
    render._writer = trailer_fails
elif how == "still":
    import imageio.v3
    imageio.v3.imwrite = no_space
elif how == "results":
    import auv_mujoco.engine.results as results
    results.write_npz = no_space
sys.exit(main(sys.argv[2:]))
"""


def writer_close_probes():
    """Class 2: a writer that fails (a full disk) is exit 5, the earlier file kept, never "wrote"."""

    def case(how, target, args):
        def probe(cwd):
            if _cli(cwd, "run", *SHORT, "--out", "r").returncode not in (0, 3):
                return "run failed"
            t = cwd / target
            if how != "results":
                gl = _cli(cwd, "render", "r", "--still", "probe.png", "--width", "64", "--height", "48", "--no-panel")
                if gl.returncode == 4:
                    return None  # no GL here: nothing to probe
                t.write_bytes(b"the earlier, good file")
            before = _tree(cwd / "r")
            earlier = t.read_bytes()
            p = _py(cwd, FAILING_WRITER, how, *args)
            if "Traceback" in p.stderr:
                return "traceback"
            if p.returncode != 5:
                return f"exit {p.returncode}, expected 5"
            if "wrote" in p.stdout or "saved to" in p.stdout:
                return "said it wrote"
            if "unchanged" in p.stderr and how != "results":
                return "claims every earlier result unchanged"
            if t.read_bytes() != earlier or (how == "results" and _tree(cwd / "r") != before):
                return "the earlier file was replaced"
            return None

        return probe

    small = ["--width", "64", "--height", "48", "--no-panel", "--no-progress"]
    return [
        ("video trailer on a full disk", case("video", "r/run.mp4", ["render", "r", *small])),
        ("still on a full disk", case("still", "s.png", ["render", "r", "--still", "s.png", *small])),
        ("results on a full disk", case("results", "r/results.npz", ["run", *SHORT, "--out", "r"])),
        (
            "video after --save-run on a full disk",
            case("video", "v.mp4", ["render", *Q, "--save-run", "saved", "--out", "v.mp4", *small]),
        ),
    ]


DAMAGE = r"""
import io, json, struct, sys, zipfile
import numpy as np
path, how = sys.argv[1], sys.argv[2]
with zipfile.ZipFile(path) as zf:
    entries = {i.filename: zf.read(i) for i in zf.infolist()}
def npy(a):
    b = io.BytesIO(); np.lib.format.write_array(b, np.asarray(a), allow_pickle=True); return b.getvalue()
def load(name):
    return np.load(io.BytesIO(entries[name]), allow_pickle=False)
meta = json.loads(str(load("_meta.npy")))
if how == "huge-header":  # claims 3.6 TiB
    h = repr({"descr": "<f8", "fortran_order": False, "shape": (2**39, 900)}).encode()
    h += b" " * (-(len(h) + 11) % 64) + b"\n"
    entries["eta.npy"] = b"\x93NUMPY\x01\x00" + struct.pack("<H", len(h)) + h
elif how == "bomb":  # a small file that inflates to gigabytes
    entries["eta.npy"] = npy(np.zeros((10**9 // 5, 5)))  # deflated below: ~8 GB of zeros
elif how == "complex":
    entries["eta.npy"] = npy(load("eta.npy").astype(complex))
elif how == "string-eta":
    entries["eta.npy"] = npy(load("eta.npy").astype(str))
elif how == "failure-type":
    meta["failure"] = "it broke"; entries["_meta.npy"] = npy(np.array(json.dumps(meta)))
elif how == "wall-type":
    meta["wall_time_s"] = "1 s"; entries["_meta.npy"] = npy(np.array(json.dumps(meta)))
elif how == "nan-time":
    t = load("time.npy").copy(); t[3] = np.nan; entries["time.npy"] = npy(t)
elif how == "reversed-time":
    entries["time.npy"] = npy(load("time.npy")[::-1].copy())
with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as zf:
    for name, raw in entries.items():
        zf.writestr(name, raw)
"""
DAMAGES = ("huge-header", "complex", "string-eta", "failure-type", "wall-type", "nan-time", "reversed-time")


def damaged_data_probes():
    """Class 4: damaged saved data is exit 2 naming the file (and the field), for every reader."""
    readers = {
        "render --still": ["render", "r", "--still", "s.png", "--width", "64", "--height", "48", "--no-panel"],
        "figures": ["figures", "r", "--format", "png"],
        "view": ["view", "r", "--seconds", "0.1"],
    }
    probes = []
    for how in DAMAGES:
        for reader, args in readers.items():

            def probe(cwd, how=how, args=args):
                if _cli(cwd, "run", *SHORT, "--out", "r").returncode not in (0, 3):
                    return "run failed"
                _py(cwd, DAMAGE, "r/results.npz", how)
                p = _cli(cwd, *args, timeout=120)
                if "Traceback" in p.stderr or "MemoryError" in p.stderr:
                    return "traceback"
                if p.returncode == 4 or (args[0] == "view" and "DISPLAY" in p.stderr):
                    return None  # no GL or display here: the reader never opened the run
                if p.returncode != 2 or "results.npz" not in p.stderr:
                    return f"exit {p.returncode}: {(p.stderr.strip().splitlines() or [''])[-1][:160]}"
                return None

            probes.append((f"{how} results.npz read by {reader}", probe))
    return probes


PLUGIN_EXIT = r"""
import sys
from auv_mujoco.cli import main as cli
from auv_mujoco.cli.commands import params
def plugin(args):
    sys.exit(7)
params.main = plugin
sys.exit(cli.main(["params"]))
"""
SIGTERM_SAVE = r"""
import os, signal, sys
import auv_mujoco.engine.results as results
from auv_mujoco.cli.main import main
real = results.write_npz
def terminated(path, arrays, **k):
    real(path, arrays, **k)
    os.kill(os.getpid(), signal.SIGTERM)
results.write_npz = terminated
sys.exit(main(sys.argv[1:]))
"""


def contract_probes():
    """Class 8: exit codes, SIGTERM, the messages, seeds, the distance mean's reduction order."""

    def documented(cwd):
        from auv_mujoco.cli.main import EXIT_CODES

        root = Path(__file__).resolve().parents[1]
        text = (root / "docs" / "cli.md").read_text()
        para = text[text.index("Exit codes:") :].split("\n\n")[0]
        import re

        codes = {int(n) for n in re.findall(r"\*\*(\d+)\*\*", para)}
        return None if codes == set(EXIT_CODES) else f"documented {sorted(codes)}, used {sorted(EXIT_CODES)}"

    def plugin_exit(cwd):
        p = _py(cwd, PLUGIN_EXIT)
        return None if p.returncode == 1 and "sys.exit" in p.stderr else f"exit {p.returncode}"

    def sigterm(cwd):
        if _cli(cwd, "run", *SHORT, "--out", "r").returncode not in (0, 3):
            return "run failed"
        before = _tree(cwd / "r")
        p = _py(cwd, SIGTERM_SAVE, "run", *SHORT, "--out", "r")
        if p.returncode != 130:
            return f"exit {p.returncode}"
        left = [q.name for q in cwd.iterdir() if ".partial-" in q.name]
        return f"left {left}" if left else (None if _tree(cwd / "r") == before else "r changed")

    def names(args, field):
        def probe(cwd):
            p = _cli(cwd, *args)
            return (
                None if p.returncode == 2 and f"{field} = " in p.stderr else f"exit {p.returncode}: {p.stderr[-160:]}"
            )

        return probe

    def reduction(cwd):
        import csv

        means = []
        for extra in ([], ["--chunk", "1"], ["--engine", "python"]):
            out = f"mc{len(means)}"
            args = ["montecarlo", "--runs", "3", "--workers", "1", "--set", "simulation.duration=2", "--no-progress"]
            if _cli(cwd, *args, *extra, "--out", out).returncode != 0:
                return "montecarlo failed"
            with open(cwd / out / "runs.csv", newline="") as f:
                means.append([row["distance_to_reference.mean"] for row in csv.DictReader(f)])
        return None if means[0] == means[1] == means[2] else f"differ: {means}"

    return [
        ("every exit code documented", documented),
        ("a plugin's sys.exit(7)", plugin_exit),
        ("SIGTERM while saving", sigterm),
        ("repairs --envelope -1 names --envelope", names(["repairs", "--envelope", "-1"], "--envelope")),
        (
            "crossval on REMUS names vehicle.model",
            names(["crossval", "--scenario", "remus100-tracking"], "vehicle.model"),
        ),
        ("a seed above 2^64 (--set)", names(["run", *SHORT, "--set", f"simulation.seed={2**64}"], "simulation.seed")),
        ("a seed above 2^64 (--seed)", names(["montecarlo", "--seed", str(2**64)], "--seed")),
        ("--chunk 1 / --engine python distance mean", reduction),
    ]


PROBE_GROUPS = {
    "output folders (31.1)": output_folder_probes,
    "writers' close (31.2)": writer_close_probes,
    "damaged data (31.4)": damaged_data_probes,
    "contracts (31.8)": contract_probes,
}


def run_probe(group, name, fn):
    cwd = Path(tempfile.mkdtemp(prefix="probe-31-"))
    try:
        problem = fn(cwd)
    except subprocess.TimeoutExpired:
        problem = "hang"
    except Exception as err:  # noqa: BLE001
        problem = f"probe error: {err!r}"
    finally:
        for q in cwd.rglob("*"):
            with contextlib.suppress(OSError):
                os.chmod(q, 0o755, follow_symlinks=False) if not q.is_symlink() else None
        shutil.rmtree(cwd, ignore_errors=True)
    return {
        "case": f"{group}: {name}",
        "args": [],
        "rc": None,
        "class": "bad" if problem else "ok",
        "wall": 0,
        "outside": [],
        "stderr_tail": problem or "",
    }


def _free_port() -> int:
    import socket

    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


def _dask_cluster(cwd, workers=1, address=None):
    """A dask scheduler (None if ``address`` names a running one) and ``workers`` worker processes (no
    nanny: a killed worker stays dead); (address, scheduler, workers)."""
    bin_dir = Path(sys.executable).parent
    quiet = dict(stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, cwd=cwd, env=_env(), start_new_session=True)
    scheduler = None
    if address is None:
        port = _free_port()
        address = f"tcp://127.0.0.1:{port}"
        scheduler = subprocess.Popen(
            [str(bin_dir / "dask"), "scheduler", "--port", str(port), "--no-dashboard"], **quiet
        )
        time.sleep(4.0)
    procs = [
        subprocess.Popen(
            [str(bin_dir / "dask"), "worker", address, "--nthreads", "1", "--no-nanny", "--no-dashboard"], **quiet
        )
        for _ in range(workers)
    ]
    time.sleep(6.0)
    return address, scheduler, procs


def _stop(*procs):
    for p in procs:
        if p is None:
            continue
        if p.poll() is None:
            os.killpg(p.pid, signal.SIGKILL)
        p.wait()


def robust_cases():
    """(name, function(cwd) -> problem or None) for the cache, the dask executor and interrupts."""
    study = ["montecarlo", "--no-progress", "--runs", "8", "--chunk", "1", "--out", "mc"] + sets(
        "simulation.duration=3"
    )
    base = [sys.executable, "-m", "auv_mujoco.cli"]

    def damaged_cache(cwd):
        from auv_mujoco.core import jit

        if jit.CACHE is None:
            return None
        copy = cwd / "cache" / Path(jit.CACHE).name
        shutil.copytree(jit.CACHE, copy)
        # every copy of the compiled closed loop's 5-DOF stage, which every paper run loads: the cache folder
        # holds one sub-folder per source path (each checkout or install of the same sources), and the one
        # this run loads is not the largest file's in general
        files = sorted(copy.rglob("kernel.run_chunk-*.nbc"))
        if not files:
            return None
        for victim in files:
            victim.write_bytes(victim.read_bytes()[: victim.stat().st_size // 2])
        env = dict(_env(), NUMBA_CACHE_DIR=str(cwd / "cache"), PYTHONWARNINGS="default")
        p = subprocess.run(
            base + ["run", "--no-progress", "--out", "r", *Q],
            cwd=cwd,
            capture_output=True,
            text=True,
            env=env,
            timeout=900,
        )
        if "Traceback" in p.stderr or p.returncode != 0:
            return f"rc={p.returncode}: {p.stderr.strip().splitlines()[-1:]}"
        if "compiling anew" not in p.stderr:
            return f"no warning for the damaged {', '.join(sorted({f.name for f in files}))}"
        ok, why = _load_ok(cwd / "r")
        return None if ok else f"results after the damaged cache: {why}"

    def sabotaged(cwd, args, sabotage, patience, what, env=None, allowed=(0, 3)):
        """Start ``args``, wait until it works, ``sabotage()``, and give it ``patience`` s to stop:
        (problem or None, exit code)."""
        p = subprocess.Popen(
            base + args, cwd=cwd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True, env=env or _env()
        )
        time.sleep(25.0)
        sabotage(p)
        t0 = time.perf_counter()
        try:
            _, err = p.communicate(timeout=patience)
        except subprocess.TimeoutExpired:
            p.kill()
            p.communicate()
            return f"hang: still running {patience:g} s after {what}", None
        if "Traceback" in err or p.returncode not in allowed:
            last = err.strip().splitlines()[-1:]
            return f"rc={p.returncode} {time.perf_counter() - t0:.0f} s after {what}: {last}", p.returncode
        return None, p.returncode

    def killed_only_worker(cwd):
        address, scheduler, workers = _dask_cluster(cwd)
        try:
            env = dict(_env(), AUV_MUJOCO_WORKERLESS_SECONDS="10")
            args = study + ["--executor", f"dask={address}"]
            problem, rc = sabotaged(cwd, args, lambda p: _stop(*workers), 90, "its only worker was killed", env)
            if problem or rc != 3:
                return problem
            kept = len(list((cwd / "mc" / ".resume").glob("chunk-*.json")))
            _, _, workers = _dask_cluster(cwd, address=address)
            again = subprocess.run(base + args, cwd=cwd, capture_output=True, text=True, env=env, timeout=300)
            if again.returncode != 0:
                return f"rerun after the lost worker: rc={again.returncode} {again.stderr.strip().splitlines()[-1:]}"
            if (cwd / "mc" / ".resume").exists():
                return "the rerun completed but left .resume/"
            return None if kept else "no finished chunk was kept"
        finally:
            _stop(scheduler, *workers)

    def killed_scheduler(cwd):
        address, scheduler, workers = _dask_cluster(cwd, workers=2)
        try:
            args = study + ["--executor", f"dask={address}"]
            return sabotaged(cwd, args, lambda p: _stop(scheduler), 120, "the scheduler was killed")[0]
        finally:
            _stop(scheduler, *workers)

    def interrupt_dask(cwd):
        args = study + ["--executor", "dask", "--workers", "2"]
        return sabotaged(cwd, args, lambda p: p.send_signal(signal.SIGINT), 30, "Ctrl-C", allowed=(0, 130))[0]

    def interrupt_mujoco_compile(cwd):
        run = base + ["run", "--no-progress", "--plant", "mujoco", "--out", "r", *Q]
        subprocess.run(run, cwd=cwd, capture_output=True, env=_env(), timeout=300)
        if not (cwd / "r" / "results.npz").exists():
            return None
        good = (cwd / "r" / "results.npz").read_bytes()
        problems = []
        # from 2 s: earlier, the interpreter is still importing the package (gymnasium's registration in
        # auv_mujoco/__init__.py), where Python's own KeyboardInterrupt traceback is all there is (issue 31, open)
        for delay in (2.0, 3.0, 4.0, 5.0, 6.0, 8.0):
            p = subprocess.Popen(run, cwd=cwd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True, env=_env())
            time.sleep(delay)
            interrupted = p.poll() is None
            p.send_signal(signal.SIGINT)
            sent = time.perf_counter()
            _, err = p.communicate(timeout=120)
            late = time.perf_counter() - sent  # an interrupt that was honoured stops the run at once
            replaced = (cwd / "r" / "results.npz").read_bytes() != good
            if interrupted and p.returncode == 0 and late > 2.0:
                problems.append(f"SIGINT at {delay:g} s ignored: exit 0 {late:.1f} s later")
            if p.returncode == 130 and replaced:
                problems.append(f"SIGINT at {delay:g} s: exit 130, but the earlier results were replaced")
            if replaced:
                good = (cwd / "r" / "results.npz").read_bytes()  # the run finished first: the new baseline
            if "Traceback" in err:
                problems.append(f"SIGINT at {delay:g} s: traceback")
        return "; ".join(problems) or None

    return [
        ("damaged numba cache", damaged_cache),
        ("dask: the only worker killed", killed_only_worker),
        ("dask: the scheduler killed", killed_scheduler),
        ("dask: Ctrl-C with 2 workers", interrupt_dask),
        ("SIGINT while the MuJoCo callback compiles", interrupt_mujoco_compile),
    ]


def run_lost(name, fn):
    cwd = Path(tempfile.mkdtemp(prefix="probe-lost-"))
    try:
        problem = fn(cwd)
    except Exception as err:  # noqa: BLE001
        problem = f"probe error: {err!r}"
    finally:
        shutil.rmtree(cwd, ignore_errors=True)
    return {
        "case": name,
        "args": [],
        "rc": None,
        "class": ("hang" if problem.startswith("hang") else "lost") if problem else "ok",
        "wall": 0,
        "outside": [],
        "stderr_tail": problem or "",
    }


def main(argv=None):
    # a process started in the background by a non-interactive shell (`python probe_cli.py &`) has SIGINT
    # ignored, and its children inherit that: the interrupt probes would then measure nothing.  A handler
    # here makes every child start with SIGINT at its default (exec resets handled signals, not ignored ones).
    signal.signal(signal.SIGINT, signal.default_int_handler)
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--timeout", type=float, default=40.0)
    ap.add_argument("--only", default=None)
    ap.add_argument(
        "--group",
        default="all",
        help="issue 31's classes alone: plugins (3), resources (6), robust (the cache, dask and interrupt probes), "
        "or a part of a probe group's name (31.1 output folders, 31.2 writers' close, 31.4 damaged data, 31.8 contracts)",
    )
    ap.add_argument("--no-lost", action="store_true")
    ap.add_argument("--json", default=None)
    a = ap.parse_args(argv)
    groups = {
        "all": cases() + plugin_cases() + resource_cases(),
        "plugins": plugin_cases(),
        "resources": resource_cases(),
        "robust": [],
    }
    todo = [c for c in groups.get(a.group, []) if a.only is None or a.only in c["klass"]]
    with ThreadPoolExecutor(a.jobs) as ex:
        results = list(ex.map(lambda c: run_case(c, a.timeout), todo))
        probes = [
            (group, name, fn)
            for group, make in PROBE_GROUPS.items()
            if a.group == "all" or a.group in group
            for name, fn in make()
            if a.only is None or a.only in name
        ]
        results += list(ex.map(lambda p: run_probe(*p), probes))
    if not a.no_lost:
        lost = ([] if a.only is not None or a.group != "all" else lost_cases()) + (
            robust_cases() if a.group in ("all", "robust") else []
        )
        results += [run_lost(n, f) for n, f in lost if a.only is None or a.only in n]
    counts: dict[str, int] = {}
    for r in results:
        counts[r["class"]] = counts.get(r["class"], 0) + 1
        if r["class"] != "ok":
            print(
                f"{r['class']:8s} rc={r['rc']} {r['case']}: {' '.join(r['args'])[:140]}\n"
                f"         {r['stderr_tail']} {r['outside'] or ''}"
            )
    print(f"\n{len(results)} cases: " + ", ".join(f"{k} {v}" for k, v in sorted(counts.items())))
    if a.json:
        Path(a.json).write_text(json.dumps(results, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
