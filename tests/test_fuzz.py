"""Hypothesis fuzz of the command line: scenario TOML documents, ``--set`` values, every command's options.

The contract (docs/cli.md, ``auv_mujoco.base.errors``): whatever the input, ``auv-track`` exits 0 (done), 2 (bad
input) or 3 (the run failed, its results saved), never with a traceback, and writes nothing outside
``--out``.  Commands run in this process (``cli.main``) in a fresh working directory; every simulated
case is at most a few hundredths of a second of simulated time, so the whole module takes tens of
seconds.  ``render`` needs an OpenGL context and a fresh process; its options are fuzzed in
``test_hardening.py`` through a subprocess instead.
"""

from __future__ import annotations

import contextlib
import io
import math
import os
import tempfile
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from auv_mujoco.cli import main as cli
from auv_mujoco.schema.scenario import dump_toml

# a longer local run: AUV_FUZZ_EXAMPLES=500 pytest tests/test_fuzz.py
FUZZ = settings(
    max_examples=int(os.environ.get("AUV_FUZZ_EXAMPLES", "25")),
    deadline=None,
    derandomize=True,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
)
SHORT = "simulation.duration=0.02"

# TOML values, as text: numbers at the edges of float arithmetic, wrong types, malformed text
NUMBERS = st.sampled_from(
    ["0", "-1", "1", "0.5", "2", "1e-300", "1e300", "-1e300", "nan", "inf", "-inf", "1e20", "1e-20", "3.0", "40", "7"]
)
VALUES = st.one_of(
    NUMBERS,
    st.sampled_from(
        [
            '"abc"',
            "true",
            "false",
            "[]",
            "[1, 2]",
            "[0, 0, 0]",
            "[1, 1, 1, 1, 1]",
            "[nan, 1, 1]",
            "[1e300, 1, 1, 1, 1]",
            "[[1, 1, 0]]",
            "[[1e308, 1e308, 0]]",
            "[[1, 2]]",
            "{a = 1}",
            '"paper"',
            '"periodic"',
            '"mujoco"',
            '"none"',
            '"random"',
            "[",
            "1979-05-27",
            "",
        ]
    ),
    st.integers(min_value=-(10**20), max_value=10**20).map(str),
    st.floats(allow_nan=True, allow_infinity=True).map(lambda x: repr(x) if math.isfinite(x) else str(x)),
)
KEYS = st.sampled_from(
    [
        "simulation.dt",
        "simulation.seed",
        "simulation.substeps",
        "initial.eta",
        "initial.nu",
        "vehicle.m",
        "vehicle.d",
        "vehicle.restoring",
        "uncertainty.mode",
        "uncertainty.delta",
        "disturbance.model",
        "disturbance.scale",
        "disturbance.phase",
        "actuators.limits",
        "metrics.settle_band",
        "plant.name",
        "plant.model",
        "plant.m44",
        "controller.name",
        "controller.Tc",
        "controller.guidance.lookahead",
        "trigger.name",
        "capture.mode",
        "capture.slip",
        "capture.abort_pitch",
        "capture.engage",
        "reference.x.terms",
        "reference.y.rate",
        "reference.z.offset",
        "reference.x",
        "nosuch.key",
        "simulation",
        "controller.nosuch",
        "trigger.every",
    ]
)
# the run's length: short, or refused
DURATIONS = st.sampled_from(["0.02", "0.01", "0.001", "0.0005", "-1", "0", "nan", "inf", "1e5", '"1"', "[1]"])


def sets(pairs):
    out = []
    for key, value in pairs:
        out += ["--set", f"{key}={value}"]
    return out


def snapshot(root: Path) -> dict:
    return {str(p.relative_to(root)): p.stat().st_mtime_ns for p in root.rglob("*") if p.is_file()}


def run_cli(argv, out_names=("out",), files=None):
    """cli.main in a fresh working directory; returns (code, stderr); asserts the contract."""
    with tempfile.TemporaryDirectory() as tmp, contextlib.chdir(tmp):
        root = Path(tmp)
        for name, text in (files or {}).items():
            (root / name).write_text(text)
        before = snapshot(root)
        err, out = io.StringIO(), io.StringIO()
        with contextlib.redirect_stderr(err), contextlib.redirect_stdout(out):
            try:
                code = cli.main(list(argv))
            except SystemExit as exc:  # argparse's usage errors
                code = exc.code
        stderr = err.getvalue()
        assert code in (0, 2, 3), (argv, code, stderr[-2000:])
        assert "Traceback" not in stderr, (argv, stderr[-2000:])
        after = snapshot(root)
        outside = [
            f
            for f, m in after.items()
            if before.get(f) != m and not any(f == o or f.startswith(o + "/") for o in out_names)
        ]
        assert not outside, (argv, outside)
        return code, stderr


@FUZZ
@given(st.lists(st.tuples(KEYS, VALUES), max_size=3), DURATIONS)
def test_run_with_fuzzed_set_values(pairs, duration):
    run_cli(
        ["run", "--no-progress", "--json", "--out", "out", *sets([("simulation.duration", duration)]), *sets(pairs)]
    )


