"""Issue 31's classes 1, 2, 4 and 8 (and issue 30's outputs), each tested as a class, not one example.

* class 1: an output folder that holds anything its writer did not write (any tree of foreign files, a
  folder another command wrote, a study's run folder with a note in it) is refused before work and left
  byte for byte as it was, by the CLI and by the library's save(); symlinks are followed, never replaced;
* class 2: a writer whose close fails (ffmpeg's trailer on a full disk) is exit 5, the earlier file kept;
* class 4: any damage to a saved results.npz (Hypothesis: truncation, flipped bytes, forged headers,
  wrong dtypes, wrong-typed _meta fields, NaN or reversed time) is a ScenarioError naming the file, never
  another exception, and never reads more than the archive can hold;
* class 8: the exit codes, SIGTERM, a plugin's sys.exit, the messages that named the wrong field, seeds
  TOML cannot hold, and the distance mean's reduction order.
"""

from __future__ import annotations

import io
import json
import os
import re
import struct
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

from auv_mujoco.base import atomic
from auv_mujoco.base.errors import OutputFolderError, ScenarioError
from auv_mujoco.base.npz import DamagedArchive, read_npz, write_npz
from auv_mujoco.engine.results import RUN_FILES, Results
from auv_mujoco.io.render import demo_results

ROOT = Path(__file__).resolve().parents[1]
SHORT = ("--set", "simulation.duration=0.05")
FAST = settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])


def snapshot(d: Path) -> dict:
    """Every entry under ``d`` (links as their target text, files as their bytes)."""
    out = {}
    for p in sorted(d.rglob("*")):
        rel = p.relative_to(d).as_posix()
        out[rel] = ("link", os.readlink(p)) if p.is_symlink() else ("dir",) if p.is_dir() else p.read_bytes()
    return out


# --------------------------------------------------------------------------- class 1: foreign files
names = st.text(alphabet="abcXYZ019._-", min_size=1, max_size=12).filter(lambda s: s not in (".", ".."))
# the names the old check let through (videos, figures/, .partial-) and the ones a run writes, as foreign files
tricky = st.sampled_from(
    ["holiday.mp4", "figures/chapter3.tex", ".results.npz.partial-x", "x.partial-y", "results.npz", "manifest.json"]
)
foreign_trees = st.lists(
    st.one_of(tricky, st.lists(names, min_size=1, max_size=3).map("/".join)), min_size=1, max_size=4
)


def plant_tree(d: Path, paths) -> int:
    """The user's files at ``paths`` under ``d`` (none over an existing one); how many were planted."""
    planted = 0
    for rel in paths:
        p = d / rel
        if any(q.exists() and not q.is_dir() for q in p.parents if d in q.parents) or p.exists():
            continue  # a file already sits there, or where a folder would go
        p.parent.mkdir(parents=True, exist_ok=True)
        p.write_bytes(b"the user's own " + rel.encode())
        planted += 1
    return planted


@FAST
@given(paths=foreign_trees, earlier=st.booleans())
@example(paths=["results.npz"], earlier=False)  # a run's own name alone: an earlier version's folder, accepted
def test_any_foreign_file_refuses_the_folder_and_nothing_changes(tmp_path_factory, paths, earlier):
    d = tmp_path_factory.mktemp("out") / "run"
    if earlier:  # an earlier run's folder, with a manifest, and the user's files added to it
        demo_results(0.05, dt=0.01).save(d)
    else:
        d.mkdir()
    if not plant_tree(d, paths):
        return  # every name fell on the run's own files: nothing foreign
    if not earlier and not atomic.foreign_entries(d, "run", RUN_FILES):
        return  # only a run's own names, no manifest: a folder an earlier version wrote (accepted, replaced)
    before = snapshot(d)
    with pytest.raises(OutputFolderError):
        atomic.check_output_folder(d, "run", legacy=RUN_FILES)  # as `auv-track run` and Results.save check it
    with pytest.raises(OutputFolderError):
        demo_results(0.05, dt=0.01).save(d)  # the library obeys the same rule
    assert snapshot(d) == before
    assert not [p for p in d.parent.iterdir() if atomic.PARTIAL in p.name]


KINDS = ("run", "montecarlo", "sweep", "pt-study", "reach", "hinf", "triggers", "figures", "openloop", "reproduce")


