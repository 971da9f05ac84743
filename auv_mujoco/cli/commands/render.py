"""``auv-track render``: a headless video (or one still) of a saved run, or of a run made first.

Exit codes: 0 written; 2 bad input; 3 the run made first stopped at a
failure (the video is still written, up to the failure, marked);
4 no headless OpenGL backend (the message names what to install).
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

from ...base.atomic import check_output_file, check_output_folder
from ...base.errors import EXIT_NO_GL, EXIT_OK, EXIT_RUN_FAILED, ScenarioError
from ...engine.results import RUN_FILES
from ._common import ProgressBar, add_scenario_arguments, default_run_folder, print_json, scenario_from_args

NAME = "render"
HELP = "render a saved run (or a run made first) as an MP4 video or a PNG still, headless"


def add_arguments(p):
    p.add_argument(
        "run_dir",
        nargs="?",
        metavar="RUN_DIR",
        help="a results folder written by `auv-track run` (omit to run --scenario first)",
    )
    add_scenario_arguments(p)
    p.add_argument(
        "--out", metavar="FILE.mp4", help="the video (default: RUN_DIR/run.mp4, or runs/<scenario>-<plant>.mp4)"
    )
    p.add_argument("--still", metavar="FILE.png", help="write one frame as a PNG instead of a video")
    p.add_argument("--still-time", type=float, metavar="T", help="time of the still (s; default: the last sample)")
    p.add_argument("--save-run", metavar="DIR", help="when running first: also save the results here")
    p.add_argument("--model", metavar="SCENE.xml", help="MJCF scene (default: the package's models/auv/scene.xml)")
    g = p.add_argument_group("picture")
    g.add_argument("--width", type=int, help="frame width (px, even; default 640)")
    g.add_argument("--height", type=int, help="frame height (px, even; default 480)")
    g.add_argument("--fps", type=float, help="frames per second of simulated time (default 30)")
    g.add_argument("--camera", choices=("chase", "overview", "both"), help="view(s) (default both, side by side)")
    g.add_argument(
        "--framing",
        choices=("fit", "model", "free"),
        help="fit (default): the model's chase camera and an overview framing this run; "
        "model: the model's chase and overview cameras; free: both computed",
    )
    g.add_argument("--no-panel", dest="panel", action="store_false", default=None, help="no error/trigger panel")
    g.add_argument("--no-trail", dest="trail", action="store_false", default=None, help="no vehicle trail")
    g.add_argument("--no-fog", dest="fog", action="store_false", default=None, help="no fog")
    g.add_argument("--visibility", type=float, metavar="M", help="fog visibility (m; default: the scene's fog)")
    g.add_argument("--shadows", action="store_true", default=None, help="shadow pass (slow on a software renderer)")
    g.add_argument("--reflections", action="store_true", default=None, help="reflections (slow)")
    g.add_argument("--multisample", type=int, metavar="N", help="MSAA samples (default 0; 4 costs ~40%%)")
    g.add_argument("--crf", type=int, help="H.264 quality, 0-51 (default 23)")
    p.add_argument("--json", action="store_true", help="print what was written as JSON")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")


OPTION_KEYS = (
    "width",
    "height",
    "fps",
    "camera",
    "framing",
    "panel",
    "trail",
    "fog",
    "visibility",
    "shadows",
    "reflections",
    "multisample",
    "crf",
)


def _check_run_dir(args):
    if args.scenario or args.overrides or getattr(args, "plant", None):
        raise ScenarioError("RUN_DIR", args.run_dir, "either RUN_DIR or --scenario/--set/--plant, not both")
    d = Path(args.run_dir)
    if not (d / "results.npz").is_file() or not (d / "scenario.toml").is_file():
        raise ScenarioError("RUN_DIR", args.run_dir, "a folder written by `auv-track run` (results.npz, scenario.toml)")


VIDEO_SUFFIXES = (".mp4", ".mkv", ".mov")  # containers that take H.264 from imageio-ffmpeg
STILL_SUFFIXES = (".png", ".jpg", ".jpeg")


def _check_outputs(args):
    """Every output path and option checked before anything is simulated or rendered."""
    if args.still:
        check_output_file(args.still, "--still", STILL_SUFFIXES)
    if args.out is not None:
        if args.still:
            raise ScenarioError("--out", args.out, "not with --still (the still is written to the --still path)")
        check_output_file(args.out, "--out", VIDEO_SUFFIXES)
    elif not args.still and args.run_dir:  # the default video, RUN_DIR/run.mp4, checked as one given
        check_output_file(Path(args.run_dir) / "run.mp4", "--out", VIDEO_SUFFIXES)
    if args.still_time is not None and not (math.isfinite(args.still_time) and args.still_time >= 0):
        raise ScenarioError("--still-time", args.still_time, "a time >= 0 (s) within the run")
    if args.save_run is not None:
        if args.run_dir:
            raise ScenarioError("--save-run", args.save_run, "only when running first (without RUN_DIR)")
        check_output_folder(args.save_run, "run", "--save-run", legacy=RUN_FILES)
    if args.model is not None:
        from ...io.render import check_mjcf

        if not Path(args.model).is_file():
            raise ScenarioError("--model", args.model, "an existing MJCF scene file")
        check_mjcf(Path(args.model))


def _check_still_time(args, results):
    if args.still and args.still_time is not None:
        end = float(results.time[-1]) if results.samples else 0.0
        if args.still_time > end + 1e-9:
            raise ScenarioError("--still-time", args.still_time, f"a time within the run, 0 ... {end:g} s")


def _results(args):
    """(results, made_here, name) from RUN_DIR or by running the scenario."""
    from ...engine.results import Results

    if args.run_dir:
        _check_run_dir(args)
        d = Path(args.run_dir)
        return Results.load(d), False, d
    from ...engine.simulation import simulate

    scenario = scenario_from_args(args)
    if args.still and args.still_time is not None and args.still_time > scenario.simulation.duration:
        raise ScenarioError(
            "--still-time", args.still_time, f"a time within the run, 0 ... {scenario.simulation.duration:g} s"
        )
    if not args.still and args.out is None:  # the default video, checked before simulating
        check_output_file(Path(default_run_folder(scenario)).with_suffix(".mp4"), "--out", VIDEO_SUFFIXES)
    progress = None if (args.json or args.no_progress) else ProgressBar("simulating")
    results = simulate(scenario, progress=progress)
    if args.save_run:
        results.save(args.save_run, report=lambda message: print(message, file=sys.stderr), command="auv-track render")
        print(f"results saved to {args.save_run}/", file=sys.stderr)
    return results, True, Path(default_run_folder(scenario))


def main(args) -> int:
    from ...io import render

    options = render.RenderOptions.from_dict({k: getattr(args, k) for k in OPTION_KEYS})
    if args.run_dir:
        _check_run_dir(args)
    _check_outputs(args)
    try:
        render.choose_gl_backend()  # before anything (a MuJoCo-plant run) imports mujoco
    except render.GLBackendError as err:
        print(f"auv-track render: {err}", file=sys.stderr)
        return EXIT_NO_GL
    results, made_here, where = _results(args)
    _check_still_time(args, results)
    try:
        if args.still:
            path = render.render_still(results, args.still, args.still_time, options, args.model)
            info = {"path": str(path), "frames": 1, "width": options.width, "height": options.height}
        else:
            out = Path(args.out) if args.out else (where / "run.mp4" if not made_here else where.with_suffix(".mp4"))
            progress = None if (args.json or args.no_progress) else ProgressBar("rendering")
            info = render.render_video(results, out, options, args.model, progress=progress)
    except render.GLBackendError as err:
        print(f"auv-track render: {err}", file=sys.stderr)
        return EXIT_NO_GL
    info["run_failed"] = results.failure
    if args.json:
        print_json(info)
    else:
        line = (
            f"wrote {info['path']} ({info['frames']} frame{'s' if info['frames'] != 1 else ''}, "
            f"{info['width']}x{info['height']}"
        )
        if "seconds" in info:
            line += f", {info['fps']:g} fps, {info['seconds']:.1f} s wall, MUJOCO_GL={info['gl']}"
        print(line + ")")
        if results.failure is not None:
            f = results.failure
            print(
                f"note: the run stopped at t = {f['time']:.3f} s ({f['channel']}: {f['reason']}); rendered up to there"
            )
    return EXIT_RUN_FAILED if (made_here and results.failure is not None) else EXIT_OK