SECTIONS = {
    "simulation": ["dt", "seed", "substeps", "bogus"],
    "initial": ["eta", "nu"],
    "vehicle": ["m", "d", "restoring"],
    "disturbance": ["model", "scale", "phase"],
    "controller": ["name", "Tc", "lookahead"],
    "trigger": ["name"],
    "actuators": ["limits"],
    "metrics": ["settle_band"],
    "plant": ["name", "model"],
    "reference.x": ["offset", "rate", "terms"],
    "nosuch": ["x"],
}


@st.composite
def scenario_documents(draw):
    lines = []
    extends = draw(
        st.sampled_from(['"paper"', '"paper-literal"', '"base.toml"', '"/etc/passwd"', '"doc.toml"', "3", None, None])
    )
    if extends is not None:
        lines.append(f"extends = {extends}")
    for section in draw(st.lists(st.sampled_from(sorted(SECTIONS)), max_size=4, unique=True)):
        lines.append(f"[{section}]")
        for key in draw(st.lists(st.sampled_from(SECTIONS[section]), max_size=3, unique=True)):
            lines.append(f"{key} = {draw(VALUES)}")
    if draw(st.booleans()):
        lines.insert(
            draw(st.integers(0, len(lines))),
            draw(st.sampled_from(["[simulation", "x = ", "= 1", "[[a]]", "\x00", '"unterminated'])),
        )
    return "\n".join(lines) + "\n"


@FUZZ
@given(scenario_documents())
def test_run_with_fuzzed_scenario_documents(text):
    base = dump_toml({"simulation": {"duration": 0.01}}) + 'extends = "doc.toml"\n'
    run_cli(
        ["run", "--no-progress", "--out", "out", "--scenario", "doc.toml", "--set", SHORT],
        files={"doc.toml": text, "base.toml": base},
    )


INTS = st.sampled_from(["-1", "0", "1", "2", "99999999999999999999", "x", ""])
OUTS = st.sampled_from(["out", "", "f.txt", "out/x.md", "out/", "."])


@st.composite
def command_lines(draw):
    command = draw(
        st.sampled_from(
            [
                "params",
                "figures",
                "montecarlo",
                "sweep",
                "pt-study",
                "acceptance",
                "repairs",
                "reproduce",
                "crossval",
                "reach",
                "run",
            ]
        )
    )
    out = draw(OUTS)
    short = ["--set", SHORT]
    if command == "params":
        return [command, "--out", out]
    if command == "figures":
        fmt = draw(st.sampled_from(["png", "svg", "gif"]))
        extra = draw(
            st.sampled_from(
                [[], ["--primary", "zz"], ["--label", "a", "--label", "b"], ["--compare", "good"], ["--label", "x"]]
            )
        )
        return [command, draw(st.sampled_from(["good", "nope", "f.txt", "."])), "--out", out, "--format", fmt, *extra]
    if command in ("montecarlo", "sweep", "pt-study"):
        args = [
            command,
            "--no-progress",
            "--workers",
            draw(st.sampled_from(["1", "0", "-2"])),
            "--out",
            out,
            "--runs",
            draw(st.sampled_from(["1", "2", "0", "-1", "2000000"])),
            *short,
        ]
        if draw(st.booleans()):
            args += ["--seed", draw(INTS)]
        if draw(st.booleans()):
            args += [
                "--draw",
                draw(st.sampled_from(["position=1", "position=-1", "nope=1", "yaw", "phase=nan", "position=1e300"])),
            ]
        if draw(st.booleans()):
            args += ["--log-every", draw(INTS)]
        if command == "sweep":
            args += [
                "--grid",
                draw(
                    st.sampled_from(
                        [
                            "controller.Tc=[2, 5]",
                            "controller.Tc=[]",
                            "controller.Tc",
                            "nope.x=[1]",
                            "controller.Tc=[nan]",
                            "simulation.duration=[1e5]",
                            "controller.Tc=3",
                        ]
                    )
                ),
            ]
        if command == "pt-study" and draw(st.booleans()):
            args += ["--tc", draw(st.sampled_from(["[2]", "[]", "abc", "[0]", "[nan]", "[1e300]"]))]
        return args
    if command == "reach":  # a search of a few solves at most: one short horizon, no restarts
        args = ["reach", "--no-progress", "--workers", "1", "--out", out, *short]
        args += ["--runs", draw(st.sampled_from(["1", "0", "-1", "2000000"]))]
        args += ["--reach", "restarts=0", "--reach", "horizons=[0.5]", "--reach", "max_evaluations=10"]
        args += ["--reach", "continuation_step=0.5"]
        if draw(st.booleans()):
            args += [
                "--reach",
                draw(
                    st.sampled_from(
                        [
                            "knots=1", "knots=99999999999", "substeps=0", "resolution=0", "resolution=nan",
                            "horizons=[]", "horizons=[-1]", "horizons=[1e300]", "nope=1", "seed=-1", "knots",
                            "speed_limits=false", "speed_limits=1", "continuation_step=1e-300",
                        ]
                    )
                ),
            ]  # fmt: skip
        if draw(st.booleans()):
            args += ["--within", draw(st.sampled_from(["[2]", "[]", "abc", "[0]", "[nan]", "2"]))]
        if draw(st.booleans()):
            args += ["--envelope"]
        return args
    if command == "acceptance":
        return [
            command,
            "--workers",
            draw(st.sampled_from(["1", "0"])),
            "--per-reference",
            draw(st.sampled_from(["1", "0", "-3"])),
            # a small envelope tier: 1000 starts would each be predicted (and about half planned) by the capture
            "--mc-runs",
            draw(st.sampled_from(["3", "0", "-1"])),
            "--seed",
            draw(st.sampled_from(["1", "-1"])),
            "--out",
            draw(st.sampled_from(["out/a.md", "", "out/", "a.txt"])),
            "--set",
            draw(st.sampled_from([SHORT, "simulation.duration=-1", "nope"])),
        ]
    if command == "repairs":
        return [
            command,
            "--workers",
            draw(st.sampled_from(["1", "0"])),
            "--varied",
            draw(st.sampled_from(["0", "-1"])),
            "--out",
            draw(st.sampled_from(["out/r.md", "", "out/", "r.txt"])),
            "--set",
            draw(st.sampled_from([SHORT, "simulation.duration=-1", "nope"])),
        ]
    if command == "reproduce":
        return [
            command,
            "--no-progress",
            "--no-figures",
            "--workers",
            draw(st.sampled_from(["1", "0"])),
            "--out",
            out,
            "--only",
            draw(st.sampled_from(["proposed", "zz"])),
            *short,
            *sets([(draw(KEYS), draw(VALUES))]),
        ]
    if command == "crossval":  # its open-loop cases are 20 s runs: only the refusals are fuzzed here
        return [
            command,
            "--no-closed-loop",
            *sets([("simulation.duration", draw(st.sampled_from(["-1", "nan", '"x"'])))]),
        ]
    return [command, "--no-progress", "--out", out, *short, draw(st.sampled_from(["--json", "--no-progress"]))]


