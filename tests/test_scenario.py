"""Scenario loading: every field type- and range-checked, with the field, value and range named.

The allowed ranges asserted here are the issue's (0 < lambda1 < 1, 0 < lambda4
< 1, 0 < mu(0) < 1, jbar > j/(1 - mu(0)), theta > 0, zeta > 0, 0 < varphi <
1, T_c > 0, dt > 0, duration an integer multiple of dt, limits > 0,
|theta(0)| < pi/2), not read back from the code.
"""

from __future__ import annotations

import math

import pytest

from auv_mujoco.base.errors import ScenarioError
from auv_mujoco.schema.scenario import dump_toml, load_scenario


def bad(overrides, source="paper"):
    with pytest.raises(ScenarioError) as info:
        load_scenario(source, overrides)
    return info.value


# (override, field named, value shown in the message, a fragment of the allowed range)
OUT_OF_RANGE = [
    ("controller.lambda1=[0.5, 1.0, 0.85]", "controller.lambda1", "1.0", "< 1"),
    ("controller.lambda1=[0.0, 0.5, 0.5]", "controller.lambda1", "0.0", "> 0"),
    ("controller.lambda4=1.2", "controller.lambda4", "1.2", "< 1"),
    ("trigger.mu0=[0.02, 1.0, 0.02]", "trigger.mu0", "1.0", "< 1"),
    ("trigger.mu0=0", "trigger.mu0", "0", "> 0"),
    ("controller.theta=0", "controller.theta", "0", "> 0"),
    ("controller.theta=-0.5", "controller.theta", "-0.5", "> 0"),
    ("controller.zeta=0", "controller.zeta", "0", "> 0"),
    ("controller.varphi=1", "controller.varphi", "1", "< 1"),
    ("controller.varphi=0", "controller.varphi", "0", "> 0"),
    ("controller.Tc=0", "controller.Tc", "0", "> 0"),
    ("controller.Tc=-5", "controller.Tc", "-5", "> 0"),
    ("simulation.dt=0", "simulation.dt", "0", "> 0"),
    ("simulation.dt=-0.001", "simulation.dt", "-0.001", "> 0"),
    ("simulation.duration=0", "simulation.duration", "0", "> 0"),
    ("simulation.duration=0.0015", "simulation.duration", "0.0015", "multiple of simulation.dt"),
    ("simulation.duration=inf", "simulation.duration", "inf", "finite"),
    ("simulation.dt=inf", "simulation.dt", "inf", "finite"),
    ("simulation.duration=nan", "simulation.duration", "nan", "> 0"),
    ("actuators.limits=[200, 0, 240]", "actuators.limits", "0", "> 0"),
    ("actuators.limits=-1", "actuators.limits", "-1", "> 0"),
    ("initial.eta=[1.5, 9.5, 9.5, 1.6, 0]", "initial.eta[3]", "1.6", "pi/2"),
    ("initial.eta=[1.5, 9.5, 9.5, -1.5707963267948966, 0]", "initial.eta[3]", "-1.57", "pi/2"),
    ("initial.eta=[inf, 9.5, 9.5, 0, 0]", "initial.eta", "inf", "finite"),
    ("uncertainty.delta=-0.1", "uncertainty.delta", "-0.1", "≥ 0"),
    ("simulation.substeps=0", "simulation.substeps", "0", "≥ 1"),
    ("reference.z.offset=inf", "reference.z.offset", "inf", "finite"),
    ("vehicle.m=[25, 17.5, inf, 22.5, 15]", "vehicle.m", "inf", "finite numbers each > 0"),
    ("controller.Tc=inf", "controller.Tc", "inf", "a finite number > 0"),
    ("actuators.limits=[inf, 240, 240]", "actuators.limits", "inf", "finite"),
    ("reference.x.terms=[[1.0, inf, 0.0]]", "reference.x.terms[0]", "inf", "finite"),
]


@pytest.mark.parametrize("override,field,shown,allowed", OUT_OF_RANGE, ids=[o[0] for o in OUT_OF_RANGE])
def test_out_of_range_names_field_value_and_range(override, field, shown, allowed):
    err = bad([override])
    assert err.field == field
    message = str(err)
    assert field in message and shown in message and allowed in message, message


def test_inf_is_accepted_where_it_is_the_default():
    # alpha_limits defaults to inf ("no limit", the paper's reading); inf stays a valid value there
    sc = load_scenario("paper", ["controller.virtual_control.alpha_limits=[inf, 3, 3]"])
    assert sc.controller.params.virtual_control.alpha_limits == (math.inf, 3.0, 3.0)


