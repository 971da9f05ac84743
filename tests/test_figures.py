"""Figures from saved results: written, non-empty, drawn from the log (never
re-simulated), for several labelled runs, with failed runs drawn up to the
failure.  Short synthetic runs (``demo_results``, 10 ms sampling) keep this
module at a few seconds."""

from __future__ import annotations

import json

import numpy as np
import pytest

from auv_mujoco.base import figures
from auv_mujoco.io.render import demo_results
from auv_mujoco.schema.scenario import load_scenario

EXPECTED_STEMS = (
    "fig04_trajectory_3d",
    "fig05_xyz",
    "fig06_los_errors",
    "fig07_trajectory_3d",
    "fig08_uncertainty",
    "fig09_bounds",
    "fig11_control_inputs",
    "fig12_triggers",
)


@pytest.fixture(scope="module")
def runs():
    fixed = load_scenario(None, [("controller.kappa_c1", [0.0, 0.0, 0.0])])
    return {
        "Proposed": demo_results(4.0, dt=0.01),
        "Reference 1": demo_results(4.0, dt=0.01, fail_at=2.0),
        "Fixed bound": demo_results(4.0, dt=0.01, scenario=fixed, fail_at=1.0),
    }


def _png_content(path):
    import imageio.v3 as iio

    img = iio.imread(path)
    return img[..., :3].astype(float)


def test_study_figures_written_and_not_empty(runs, tmp_path):
    written = figures.write_study_figures(runs, tmp_path)
    names = {p.name for p in written}
    for stem in EXPECTED_STEMS + ("fig10_fixed_bound",):
        assert f"{stem}.png" in names and f"{stem}.pdf" in names
    for p in written:
        assert p.is_file() and p.stat().st_size > 1000  # an empty figure is still ~1 kB; ours hold curves
        if p.suffix == ".png":
            img = _png_content(p)
            # not a blank canvas: a fair share of pixels are not the white background
            assert (img.min(axis=2) < 200).mean() > 0.01, p.name
        else:
            assert p.read_bytes()[:5] == b"%PDF-"


def test_fixed_bound_figure_only_with_a_fixed_bound_run(runs, tmp_path):
    without = {k: v for k, v in runs.items() if k != "Fixed bound"}
    names = {p.name for p in figures.write_study_figures(without, tmp_path, formats=("png",))}
    assert "fig10_fixed_bound.png" not in names
    assert figures.is_fixed_bound(runs["Fixed bound"]) and not figures.is_fixed_bound(runs["Proposed"])


def test_primary_run_is_the_proposed_one(runs):
    assert figures.primary_label({"Reference 1": runs["Reference 1"], "Proposed": runs["Proposed"]}) == "Proposed"
    assert figures.primary_label({"a": runs["Proposed"], "b": runs["Reference 1"]}) == "a"


def test_trajectory_figure_draws_the_logged_path(tmp_path):
    """The 3-D axes hold exactly the logged positions (read back from the
    figure's artists), so nothing is re-simulated or resampled."""
    import matplotlib

    matplotlib.use("Agg")
    r = demo_results(2.0, dt=0.01, fail_at=1.5)
    captured = {}
    real_save = figures._save

    def keep(fig, out_dir, stem, formats=figures.FORMATS):
        captured["fig"] = fig
        return real_save(fig, out_dir, stem, ("png",))

    figures._save = keep
    try:
        figures.trajectory_3d({"run": r}, tmp_path)
    finally:
        figures._save = real_save
    ax = captured["fig"].axes[0]
    lines = [ln for ln in ax.get_lines() if ln.get_label().startswith("run")]
    x, y, z = lines[0].get_data_3d()
    np.testing.assert_array_equal(x, r["eta"][:, 0])
    np.testing.assert_array_equal(z, r["eta"][:, 2])
    assert "failed" in lines[0].get_label()  # a failed run says so in the legend
    assert ax.zaxis_inverted()  # depth grows downwards (NED)


