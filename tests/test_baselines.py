"""Reference 1 (fixed-time) and Reference 2 (predefined-time pi / exponential forms).

The settling-time formulas of the docstrings are checked against numerical
quadrature of dt = dx / F(x) and against an ODE integration of x' = -F(x);
the controllers are checked to use their term everywhere the paper's k(x)
was used, and every registered controller x trigger pair runs.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import quad, solve_ivp

from auv_mujoco.base import registry
from auv_mujoco.base.errors import ScenarioError
from auv_mujoco.controllers.fixed_time import FixedTimeController, FixedTimeTerm
from auv_mujoco.controllers.paper import PaperController
from auv_mujoco.controllers.predefined_pi import (
    ExponentialPredefinedTimeTerm,
    PiPredefinedTimeTerm,
    PredefinedPiController,
)
from auv_mujoco.engine.simulation import make_plant, make_trigger, simulate
from auv_mujoco.schema.scenario import apply_overrides, build_scenario, load_scenario, read_toml

# A short run of the default (repaired) scenario: 301 samples, enough for
# every block and trigger to act, cheap enough for 25 pairs.
SHORT_RUN = [("simulation.duration", 0.3)]


def time_to_origin(term, x0):
    """int_0^x0 dx / F(x), by quadrature split at 1 (the integrand is singular at 0)."""
    f = lambda x: 1.0 / term(x)
    lo = quad(f, 0.0, min(1.0, x0), limit=200)[0]
    hi = quad(f, 1.0, x0, limit=200)[0] if x0 > 1.0 else 0.0
    return lo + hi


# --------------------------------------------------------------------------- fixed-time term
@pytest.mark.parametrize("a,b,ratio", [(0.5, 1.5, 1.0), (0.6, 1.4, 2.0), (0.3, 2.5, 0.5)])
def test_tight_bound_is_the_integral_to_infinity(a, b, ratio):
    term = FixedTimeTerm(0.7, 0.7 * ratio, a, b)
    numeric = quad(lambda x: 1.0 / term(x), 0.0, 1.0)[0] + quad(lambda x: 1.0 / term(x), 1.0, math.inf)[0]
    # quadrature of a smooth, integrable integrand: agrees to ~1e-8 relative
    assert term.tight_bound() == pytest.approx(numeric, rel=1e-6)
    # Polyakov's bound adds the two pieces' worst cases: strictly conservative
    assert term.polyakov_bound() > term.tight_bound()


@pytest.mark.parametrize("rule", ["polyakov", "tight"])
def test_gain_rule_puts_the_chosen_bound_at_tc(rule):
    term = FixedTimeTerm.for_bound(5.0, 0.5, 1.5, 1.0, rule)
    bound = term.polyakov_bound() if rule == "polyakov" else term.tight_bound()
    assert bound == pytest.approx(5.0, rel=1e-12)  # closed-form gain: round-off only
    if rule == "polyakov":
        # the documented choice: k1 = k2 = (2 + 2) / 5 = 0.8, tight bound pi / 0.8
        assert (term.k1, term.k2) == pytest.approx((0.8, 0.8), rel=1e-12)
        assert term.tight_bound() == pytest.approx(math.pi / 0.8, rel=1e-12)


def test_fixed_time_ode_settles_within_the_tight_bound_from_far_away():
    term = FixedTimeTerm.for_bound(5.0, 0.5, 1.5, 1.0, "polyakov")
    hit = lambda t, x: x[0] - 1e-8
    hit.terminal = True
    for x0 in (0.5, 10.0, 1e4):
        sol = solve_ivp(lambda t, x: [-term(x[0])], (0.0, 20.0), [x0], events=hit, rtol=1e-10, atol=1e-12)
        t_hit = sol.t_events[0][0]
        # the integrator agrees with the quadrature (stopping 1e-8 short of 0 costs
        # 2 sqrt(1e-8) / k1 = 2.5e-4 s), and never exceeds the fixed-time bound
        assert t_hit == pytest.approx(time_to_origin(term, x0), abs=5e-4)
        assert t_hit < term.tight_bound()


# --------------------------------------------------------------------------- predefined-time terms
@pytest.mark.parametrize("cls", [PiPredefinedTimeTerm, ExponentialPredefinedTimeTerm])
@pytest.mark.parametrize("p", [0.5, 1.0])
def test_predefined_settling_time_closed_form(cls, p):
    term = cls(p, 5.0)
    for x0 in (0.01, 0.7, 3.0, 12.0):
        # quadrature agrees to ~1e-8 relative; the closed form is exact
        assert term.settling_time(x0) == pytest.approx(time_to_origin(term, x0), rel=1e-6)
        assert term.settling_time(x0) < term.settling_time_bound() == 5.0


@pytest.mark.parametrize("cls", [PiPredefinedTimeTerm, ExponentialPredefinedTimeTerm])
def test_predefined_bound_is_the_integral_to_infinity(cls):
    term = cls(0.5, 5.0)
    f = lambda x: 1.0 / term(x)
    numeric = quad(f, 0.0, 1.0)[0] + quad(f, 1.0, math.inf)[0]
    # T_c is the least upper bound (x0 -> inf); quadrature to ~1e-8 relative
    assert numeric == pytest.approx(5.0, rel=1e-6)


def test_pi_form_is_the_fixed_time_family_with_tight_gains():
    # pi / (p Tc) (sig^(1-p/2) + sig^(1+p/2)) is F with a, b = 1 -/+ p/2, k1 = k2,
    # whose tight bound is Tc: two independent formulas for the same number
    p, tc = 0.5, 5.0
    ft = FixedTimeTerm.for_bound(tc, 1 - p / 2, 1 + p / 2, 1.0, "tight")
    pi = PiPredefinedTimeTerm(p, tc)
    assert ft.k1 == pytest.approx(pi.gain, rel=1e-12)
    xs = [-3.0, -0.2, 0.0, 1e-6, 0.4, 7.0]
    assert [ft(x) for x in xs] == pytest.approx([pi(x) for x in xs], rel=1e-12, abs=0)


@pytest.mark.parametrize(
    "term", [FixedTimeTerm(0.8, 0.8, 0.5, 1.5), PiPredefinedTimeTerm(0.5, 5.0), ExponentialPredefinedTimeTerm(0.5, 5.0)]
)
def test_terms_are_odd(term):
    xs = [-4.0, -0.3, 0.0, 0.2, 5.0]
    # sign-symmetric operations on |x|: exactly odd
    assert [term(-x) for x in xs] == [-term(x) for x in xs]


# --------------------------------------------------------------------------- controllers
def scenario_with(controller, extra=()):
    raw, label = read_toml("paper")
    raw["controller"]["name"] = controller
    apply_overrides(raw, SHORT_RUN + list(extra))
    return build_scenario(raw, label)


@pytest.mark.parametrize(
    "name,cls,term",
    [
        ("fixed-time", FixedTimeController, FixedTimeTerm(0.8, 0.8, 0.5, 1.5)),
        ("predefined-pi", PredefinedPiController, PiPredefinedTimeTerm(0.5, 5.0)),
    ],
)
def test_baseline_is_the_paper_controller_with_its_term_everywhere(name, cls, term):
    """A paper controller whose k(x) is swapped by hand for the baseline's term
    gives the baseline's run sample for sample: the term is used in (36), the
    filter and (47), and nothing else differs."""
    sc = scenario_with(name)
    base = simulate(sc)
    assert base.completed
    # Tc = 5 s and the documented default gains
    ctrl = cls(sc.controller.params, sc)
    for field in term.__dataclass_fields__:
        assert getattr(ctrl.k_term, field) == pytest.approx(getattr(term, field), rel=1e-12)
    swapped = PaperController(load_scenario("paper", SHORT_RUN).controller.params, sc)
    swapped.k_term = term
    other = simulate(sc, controller=swapped)
    # same arithmetic in the same order: identical to the last bit
    np.testing.assert_array_equal(other["command"], base["command"])
    # and the paper's own k(x) gives a different run (the term matters)
    paper = simulate(load_scenario("paper", SHORT_RUN))
    assert np.max(np.abs(paper["command"] - base["command"])) > 1e-3


def test_baseline_parameter_ranges():
    with pytest.raises(ScenarioError, match="ft_a"):
        scenario_with("fixed-time", [("controller.ft_a", 1.2)])
    with pytest.raises(ScenarioError, match="pd_p"):
        scenario_with("predefined-pi", [("controller.pd_p", 1.5)])
    with pytest.raises(ScenarioError, match="pd_form"):
        scenario_with("predefined-pi", [("controller.pd_form", "cubic")])


@pytest.mark.parametrize("controller", registry.names("controllers"))
@pytest.mark.parametrize("trigger", registry.names("triggers"))
def test_every_controller_trigger_pair_completes_a_short_run(controller, trigger):
    raw, label = read_toml("paper")
    raw["controller"]["name"] = controller
    raw["trigger"] = {"name": trigger}
    apply_overrides(raw, SHORT_RUN)
    sc = build_scenario(raw, label)
    r = simulate(sc, plant=make_plant(sc), trigger=make_trigger(sc))
    assert r.completed, r.failure
    assert r.samples == sc.simulation.n_steps + 1
    assert np.isfinite(r.log).all()
    # the applied command is the held one after saturation (6), in every channel
    lim = np.array(sc.actuators.limits)
    np.testing.assert_array_equal(r["applied"], np.clip(r["held"], -lim, lim))
    # the held command changes only at trigger instants
    changed = np.diff(r["held"], axis=0) != 0
    assert np.all(~changed | (r["triggered"][1:] > 0.5))