@pytest.mark.parametrize("first", KINDS)
def test_a_folder_another_command_wrote_is_refused(tmp_path, first):
    d = tmp_path / "d"
    with atomic.folder(d, kind=first, command=f"auv-track {first}") as tmp:
        (tmp / "out.txt").write_text(first)
    before = snapshot(d)
    for second in KINDS:
        if second == first:
            atomic.check_output_folder(d, second)  # its own: accepted (and replaced as a unit)
        else:
            with pytest.raises(OutputFolderError, match=re.escape(f"auv-track {first}")):
                atomic.check_output_folder(d, second)
    assert snapshot(d) == before


def test_a_concurrent_commands_write_probe_is_not_a_foreign_file(tmp_path, monkeypatch):
    """Two commands checking one folder at once: each sees the other's write probe (an empty file that lives
    between its creation and its removal), which is not a file the user put there; a non-empty file of that
    name is. And a probe removed under its command (the folder replaced by the other) is no error."""
    d = tmp_path / "d"
    with atomic.folder(d, kind="run", command="auv-track run") as tmp:
        (tmp / "out.txt").write_text("run")
    probe = d / (atomic.WRITE_PROBE + "x1y2")
    probe.touch()
    atomic.check_output_folder(d, "run")
    probe.write_text("not empty: not a probe")
    with pytest.raises(OutputFolderError, match=re.escape(probe.name)):
        atomic.check_output_folder(d, "run")
    probe.unlink()

    made = atomic.tempfile.mkstemp

    def made_then_removed(**kw):
        fd, name = made(**kw)
        os.unlink(name)  # the other command's swap took the folder, probe and all
        return fd, name

    monkeypatch.setattr(atomic.tempfile, "mkstemp", made_then_removed)
    assert atomic.check_output_folder(d, "run") == d


def test_a_runs_derived_outputs_go_with_it_others_do_not(tmp_path):
    run = tmp_path / "r"
    demo_results(0.05, dt=0.01).save(run)
    with atomic.folder(run / "figures", kind="figures") as tmp:  # figures' default: RUN_DIR/figures
        (tmp / "fig09.png").write_bytes(b"png")
    atomic.note(run / "run.mp4", "render")  # render's default video: RUN_DIR/run.mp4
    (run / "run.mp4").write_bytes(b"video")
    assert atomic.read_manifest(run)["files"]["figures/"] == "figures"
    messages = []
    demo_results(0.05, dt=0.01).save(run, report=messages.append)
    assert "figures" in messages[0] and "run.mp4" in messages[0]
    (run / "figures").mkdir()
    (run / "figures" / "mine.tex").write_text("mine")  # not figures' (no manifest): foreign
    with pytest.raises(OutputFolderError, match="figures/mine.tex"):
        demo_results(0.05, dt=0.01).save(run)


def test_a_study_run_folder_with_a_note_refuses_the_study(tmp_path):
    from auv_mujoco.studies import study

    d = tmp_path / "study"
    atomic.record(d, [], "reproduce", "auv-track reproduce")
    atomic.record(d, ["runs/proposed/"], "run")
    demo_results(0.05, dt=0.01).save(d / "runs" / "proposed")
    atomic.check_output_folder(d, "reproduce", legacy=study.legacy_name)
    (d / "runs" / "proposed" / "notes.md").write_text("mine")
    with pytest.raises(OutputFolderError, match="runs/proposed/notes.md"):
        atomic.check_output_folder(d, "reproduce", legacy=study.legacy_name)


def test_a_folder_from_before_manifests_is_accepted_only_with_the_commands_own_names(tmp_path):
    d = tmp_path / "old"
    d.mkdir()
    for name in ("results.npz", "scenario.toml", "summary.json"):
        (d / name).write_text("old")
    atomic.check_output_folder(d, "run", legacy=("results.npz", "scenario.toml", "summary.json"))
    with pytest.raises(OutputFolderError):  # montecarlo's earlier files are not run's
        atomic.check_output_folder(d, "montecarlo", legacy=("runs.csv", "summary.json", "summary.md"))


