"""Closed-form inverse dynamics of the planar boom-arm-bucket chain (thesis Chapter 3, Eqs 6.16-6.18).

The thesis's bond graph gives each joint torque as a sum over the links it carries of
``J_i * alpha_i + (dG_i/dtheta_j) . M_i (a_Gi + g)`` (Kane's form), where the partial velocities
dG_i/dtheta_j are its modulated-transformer ratios r1-r12 (Eqs 3.18-3.33) and the tip's are
r13-r18 (Eqs 3.46-3.47), which carry the soil force. Since ``perp(v) . f = v x f``, each term is
the moment about the joint of the link's effective force, so the three torques share partial sums:

    tau_bucket = J4 a4 + h4 x f4 - w4 x F
    tau_arm    = tau_bucket + J3 a3 + h3 x f3 + w3 x (f4 - F)
    tau_boom   = tau_arm + J2 a2 + h2 x f2 + w2 x (f3 + f4 - F)

with w_k the link vectors (O_(k-1) -> O_k), h_k the vectors from each link's proximal pin to its
centre of mass, f_i = M_i (a_Gi + g y) and F the soil force at the tip. Arithmetic runs on blocks
of samples sized to stay in cache: vectorised, no Python loop over samples.
"""

from __future__ import annotations

import numpy as np

BLOCK = 4096


def _as_params(lengths_m, com_distal_m, com_angle_rad, masses_kg, inertias_kg_m2):
    lengths = np.asarray(lengths_m, float)
    d = np.asarray(com_distal_m, float)
    sig = np.asarray(com_angle_rad, float)
    # centre of mass in the link frame with origin at the PROXIMAL pin (thesis gives it from the distal pin)
    gx = lengths - d * np.cos(sig)
    gy = d * np.sin(sig)
    return lengths, gx, gy, np.asarray(masses_kg, float), np.asarray(inertias_kg_m2, float)


def _block(q, qd, qdd, tip, lengths, gx, gy, m, inertia, g, out):
    """Torques for one block of samples into ``out`` (n, 3)."""
    p2 = q[:, 0]
    p3 = p2 + q[:, 1]
    p4 = p3 + q[:, 2]
    w2r, w3r, w4r = qd[:, 0], qd[:, 0] + qd[:, 1], qd[:, 0] + qd[:, 1] + qd[:, 2]
    a2, a3, a4 = qdd[:, 0], qdd[:, 0] + qdd[:, 1], qdd[:, 0] + qdd[:, 1] + qdd[:, 2]
    c2, s2, c3, s3, c4, s4 = np.cos(p2), np.sin(p2), np.cos(p3), np.sin(p3), np.cos(p4), np.sin(p4)
    # link vectors w_k and proximal-pin-to-centre-of-mass vectors h_k, base frame
    w2x, w2y = lengths[0] * c2, lengths[0] * s2
    w3x, w3y = lengths[1] * c3, lengths[1] * s3
    w4x, w4y = lengths[2] * c4, lengths[2] * s4
    h2x, h2y = gx[0] * c2 - gy[0] * s2, gx[0] * s2 + gy[0] * c2
    h3x, h3y = gx[1] * c3 - gy[1] * s3, gx[1] * s3 + gy[1] * c3
    h4x, h4y = gx[2] * c4 - gy[2] * s4, gx[2] * s4 + gy[2] * c4
    # accelerations of points fixed in a link: alpha perp(v) - omega^2 v
    o2, o3, o4 = w2r * w2r, w3r * w3r, w4r * w4r
    acc_cx = -a2 * w2y - o2 * w2x          # boom tip C
    acc_cy = a2 * w2x - o2 * w2y
    acc_dx = acc_cx - a3 * w3y - o3 * w3x  # arm tip D
    acc_dy = acc_cy + a3 * w3x - o3 * w3y
    f2x = m[0] * (-a2 * h2y - o2 * h2x)
    f2y = m[0] * (a2 * h2x - o2 * h2y + g)
    f3x = m[1] * (acc_cx - a3 * h3y - o3 * h3x)
    f3y = m[1] * (acc_cy + a3 * h3x - o3 * h3y + g)
    f4x = m[2] * (acc_dx - a4 * h4y - o4 * h4x)
    f4y = m[2] * (acc_dy + a4 * h4x - o4 * h4y + g)
    if tip is not None:
        f4x_net, f4y_net = f4x - tip[:, 0], f4y - tip[:, 1]
        t4 = inertia[2] * a4 + (h4x * f4y - h4y * f4x) - (w4x * tip[:, 1] - w4y * tip[:, 0])
    else:
        f4x_net, f4y_net = f4x, f4y
        t4 = inertia[2] * a4 + (h4x * f4y - h4y * f4x)
    t3 = t4 + inertia[1] * a3 + (h3x * f3y - h3y * f3x) + (w3x * f4y_net - w3y * f4x_net)
    sx, sy = f3x + f4x_net, f3y + f4y_net
    t2 = t3 + inertia[0] * a2 + (h2x * f2y - h2y * f2x) + (w2x * sy - w2y * sx)
    out[:, 0], out[:, 1], out[:, 2] = t2, t3, t4


