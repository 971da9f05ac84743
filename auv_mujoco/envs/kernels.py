"""The vector environment's per-step work, compiled: N plants and N observations.

Each function loops over the sub-environments and calls the same compiled
blocks a single environment calls (``plants.ode.advance``,
``controllers.los.los_errors``, ``controllers.performance.transient``), so a
sub-environment computes the single environment's numbers; each
sub-environment has its own sample index k (its step count since its reset).
"""

from __future__ import annotations

import math

from ..components.plants.ode import advance_row, state_row
from ..controllers.guidance import AlongTrack, along_track_point, target_point
from ..controllers.los import los_errors
from ..controllers.performance import transient
from ..core.jit import compiled
from ..core.reference import ReferenceSample


@compiled
def advance_envs(pp, states, ks, taus, deltas, phases, codes, active):
    """Advance sub-environment r from sample ks[r] to ks[r] + 1, in place, where ``active[r]``
    (``plants.ode.advance_many`` with a sample index per run); the others keep their state and code."""
    for r in range(states.shape[0]):
        if active[r]:
            advance_row(pp, states, r, 0.0, ks[r], taus, deltas, phases, codes)


@compiled
def guidance_errors(
    table_row, eta, nu, sign, along_track, cap, slope, capture, cap_inner, cap_outer, range_lookahead, rho_d, knee, far
):
    """(delta, target) of one run: the scenario controller's guidance from the
    tabulated p_h, p_h', p_h'' and L(t), L'(t) of its sample (``observation.py``)."""
    ref = ReferenceSample(
        (table_row[0], table_row[1], table_row[2]),
        (table_row[3], table_row[4], table_row[5]),
        (table_row[6], table_row[7], table_row[8]),
    )
    L, L_rate = table_row[9], table_row[10]
    s_along = 0.0
    if along_track:
        # the braking-curve lookahead (approach_curvature: REMUS 100's) is left out, as observation.py leaves
        # out the speed-scheduled lookahead and the sideslip aim; numba's NamedTuple takes every field
        aim = AlongTrack(cap, slope, capture, cap_inner, cap_outer, knee, far, 0.0, 1.0)
        target, velocity, s_along, _, _, _ = along_track_point(ref, eta, nu, L, L_rate, aim)
    else:
        target, velocity, _ = target_point(ref, L, L_rate)
    los, _, _ = los_errors(eta, nu, target, velocity, sign)
    if along_track:
        first = s_along
    elif range_lookahead:
        first = los[0] - L
    else:
        first = los[0] - rho_d
    return (first, los[1], los[2]), target


@compiled
def observe(table_row, s, t, guidance, s0, lambda1, lambda2, lambda3, floor):
    """(delta (3), bound (3), p - p_h (3)) of one run at one sample: see ``observation.py``."""
    sign, along_track, cap, slope, capture, cap_inner, cap_outer, range_lookahead, rho_d, knee, far = guidance
    eta = (s[0], s[1], s[2], s[3], s[4])
    nu = (s[5], s[6], s[7], s[8], s[9])
    delta, _ = guidance_errors(
        table_row,
        eta,
        nu,
        sign,
        along_track,
        cap,
        slope,
        capture,
        cap_inner,
        cap_outer,
        range_lookahead,
        rho_d,
        knee,
        far,
    )
    bound = (
        transient(t, s0[0], lambda1[0], lambda2[0], lambda3[0])[0] + floor[0],
        transient(t, s0[1], lambda1[1], lambda2[1], lambda3[1])[0] + floor[1],
        transient(t, s0[2], lambda1[2], lambda2[2], lambda3[2])[0] + floor[2],
    )
    position = (s[0] - table_row[0], s[1] - table_row[1], s[2] - table_row[2])
    return delta, bound, position


@compiled
def observe_envs(table, ks, states, dt, guidance, s0, lambda1, lambda2, lambda3, floor, out, distance, finite):
    """Observation rows of every sub-environment into ``out`` (N, 17) where
    finite (a row that is not keeps its previous value); ``distance`` (N,)
    |p - p_h| and ``finite`` (N,) whether the row was."""
    for r in range(states.shape[0]):
        k = ks[r]
        s = state_row(states, r)
        delta, bound, pos = observe(
            table[k],
            s,
            k * dt,
            guidance,
            (s0[r, 0], s0[r, 1], s0[r, 2]),
            lambda1,
            lambda2,
            (lambda3[r, 0], lambda3[r, 1], lambda3[r, 2]),
            floor,
        )
        row = (
            delta[0],
            delta[1],
            delta[2],
            bound[0],
            bound[1],
            bound[2],
            s[5],
            s[6],
            s[7],
            s[8],
            s[9],
            pos[0],
            pos[1],
            pos[2],
            s[3],
            math.sin(s[4]),
            math.cos(s[4]),
        )
        ok = True
        for v in row:
            if v - v != 0.0:
                ok = False
        finite[r] = ok
        distance[r] = math.sqrt(pos[0] * pos[0] + pos[1] * pos[1] + pos[2] * pos[2])
        if ok:
            for i in range(17):
                out[r, i] = row[i]
