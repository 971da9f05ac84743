"""How fast can any controller settle a start, at these actuator limits? (issue 10, deliverable 4)

The predefined-time claim says the errors settle within a requested T_c.
Whatever the controller, a start cannot settle before the vehicle has

* closed its distance to p_h to within ``metrics.distance_band`` (settled
  errors mean the vehicle is on p_h: with the along-track guidance
  delta_u = s and theta_e, phi_e are angles to a point a fraction of a
  metre ahead of its projection), and
* turned its heading and its pitch onto the path's tangent, to within the
  settling band of phi_e and theta_e.

Each is estimated on its own degree of freedom of Eq. (5) with the full
torque of that axis (``actuators.limits``) plus the largest disturbance of
the scenario's model helping, from the start's velocity:

* surge, m11 u' = F - d11 u: the longest distance that can be covered by
  time T, x(T) = u_s T + (u_0 - u_s) tau (1 - e^{-T/tau}), u_s = F/d11,
  tau = m11/d11, with u_0 the start's whole speed |(u, v, w)|, and the
  vehicle may move straight at p_h(T);
* yaw, m66 r' = N - d66 r (pitch likewise with m55, d55): the bang-bang
  turn through the angle that ends at rest, full torque one way and then
  the other (:func:`turn_time`).  Sway is not actuated, so a vehicle that
  moves along its nose faces the bearing of its displacement (the chord
  from p(0) to the meeting point on p_h) at some instant, by the mean value
  theorem for plane curves (or faces away from it, reversing): the yaw
  turns from psi(0) to that bearing and on to the path's heading (the sum
  of the two when they turn the same way, the second alone otherwise; the
  smaller of the two bearings).

The surge-sway-heave and yaw-sway couplings of (5) (so the sway the
turns induce) and the restoring moment are left out and the moves are taken as simultaneous, so this is an
estimate of the fastest settling, not a proof: a start whose estimate
exceeds T_c cannot be expected to settle within it by any controller at
these limits, while one below it may still be out of reach (an
underactuated hull cannot move sideways).  Its distribution over a study's
draws says which T_c is feasible at all: no controller settles 99 % of them
within a T_c below their 99th percentile.  ``auv-track pt-study`` prints it
beside the measured settling times.  Mass and damping are the scenario's
nominal values scaled by its uncertainty (the lighter end of a random
range: Delta = 0).
"""

from __future__ import annotations

import math

import numpy as np


def first_order(t, rate0: float, steady: float, tau: float):
    """(rate, integral) at time t of x'' = (steady - x') / tau from x'(0) = rate0, x(0) = 0 (closed form):
    m u' = F - d u under a constant force, with steady = F/d and tau = m/d (t a number or an array)."""
    t = np.asarray(t, float)
    decay = np.exp(-t / tau)
    return steady + (rate0 - steady) * decay, steady * t + (rate0 - steady) * tau * -np.expm1(-t / tau)


def coast_distance(T, speed0: float, mass: float, damping: float, force: float):
    """x(T) of m u' = F - d u from u(0) = speed0 under full force F (closed form; T a number or an array)."""
    return first_order(T, speed0, force / damping, mass / damping)[1]


def turn_time(angle: float, rate0: float, inertia: float, damping: float, torque: float) -> float:
    """The shortest time to turn through ``angle`` (rad, >= 0) and end at rest,
    for I r' = N - d r with |N| <= torque, from r(0) = rate0 (signed: > 0 turns
    the way the angle goes).  Bang-bang: +torque until t1, then -torque until
    r = 0; t1 by bisection on the angle turned, which grows with t1."""
    if angle <= 0.0 and rate0 == 0.0:
        return 0.0
    steady, tau = torque / damping, inertia / damping

    def turned(t1):  # (total time, angle) with the switch at t1
        r1, a1 = first_order(t1, rate0, steady, tau)
        if r1 <= 0.0:  # still turning the wrong way: nothing to brake
            return t1, float(a1)
        t2 = tau * math.log1p(r1 / steady)  # -torque from r1 until r = 0
        return t1 + t2, float(a1 + first_order(t2, r1, -steady, tau)[1])

    if turned(0.0)[1] >= angle:  # braking at once already turns far enough (or overshoots)
        return turned(0.0)[0]
    lo, hi = 0.0, 1.0
    while turned(hi)[1] < angle:
        hi *= 2.0
    for _ in range(80):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if turned(mid)[1] < angle else (lo, mid)
    return turned(hi)[0]