def test_jbar_must_exceed_j_over_one_minus_mu0(paper):
    p = paper.trigger.params
    need = p.j[1] / (1 - p.mu0[1])
    err = bad([f"trigger.j_bar=[{p.j_bar[0]}, {need * 0.999}, {p.j_bar[2]}]"])
    assert err.field == "trigger.j_bar[1]" and "j / (1 - mu0)" in str(err)
    # just above the threshold is accepted
    load_scenario("paper", [f"trigger.j_bar=[{p.j_bar[0]}, {need * 1.001}, {p.j_bar[2]}]"])


WRONG_TYPE = [
    ('controller.Tc="five"', "controller.Tc"),
    ("controller.Tc=true", "controller.Tc"),
    ("simulation.substeps=1.5", "simulation.substeps"),
    ("simulation.seed=-1", "simulation.seed"),
    ("actuators.limits=[200, 240]", "actuators.limits"),
    ('actuators.limits=[200, "a", 240]', "actuators.limits"),
    ('controller.bound.transform="sym"', "controller.bound.transform"),
    ('uncertainty.mode="gaussian"', "uncertainty.mode"),
    ("reference.x.terms=[[1.0, 2.0]]", "reference.x.terms[0]"),
]


@pytest.mark.parametrize("override,field", WRONG_TYPE, ids=[o[0] for o in WRONG_TYPE])
def test_wrong_type_is_rejected(override, field):
    err = bad([override])
    assert err.field == field, str(err)


def test_section_of_wrong_type_in_a_file(tmp_path):
    f = tmp_path / "flat.toml"
    f.write_text('extends = "paper"\nactuators = 3\n')
    err = bad([], source=str(f))
    assert err.field == "actuators" and "a table" in err.allowed


def test_choice_error_lists_the_choices():
    err = bad(['controller.bound.release="gradual"'])
    assert "'instant'" in err.allowed and "'decay'" in err.allowed


@pytest.mark.parametrize(
    "override,field,suggestion",
    [
        ("controller.Tcc=5", "controller.Tcc", "'Tc'"),
        ("controller.lamda1=0.5", "controller.lamda1", "'lambda1'"),
        ("trigger.jbar=[12.5, 20.5, 20.5]", "trigger.jbar", "'j_bar'"),
        ("simulation.durration=1", "simulation.durration", "'duration'"),
        ("controler.Tc=5", "controler.Tc", "'controller'"),
        ('controller.name="papr"', "controller.name", "'paper'"),
    ],
)
def test_unknown_key_names_nearest_valid_name(override, field, suggestion):
    err = bad([override])
    assert err.field == field and "did you mean " + suggestion in str(err), str(err)


def test_unknown_key_in_a_file(tmp_path):
    f = tmp_path / "typo.toml"
    f.write_text('extends = "paper"\n[actuators]\nlimit = [1, 2, 3]\n')
    err = bad([], source=str(f))
    assert err.field == "actuators.limit" and "'limits'" in str(err) and str(f) in str(err)


def test_malformed_toml_names_the_line(tmp_path):
    f = tmp_path / "broken.toml"
    f.write_text('extends = "paper"\n\n[controller]\nTc = = 3\n')
    err = bad([], source=str(f))
    assert "line 4" in str(err) and str(f) in str(err)


def test_missing_scenario_file():
    err = bad([], source="/nonexistent/scenario.toml")
    assert err.field == "--scenario"


def test_extends_overlays_tables(tmp_path, paper):
    base = tmp_path / "base.toml"
    base.write_text('extends = "paper"\n[controller]\nTc = 2.0\n[actuators]\nlimits = [100, 100, 100]\n')
    child = tmp_path / "sub" / "child.toml"
    child.parent.mkdir()
    child.write_text('extends = "../base.toml"\n[controller]\ntheta = 0.8\n')
    sc = load_scenario(str(child))
    c = sc.controller.params
    assert c.Tc == 2.0 and c.theta == 0.8  # both levels applied
    assert sc.actuators.limits == (100.0, 100.0, 100.0)
    assert c.varphi == paper.controller.params.varphi  # the rest from paper
    assert sc.reference == paper.reference


def test_extends_cycle_is_bad_input(tmp_path):
    a = tmp_path / "a.toml"
    b = tmp_path / "b.toml"
    a.write_text('extends = "b.toml"\n')
    b.write_text('extends = "a.toml"\n')
    err = bad([], source=str(a))
    assert err.field == "extends"


