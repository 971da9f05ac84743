"""The paper's controller as registered versions and nested tables (docs/versions.md, issue 27 item 5).

Independent values: the departures of the earlier flat ``[controller]`` table of
``models/paper.toml`` from the paper's reading (written out below as they were,
flat keys and all), and the final state of runs made before the tables existed
(main at 89dc9bf), which the blocks must reproduce to the last bit.
"""

from __future__ import annotations

import math
import subprocess
import sys

import numpy as np
import pytest

from auv_mujoco.base import registry
from auv_mujoco.base.errors import ScenarioError
from auv_mujoco.base.params import to_table
from auv_mujoco.controllers.paper import GROUPS, MOVED, PaperParams
from auv_mujoco.controllers.versions import DEFAULT, VERSIONS
from auv_mujoco.engine.simulation import simulate
from auv_mujoco.schema.scenario import load_scenario

inf = math.inf

# models/paper.toml's [controller] table before the nested tables: every flat key whose value departed
# from the paper's reading (PaperParams' defaults then), as the file spelled it.
FLAT_REPAIRED = {
    "ell": 2.0,
    "kappa_filter": [0.05, 0.1, 0.1],
    "release": "decay",
    "bound_rate": "transient",
    "los_sign": "target-ahead",
    "lookahead": 0.125,
    "lookahead_final": 0.125,
    "range_reference": "lookahead",
    "pitch_limit": 1.35,
    "alpha_limits": [3.0, 3.0, 3.0],
    "bound_init": "scaled",
    "bound_margin": 0.6,
    "turn_first": [0.0, 0.2],
    "turn_first_bearing": "horizontal",
    "guidance": "along-track",
    "along_track_cap": 2.0,
    "along_track_cap_band": [0.5, 1.5],
    "along_track_slope": 0.25,
    "along_track_slope_knee": 2.0,
    "along_track_slope_far": 0.15,
    "capture_lookahead_min": 0.5,
    "surge_min": -0.5,
    "surge_min_scale": 1.0,
    "reverse_ramp": 1.0,
    "lookahead_speed_gain": 1.0,
    "turn_window": [1.2, 2.1],
    "turn_window_release": 1.5707963267948966,
    "gain_damping": [0.0, 0.0, 0.3],
    "gain_floor": 0.1,
}
# models/paper-literal.toml's departures from those defaults (the rest was the paper's reading already)
FLAT_LITERAL = {"transform": "literal"}
# The earlier defaults were paper-v0's but for the symmetric transform
EARLIER_DEFAULTS = [("controller.bound.transform", "symmetric")]

# The last state [x, y, z, theta, psi] of runs on main (89dc9bf), before the versions and blocks.
FINAL_PAPER_40S = (10.018336569334812, 6.965299879818358, 7.685809255997112, 0.7258208251786015, -1.740772458811258)
FINAL_REMUS_20S = (25.4626225311411, -13.670015655616686, 6.972113372495891, -0.08313830846131699, -1.0681298775016357)
# remus100-tracking's gains and trigger as they were then (Table 3's), before `auv-track tune` (issue 29)
HAND_REMUS = [
    ("controller.upsilon", 1.0),
    ("controller.lambda_z2", 1.0),
    ("controller.zeta", 1.0),
    ("controller.ell", 1.0),
    ("trigger.j", [2.5, 10.5, 10.5]),
    ("trigger.j_bar", [12.5, 20.5, 20.5]),
    ("trigger.epsilon", [3.0, 3.0, 3.0]),
    # and as they were before the sideslip compensation, the fin-limit clip, the lookahead and surge_min (issue 29)
    ("controller.guidance.sideslip_gain", 0.0),
    ("actuators.limits", [70.0, 2.0, 1.6]),
    ("controller.guidance.lookahead", 1.0),
    ("controller.guidance.lookahead_final", 1.0),
    ("controller.guidance.lookahead_tau", math.inf),  # and before the lookahead schedule
    ("controller.guidance.approach_curvature", 0.0),  # and before the braking curve
    ("controller.surge.surge_min", 0.8),
]


def moved(flat: dict) -> list:
    """The flat keys' overrides at their new places (controller.guidance = 'along-track' is along_track = true)."""
    out = []
    for key, value in flat.items():
        new = MOVED[key][0] if key in MOVED else key
        out.append((f"controller.{new}", value == "along-track" if key == "guidance" else value))
    return out


def bare(version: str, extra=()) -> list:
    """The paper scenario with ``version``'s own defaults: another name drops the file's [controller] tables."""
    return [("controller.name", version), *extra]


def test_paper_is_the_alias_of_the_default_version():
    names = registry.names("controllers")
    assert {"paper", "paper-v0", "paper-v1", "paper-v2"} <= set(names)
    assert registry.load("controllers", "paper") is VERSIONS[DEFAULT]
    for name, cls in VERSIONS.items():
        assert registry.load("controllers", name) is cls and cls.NAME == name
        assert issubclass(cls.Params, PaperParams)


