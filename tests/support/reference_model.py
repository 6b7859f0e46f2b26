"""A second, independent implementation of the model (docs/model.md), for whole-system checks.

Written from the model document alone and sharing no code with ``tdcr_sys``: the tip is a
product of 4x4 homogeneous transforms, every Jacobian is a central finite
difference, J# is ``np.linalg.pinv``, and tendons -> configuration solves,
segment by segment, the 3x3 linear system of its tendons with an explicit
common-mode unknown. It is slow (plain numpy, ~0.5 ms per step) and meant
only to say whether the package's loop computes what the model says, not to
be fast or general.

Units: mm, rad, s.
"""

import numpy as np

S = np.array([50.0, 50.0, 50.0])  # segment lengths, mm
D = 4.0  # tendon hole radius, mm
GAMMA = np.array([[2 * np.pi * j / 3 + k * 2 * np.pi / 9 for j in range(3)] for k in range(3)])
RATE_LIMIT = 0.5 * 10.0  # omega_max * pulley radius, mm/s


def _rz(a):
    """Rotations about z, (n, 3, 3), of the angles a (n,)."""
    c, s = np.cos(a), np.sin(a)
    r = np.zeros((len(a), 3, 3))
    r[:, 0, 0], r[:, 0, 1], r[:, 1, 0], r[:, 1, 1], r[:, 2, 2] = c, -s, s, c, 1.0
    return r


def segment_transform(theta, phi, length):
    """Transforms (n, 4, 4) of constant-curvature segments, R = Rz(phi) Ry(theta) Rz(-phi).

    theta and phi are (n,): every configuration of a batch at once (the
    finite-difference Jacobians evaluate 12 configurations per step).
    """
    c, s = np.cos(theta), np.sin(theta)
    ry = np.zeros((len(theta), 3, 3))
    ry[:, 0, 0], ry[:, 0, 2], ry[:, 1, 1], ry[:, 2, 0], ry[:, 2, 2] = c, s, 1.0, -s, c
    t = np.zeros((len(theta), 4, 4))
    t[:, 3, 3] = 1.0
    t[:, :3, :3] = _rz(phi) @ ry @ _rz(-phi)
    # the chord tends to the straight segment; error O(theta) * 1e-8 mm
    straight = np.abs(theta) < 1e-8
    safe = np.where(straight, 1.0, theta)
    t[:, 0, 3] = np.where(straight, 0.0, length * np.cos(phi) * (1 - c) / safe)
    t[:, 1, 3] = np.where(straight, 0.0, length * np.sin(phi) * (1 - c) / safe)
    t[:, 2, 3] = np.where(straight, length, length * s / safe)
    return t


def _tips(psis):
    """Tip positions (n, 3), mm, of configurations psis (n, 6)."""
    t = np.broadcast_to(np.eye(4), (len(psis), 4, 4))
    for k in range(3):
        t = t @ segment_transform(psis[:, 2 * k], psis[:, 2 * k + 1], S[k])
    return t[:, :3, 3]


def tip(psi):
    """Tip position (3,), mm, of psi = [theta_1, phi_1, ..., phi_3]."""
    return _tips(np.asarray(psi, dtype=float)[None, :])[0]


def _tendons(psis):
    """Tendon lengths (n, 9), mm: L_kj = sum_{i<=k} S_i - theta_i d cos(gamma_kj - phi_i)."""
    theta, phi = psis[:, 0::2], psis[:, 1::2]  # (n, 3) each
    # term[n, k, j, i]: segment i's share of tendon j of segment k (counted for i <= k)
    term = S - theta[:, None, None, :] * D * np.cos(GAMMA[None, :, :, None] - phi[:, None, None, :])
    return np.sum(term * _BELOW, axis=3).reshape(len(psis), 9)


# _BELOW[k, 0, i] = 1 where segment i is at or below segment k (its tendons pass it)
_BELOW = (np.arange(3)[None, :] <= np.arange(3)[:, None]).astype(float)[:, None, :]


def tendons(psi):
    """Tendon lengths (9,), mm: L_kj = sum_{i<=k} S_i - theta_i d cos(gamma_kj - phi_i)."""
    return _tendons(np.asarray(psi, dtype=float)[None, :])[0]


