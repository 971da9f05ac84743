"""LOS errors (10)-(16): delta' = L (u, q, r) + Phi, checked by finite differences.

The plant is run open loop with fixed torques that pitch and turn the vehicle
(theta goes from 0.1 to ~0.7 rad, so the tan(theta) terms of L_r, Phi_q are live),
integrated by RK4 at h = 1e-4 s (global error ~h^4, far below what the
difference sees).  Along the stored trajectory delta(t) = los(eta(t), p_t(t))
is differentiated by the fourth-order central difference

    f'(t) ~ (f(t-2H) - 8 f(t-H) + 8 f(t+H) - f(t+2H)) / (12 H),   H = 1e-3 s,

whose truncation error is H^4 f^(5) / 30 ~ 3e-14 f^(5) and whose round-off is
~ 1.5 eps |f| / H ~ 1e-12 |f|; both sit ~5 orders below the 1e-6 tolerance,
while any wrong term in L or Phi (e.g. the misprinted Phi_q, NOTES 1) gives an
O(1) relative error.  H = 1e-3 (ten integration steps) keeps round-off small;
the second-order difference at this H would have ~1e-7 relative truncation
error, too close to the tolerance, hence the fourth-order stencil.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from auv_mujoco.components.plants.ode import plant_kernel, rk4_step
from auv_mujoco.controllers.guidance import target_point
from auv_mujoco.controllers.los import los_errors

H_INT = 1e-4  # s, RK4 integration step
STRIDE = 10  # samples per FD step: H = 1e-3 s
T_END = 6.0  # s
REL_TOL = 1e-6  # relative residual, see the module docstring


@pytest.fixture(scope="module")
def open_loop(paper):
    """States of an open-loop run with torques that pitch, yaw and drive the vehicle."""
    pp = plant_kernel(paper)
    v = paper.vehicle
    tau = (40.0, 3.0, 2.0)  # N, N m, N m: settles theta near asin(3/5) against the restoring moment
    eta0 = tuple(paper.initial.eta[:3]) + (0.1, 0.2)
    s = eta0 + (0.3, 0.0, 0.0, 0.0, 0.0)
    n = int(round(T_END / H_INT))
    states = np.empty((n + 1, 10))
    states[0] = s
    t = 0.0
    for k in range(n):
        s = rk4_step(pp, t, s, H_INT, tau, v.m, v.d, v.restoring, 0.0, t + H_INT)
        t = (k + 1) * H_INT
        states[k + 1] = s
    times = np.arange(n + 1) * H_INT
    return times, states


def los_at(scenario, t, state, sign, lookahead):
    """(delta, L (u, q, r) + Phi) at one trajectory sample."""
    ref = scenario.reference.sample(float(t))
    target, velocity, _ = target_point(ref, lookahead)
    los, L, Phi = los_errors(tuple(state[:5]), tuple(state[5:]), target, velocity, sign)
    u, q, r = state[5], state[8], state[9]
    return np.array(los), np.array((L[0] * u + Phi[0], L[1] * q + Phi[1], L[2] * r + Phi[2]))


def fd_and_model(scenario, times, states, sign, lookahead, idx):
    """Fourth-order central differences of delta and the model rate at samples ``idx``."""
    h = STRIDE * H_INT
    fd = np.empty((len(idx), 3))
    model = np.empty((len(idx), 3))
    rho = np.empty(len(idx))
    for n, i in enumerate(idx):
        stencil = [i - 2 * STRIDE, i - STRIDE, i + STRIDE, i + 2 * STRIDE]
        d = np.array([los_at(scenario, times[j], states[j], sign, lookahead)[0] for j in stencil])
        d[:, 2] = np.unwrap(d[:, 2])  # phi_e is an atan2: remove a +-2 pi jump inside the stencil
        fd[n] = (d[0] - 8 * d[1] + 8 * d[2] - d[3]) / (12 * h)
        delta, model[n] = los_at(scenario, times[i], states[i], sign, lookahead)
        rho[n] = delta[0]
    return fd, model, rho


def test_open_loop_trajectory_has_pitch(open_loop):
    _, states = open_loop
    # the tan(theta) terms must be exercised: require |theta| well away from 0
    assert np.max(np.abs(states[:, 3])) > 0.2


@pytest.mark.parametrize(
    "sign,lookahead",
    [(1.0, 0.0), (-1.0, 0.0), (1.0, 3.0), (-1.0, 3.0)],
    ids=["paper", "target-ahead", "paper-lookahead", "target-ahead-lookahead"],
)
def test_los_rate_matches_finite_differences(paper, open_loop, sign, lookahead):
    times, states = open_loop
    idx = np.arange(2 * STRIDE, len(times) - 2 * STRIDE, 50)
    fd, ref, rho = fd_and_model(paper, times, states, sign, lookahead, idx)
    assert np.all(rho > 0.5), "the check needs rho_e away from 0 (Phi ~ 1/rho_e)"
    for ch, name in enumerate(("rho_e", "theta_e", "phi_e")):
        scale = np.max(np.abs(ref[:, ch]))
        assert scale > 1e-2, f"{name}' is ~0 along the trajectory: the check would be vacuous"
        residual = np.max(np.abs(fd[:, ch] - ref[:, ch])) / scale
        assert residual <= REL_TOL, f"{name}: relative residual {residual:.3e}"


@pytest.mark.parametrize("lookahead", [0.0, 3.0])
def test_target_point_velocity_matches_finite_differences(paper, lookahead):
    # p_t' of guidance.py (uses p_h'') against a 4th-order difference of p_t(t);
    # same error budget as above (H = 1e-3 s, truncation ~1e-14).
    h = 1e-3

    def p_t(t):
        return np.array(target_point(paper.reference.sample(t), lookahead)[0])

    worst = 0.0
    scale = 0.0
    for t in np.linspace(0.5, 39.5, 40):
        fd = (p_t(t - 2 * h) - 8 * p_t(t - h) + 8 * p_t(t + h) - p_t(t + 2 * h)) / (12 * h)
        v = np.array(target_point(paper.reference.sample(t), lookahead)[1])
        worst = max(worst, np.max(np.abs(fd - v)))
        scale = max(scale, np.max(np.abs(v)))
    assert worst <= 1e-8 * max(scale, 1.0)


@pytest.mark.parametrize("lookahead", [3.0, 0.5])
def test_target_point_is_lookahead_ahead_on_tangent(paper, lookahead):
    # |p_t - p_h| = L along the unit tangent (guidance.py docstring); exact up to rounding.
    for t in (0.0, 7.3, 21.0):
        ref = paper.reference.sample(t)
        target, _, speed = target_point(ref, lookahead)
        d = np.subtract(target, ref.p)
        assert math.isclose(np.linalg.norm(d), lookahead, rel_tol=1e-12)
        assert np.allclose(d / lookahead, np.array(ref.dp) / speed, atol=1e-12)


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_los_spherical_coordinates_reconstruct_body_error(sign):
    # (13): x_e = rho c(th_e) c(ph_e), y_e = rho c(th_e) s(ph_e), z_e = rho s(th_e), with e the
    # body-frame error of (10) computed here independently as sign * R^T (p - p_t).
    rng = np.random.default_rng(3)
    for _ in range(20):
        x, y, z = rng.uniform(-5, 5, 3)
        theta, psi = rng.uniform(-1.2, 1.2), rng.uniform(-3, 3)
        target = tuple(rng.uniform(-5, 5, 3))
        (rho, th_e, ph_e), _, _ = los_errors((x, y, z, theta, psi), (0.0,) * 5, target, (0.0, 0.0, 0.0), sign)
        Rz = np.array([[math.cos(psi), -math.sin(psi), 0], [math.sin(psi), math.cos(psi), 0], [0, 0, 1]])
        Ry = np.array([[math.cos(theta), 0, math.sin(theta)], [0, 1, 0], [-math.sin(theta), 0, math.cos(theta)]])
        e = sign * (Rz @ Ry).T @ (np.array([x, y, z]) - np.array(target))
        recon = rho * np.array([math.cos(th_e) * math.cos(ph_e), math.cos(th_e) * math.sin(ph_e), math.sin(th_e)])
        assert np.allclose(recon, e, atol=1e-12)


def test_shrinking_lookahead_rate_matches_finite_differences():
    # guidance.lookahead_distance: L(t) = L_f + (L0 - L_f) e^(-t/tau) and its exact L'(t);
    # 4th-order difference at H = 1e-3 (truncation ~H^4 L^(5) ~1e-12 relative to L').
    from auv_mujoco.controllers.guidance import lookahead_distance

    H = 1e-3
    for t in (0.0 + 2 * H, 1.0, 5.0, 20.0):
        f = [lookahead_distance(t + j * H, 3.0, 1.0, 5.0)[0] for j in (-2, -1, 1, 2)]
        fd = (f[0] - 8 * f[1] + 8 * f[2] - f[3]) / (12 * H)
        assert math.isclose(fd, lookahead_distance(t, 3.0, 1.0, 5.0)[1], rel_tol=1e-9)
    assert lookahead_distance(7.0, 3.0, 1.0, math.inf) == (3.0, 0.0)  # tau = inf: constant


def test_target_point_with_shrinking_lookahead_velocity(paper):
    # p_t' with L(t) varying carries L' t (guidance.py docstring); checked against a 4th-order
    # difference of p_t(t) = target_point(p_h(t), L(t))[0], same budget as above.
    from auv_mujoco.controllers.guidance import lookahead_distance

    h = 1e-3

    def p_t(t):
        look, rate = lookahead_distance(t, 3.0, 1.0, 5.0)
        return np.array(target_point(paper.reference.sample(t), look, rate)[0])

    for t in np.linspace(0.5, 39.5, 20):
        look, rate = lookahead_distance(t, 3.0, 1.0, 5.0)
        v = np.array(target_point(paper.reference.sample(t), look, rate)[1])
        fd = (p_t(t - 2 * h) - 8 * p_t(t - h) + 8 * p_t(t + h) - p_t(t + 2 * h)) / (12 * h)
        assert np.max(np.abs(fd - v)) <= 1e-8 * max(np.max(np.abs(v)), 1.0)


def test_range_reference_rate_along_trajectory(paper, open_loop):
    # range_reference = "lookahead": delta_u = rho_e - L(t), whose rate is L_u u + Phi_u - L'(t)
    # (paper.py); the same 4th-order difference and 1e-6 relative tolerance as the LOS test,
    # with the shrinking lookahead's target point.
    from auv_mujoco.controllers.guidance import lookahead_distance

    times, states = open_loop

    def delta_u(k):
        t = float(times[k])
        look, rate = lookahead_distance(t, 3.0, 1.0, 2.0)
        target, velocity, _ = target_point(paper.reference.sample(t), look, rate)
        los, L, Phi = los_errors(tuple(states[k, :5]), tuple(states[k, 5:]), target, velocity, -1.0)
        return los[0] - look, L[0] * states[k, 5] + Phi[0] - rate

    h = STRIDE * H_INT
    worst, scale = 0.0, 0.0
    for i in range(2 * STRIDE, len(times) - 2 * STRIDE, 100):
        d = [delta_u(i + j * STRIDE)[0] for j in (-2, -1, 1, 2)]
        fd = (d[0] - 8 * d[1] + 8 * d[2] - d[3]) / (12 * h)
        model = delta_u(i)[1]
        worst, scale = max(worst, abs(fd - model)), max(scale, abs(model))
    assert scale > 1e-2 and worst <= REL_TOL * scale, (worst, scale)