def _bearings(chord):
    """The chord's bearing and its opposite (a vehicle may reverse along it)."""
    bearing = math.atan2(chord[1], chord[0])
    return bearing, _wrap(bearing + math.pi)


def _via(psi0, bearing, psi_end):
    """The signed yaw turn from psi0 through ``bearing`` to psi_end: the sum of the two turns
    when they go the same way; otherwise the second alone (the first is undone on the way)."""
    out_turn, back_turn = _wrap(bearing - psi0), _wrap(psi_end - bearing)
    return math.copysign(abs(out_turn) + abs(back_turn), out_turn) if out_turn * back_turn > 0 else back_turn


def _wrap(a):
    return (a + math.pi) % (2.0 * math.pi) - math.pi


def _largest_disturbance(scenario) -> np.ndarray:
    """max |omega| per channel (u, v, w, q, r) over a 200 s grid of the scenario's model."""
    from ..core.disturbance import MODELS, disturbance

    model, scale = MODELS[scenario.disturbance.model], float(scenario.disturbance.scale)
    ts = np.arange(0.0, 200.0, 0.01)
    return np.max(np.abs([disturbance(model, float(t), scale, 0.0) for t in ts]), axis=0)


def settling_estimates(scenario, eta0, nu0, horizon: float | None = None) -> np.ndarray:
    """The estimated fastest settling time (s) of each start (rows of eta0, nu0);
    inf where the distance cannot be closed within ``horizon`` (default: the
    run's duration)."""
    from ..core.vehicle import effective_parameters

    horizon = float(scenario.simulation.duration if horizon is None else horizon)
    delta = scenario.uncertainty.delta if scenario.uncertainty.mode == "constant" else 0.0
    m, d, _ = effective_parameters(scenario.vehicle.m, scenario.vehicle.d, scenario.vehicle.restoring, (delta,) * 11)
    omega = _largest_disturbance(scenario)
    thrust, pitch_torque, yaw_torque = (float(x) for x in scenario.actuators.limits)
    band_distance = float(scenario.metrics.distance_band)
    _, band_theta, band_phi = (float(x) for x in scenario.metrics.settle_band)
    times = np.arange(0.0, horizon + 1e-9, 0.005)
    series = scenario.reference.series(times)
    positions, velocities = series[:, 0], series[:, 1]
    out = np.empty(len(eta0))
    for i, (eta, nu) in enumerate(zip(np.asarray(eta0, float), np.asarray(nu0, float))):
        speed0 = float(np.linalg.norm(nu[:3]))
        needed = np.linalg.norm(positions - eta[:3], axis=1) - band_distance
        reach = coast_distance(times, speed0, m[0], d[0], thrust + omega[0])
        hit = np.nonzero(reach >= needed)[0]
        t_reach = float(times[hit[0]]) if hit.size else math.inf
        meet = hit[0] if hit.size else 0  # where the vehicle could meet p_h (or the start)
        v = velocities[meet]
        psi_path = math.atan2(v[1], v[0])
        theta_path = -math.atan2(v[2], math.hypot(v[0], v[1]))  # NED: theta > 0 noses up, z grows down
        yaw = _wrap(psi_path - eta[4])
        chord = positions[meet] - eta[:3]
        if math.hypot(chord[0], chord[1]) > band_distance:
            # moving along its nose (sway is not actuated), the vehicle faces the chord's bearing at some
            # instant (the mean value theorem for plane curves): psi(0) -> bearing -> the path's heading
            # (or its opposite, reversing): the smaller turn of the two
            yaw = min((_via(eta[4], b, psi_path) for b in _bearings(chord)), key=abs)
        # (error, band, index of q / r in nu, of m55 / m66 in m, of d55 / d66 in d and of omega_q / omega_r, torque)
        turns = [
            turn_time(max(abs(error) - band, 0.0), math.copysign(1.0, error) * nu[j], m[j], d[j], limit + omega[j])
            for error, band, j, limit in (
                (theta_path - eta[3], band_theta, 3, pitch_torque),
                (yaw, band_phi, 4, yaw_torque),
            )
        ]
        out[i] = max(t_reach, *turns)
    return out
