"""Line-of-sight errors, Eqs (10)-(16), with the corrected Phi_q (NOTES 1).

The body-frame position error e = s R^T (p - p_t), R = R_z(psi) R_y(theta),
has the exact derivative (11)

    e' = -omega_b x e + s (nu_lin + N),   N = -R^T p_t',   omega_b = (-r tan(theta), q, r),

and its spherical coordinates (13) rho_e, theta_e, phi_e obey (14)

    rho_e'   = u L_u + Phi_u,   L_u = s cos(theta_e) cos(phi_e)
    theta_e' = q L_q + Phi_q,   L_q = cos(phi_e)
    phi_e'   = r L_r + Phi_r,   L_r = -(1 + cos(phi_e) tan(theta_e) tan(theta))

    Phi_u = s [ (v+N_y) c(theta_e) s(phi_e) + (w+N_z) s(theta_e) + N_x c(theta_e) c(phi_e) ]
    Phi_q = r tan(theta) s(phi_e)
            + s [ c(theta_e)(w+N_z) - s(theta_e) c(phi_e)(u+N_x) - s(theta_e) s(phi_e)(v+N_y) ] / rho_e
    Phi_r = q s(phi_e) tan(theta_e) + s [ c(phi_e)(v+N_y) - s(phi_e)(u+N_x) ] / (rho_e c(theta_e))

``s = +1`` is the paper's convention e = R^T(p - p_t) (the target sits at
the origin of the vehicle-to-target sphere, seen from behind); ``s = -1`` is
the target-ahead convention e = R^T(p_t - p), under which (rho_e, 0, 0)
means "the target is straight ahead" (``docs/diagnosis.md``).  Only L_u and
the translational terms change sign.
"""

from __future__ import annotations

import math

from auv_mujoco.core.jit import compiled


@compiled
def body_error(eta, target, sign):
    """(x_e, y_e, z_e) of (10), times ``sign``; also the trig values reused."""
    x, y, z, theta, psi = eta
    ct = math.cos(theta)
    st = math.sin(theta)
    cp = math.cos(psi)
    sp = math.sin(psi)
    dx = sign * (x - target[0])
    dy = sign * (y - target[1])
    dz = sign * (z - target[2])
    xe = dx * cp * ct + dy * sp * ct - dz * st
    ye = -dx * sp + dy * cp
    ze = dx * cp * st + dy * sp * st + dz * ct
    return (xe, ye, ze), (ct, st, cp, sp)


@compiled
def los_errors(eta, nu, target, target_velocity, sign):
    """LOS errors and their input gains / drifts, Eqs (13)-(16).

    Returns ``(rho, theta_e, phi_e), (L_u, L_q, L_r), (Phi_u, Phi_q, Phi_r)``
    so that delta' = L * (u, q, r) + Phi.
    """
    (xe, ye, ze), (ct, st, cp, sp) = body_error(eta, target, sign)
    u, v, w, q, r = nu
    h = math.sqrt(xe * xe + ye * ye)
    rho = math.sqrt(h * h + ze * ze)
    theta_e = math.atan2(ze, h)
    phi_e = math.atan2(ye, xe)
    # cos/sin of the spherical angles straight from e (no trig): singular, as
    # L_r and Phi_r are, where the target is straight above or below (h = 0)
    cte = h / rho
    ste = ze / rho
    cpe = xe / h
    spe = ye / h
    tan_theta = st / ct
    tan_theta_e = ze / h
    # N = -R^T p_t'  (11)
    vx, vy, vz = target_velocity
    nx = -(vx * cp * ct + vy * sp * ct - vz * st)
    ny = -(-vx * sp + vy * cp)
    nz = -(vx * cp * st + vy * sp * st + vz * ct)
    ux = u + nx
    vy_ = v + ny
    wz = w + nz
    L_u = sign * cte * cpe
    L_q = cpe
    L_r = -(1.0 + cpe * tan_theta_e * tan_theta)
    phi_u = sign * (vy_ * cte * spe + wz * ste + nx * cte * cpe)
    phi_q = r * tan_theta * spe + sign * (cte * wz - ste * cpe * ux - ste * spe * vy_) / rho
    phi_r = q * spe * tan_theta_e + sign * (cpe * vy_ - spe * ux) / (rho * cte)
    return (rho, theta_e, phi_e), (L_u, L_q, L_r), (phi_u, phi_q, phi_r)
