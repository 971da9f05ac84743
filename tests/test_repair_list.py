"""The repair list of ``auv-track repairs`` covers every way the default departs from the paper's reading.

``docs/repairs.md`` measures each repair alone and left out; a default value that
differs from ``paper-literal`` but belongs to no repair would be measured nowhere.
The differences are taken from the two scenario files here, not from the list.
"""

from __future__ import annotations

from collections import Counter

from auv_mujoco.schema.scenario import load_scenario
from auv_mujoco.studies.repairs import NEW, REPAIRS, controller_values


def controller_table(name):
    return controller_values(name)


def test_every_departure_from_the_literal_reading_is_one_repair():
    default, literal = controller_table("paper"), controller_table("paper-literal")
    # the names differ (paper, the alias of paper-v1, and paper-v0: docs/versions.md); every value is a repair's
    departures = {key for key in default if key != "name" and default[key] != literal[key]}
    switched = Counter(key for rep in REPAIRS for key in rep.keys)
    assert departures - set(switched) == set()  # nothing the default changes goes unmeasured
    assert [key for key, n in switched.items() if n > 1] == []  # and no key is switched by two repairs


def test_repairs_name_existing_keys_and_repairs():
    keys = set(controller_table("paper"))
    names = [rep.name for rep in REPAIRS]
    assert len(set(names)) == len(names)
    for rep in REPAIRS:
        assert set(rep.keys) <= keys, rep.name
        assert set(rep.requires) <= set(names), rep.name
    assert set(NEW) <= set(names)


def test_every_repair_is_switched_off_in_the_literal_reading():
    # a repair whose keys paper-literal inherits unchanged from paper.toml would be "left out" without changing
    # anything, and its "all but" rows would silently measure the default
    default, literal = controller_table("paper"), controller_table("paper-literal")
    for rep in REPAIRS:
        assert any(default[key] != literal[key] for key in rep.keys), rep.name


def test_every_ablation_run_is_a_valid_scenario():
    # "only: X" switches on what X needs, and what that needs in turn: a repair whose requirement has a
    # requirement of its own (branch release -> turn sense -> target-ahead LOS) is otherwise refused at load
    from auv_mujoco.studies.repairs import ablation_runs

    runs = ablation_runs()
    assert len(runs) == 2 + 2 * len(REPAIRS)
    for label, name, overrides in runs:
        load_scenario(name, list(overrides))  # raises ScenarioError (exit 2 of `auv-track repairs`) if not
    labels = [label for label, _, _ in runs]
    assert any(label.startswith("only: branch release (+ ") and "target-ahead LOS" in label for label in labels)