def test_cli_figures_several_run_dirs(runs, tmp_path, capsys):
    from auv_mujoco.cli.main import main

    dirs = []
    for name in ("proposed", "reference1"):
        d = tmp_path / name
        runs["Proposed" if name == "proposed" else "Reference 1"].save(d)
        dirs.append(str(d))
    out = tmp_path / "figs"
    assert main(["figures", *dirs, "--out", str(out), "--json", "--format", "png"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert len(report["files"]) == len(EXPECTED_STEMS) and all(f.endswith(".png") for f in report["files"])
    assert all((out / f.split("/")[-1]).is_file() for f in report["files"])


def test_cli_figures_bad_input(tmp_path):
    from auv_mujoco.cli.main import main

    assert main(["figures", str(tmp_path / "missing")]) == 2
    r = demo_results(0.5, dt=0.01)
    r.save(tmp_path / "a")
    assert main(["figures", str(tmp_path / "a"), "--label", "x", "--label", "y"]) == 2
    assert main(["figures", str(tmp_path / "a"), "--primary", "nope"]) == 2


def _without_ppc(r):
    """The same run as a controller that logs no PPC diagnostics would save it."""
    from auv_mujoco.engine.results import Results, column_layout

    layout = column_layout(("los",))
    log = np.zeros((r.samples, layout.width))
    for name in layout.names:
        log[:, layout.slice(name)] = r[name]
    return Results(log=log, layout=layout, scenario=r.scenario, failure=r.failure, plant=r.plant)


def test_a_run_without_bounds_still_plots(tmp_path):
    r = _without_ppc(demo_results(2.0, dt=0.01))
    names = {p.name for p in figures.write_study_figures({"Baseline": r}, tmp_path, formats=("png",))}
    assert "fig06_los_errors.png" in names and "fig11_control_inputs.png" in names
    assert "fig09_bounds.png" not in names  # nothing to draw: the run has no bound varpi


def test_study_run_names_select_the_papers_figures(tmp_path):
    """With `auv-track reproduce`'s run names, Figs 4-6 compare the three
    methods only and Figs 7-12 show the random-Delta run."""
    fixed = load_scenario(None, [("controller.kappa_c1", [0.0, 0.0, 0.0])])
    study = {
        "proposed": demo_results(1.0, dt=0.01),
        "reference-1": demo_results(1.0, dt=0.01),
        "untriggered": demo_results(1.0, dt=0.01),
        "random": demo_results(1.5, dt=0.01),
        "random-fixed-bound": demo_results(1.0, dt=0.01, scenario=fixed, fail_at=0.5),
        "literal": demo_results(1.0, dt=0.01),
        "literal-fixed-bound": demo_results(1.0, dt=0.01, scenario=fixed, fail_at=0.5),
    }
    captured = []
    real_save = figures._save

    def keep(fig, out_dir, stem, formats=figures.FORMATS):
        captured.append((stem, fig))
        return real_save(fig, out_dir, stem, ("png",))

    figures._save = keep
    try:
        figures.write_study_figures(study, tmp_path)
    finally:
        figures._save = real_save
    by_stem = dict(captured)
    legend = [t.get_text() for t in by_stem["fig05_xyz"].axes[0].get_legend().get_texts()]
    assert legend == ["reference", "Proposed", "Reference 1"]
    # fig07 shows the random run: its line is as long as that run's log
    line = [ln for ln in by_stem["fig07_trajectory_3d"].axes[0].get_lines() if ln.get_label() == "random"][0]
    assert len(line.get_data_3d()[0]) == study["random"].samples
    assert {"fig10_fixed_bound", "fig10_fixed_bound_literal-fixed-bound", "fig09_bounds_literal"} <= set(by_stem)


def test_study_distribution_figures_draw_their_data(tmp_path):
    """settling_distribution and success_by_geometry (Monte-Carlo and pt-study) write a PNG with curves, an
    unsettled run (None or inf) included and nothing else written."""
    rng = np.random.default_rng(3)
    times = list(rng.uniform(1.0, 9.0, 40)) + [None, float("inf")]
    written = figures.settling_distribution({"": (times, 5.0), "T_c = 2 s": (times[::2], 2.0)}, tmp_path, 20.0)
    ok = rng.random(42) < 0.8
    written += figures.success_by_geometry(
        {"distance (m)": rng.uniform(0, 8, 42), "angle (rad)": rng.uniform(0, 3, 42)}, {"": ok}, tmp_path
    )
    assert sorted(p.name for p in written) == ["settling_time.png", "success_geometry.png"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["settling_time.png", "success_geometry.png"]
    for p in written:
        assert (_png_content(p).min(axis=2) < 200).mean() > 0.01, p.name