def test_symlinked_out_is_followed_and_dangling_refused(tmp_path):
    real = tmp_path / "real"
    real.mkdir()
    link = tmp_path / "link"
    link.symlink_to(real, target_is_directory=True)
    demo_results(0.05, dt=0.01).save(link)
    demo_results(0.1, dt=0.01).save(link)  # replaced through the link, twice
    assert link.is_symlink() and os.readlink(link) == str(real)
    assert Results.load(real).samples == 11
    assert sorted(p.name for p in tmp_path.iterdir()) == ["link", "real"]  # no .partial-* left
    dangling = tmp_path / "dangling"
    dangling.symlink_to(tmp_path / "nowhere")
    with pytest.raises(ScenarioError, match="does not exist"):
        atomic.check_output_folder(dangling, "run")
    with pytest.raises(ScenarioError, match="does not exist"):
        atomic.check_output_file(dangling, "--out")


@pytest.mark.parametrize("length", [230, 256, 5000])
def test_too_long_names_are_bad_input(tmp_path, length):
    for check in (lambda p: atomic.check_output_folder(p, "run"), lambda p: atomic.check_output_file(p, "--out")):
        with pytest.raises(ScenarioError, match="names are at most"):
            check(tmp_path / ("n" * length) / "x")
        with pytest.raises(ScenarioError, match="path of at most"):
            check(tmp_path / "/".join(["d" * (length % 200 + 1)] * (5000 // (length % 200 + 2))) / "x")


@pytest.mark.skipif(os.geteuid() == 0, reason="root writes into read-only folders")
def test_read_only_out_is_bad_input(tmp_path):
    d = tmp_path / "ro"
    d.mkdir()
    d.chmod(0o555)
    try:
        with pytest.raises(ScenarioError, match="writable"):
            atomic.check_output_folder(d / "run", "run")
    finally:
        d.chmod(0o755)


def test_cli_refuses_before_simulating_and_per_scenario_plant_defaults(run_cli, tmp_path):
    p = run_cli("run", *SHORT, "--no-progress")
    assert p.returncode in (0, 3), p.stderr
    assert (tmp_path / "runs" / "paper-ode" / "manifest.json").is_file()  # one folder per scenario and plant
    with zipfile.ZipFile(tmp_path / "runs" / "paper-ode" / "results.npz") as zf:  # compressed members
        assert any(i.compress_type == zipfile.ZIP_DEFLATED for i in zf.infolist())
    d = tmp_path / "mine"
    d.mkdir()
    (d / "holiday.mp4").write_bytes(b"precious")
    p = run_cli("run", "--out", str(d), "--set", "simulation.duration=300")  # minutes, if it ran
    assert p.returncode == 2 and "holiday.mp4" in p.stderr and "Traceback" not in p.stderr
    assert (d / "holiday.mp4").read_bytes() == b"precious"


def test_old_uncompressed_archives_still_load(tmp_path):
    r = demo_results(0.1, dt=0.01)
    d = tmp_path / "r"
    r.save(d)
    arrays = read_npz(d / "results.npz", kinds={"_meta": "U"})
    np.savez(d / "results.npz", **arrays)  # what the earlier versions wrote: np.savez, stored
    back = Results.load(d)
    assert np.array_equal(back.log, r.log)


# --------------------------------------------------------------------------- class 2: writers' close
FULL_DISK_RENDER = r"""
import sys
from pathlib import Path
import auv_mujoco.io.render as render
from auv_mujoco.cli.main import main

real = render._writer

def writer_whose_trailer_fails(path, *a, **k):
    w = real(path, *a, **k)
    class Writer:
        def send(self, frame):
            return w.send(frame)
        def close(self):  # ffmpeg's trailer hit a full disk: imageio-ffmpeg's close() still returns
            w.close()
            data = Path(path).read_bytes()
            Path(path).write_bytes(data[: len(data) // 3])
    return Writer()

render._writer = writer_whose_trailer_fails
sys.exit(main(sys.argv[1:]))
"""


def test_a_video_whose_writer_fails_on_close_is_exit_5_and_keeps_the_earlier(tmp_path):
    from test_render import _REASON

    if _REASON is not None:
        pytest.skip(str(_REASON))
    run = tmp_path / "r"
    demo_results(0.3, dt=0.01).save(run)
    video = run / "run.mp4"
    atomic.note(video, "render")
    video.write_bytes(b"the earlier, complete video")
    p = subprocess.run(
        [sys.executable, "-c", FULL_DISK_RENDER, "render", str(run), "--width", "64", "--height", "48", "--no-panel",
         "--no-progress"],
        capture_output=True, text=True, timeout=300,
        env=dict(os.environ, MUJOCO_GL=os.environ.get("MUJOCO_GL", "egl")),
    )  # fmt: skip
    assert p.returncode == 5, p.stderr[-2000:]
    assert "wrote" not in p.stdout and "run.mp4" in p.stderr and "Traceback" not in p.stderr
    assert video.read_bytes() == b"the earlier, complete video"
    assert not [q for q in run.iterdir() if atomic.PARTIAL in q.name]


# --------------------------------------------------------------------------- class 4: damaged archives
_VALID: dict = {}


def valid_archive() -> bytes:
    if "bytes" not in _VALID:
        import tempfile

        with tempfile.TemporaryDirectory() as d:
            demo_results(0.05, dt=0.01).save(Path(d) / "r")
            _VALID["bytes"] = (Path(d) / "r" / "results.npz").read_bytes()
            _VALID["toml"] = (Path(d) / "r" / "scenario.toml").read_bytes()
    return _VALID["bytes"]


def members(data: bytes) -> dict:
    with zipfile.ZipFile(io.BytesIO(data)) as zf:
        return {i.filename: zf.read(i) for i in zf.infolist()}


def rezip(entries: dict) -> bytes:
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", zipfile.ZIP_DEFLATED) as zf:
        for name, raw in entries.items():
            zf.writestr(name, raw)
    return buf.getvalue()


def npy(a) -> bytes:
    buf = io.BytesIO()
    np.lib.format.write_array(buf, np.asarray(a), allow_pickle=True)
    return buf.getvalue()


def forged_header(shape, dtype="<f8") -> bytes:  # a header claiming ``shape``, with no data behind it
    header = repr({"descr": dtype, "fortran_order": False, "shape": tuple(shape)}).encode()
    header += b" " * (-(len(header) + 11) % 64) + b"\n"
    return b"\x93NUMPY\x01\x00" + struct.pack("<H", len(header)) + header


def _meta(entries) -> dict:
    return json.loads(str(np.load(io.BytesIO(entries["_meta.npy"]))))


@st.composite
def damaged_archives(draw):
    """A results.npz damaged one way: bytes (truncated, flipped), a member (forged header, wrong dtype,
    complex, object, NaN or reversed time) or a _meta field of the wrong type."""
    data = valid_archive()
    kind = draw(st.sampled_from(["truncate", "flip", "forge", "dtype", "time", "meta", "drop"]))
    entries = members(data)
    series = sorted(k for k in entries if k != "_meta.npy")
    if kind == "truncate":
        return data[: draw(st.integers(0, len(data) - 1))]
    if kind == "flip":
        raw = bytearray(data)
        for _ in range(draw(st.integers(1, 8))):
            i = draw(st.integers(0, len(raw) - 1))
            raw[i] ^= draw(st.integers(1, 255))
        return bytes(raw)
    name = draw(st.sampled_from(series))
    if kind == "forge":  # 3.6 TiB, negative, or a size the entry does not hold
        shape = draw(st.sampled_from([(2**40, 3), (10**7, 10**6), (-1, 3), (6, 3)]))
        entries[name] = forged_header(shape)
    elif kind == "dtype":
        a = np.load(io.BytesIO(entries[name]))
        bad = draw(st.sampled_from(["complex", "str", "object"]))
        entries[name] = npy(
            a.astype(complex) if bad == "complex" else a.astype(str) if bad == "str" else a.astype(object)
        )
    elif kind == "time":
        t = np.load(io.BytesIO(entries["time.npy"]))
        entries["time.npy"] = npy(
            t[::-1].copy() if draw(st.booleans()) else np.where(np.arange(t.size) == 2, np.nan, t)
        )
    elif kind == "meta":
        meta = _meta(entries)
        field = draw(st.sampled_from(["failure", "wall_time_s", "plant", "extra", "layout"]))
        meta[field] = draw(st.sampled_from(["a string", 7, [1, 2], {"time": "soon"}, None, True]))
        if meta[field] is None and field in ("failure",):
            meta[field] = 3
        entries["_meta.npy"] = npy(np.array(json.dumps(meta)))
    else:
        del entries[name]
    return rezip(entries)


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(damaged=damaged_archives())
def test_a_damaged_archive_is_named_never_another_exception(tmp_path_factory, damaged):
    d = tmp_path_factory.mktemp("damaged")
    valid_archive()
    (d / "results.npz").write_bytes(damaged)
    (d / "scenario.toml").write_bytes(_VALID["toml"])
    try:
        r = Results.load(d)
    except ScenarioError as err:
        assert "results.npz" in str(err)
        return
    # what loads is a run: a finite, increasing time axis, real finite-typed series
    assert np.all(np.isfinite(r.time)) and np.all(np.diff(r.time) > 0)
    assert r.log.dtype == np.float64


@pytest.mark.parametrize("where", ["central", "local"])
@pytest.mark.parametrize("field", ["version", "method"])
def test_a_zip_version_or_method_zipfile_cannot_read_is_a_damaged_archive(tmp_path, where, field):
    """One damaged byte can claim a zip version (the central directory's "needed to extract", 10.9 here: the
    case Hypothesis found) or a compression method (99) that zipfile does not implement: zipfile raises
    NotImplementedError, which must come out as the damaged archive, named."""
    data = bytearray(valid_archive())
    signature, offset = (b"PK\x01\x02", {"version": 6, "method": 10}) if where == "central" else (
        b"PK\x03\x04", {"version": 4, "method": 8})  # fmt: skip
    at = data.rfind(signature)  # the last entry's header
    data[at + offset[field] : at + offset[field] + 2] = struct.pack("<H", 109 if field == "version" else 99)
    (tmp_path / "x.npz").write_bytes(bytes(data))
    with pytest.raises(DamagedArchive, match="x.npz"):
        read_npz(tmp_path / "x.npz")


def test_a_header_claiming_terabytes_is_refused_before_reading(tmp_path):
    entries = members(valid_archive())
    entries["eta.npy"] = forged_header((2**40, 5)) + b"\x00" * 64
    (tmp_path / "x.npz").write_bytes(rezip(entries))
    with pytest.raises(DamagedArchive, match="eta"):
        read_npz(tmp_path / "x.npz")
    # a zip bomb: 200 MB of zeros in a few hundred kB, refused by the limit, not after inflating it
    write_npz(tmp_path / "bomb.npz", {"a": np.zeros(25_000_000)}, selective=False)
    assert (tmp_path / "bomb.npz").stat().st_size < 1_000_000
    with pytest.raises(DamagedArchive, match="beyond"):
        read_npz(tmp_path / "bomb.npz", max_bytes=100_000_000)


def test_damaged_meta_and_time_name_the_field(tmp_path):
    r = demo_results(0.05, dt=0.01)
    for field, value, expected in (
        ("failure", "oops", "_meta.failure"),
        ("wall_time_s", "1 s", "_meta.wall_time_s"),
        ("time", None, "field time"),
    ):
        d = tmp_path / field
        r.save(d)
        entries = members((d / "results.npz").read_bytes())
        if field == "time":
            t = np.load(io.BytesIO(entries["time.npy"]))
            entries["time.npy"] = npy(t[::-1].copy())
        else:
            meta = _meta(entries)
            meta[field] = value
            entries["_meta.npy"] = npy(np.array(json.dumps(meta)))
        (d / "results.npz").write_bytes(rezip(entries))
        with pytest.raises(ScenarioError, match=re.escape(expected)):
            Results.load(d)


# --------------------------------------------------------------------------- class 8: contracts
def test_every_exit_code_is_documented():
    from auv_mujoco.cli.main import EXIT_CODES

    text = (ROOT / "docs" / "cli.md").read_text()
    para = text[text.index("Exit codes:") :].split("\n\n")[0]
    documented = {int(n) for n in re.findall(r"\*\*(\d+)\*\*", para)}
    assert documented == set(EXIT_CODES)
    readme = (ROOT / "README.md").read_text()
    assert {int(n) for n in re.findall(r"\*\*(\d+)\*\*", readme[readme.index("Exit codes") :].split("\n\n")[0])} == set(
        EXIT_CODES
    )


@pytest.mark.parametrize("code", [7, 0, None, "text", 2])
def test_a_plugins_sys_exit_does_not_pass_through(monkeypatch, capsys, code):
    from auv_mujoco.cli import main as cli
    from auv_mujoco.cli.commands import params

    def plugin_exits(args):
        sys.exit(code)

    monkeypatch.setattr(params, "main", plugin_exits)
    assert cli.main(["params"]) == 1
    assert "sys.exit" in capsys.readouterr().err


SIGTERM_MID_SAVE = r"""
import os, signal, sys
import auv_mujoco.engine.results as results
from auv_mujoco.cli.main import main

real = results.write_npz

def terminated(path, arrays, **k):
    real(path, arrays, **k)
    os.kill(os.getpid(), signal.SIGTERM)  # `kill PID` while the results are being written

results.write_npz = terminated
sys.exit(main(sys.argv[1:]))
"""


def test_sigterm_is_handled_as_sigint(tmp_path):
    out = tmp_path / "r"
    demo_results(0.05, dt=0.01).save(out)
    before = snapshot(out)
    p = subprocess.run(
        [sys.executable, "-c", SIGTERM_MID_SAVE, "run", "--out", str(out), *SHORT, "--no-progress"],
        capture_output=True, text=True, timeout=300,
    )  # fmt: skip
    assert p.returncode == 130, p.stderr[-2000:]
    assert snapshot(out) == before
    assert sorted(q.name for q in tmp_path.iterdir()) == ["r"]  # no .r.partial-* sibling


@pytest.mark.parametrize(
    "argv, field",
    [
        (["repairs", "--envelope", "-1"], "--envelope"),
        (["crossval", "--scenario", "remus100-tracking"], "vehicle.model"),
        (["run", "--set", f"simulation.seed={2**64}"], "simulation.seed"),
        (["run", "--set", f"simulation.seed={2**63}"], "simulation.seed"),
        (["montecarlo", "--seed", str(2**64)], "--seed"),
    ],
)
def test_messages_name_the_field_the_user_set(capsys, argv, field):
    from auv_mujoco.cli.main import main

    assert main(argv) == 2
    err = capsys.readouterr().err
    assert f"bad input: {field} = " in err


def test_the_largest_toml_seed_is_accepted():
    from auv_mujoco.schema.scenario import MAX_SEED, load_scenario

    assert load_scenario(None, [("simulation.seed", MAX_SEED)]).simulation.seed == MAX_SEED == 2**63 - 1


def test_distance_mean_is_the_same_however_the_batch_is_cut():
    from auv_mujoco.schema.scenario import load_scenario
    from auv_mujoco.studies.montecarlo import run_montecarlo

    scenario = load_scenario(None, [("simulation.duration", 0.3)])
    tables = [
        [
            s["distance_to_reference"]["mean"]
            for s in run_montecarlo(scenario, 3, workers=1, chunk_size=c, engine=e).summaries
        ]
        for c, e in ((3, "compiled"), (1, "compiled"), (3, "python"))
    ]
    assert tables[0] == tables[1] == tables[2]  # bit for bit: one reduction order


@pytest.mark.parametrize("height", [16, 48, 96, 118])
def test_a_frame_too_short_for_the_panel_is_bad_input(height):
    from auv_mujoco.io.render import MIN_PANEL_PX, RenderOptions

    with pytest.raises(ScenarioError, match="render.height"):  # was: matplotlib's ValueError, a traceback
        RenderOptions.from_dict({"width": 64, "height": height})
    RenderOptions.from_dict({"width": 64, "height": height, "panel": False})  # no panel: any even height
    assert round(120 * 0.3) >= MIN_PANEL_PX
    RenderOptions.from_dict({"width": 64, "height": 120})


def test_a_folder_from_before_manifests_is_adopted_when_claimed(tmp_path):
    from auv_mujoco.studies import study

    d = tmp_path / "study"
    (d / "runs" / "random").mkdir(parents=True)
    for name in ("tables.md", "study.json", "runs/random/results.npz", "runs/random/summary.json"):
        (d / name).write_text("an earlier version's")
    atomic.check_output_folder(d, "reproduce", legacy=study.legacy_name)
    atomic.record(d, [], "reproduce", "auv-track reproduce")  # what reproduce --only proposed does first
    atomic.record(d, ["runs/proposed/"], "run")
    atomic.check_output_folder(d, "reproduce", legacy=study.legacy_name)  # runs/random/ is named now
    assert "runs/random/results.npz" in atomic.read_manifest(d)["files"]
