"""The error transform (24) in both readings (NOTES 8) and its rate (29) corrected (NOTES 2).

Independent values: the closed form xi = varpi delta / (varpi - |delta|)
evaluated here, its partial derivatives by central differences, and the time
derivative of xi(delta(t), varpi(t)) by a fourth-order central difference.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from auv_mujoco.controllers.transform import transform, transform_rate

BOUNDS = (0.05, 0.68, 3.0, 29.0)


def xi(delta, bound, symmetric=True):
    return transform(delta, bound, symmetric)[0]


@pytest.mark.parametrize("bound", BOUNDS)
def test_symmetric_transform_is_odd_zero_at_zero_and_monotone(bound):
    positive = np.linspace(0.0, bound, 1001)[1:-1]
    deltas = np.concatenate([-positive[::-1], [0.0], positive])
    values = np.array([xi(d, bound) for d in deltas])
    assert xi(0.0, bound) == 0.0
    # odd: exact, |delta| is the same float for +-delta and the operations are sign-symmetric
    assert all(xi(-d, bound) == -xi(d, bound) for d in positive)
    # strictly increasing on (-varpi, varpi)
    assert np.all(np.diff(values) > 0.0)
    # and equal to delta to first order at 0 (slope varpi^2 Gamma = 1)
    h = 1e-7 * bound
    assert math.isclose((xi(h, bound) - xi(-h, bound)) / (2 * h), 1.0, rel_tol=1e-6)


@pytest.mark.parametrize("bound", BOUNDS)
def test_symmetric_transform_is_singular_exactly_at_the_bound(bound):
    # Finite for |delta| < varpi however close (one ulp inside), singular at |delta| = varpi.
    inside = math.nextafter(bound, 0.0)
    assert math.isfinite(xi(inside, bound)) and math.isfinite(xi(-inside, bound))
    assert abs(xi(inside, bound)) > 1e10 * bound  # diverges as the margin closes
    # at |delta| = varpi the margin (which the controller's failure check reads) is exactly 0 and
    # xi is infinite (IEEE division, as compiled: auv_mujoco.core.jit)
    for d in (bound, -bound):
        value, _, _, margin = transform(d, bound, True)
        assert margin == 0.0 and math.isinf(value)


def test_literal_transform_singular_only_at_plus_bound():
    # (24) as printed: varpi delta / (varpi - delta); finite at delta = -varpi, singular at +varpi.
    bound = 0.7
    assert math.isclose(xi(-bound, bound, symmetric=False), -bound / 2, rel_tol=1e-15)
    assert transform(bound, bound, False)[3] == 0.0 and math.isinf(xi(bound, bound, symmetric=False))
    # agrees with the symmetric one for delta >= 0 (NOTES 8)
    for d in np.linspace(0, 0.99 * bound, 7):
        assert xi(d, bound, False) == xi(d, bound, True)


@pytest.mark.parametrize("symmetric", [True, False], ids=["symmetric", "literal"])
def test_gamma_is_the_partial_derivatives(symmetric):
    # d xi / d delta = varpi^2 Gamma, d xi / d varpi = -delta s Gamma  (NOTES 2, 8), by central
    # differences with h = 1e-6: truncation ~h^2 xi''' ~1e-11, round-off ~eps xi / h ~1e-10.
    rng = np.random.default_rng(1)
    h = 1e-6
    for _ in range(50):
        bound = rng.uniform(0.2, 5.0)
        delta = rng.uniform(-0.9, 0.9) * bound
        _, gamma, s, _ = transform(delta, bound, symmetric)
        d_delta = (xi(delta + h, bound, symmetric) - xi(delta - h, bound, symmetric)) / (2 * h)
        d_bound = (xi(delta, bound + h, symmetric) - xi(delta, bound - h, symmetric)) / (2 * h)
        assert math.isclose(d_delta, bound**2 * gamma, rel_tol=1e-6)
        assert math.isclose(d_bound, -delta * s * gamma, rel_tol=1e-6, abs_tol=1e-9)


@pytest.mark.parametrize("symmetric", [True, False], ids=["symmetric", "literal"])
def test_transform_rate_matches_time_finite_difference(symmetric):
    # delta(t) crosses zero (the |delta| kink is where a sign slip would show) and the bound decays
    # like (23): varpi(t) = 2/(exp(0.9 t + 0.05) - 1) + 0.374.  Fourth-order difference, H = 1e-4:
    # truncation ~H^4 xi^(5) ~1e-15, round-off ~1e-12 / 1e-4 ~1e-11 relative; tolerance 1e-7 relative.
    def delta_of(t):
        return 0.3 * math.sin(2.0 * t) + 0.05, 0.6 * math.cos(2.0 * t)

    def bound_of(t):
        e = math.exp(0.9 * t + 0.05)
        return 2.0 / (e - 1.0) + 0.374, -2.0 * 0.9 * e / (e - 1.0) ** 2

    def xi_t(t):
        return xi(delta_of(t)[0], bound_of(t)[0], symmetric)

    H = 1e-4
    checked = 0
    for t in np.linspace(0.3, 6.0, 80):
        d, dd = delta_of(t)
        b, db = bound_of(t)
        if abs(d) < 5 * H:  # |delta| is not differentiable at 0; skip the stencil straddling it
            continue
        _, gamma, s, _ = transform(d, b, symmetric)
        model = transform_rate(d, dd, b, db, gamma, s)
        fd = (xi_t(t - 2 * H) - 8 * xi_t(t - H) + 8 * xi_t(t + H) - xi_t(t + 2 * H)) / (12 * H)
        assert math.isclose(fd, model, rel_tol=1e-7, abs_tol=1e-9), (t, fd, model)
        checked += 1
    assert checked > 60


# --------------------------------------------------------------------------- (36)-(37), (47)
@pytest.mark.parametrize("symmetric", [True, False], ids=["symmetric", "literal"])
def test_virtual_control_gives_the_lyapunov_rate_of_37(symmetric):
    # With alpha of (36) (corrected, NOTES 2-3) and the velocity u = alpha + v_e, the transformed
    # error obeys xi' = Gamma varpi^2 L v_e - k(xi) - ell xi (V1' of (37) divided by xi).  Here
    # xi' is built from the chain rule (29) with delta' = L u + Phi, independently of (36)'s
    # algebra; the identity is exact, so the tolerance is rounding (1e-9 relative).
    from auv_mujoco.controllers.predefined_time import PredefinedTimeTerm
    from auv_mujoco.controllers.virtual_control import virtual_control

    k = PredefinedTimeTerm(0.9, 0.65, 1.0, 5.0)
    rng = np.random.default_rng(5)
    for _ in range(200):
        bound = rng.uniform(0.3, 5.0)
        delta = rng.uniform(-0.95, 0.95) * bound
        bound_rate = rng.uniform(-2.0, 0.0)
        L, Phi, v_e, ell = rng.choice([-1, 1]) * rng.uniform(0.2, 2.0), rng.normal(), rng.normal(), 1.0
        xi_, gamma, s, _ = transform(delta, bound, symmetric)
        alpha = virtual_control(k.kterm(), delta, bound, bound_rate, xi_, gamma, s, L, Phi, ell, math.inf)
        delta_rate = L * (alpha + v_e) + Phi
        xi_rate = transform_rate(delta, delta_rate, bound, bound_rate, gamma, s)
        expect = gamma * bound**2 * L * v_e - k(xi_) - ell * xi_
        assert math.isclose(xi_rate, expect, rel_tol=1e-9, abs_tol=1e-9 * (abs(xi_rate) + gamma * bound**2)), (
            xi_rate,
            expect,
        )


def test_virtual_control_limit_clips():
    from auv_mujoco.controllers.predefined_time import PredefinedTimeTerm
    from auv_mujoco.controllers.virtual_control import virtual_control

    k = PredefinedTimeTerm(0.9, 0.65, 1.0, 5.0)
    xi_, gamma, s, _ = transform(0.9, 1.0, True)
    free = virtual_control(k.kterm(), 0.9, 1.0, 0.0, xi_, gamma, s, 1.0, 0.0, 1.0, math.inf)
    assert abs(free) > 0.5  # near the bound the unclipped command is not small...
    # ...and a limit below it clips it to +-limit with its sign; a limit above it leaves it alone
    assert virtual_control(k.kterm(), 0.9, 1.0, 0.0, xi_, gamma, s, 1.0, 0.0, 1.0, 0.5) == math.copysign(0.5, free)
    assert virtual_control(k.kterm(), 0.9, 1.0, 0.0, xi_, gamma, s, 1.0, 0.0, 1.0, 10.0) == free


def test_hinf_law_gives_the_velocity_error_dynamics_of_47():
    # (47) with T tau applied to the nominal model v' = P + T tau (no disturbance) gives
    # v_e' = v' - alpha_c' = -Gamma xi varpi^2 L - (lambda_2^2/2 + 1/(2 Upsilon^2)) v_e - k(v_e),
    # the terms that cancel the cross term of V1' and leave the H-infinity dissipation (45).
    from auv_mujoco.controllers.hinf import hinf_law
    from auv_mujoco.controllers.predefined_time import PredefinedTimeTerm

    k = PredefinedTimeTerm(0.9, 0.65, 1.0, 5.0)
    rng = np.random.default_rng(8)
    for _ in range(100):
        m_inv = rng.uniform(10, 30)  # T^-1 = m
        ac_rate, P, gamma, xi_, bound, L, v_e = rng.normal(size=7)
        gamma, bound = abs(gamma) + 0.1, abs(bound) + 0.1
        lz2, ups = rng.uniform(0.5, 2), rng.uniform(0.5, 2)
        tau = hinf_law(k.kterm(), m_inv, ac_rate, P, gamma, xi_, bound, L, v_e, lz2, ups)
        v_e_rate = P + tau / m_inv - ac_rate
        expect = -gamma * xi_ * bound**2 * L - (lz2**2 / 2 + 1 / (2 * ups**2)) * v_e - k(v_e)
        assert math.isclose(v_e_rate, expect, rel_tol=1e-9, abs_tol=1e-12 * (abs(tau) + 1))


# --------------------------------------------------------------------------- the bound (23)
@pytest.mark.parametrize("s0", [1.0, -1.0])
def test_transient_rate_matches_finite_difference(s0):
    # performance.transient returns (value, exact derivative) of (s0 + l1)/(exp(l2 t + l3) - 1);
    # 4th-order difference at H = 1e-4 (truncation ~1e-15, round-off ~1e-12 relative).
    from auv_mujoco.controllers.performance import transient

    H = 1e-4
    for l1, l2, l3 in ((0.5, 0.9, 0.05), (0.85, 0.45, 1.2)):
        for t in (0.01, 0.5, 3.0, 10.0):
            f = [transient(t + j * H, s0, l1, l2, l3)[0] for j in (-2, -1, 1, 2)]
            fd = (f[0] - 8 * f[1] + 8 * f[2] - f[3]) / (12 * H)
            assert math.isclose(fd, transient(t, s0, l1, l2, l3)[1], rel_tol=1e-7)


def test_scaled_initial_bound(repaired):
    # bound_init = "scaled": varpi(0) = max(ratio |delta(0)|, 2 lambda4 rho_inf) per channel
    # (performance.lambda3_for_initial_bound's docstring), read off the controller's first sample.
    from auv_mujoco.controllers.paper import PaperController

    sc = repaired
    p = sc.controller.params
    assert p.bound.bound_init == "scaled"
    ctrl = PaperController(p, sc)
    out = ctrl.compute(0.0, sc.initial.eta, sc.initial.nu, sc.reference.sample(0.0), (False,) * 3)
    names = PaperController.DIAGNOSTICS
    delta, bound = out.diagnostics[names.index("delta")], out.diagnostics[names.index("bound")]
    for i in range(3):
        expect = max(p.bound.bound_init_ratio * abs(delta[i]), 2 * p.lambda4[i] * p.rho_inf[i])
        assert math.isclose(bound[i], expect, rel_tol=1e-12)
        assert abs(delta[i]) < bound[i]  # starts inside, as the ratio > 1 promises


def test_pitch_guard_interval():
    # virtual_control.pitch_guard: alpha_q clipped to [-g (limit + theta), g (limit - theta)], so that
    # theta' = q = alpha_q points back inside |theta| < limit when theta is beyond it.
    from auv_mujoco.controllers.virtual_control import pitch_guard

    g, limit = 2.0, 1.2
    for theta in (-1.3, -0.5, 0.0, 0.7, 1.19, 1.25):
        for alpha in (-10.0, -0.1, 0.0, 0.3, 10.0):
            got = pitch_guard(alpha, theta, limit, g)
            assert -g * (limit + theta) - 1e-15 <= got <= g * (limit - theta) + 1e-15
            if -g * (limit + theta) <= alpha <= g * (limit - theta):
                assert got == alpha  # untouched inside the interval
        if theta > limit:
            assert pitch_guard(10.0, theta, limit, g) < 0  # beyond the limit: pitch back


def test_scaled_initial_bound_literal_reading():
    from auv_mujoco.controllers.paper import PaperController
    from auv_mujoco.schema.scenario import load_scenario

    sc = load_scenario("paper-literal", ['controller.bound.bound_init="scaled"'])
    p = sc.controller.params
    ctrl = PaperController(p, sc)
    out = ctrl.compute(0.0, sc.initial.eta, sc.initial.nu, sc.reference.sample(0.0), (False,) * 3)
    names = PaperController.DIAGNOSTICS
    delta, bound = out.diagnostics[names.index("delta")], out.diagnostics[names.index("bound")]
    assert delta[1] < 0  # the case in question: a negative initial error under the one-sided bound
    for i in range(3):
        # |varpi(0)|, whichever side the one-sided bound is on
        expect = max(p.bound.bound_init_ratio * abs(delta[i]), 2 * p.lambda4[i] * p.rho_inf[i])
        assert math.isclose(abs(bound[i]), expect, rel_tol=1e-12), (i, bound[i], expect)