def inverse_dynamics(q, qd, qdd, lengths_m, com_distal_m, com_angle_rad, masses_kg, inertias_kg_m2,
                     gravity_m_s2=9.81, tip_force_n=None):
    """Joint torques the actuators must supply (thesis Eqs 6.16-6.18 with r1-r18).

    Parameters
    ----------
    q, qd, qdd : array (N, 3)
        Joint angles [rad], rates [rad/s] and accelerations [rad/s^2]: theta2 (boom from the
        horizontal), theta3 (arm from the boom), theta4 (bucket from the arm).
    lengths_m : array (3,)
        Pin-to-pin lengths L_O1O2, L_O2O3, L_O3O4 [m].
    com_distal_m, com_angle_rad : array (3,)
        Centre of mass distance from the distal pin [m] and its angle sigma from the line
        O_i -> O_(i-1) [rad] (Eqs 3.15, 3.22, 3.29).
    masses_kg, inertias_kg_m2 : array (3,)
        Link masses [kg] and centroidal inertias [kg m^2].
    gravity_m_s2 : float
        Gravitational acceleration [m/s^2], acting along -y.
    tip_force_n : array (N, 2), optional
        Force [N] the soil applies to the bucket at its tip O4, base frame (Eqs 3.43-3.44).

    Returns
    -------
    tau : array (N, 3)
        Boom, arm and bucket joint torques [N m].
    """
    q = np.atleast_2d(np.asarray(q, float))
    qd = np.atleast_2d(np.asarray(qd, float))
    qdd = np.atleast_2d(np.asarray(qdd, float))
    n = q.shape[0]
    if q.shape != (n, 3) or qd.shape != (n, 3) or qdd.shape != (n, 3):
        raise ValueError(f"q, qd, qdd must all be (N, 3); got {q.shape}, {qd.shape}, {qdd.shape}")
    tip = None
    if tip_force_n is not None:
        tip = np.atleast_2d(np.asarray(tip_force_n, float))
        if tip.shape != (n, 2):
            raise ValueError(f"tip_force_n must be (N, 2) = ({n}, 2); got {tip.shape}")
    params = _as_params(lengths_m, com_distal_m, com_angle_rad, masses_kg, inertias_kg_m2)
    out = np.empty((n, 3))
    for i in range(0, n, BLOCK):
        sl = slice(i, i + BLOCK)
        _block(q[sl], qd[sl], qdd[sl], None if tip is None else tip[sl], *params, float(gravity_m_s2), out[sl])
    return out


def link_parameters(design):
    """Unpack a design's links into the arrays :func:`inverse_dynamics` takes."""
    links = tuple(design.links)
    return (np.array([lk.length_m for lk in links]), np.array([lk.com_from_distal_pin_m for lk in links]),
            np.array([lk.com_angle_rad for lk in links]), np.array([lk.mass_kg for lk in links]),
            np.array([lk.inertia_kg_m2 for lk in links]))


def joint_torques(design, q, qd, qdd, tip_force=None):
    """Joint torques [N m], (N, 3), for a design (Eqs 6.16-6.18); see :func:`inverse_dynamics`."""
    return inverse_dynamics(q, qd, qdd, *link_parameters(design), gravity_m_s2=design.gravity_m_s2,
                            tip_force_n=tip_force)


def mass_matrix(design, q):
    """Joint-space mass matrix M(q) [kg m^2], (N, 3, 3): columns are the torques for unit
    accelerations with no gravity and no rates (Eqs 6.16-6.18 with g = 0, qd = 0)."""
    q = np.atleast_2d(np.asarray(q, float))
    params = link_parameters(design)
    zeros = np.zeros_like(q)
    out = np.empty((q.shape[0], 3, 3))
    for k in range(3):
        e = np.zeros_like(q)
        e[:, k] = 1.0
        out[:, :, k] = inverse_dynamics(q, zeros, e, *params, gravity_m_s2=0.0)
    return out


def bias_torques(design, q, qd, tip_force=None):
    """Coriolis, centrifugal, gravity and soil torques h(q, qd) [N m], so that M qdd + h = tau."""
    q = np.atleast_2d(np.asarray(q, float))
    return joint_torques(design, q, qd, np.zeros_like(q), tip_force)


def tip_position(design, q):
    """Bucket tip O4 in the base frame [m], (N, 2)."""
    q = np.atleast_2d(np.asarray(q, float))
    lengths = link_parameters(design)[0]
    phi = np.cumsum(q, axis=1)
    return np.stack([(lengths * np.cos(phi)).sum(axis=1), (lengths * np.sin(phi)).sum(axis=1)], axis=1)


def tip_jacobian(design, q):
    """d(tip)/d(theta) [m/rad], (N, 2, 3): the ratios r13-r18 of Eqs 3.46-3.47."""
    q = np.atleast_2d(np.asarray(q, float))
    lengths = link_parameters(design)[0]
    phi = np.cumsum(q, axis=1)
    wx, wy = lengths * np.cos(phi), lengths * np.sin(phi)
    # column j sums the link vectors from joint j outwards: r13..r15 (x), r16..r18 (y)
    jx = -np.cumsum(wy[:, ::-1], axis=1)[:, ::-1]
    jy = np.cumsum(wx[:, ::-1], axis=1)[:, ::-1]
    return np.stack([jx, jy], axis=1)