GOOD_RUN = None


def _good_run_files() -> dict:
    """A saved run's files (results.npz as bytes is not text: made once, copied per example)."""
    global GOOD_RUN
    if GOOD_RUN is None:
        with tempfile.TemporaryDirectory() as tmp:
            with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(io.StringIO()):
                assert cli.main(["run", "--no-progress", "--out", f"{tmp}/good", "--set", SHORT]) == 0
            GOOD_RUN = {p.name: p.read_bytes() for p in Path(tmp, "good").iterdir()}
    return GOOD_RUN


@FUZZ
@given(command_lines())
def test_every_command_with_fuzzed_arguments(argv):
    good = _good_run_files()
    with tempfile.TemporaryDirectory() as tmp, contextlib.chdir(tmp):
        root = Path(tmp)
        (root / "good").mkdir()  # a saved run for figures
        for name, data in good.items():
            (root / "good" / name).write_bytes(data)
        (root / "f.txt").write_text("not a folder")  # --out naming an existing file
        outs = [a for i, a in enumerate(argv) if i and argv[i - 1] == "--out"]
        allowed = [o.rstrip("/").split("/")[0] for o in outs if o.strip()]
        if argv[0] == "figures":
            allowed += ["figures", "good/figures"]  # its default output folders
        before = snapshot(root)
        err = io.StringIO()
        with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
            try:
                code = cli.main(list(argv))
            except SystemExit as exc:  # argparse's usage errors
                code = exc.code
        stderr = err.getvalue()
        assert code in (0, 2, 3), (argv, code, stderr[-2000:])
        assert "Traceback" not in stderr, (argv, stderr[-2000:])
        if "." in allowed:  # --out . : the working directory is the output
            return
        after = snapshot(root)
        outside = [
            f
            for f, m in after.items()
            if before.get(f) != m and not any(f == o or f.startswith(o + "/") for o in allowed)
        ]
        assert not outside, (argv, outside)


@pytest.mark.parametrize(
    "argv",
    [
        ["run", "--out", "", "--set", SHORT],
        ["montecarlo", "--out", "", "--runs", "1", "--workers", "1", "--set", SHORT],
        ["params", "--out", ""],
    ],
)
def test_an_empty_out_is_refused_and_nothing_is_written(argv):
    code, stderr = run_cli(argv, out_names=())
    assert code == 2 and "--out" in stderr


def test_fuzz_helpers_see_a_write_outside_out():
    # the contract check itself must be able to fail: a command writing next to --out is caught
    with pytest.raises(AssertionError):
        with tempfile.TemporaryDirectory() as tmp, contextlib.chdir(tmp):
            before = snapshot(Path(tmp))
            Path(tmp, "stray.txt").write_text("x")
            after = snapshot(Path(tmp))
            outside = [f for f, m in after.items() if before.get(f) != m and not f.startswith("out/")]
            assert not outside, outside