def test_overrides_set_values_and_scalar_broadcasts():
    sc = load_scenario(
        "paper", ["controller.Tc=2", "actuators.limits=150", 'controller.bound.release="decay"', ("simulation.seed", 9)]
    )
    assert sc.controller.params.Tc == 2.0
    assert sc.actuators.limits == (150.0, 150.0, 150.0)
    assert sc.controller.params.bound.release == "decay" and sc.simulation.seed == 9


def test_bare_word_override_is_a_string():
    sc = load_scenario("paper", ["controller.bound.release=decay"])
    assert sc.controller.params.bound.release == "decay"


@pytest.mark.parametrize("item", ["controller.Tc", "Tc=2", "controller..Tc=2"])
def test_malformed_override(item):
    err = bad([item])
    assert err.field == "--set"


@pytest.mark.parametrize("name", ["paper", "paper-random", "paper-literal"])
def test_dump_and_reload_is_identity(tmp_path, name):
    # to_dict -> TOML text -> load gives the same frozen scenario (inf limits included)
    sc = load_scenario(name)
    f = tmp_path / "round.toml"
    f.write_text(dump_toml(sc.to_dict()))
    again = load_scenario(str(f))
    assert again.to_dict() == sc.to_dict()


def test_embedded_scenarios_are_valid_and_related(paper):
    random = load_scenario("paper-random")
    literal = load_scenario("paper-literal")
    assert random.uncertainty.mode == "random" and random.uncertainty.delta == 1.0  # Section V's 2nd study
    assert (
        literal.controller.params.bound.transform == "literal"
        and literal.controller.params.guidance.los_sign == "paper"
    )
    assert random.vehicle == paper.vehicle and literal.reference == paper.reference
    # Section V: 40 s, 1 ms (NOTES 14), theta(0) = 0
    assert paper.simulation.n_steps + 1 == 40001
    assert math.isclose(paper.initial.eta[3], 0.0)


def test_directory_named_like_embedded_scenario_does_not_shadow_it(tmp_path, monkeypatch, paper):
    # A folder "paper/" in the working directory (e.g. /work/shared) used to make the default
    # scenario read_text() a directory: IsADirectoryError, a traceback instead of a run.
    (tmp_path / "paper").mkdir()
    monkeypatch.chdir(tmp_path)
    assert load_scenario(None).to_dict() == paper.to_dict()
    assert load_scenario("paper-random").uncertainty.mode == "random"  # extends = "paper" inside


def test_unreadable_scenario_file_is_bad_input(tmp_path):
    f = tmp_path / "binary.toml"
    f.write_bytes(b"\xff\xfe\x00garbage")
    err = bad([], source=str(f))
    assert err.field == "--scenario" and "UTF-8" in err.allowed
    err = bad([], source=str(tmp_path))  # a directory that is no embedded name
    assert err.field == "--scenario"


def test_switching_a_component_by_override_drops_the_old_parameters():
    # trigger.name=periodic used to keep the paper trigger's mu0, j, ... and reject them as
    # unknown keys of the periodic trigger; keys set in the same call, in any order, are kept.
    sc = load_scenario("paper", ["trigger.name=periodic"])
    assert sc.trigger.name == "periodic" and sc.trigger.params.every == 1
    sc = load_scenario("paper", ["trigger.every=10", "trigger.name=periodic"])
    assert sc.trigger.params.every == 10
    sc = load_scenario("paper", ["trigger.name=periodic", "trigger.every=4"])
    assert sc.trigger.params.every == 4
    # the same name keeps the table: an override of one key merges
    sc = load_scenario("paper", ["trigger.name=paper", "trigger.j=[3, 11, 11]"])
    assert sc.trigger.params.mu0 == load_scenario("paper").trigger.params.mu0
    # and the old component's keys are still rejected if set explicitly
    err = bad(["trigger.name=periodic", "trigger.mu0=0.1"])
    assert err.field == "trigger.mu0"


def test_switching_a_component_in_an_extending_file(tmp_path):
    f = tmp_path / "periodic.toml"
    f.write_text('extends = "paper"\n[trigger]\nname = "periodic"\nevery = 5\n')
    sc = load_scenario(str(f))
    assert sc.trigger.name == "periodic" and sc.trigger.params.every == 5
    assert sc.controller == load_scenario("paper").controller  # other tables still merge