def test_paper_v1_is_the_earlier_flat_repaired_table():
    v1 = to_table(load_scenario("paper", bare("paper-v1")).controller.params)
    assert (
        to_table(load_scenario("paper", bare("paper-v0", EARLIER_DEFAULTS + moved(FLAT_REPAIRED))).controller.params)
        == v1
    )
    assert to_table(load_scenario("paper").controller.params) == v1  # models/paper.toml writes paper-v1's defaults out
    # and paper-v0 is the earlier defaults with the printed transform
    v0 = to_table(load_scenario("paper", bare("paper-v0")).controller.params)
    assert (
        to_table(load_scenario("paper", bare("paper-v0", EARLIER_DEFAULTS + moved(FLAT_LITERAL))).controller.params)
        == v0
    )
    assert to_table(load_scenario("paper-literal").controller.params) == v0
    assert to_table(PaperParams()) == to_table(
        load_scenario("paper", bare("paper-v0", EARLIER_DEFAULTS)).controller.params
    )


def test_versions_run_the_earlier_scenarios_bit_for_bit():
    default = simulate(load_scenario("paper"))
    assert tuple(default.log[-1, 1:6].tolist()) == FINAL_PAPER_40S
    for overrides in (bare("paper-v1"), bare("paper-v0", EARLIER_DEFAULTS + moved(FLAT_REPAIRED))):
        assert np.array_equal(simulate(load_scenario("paper", overrides)).log, default.log)
    literal = simulate(load_scenario("paper-literal"))
    assert literal.failure == {"time": 0.003, "channel": "u", "reason": "non-finite value in the bound (23)"}
    assert np.array_equal(simulate(load_scenario("paper", bare("paper-v0"))).log, literal.log)
    remus = simulate(load_scenario("remus100-tracking", [("simulation.duration", 20.0), *HAND_REMUS]))
    assert tuple(remus.log[-1, 1:6].tolist()) == FINAL_REMUS_20S


@pytest.mark.parametrize("key", sorted(MOVED))
def test_every_flat_key_names_its_new_place(key):
    value = "pursuit" if key == "guidance" else 1.0  # refused for its place, before its type
    for scenario in ("paper", "paper-literal"):
        with pytest.raises(ScenarioError) as err:
            load_scenario(scenario, [(f"controller.{key}", value)])
        new = MOVED[key][0]
        assert err.value.field == f"controller.{key}"
        assert f"controller.{key} moved to controller.{new}" in str(err.value)
        assert new.split(".")[0] in GROUPS


def test_an_old_flat_key_is_exit_2_naming_its_new_place(tmp_path):
    old = tmp_path / "old.toml"
    old.write_text('extends = "paper"\n\n[controller]\nalong_track_cap = 3.0\n')
    for args in (
        ["--scenario", str(old)],
        ["--set", "controller.lookahead=0.3"],
        ["--set", "controller.guidance=pursuit"],
    ):
        proc = subprocess.run(
            [sys.executable, "-m", "auv_mujoco.cli", "run", *args, "--out", str(tmp_path / "run")],
            capture_output=True,
            text=True,
        )
        assert proc.returncode == 2, proc.stderr
        assert "moved to controller.guidance." in proc.stderr, proc.stderr


def test_nested_keys_set_and_validate():
    sc = load_scenario("paper-literal", ["controller.guidance.along_track=true", "controller.surge.surge_min=-0.2"])
    assert sc.controller.params.guidance.along_track is True and sc.controller.params.surge.surge_min == -0.2
    with pytest.raises(ScenarioError, match="controller.bound.transform"):
        load_scenario("paper", ['controller.bound.transform="sym"'])
    with pytest.raises(ScenarioError, match="controller.guidance.lookahed"):
        load_scenario("paper", ["controller.guidance.lookahed=1"])
    with pytest.raises(ScenarioError, match="controller.virtual_control.pitch_limit"):
        load_scenario("paper", ["controller.virtual_control.pitch_limit=2.0"])
    with pytest.raises(ScenarioError, match="controller.virtual_control.turn_first"):  # needs the target-ahead LOS
        load_scenario("paper", ['controller.guidance.los_sign="paper"', "controller.guidance.turn_window=[inf, inf]"])
    # a name set after nested keys keeps them (and drops the file's tables)
    sc = load_scenario("paper", [("controller.guidance.lookahead", 0.5), ("controller.name", "paper-v0")])
    assert sc.controller.name == "paper-v0" and sc.controller.params.guidance.lookahead == 0.5
    assert sc.controller.params.guidance.along_track is False


def test_saved_scenario_round_trips_with_its_tables(tmp_path):
    sc = load_scenario("paper", [("simulation.duration", 0.01)])
    again = sc.with_overrides([])
    assert again.controller == sc.controller
    from auv_mujoco.schema.scenario import dump_toml

    text = dump_toml(sc.to_dict())
    assert "[controller.guidance]" in text and "[controller.surge]" in text
    path = tmp_path / "s.toml"
    path.write_text(text)
    assert load_scenario(str(path)).controller.params == sc.controller.params


def test_the_version_history_lists_every_version_and_moved_key():
    from pathlib import Path

    text = (Path(__file__).resolve().parents[1] / "docs" / "versions.md").read_text()
    for name in VERSIONS:
        assert f"| `{name}` |" in text, name
    for key, (new, _) in MOVED.items():
        group, leaf = new.split(".")
        row = next(line for line in text.splitlines() if line.startswith(f"| `[controller.{group}]` |"))
        assert f"`{leaf}`" in row, key