def config(q):
    """Configuration (6,) of tendon lengths q (9,), mm; theta >= 0 and phi = 0 when straight."""
    psi = np.zeros(6)
    for k in range(3):
        known = [
            sum(S[i] - psi[2 * i] * D * np.cos(GAMMA[k, j] - psi[2 * i + 1]) for i in range(k))
            for j in range(3)
        ]
        # unknowns (theta cos phi, theta sin phi, common length) of segment k's three tendons
        u, v, _ = _TENDON_SYSTEMS[k] @ (q[3 * k : 3 * k + 3] - np.array(known))
        psi[2 * k] = np.hypot(u, v)
        # the experiments start from psi_s = 0: the straight segment's phi is 0, not atan2 noise.
        psi[2 * k + 1] = np.arctan2(v, u) if psi[2 * k] > 1e-12 else 0.0
    return psi


# the inverse of each segment's 3x3 system (three tendons 120 degrees apart: regular)
_TENDON_SYSTEMS = [
    np.linalg.inv(np.array([[-D * np.cos(g), -D * np.sin(g), 1.0] for g in GAMMA[k]]))
    for k in range(3)
]


H = 1e-6  # finite-difference step, rad


def _jac(f, x, h=H):
    """Central-difference Jacobian of the batch function f at x (all 2 n points in one call)."""
    steps = h * np.eye(len(x))
    values = f(np.vstack([x + steps, x - steps]))
    return (values[: len(x)] - values[len(x) :]).T / (2 * h)


def _wrap(a):
    return np.pi - np.mod(np.pi - a, 2 * np.pi)


def circle(t, period=30.0):
    """Eq. 14: desired position and velocity, mm and mm/s."""
    w = 2 * np.pi / period
    return (
        np.array([50 * np.cos(w * t), 50 * np.sin(w * t), 90.0]),
        np.array([-50 * w * np.sin(w * t), 50 * w * np.cos(w * t), 0.0]),
    )


def spiral(t, period=50.0):
    """Eq. 17: desired position and velocity, mm and mm/s."""
    w = 2 * np.pi / period
    return (
        np.array([50 * np.cos(w * t), 50 * np.sin(w * t), 120 - 5 * 4 * np.pi * t / period]),
        np.array([-50 * w * np.sin(w * t), 50 * w * np.cos(w * t), -20 * np.pi / period]),
    )


def paper_disturbance(omega):
    """delta (9,) of time, mm/s: k sin(omega t) on every tendon of segment k (weights 1, 1, 1)."""
    k = np.repeat([1.0, 2.0, 3.0], 3)
    return lambda t: k * np.sin(omega * t)


def run(trajectory, duration, disturbance=None, kp=30.0, k0=1.0, dt=1e-3):
    """Fixed-step loop (control law, motor, plant) from psi_s = 0; returns (time, |e|), s and mm.

    Compensation is on (delta_hat = delta), so the motor runs at
    clip(q_dot_cmd + delta) and the tendon moves at that minus delta. The
    length-limit hold is left out: callers check that no tendon reached a limit.
    """
    q = tendons(np.zeros(6))
    n = int(round(duration / dt))
    time = np.arange(n + 1) * dt
    err = np.empty(n + 1)
    steps = H * np.eye(6)
    for i, t in enumerate(time):
        psi = config(q)
        p_d, v_d = trajectory(t)
        # the tip and the 12 points of its finite-difference Jacobian in one batch
        tips = _tips(np.vstack([psi[None, :], psi + steps, psi - steps]))
        e = p_d - tips[0]
        err[i] = np.linalg.norm(e)
        jac = (tips[1:7] - tips[7:]).T / (2 * H)
        jinv = np.linalg.pinv(jac)
        pull = _wrap(-psi)  # psi0 - psi with psi0 = 0
        psi_dot = jinv @ (v_d + kp * e) + k0 * (np.eye(6) - jinv @ jac) @ pull
        q_dot_cmd = _jac(_tendons, psi) @ psi_dot
        delta = np.zeros(9) if disturbance is None else disturbance(t)
        q = q + dt * (np.clip(q_dot_cmd + delta, -RATE_LIMIT, RATE_LIMIT) - delta)
    return time, err


def settling_time(time, err, tol=1.0):
    """First time after which err stays below tol, s (0 if it always does)."""
    above = np.nonzero(err >= tol)[0]
    return 0.0 if len(above) == 0 else float(time[min(above[-1] + 1, len(time) - 1)])
