"""Tests of the constant-curvature kinematics in ``tdcr_sys.robot``.

Every expected value here comes from a reference written in this file and
independent of the module: a numerically integrated backbone (Cosserat-rod
style kinematics, dR/ds = R hat(u), dp/ds = R e3, with the tendon path
lengths integrated alongside), a high-precision ``decimal`` evaluation of
the forward kinematics and of the bending functions' Taylor series, the
closed-form tendon formula of docs/model.md ("Tendon map") and central finite
differences.  The module is only ever the thing under test.
"""

from __future__ import annotations

import dataclasses
import json
import math
from decimal import Decimal, localcontext

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import solve_ivp

from tdcr_sys import robot as robot_module
from tdcr_sys.robot import Robot, bending_functions, wrap_angle

TWO_PI = 2.0 * math.pi
E3 = np.array([0.0, 0.0, 1.0])

# Required agreement with the independent references: mm for positions and
# tendon lengths, rad for orientations.
POS_TOL = 1e-6
ROT_TOL = 1e-9

HYPOTHESIS = settings(deadline=None, max_examples=100)


# --------------------------------------------------------------------------
# Robot cases: the module's constructor arguments and, separately, the
# geometry the reference uses (written out here, never read back from the
# module, so a wrong default or a mis-stored parameter shows up).
# --------------------------------------------------------------------------
def _even_holes(n: int, m: int, offset: float) -> np.ndarray:
    """Hole angles ``gamma_kj = 2 pi j / m + k * offset`` (0-based k, j).

    Parameters
    ----------
    n, m : int
        Segments and tendons per segment.
    offset : float
        Angle between consecutive segments' hole patterns, rad.

    Returns
    -------
    ndarray, shape (n, m)
    """
    k = np.arange(n)[:, None]
    j = np.arange(m)[None, :]
    return TWO_PI * j / m + k * offset


FOUR_SEG_HOLES = _even_holes(4, 4, 0.37)

CASES = {
    # docs/model.md, "Robot and parameters": gamma_kj = 2 pi (j-1)/3 + (k-1) 2 pi/9.
    "default": dict(
        kwargs={}, lengths=(50.0, 50.0, 50.0), d=4.0, gamma=_even_holes(3, 3, TWO_PI / 9)
    ),
    "two_segments": dict(
        kwargs=dict(segment_lengths=(40.0, 70.0), d=3.0, disc_radius=4.0, segment_offset=0.3),
        lengths=(40.0, 70.0),
        d=3.0,
        gamma=_even_holes(2, 3, 0.3),
    ),
    "four_segments_four_tendons": dict(
        kwargs=dict(
            segment_lengths=(30.0, 45.0, 35.0, 60.0),
            d=2.5,
            tendons_per_segment=4,
            hole_angles=tuple(tuple(row) for row in FOUR_SEG_HOLES.tolist()),
        ),
        lengths=(30.0, 45.0, 35.0, 60.0),
        d=2.5,
        gamma=FOUR_SEG_HOLES,
    ),
}


def make_robot(case: str) -> Robot:
    """The module's robot for a named case of ``CASES``."""
    return Robot(**CASES[case]["kwargs"])


ROBOT = Robot()


# --------------------------------------------------------------------------
# Independent references
# --------------------------------------------------------------------------
def hat(u: np.ndarray) -> np.ndarray:
    """Skew-symmetric matrices of a batch of 3-vectors.

    Parameters
    ----------
    u : ndarray, shape (N, 3)

    Returns
    -------
    ndarray, shape (N, 3, 3)
        ``hat(u) @ v == cross(u, v)``.
    """
    out = np.zeros(u.shape[:-1] + (3, 3))
    out[..., 0, 1] = -u[..., 2]
    out[..., 0, 2] = u[..., 1]
    out[..., 1, 0] = u[..., 2]
    out[..., 1, 2] = -u[..., 0]
    out[..., 2, 0] = -u[..., 1]
    out[..., 2, 1] = u[..., 0]
    return out


def integrate_robot(psi, lengths, d, gamma, points_per_segment: int = 4) -> dict:
    """Integrate the backbone and tendon paths of a batch of configurations.

    Each segment has constant body-frame curvature
    ``u = (theta/S) (-sin phi, cos phi, 0)``: a rotation about the in-plane
    axis ``Rz(phi) e_y``, which is exactly ``Rz(phi) Ry(theta) Rz(-phi)``
    after arc length ``S`` and bends toward +x at ``phi = 0``.  Segments are
    integrated one after another, the end frame of one being the base frame
    of the next.  All configurations share one ``solve_ivp`` call per
    segment, which keeps the test fast.

    Tendon ``(k, j)`` sits at ``r = d (cos gamma_kj, sin gamma_kj, 0)`` in
    every disc frame of segments ``0..k``; its length grows by
    ``|d/ds (p + R r)|`` there.

    Parameters
    ----------
    psi : array_like, shape (N, 2n)
        Configurations ``[theta_1, phi_1, ...]``, rad.
    lengths : sequence of float
        Segment arc lengths, mm.
    d : float
        Hole circle radius, mm.
    gamma : array_like, shape (n, m)
        Hole angles, rad.
    points_per_segment : int, optional
        Backbone samples per segment (as ``Robot.backbone``).

    Returns
    -------
    dict
        ``rot`` (N, 3, 3) and ``pos`` (N, 3) of the tip, ``tendons``
        (N, n*m) path lengths, ``points`` (N, n*points_per_segment + 1, 3)
        backbone samples, and ``segments``: per segment the local
        ``(rot, pos)`` of that segment integrated from the identity.
    """
    psi = np.atleast_2d(np.asarray(psi, dtype=float))
    count = psi.shape[0]
    gamma = np.asarray(gamma, dtype=float)
    n, m = gamma.shape
    n_t = n * m
    holes = d * np.stack(
        [np.cos(gamma.ravel()), np.sin(gamma.ravel()), np.zeros(n_t)], axis=1
    )  # (n_t, 3)
    owner = np.repeat(np.arange(n), m)
    width = 12 + n_t

    def run(rot0, pos0, len0, u, active, length):
        uhat = hat(u)
        # Hole velocity in the disc frame, constant along a segment.
        w = E3 + np.cross(u[:, None, :], holes[None, :, :])  # (N, n_t, 3)

        def rhs(_s, y):
            state = y.reshape(count, width)
            rot = state[:, :9].reshape(count, 3, 3)
            d_rot = rot @ uhat
            d_pos = rot[:, :, 2]
            vel = np.einsum("nab,njb->nja", rot, w)
            d_len = np.linalg.norm(vel, axis=2) * active
            return np.concatenate([d_rot.reshape(count, 9), d_pos, d_len], axis=1).ravel()

        y0 = np.concatenate([rot0.reshape(count, 9), pos0, len0], axis=1).ravel()
        s_eval = np.linspace(0.0, length, points_per_segment + 1)
        sol = solve_ivp(
            rhs, (0.0, length), y0, method="DOP853", rtol=1e-12, atol=1e-12, t_eval=s_eval
        )
        assert sol.success, sol.message
        states = sol.y.T.reshape(len(s_eval), count, width)
        return states

    rot = np.broadcast_to(np.eye(3), (count, 3, 3)).copy()
    pos = np.zeros((count, 3))
    tendons = np.zeros((count, n_t))
    points = [pos.copy()]
    segments = []
    for k in range(n):
        theta, phi = psi[:, 2 * k], psi[:, 2 * k + 1]
        u = (theta / lengths[k])[:, None] * np.stack(
            [-np.sin(phi), np.cos(phi), np.zeros(count)], axis=1
        )
        active = (owner >= k).astype(float)
        states = run(rot, pos, tendons, u, active, lengths[k])
        points.extend(states[i, :, 9:12] for i in range(1, points_per_segment + 1))
        end = states[-1]
        rot = end[:, :9].reshape(count, 3, 3)
        pos = end[:, 9:12]
        tendons = end[:, 12:]
        # The segment alone, from the identity: reference for segment_transform.
        local = run(
            np.broadcast_to(np.eye(3), (count, 3, 3)).copy(),
            np.zeros((count, 3)),
            np.zeros((count, n_t)),
            u,
            np.zeros(n_t),
            lengths[k],
        )[-1]
        segments.append((local[:, :9].reshape(count, 3, 3), local[:, 9:12]))
    return dict(
        rot=rot, pos=pos, tendons=tendons, points=np.stack(points, axis=1), segments=segments
    )


def closed_form_tendons(psi, lengths, d, gamma) -> np.ndarray:
    """Tendon lengths of the model, ``sum_{i<=k} S_i - theta_i d cos(gamma_kj - phi_i)``.

    Parameters
    ----------
    psi : array_like, shape (N, 2n)
    lengths : sequence of float
    d : float
    gamma : array_like, shape (n, m)

    Returns
    -------
    ndarray, shape (N, n*m)
    """
    psi = np.atleast_2d(np.asarray(psi, dtype=float))
    gamma = np.asarray(gamma, dtype=float)
    n, m = gamma.shape
    out = np.zeros((psi.shape[0], n * m))
    for k in range(n):
        for j in range(m):
            acc = np.full(psi.shape[0], float(sum(lengths[: k + 1])))
            for i in range(k + 1):
                acc = acc - psi[:, 2 * i] * d * np.cos(gamma[k, j] - psi[:, 2 * i + 1])
            out[:, k * m + j] = acc
    return out


def rotation_angle(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Angle (rad) of ``a^T b`` for batches of rotations, accurate near zero.

    ``arccos((tr - 1)/2)`` loses all digits below ~1e-8 rad; the atan2 of
    the skew part and the trace does not.

    Parameters
    ----------
    a, b : ndarray, shape (..., 3, 3)

    Returns
    -------
    ndarray, shape (...)
    """
    rel = np.swapaxes(a, -1, -2) @ b
    skew = np.stack(
        [
            rel[..., 2, 1] - rel[..., 1, 2],
            rel[..., 0, 2] - rel[..., 2, 0],
            rel[..., 1, 0] - rel[..., 0, 1],
        ],
        axis=-1,
    )
    trace = rel[..., 0, 0] + rel[..., 1, 1] + rel[..., 2, 2]
    return np.arctan2(0.5 * np.linalg.norm(skew, axis=-1), 0.5 * (trace - 1.0))


def random_configs(rng: np.random.Generator, count: int, n: int) -> np.ndarray:
    """Random configurations with the awkward bending angles mixed in.

    Rows 0.. hold whole-robot special cases (straight, +-pi, tiny, at the
    series switch); the other rows are uniform in theta in [-pi, pi] and phi
    in [-2 pi, 2 pi], with about a third of their thetas replaced by one of
    the special values.

    Parameters
    ----------
    rng : numpy.random.Generator
    count : int
        Number of configurations (>= 20).
    n : int
        Segments.

    Returns
    -------
    ndarray, shape (count, 2n)
    """
    specials = [0.0, -0.0, 1e-8, -1e-8, 3e-9, -7e-10, 1e-300, math.pi, -math.pi]
    specials += [1e-2, -1e-2, 0.0099, 0.0101, float(np.nextafter(1e-2, 0.0))]
    theta = rng.uniform(-math.pi, math.pi, (count, n))
    phi = rng.uniform(-TWO_PI, TWO_PI, (count, n))
    mask = rng.random((count, n)) < 0.35
    theta[mask] = rng.choice(np.array(specials), size=int(mask.sum()))
    tiny = rng.random((count, n)) < 0.05
    theta[tiny] = rng.uniform(-1e-8, 1e-8, size=int(tiny.sum()))
    for row, value in enumerate(specials):
        theta[row, :] = value
    theta[len(specials)] = [math.pi if k % 2 else -math.pi for k in range(n)]
    psi = np.empty((count, 2 * n))
    psi[:, 0::2] = theta
    psi[:, 1::2] = phi
    return psi


# High-precision forward kinematics in decimal arithmetic.
def _dec_sin_cos(x: Decimal) -> tuple[Decimal, Decimal]:
    """Sine and cosine by Taylor series in the current decimal context.

    Parameters
    ----------
    x : Decimal
        Angle, rad; |x| up to a few pi (the series converges anyway, this
        only bounds the cost).

    Returns
    -------
    (Decimal, Decimal)
    """
    x2 = x * x
    sin_sum, cos_sum = Decimal(0), Decimal(0)
    term_s, term_c = x, Decimal(1)
    for k in range(1, 200):
        sin_sum += term_s
        cos_sum += term_c
        term_s = -term_s * x2 / ((2 * k) * (2 * k + 1))
        term_c = -term_c * x2 / ((2 * k - 1) * (2 * k))
        if abs(term_s) + abs(term_c) < Decimal(10) ** -80:
            break
    return sin_sum, cos_sum


def decimal_tip(psi, lengths) -> np.ndarray:
    """Tip position of eqs. 2-5 evaluated with 50 significant digits.

    The 0/0 terms use their Taylor series so that theta = 0 and tiny theta
    are exact; the float inputs are converted exactly.

    Parameters
    ----------
    psi : sequence of float, shape (2n,)
    lengths : sequence of float

    Returns
    -------
    ndarray, shape (3,)
    """
    with localcontext() as ctx:
        ctx.prec = 50
        rot = [[Decimal(int(i == j)) for j in range(3)] for i in range(3)]
        tip = [Decimal(0)] * 3
        for k, length in enumerate(lengths):
            t = Decimal(float(psi[2 * k]))
            sp, cp = _dec_sin_cos(Decimal(float(psi[2 * k + 1])))
            st_, ct = _dec_sin_cos(t)
            # (1 - cos t)/t and sin t / t from their series: no 0/0.
            f1, f2 = Decimal(0), Decimal(0)
            term1, term2 = t / 2, Decimal(1)
            for i in range(1, 200):
                f1 += term1
                f2 += term2
                term1 = -term1 * t * t / ((2 * i + 1) * (2 * i + 2))
                term2 = -term2 * t * t / ((2 * i) * (2 * i + 1))
                if abs(term1) + abs(term2) < Decimal(10) ** -80:
                    break
            vc = 1 - ct
            seg_rot = [
                [cp * cp * (ct - 1) + 1, sp * cp * (ct - 1), cp * st_],
                [sp * cp * (ct - 1), cp * cp * vc + ct, sp * st_],
                [-cp * st_, -sp * st_, ct],
            ]
            s = Decimal(float(length))
            seg_pos = [s * cp * f1, s * sp * f1, s * f2]
            tip = [tip[i] + sum(rot[i][j] * seg_pos[j] for j in range(3)) for i in range(3)]
            rot = [
                [sum(rot[i][q] * seg_rot[q][j] for q in range(3)) for j in range(3)]
                for i in range(3)
            ]
        return np.array([float(x) for x in tip])


def decimal_bending(t: float) -> tuple[float, ...]:
    """``(f1, f2, df1, df2, vc)`` of ``bending_functions`` from Taylor series, 60 digits.

    f1 = (1 - cos t)/t = sum_{k>=1} (-1)^(k+1) t^(2k-1)/(2k)!,
    f2 = sin t / t   = sum_{k>=0} (-1)^k t^(2k)/(2k+1)!, and the
    term-by-term derivatives; no subtraction of nearly equal numbers.

    Parameters
    ----------
    t : float

    Returns
    -------
    tuple of float
    """
    with localcontext() as ctx:
        ctx.prec = 60
        x = Decimal(t)
        x2 = x * x
        f1 = f2 = df1 = df2 = Decimal(0)
        power = Decimal(1)  # x^(2k-2)
        for k in range(1, 90):
            sign = 1 if k % 2 else -1
            fact = math.factorial(2 * k)
            f1 += sign * power * x / fact
            df1 += sign * (2 * k - 1) * power / fact
            power *= x2
        power = Decimal(1)  # x^(2k)
        odd = x  # x^(2k-1), for df2 (k >= 1)
        for k in range(90):
            sign = -1 if k % 2 else 1
            fact = math.factorial(2 * k + 1)
            f2 += sign * power / fact
            if k:
                df2 += sign * 2 * k * odd / fact
                odd *= x2
            power *= x2
        return tuple(float(v) for v in (f1, f2, df1, df2, x * f1))


def fd_jacobian(fun, psi, h: float) -> np.ndarray:
    """Central finite-difference Jacobian of ``fun`` at ``psi``.

    Parameters
    ----------
    fun : callable
        Maps (2n,) to (p,).
    psi : ndarray, shape (2n,)
    h : float
        Step, rad.

    Returns
    -------
    ndarray, shape (p, 2n)
    """
    psi = np.asarray(psi, dtype=float)
    cols = []
    for i in range(psi.size):
        step = np.zeros_like(psi)
        step[i] = h
        cols.append((fun(psi + step) - fun(psi - step)) / (2.0 * h))
    return np.stack(cols, axis=1)


def jacobian_error(analytic: np.ndarray, numeric: np.ndarray) -> float:
    """Largest entry error relative to the analytic Jacobian's norm."""
    return float(np.max(np.abs(analytic - numeric)) / np.linalg.norm(analytic))


def poses(robot: Robot, psis) -> np.ndarray:
    """Stack of ``robot.forward`` over configurations, shape (N, 4, 4)."""
    return np.array([robot.forward(p) for p in psis])


# --------------------------------------------------------------------------
# Backbone integration versus the module
# --------------------------------------------------------------------------
@pytest.fixture(scope="module", params=list(CASES))
def integrated(request):
    """Module outputs and the integrated reference for 200 seeded configurations."""
    case = CASES[request.param]
    robot = make_robot(request.param)
    n = len(case["lengths"])
    rng = np.random.default_rng(20240611 + n)
    psi = random_configs(rng, 200, n)
    ref = integrate_robot(psi, case["lengths"], case["d"], case["gamma"])
    return dict(case=case, robot=robot, psi=psi, ref=ref)


def _rz(a: float) -> np.ndarray:
    """Rotation about z by ``a`` rad."""
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _ry(a: float) -> np.ndarray:
    """Rotation about y by ``a`` rad."""
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def test_reference_curvature_convention():
    """The integrator's curvature reproduces the model's Rz(phi) Ry(theta) Rz(-phi).

    This pins the reference to the convention of eq. 2 (and that it
    bends toward +x at phi = 0) independently of the module.
    """
    psi = np.array([[1.1, 0.0], [1.1, 0.7], [-2.5, -2.0], [math.pi, 3.0], [0.0, 1.0]])
    ref = integrate_robot(psi, (50.0,), 4.0, np.array([[0.0, 2.0, 4.0]]))
    for row, rot in zip(psi, ref["rot"], strict=True):
        expected = _rz(row[1]) @ _ry(row[0]) @ _rz(-row[1])
        assert np.max(np.abs(rot - expected)) < 1e-10
    assert ref["pos"][0, 0] > 0.0 and abs(ref["pos"][0, 1]) < 1e-12
    # Arc geometry: chord of a circular arc of length S through angle theta.
    theta = 1.1
    chord = 2.0 * 50.0 / theta * math.sin(theta / 2.0)
    assert abs(np.linalg.norm(ref["pos"][0]) - chord) < 1e-9


def test_reference_backbone_is_consistent(integrated):
    """The integrator itself: rotations stay orthonormal, tendon integrals are exact.

    The tendon stays parallel to the backbone at a fixed offset, so the
    closed form of the tendon map is exact for the constant-curvature model;
    the integral must reproduce it.
    """
    ref, case, psi = integrated["ref"], integrated["case"], integrated["psi"]
    rot = ref["rot"]
    assert np.max(np.abs(np.swapaxes(rot, 1, 2) @ rot - np.eye(3))) < 1e-10
    expected = closed_form_tendons(psi, case["lengths"], case["d"], case["gamma"])
    assert np.max(np.abs(ref["tendons"] - expected)) < 1e-8


def test_tip_matches_integrated_backbone(integrated):
    robot, psi, ref = integrated["robot"], integrated["psi"], integrated["ref"]
    tips = np.array([robot.tip(p) for p in psi])
    err = np.linalg.norm(tips - ref["pos"], axis=1)
    assert err.max() <= POS_TOL, psi[np.argmax(err)]


def test_forward_matches_integrated_pose(integrated):
    robot, psi, ref = integrated["robot"], integrated["psi"], integrated["ref"]
    t = poses(robot, psi)
    assert np.all(t[:, 3, :] == [0.0, 0.0, 0.0, 1.0])
    pos_err = np.linalg.norm(t[:, :3, 3] - ref["pos"], axis=1)
    rot_err = rotation_angle(t[:, :3, :3], ref["rot"])
    assert pos_err.max() <= POS_TOL, psi[np.argmax(pos_err)]
    assert rot_err.max() <= ROT_TOL, psi[np.argmax(rot_err)]
    # The module's rotation is itself orthonormal to round-off.
    gram = np.swapaxes(t[:, :3, :3], 1, 2) @ t[:, :3, :3]
    assert np.max(np.abs(gram - np.eye(3))) < 1e-13


def test_segment_transform_matches_single_segment_integration(integrated):
    robot, psi, ref = integrated["robot"], integrated["psi"], integrated["ref"]
    for k, (rot_ref, pos_ref) in enumerate(ref["segments"]):
        t = np.array([robot.segment_transform(p, k) for p in psi])
        assert np.max(np.linalg.norm(t[:, :3, 3] - pos_ref, axis=1)) <= POS_TOL
        assert np.max(rotation_angle(t[:, :3, :3], rot_ref)) <= ROT_TOL


def test_backbone_points_match_integration(integrated):
    robot, psi, ref = integrated["robot"], integrated["psi"], integrated["ref"]
    pts = np.array([robot.backbone(p, points_per_segment=4) for p in psi])
    assert pts.shape == ref["points"].shape
    assert np.max(np.linalg.norm(pts - ref["points"], axis=2)) <= POS_TOL


def test_tendon_lengths_match_integrated_paths(integrated):
    robot, psi, ref = integrated["robot"], integrated["psi"], integrated["ref"]
    q = np.array([robot.tendon_lengths(p) for p in psi])
    err = np.abs(q - ref["tendons"])
    assert err.max() <= POS_TOL, psi[np.unravel_index(np.argmax(err), err.shape)[0]]


def test_inverse_of_integrated_tendons_gives_integrated_pose(integrated):
    """config_from_tendons on reference lengths lands on the reference pose."""
    robot, ref = integrated["robot"], integrated["ref"]
    psi_back = np.array([robot.config_from_tendons(q) for q in ref["tendons"]])
    t = poses(robot, psi_back)
    assert np.max(np.linalg.norm(t[:, :3, 3] - ref["pos"], axis=1)) <= POS_TOL
    # Reference lengths carry ~1e-10 mm of integration error, amplified by 1/d.
    assert np.max(rotation_angle(t[:, :3, :3], ref["rot"])) <= 1e-8


# --------------------------------------------------------------------------
# Jacobians versus central finite differences
# --------------------------------------------------------------------------
@pytest.mark.parametrize("case", list(CASES))
def test_jacobians_match_finite_differences_random(case):
    robot = make_robot(case)
    rng = np.random.default_rng(7)
    n = robot.n_segments
    for _ in range(25):
        psi = np.empty(2 * n)
        psi[0::2] = rng.uniform(-math.pi, math.pi, n)
        psi[1::2] = rng.uniform(-TWO_PI, TWO_PI, n)
        # h = 1e-5: truncation ~h^2 and round-off ~eps*150/h both far below 1e-6.
        jac = robot.task_jacobian(psi)
        assert jacobian_error(jac, fd_jacobian(robot.tip, psi, 1e-5)) <= 1e-6
        jq = robot.tendon_jacobian(psi)
        assert jacobian_error(jq, fd_jacobian(robot.tendon_lengths, psi, 1e-5)) <= 1e-6


NEAR_ZERO = [0.0, 1e-9, -1e-9, 1e-5, 1e-3, 0.0099, 0.01, 0.0101, -0.0101]


@pytest.mark.parametrize("theta", NEAR_ZERO)
@pytest.mark.parametrize("which", ["all", "middle"])
def test_jacobians_match_finite_differences_near_straight(theta, which):
    """Near theta = 0 and across the series switch at |theta| = 1e-2.

    The maps are analytic in theta, so the central difference may straddle
    theta = 0 or the switch; h = 1e-6 keeps the truncation error ~1e-12 and
    the round-off ~eps*150/h ~ 3e-8 mm/rad against a norm ~1e2 mm/rad.
    """
    rng = np.random.default_rng(11)
    psi = np.array([0.7, 0.3, -1.2, 2.0, 0.4, -2.5])
    if which == "all":
        psi[0::2] = theta
    else:
        psi[2] = theta
    psi[1::2] += rng.uniform(-0.1, 0.1, 3)
    jac = ROBOT.task_jacobian(psi)
    assert np.all(np.isfinite(jac))
    assert jacobian_error(jac, fd_jacobian(ROBOT.tip, psi, 1e-6)) <= 1e-6
    jq = ROBOT.tendon_jacobian(psi)
    assert jacobian_error(jq, fd_jacobian(ROBOT.tendon_lengths, psi, 1e-6)) <= 1e-6


def test_tip_and_jacobian_equals_separate_calls():
    rng = np.random.default_rng(3)
    for _ in range(20):
        psi = rng.uniform(-math.pi, math.pi, 6)
        tip, jac = ROBOT.tip_and_jacobian(psi)
        assert tip.shape == (3,) and jac.shape == (3, 6)
        np.testing.assert_array_equal(tip, ROBOT.tip(psi))
        np.testing.assert_array_equal(jac, ROBOT.task_jacobian(psi))


def test_straight_pose_jacobian_phi_columns_vanish():
    """At theta = 0 the bending plane is meaningless: d/dphi is exactly zero."""
    jac = ROBOT.task_jacobian(np.array([0.0, 0.4, 0.0, -1.0, 0.0, 2.0]))
    assert np.all(jac[:, 1::2] == 0.0)
    assert np.linalg.matrix_rank(jac) == 2


# --------------------------------------------------------------------------
# bending_functions and precision at tiny theta
# --------------------------------------------------------------------------
BENDING_POINTS = [
    0.0,
    -0.0,
    5e-324,
    1e-300,
    1e-12,
    1e-9,
    1e-8,
    1e-7,
    1e-5,
    1e-3,
    0.0099,
    float(np.nextafter(1e-2, 0.0)),
    1e-2,
    float(np.nextafter(1e-2, 1.0)),
    0.0101,
    0.02,
    0.1,
    0.5,
    1.0,
    2.0,
    3.0,
    math.pi,
    -1e-7,
    -0.0099,
    -1e-2,
    -0.0101,
    -1.0,
    -math.pi,
]


@pytest.mark.parametrize("t", BENDING_POINTS)
def test_bending_functions_match_series(t):
    got = bending_functions(t)
    ref = decimal_bending(t)
    names = ("f1", "f2", "df1", "df2", "vc")
    for name, g, r in zip(names, got, ref, strict=True):
        assert math.isfinite(g), name
        if name == "df2":
            # (cos t - sin t / t)/t cancels just above the switch: ~1e-11
            # relative (1e-14 absolute) there, exact to round-off elsewhere.
            assert abs(g - r) <= 1e-11 * abs(r) + 1e-15, (name, t, g, r)
        else:
            assert abs(g - r) <= 4e-16 * abs(r) + 1e-300, (name, t, g, r)


def test_bending_functions_continuous_across_switch():
    below = float(np.nextafter(1e-2, 0.0))
    for sign in (1.0, -1.0):
        lo = bending_functions(sign * below)
        hi = bending_functions(sign * 1e-2)
        for a, b in zip(lo, hi, strict=True):
            # The true change over one ulp is ~1e-18; allow the df2 round-off.
            assert abs(a - b) <= 1e-13


def test_bending_functions_dense_scan_against_series():
    """Dense sweep of |t| in [1e-4, 0.05], where the switch lives."""
    rng = np.random.default_rng(5)
    for t in np.concatenate([rng.uniform(1e-4, 0.05, 60), -rng.uniform(1e-4, 0.05, 20)]):
        got = bending_functions(float(t))
        ref = decimal_bending(float(t))
        for i, (g, r) in enumerate(zip(got, ref, strict=True)):
            tol = 1e-10 * abs(r) + 1e-15 if i == 3 else 4e-16 * abs(r) + 1e-300
            assert abs(g - r) <= tol, (i, t, g, r)


@pytest.mark.parametrize(
    "psi",
    [
        [1e-7, 0.0, 1e-7, 0.0, 1e-7, 0.0],
        [1e-7, 0.3, 1e-7, -2.1, 1e-7, 2.9],
        [-1e-7, 1.0, 1e-7, 1.5, 1e-7, -0.5],
        [1e-7, 0.3, 0.8, -2.1, 1e-7, 2.9],
    ],
)
def test_tip_precision_at_tiny_theta(psi):
    """Written literally, 1 - cos theta puts the tip ~1e-9 mm off for tiny theta."""
    exact = decimal_tip(psi, (50.0, 50.0, 50.0))
    assert np.max(np.abs(ROBOT.tip(psi) - exact)) < 1e-12


def test_precision_reference_can_tell_naive_formula_apart():
    """The decimal reference is sharp enough to catch the naive 1 - cos form."""
    theta = 1e-7
    naive_x = 50.0 * (1.0 - math.cos(theta)) / theta
    exact_x = decimal_tip([theta, 0.0], (50.0,))[0]
    assert abs(naive_x - exact_x) > 1e-10


@pytest.mark.parametrize("seed", range(5))
def test_tip_matches_decimal_reference_generic(seed):
    rng = np.random.default_rng(seed)
    psi = rng.uniform(-math.pi, math.pi, 6)
    exact = decimal_tip(psi, (50.0, 50.0, 50.0))
    assert np.max(np.abs(ROBOT.tip(psi) - exact)) < 1e-11


# --------------------------------------------------------------------------
# Round trips between configuration and tendon space
# --------------------------------------------------------------------------
def _assert_same_pose(robot: Robot, psi_a, psi_b, pos_tol=1e-9, rot_tol=1e-9):
    """Assert two configurations give the same tip pose (psi itself is not unique)."""
    ta, tb = robot.forward(psi_a), robot.forward(psi_b)
    assert np.linalg.norm(ta[:3, 3] - tb[:3, 3]) <= pos_tol, (psi_a, psi_b)
    assert rotation_angle(ta[:3, :3], tb[:3, :3]) <= rot_tol, (psi_a, psi_b)


@pytest.mark.parametrize("case", list(CASES))
def test_psi_to_q_to_psi_same_pose(case):
    robot = make_robot(case)
    rng = np.random.default_rng(17)
    for psi in random_configs(rng, 60, robot.n_segments):
        back = robot.config_from_tendons(robot.tendon_lengths(psi))
        _assert_same_pose(robot, psi, back)
        theta_b, phi_b = back[0::2], back[1::2]
        assert np.all(theta_b >= 0.0)
        assert np.all((phi_b > -math.pi) & (phi_b <= math.pi))
        np.testing.assert_allclose(theta_b, np.abs(psi[0::2]), rtol=0, atol=1e-12)


def _home_lengths() -> np.ndarray:
    """Exact tendon lengths of the paper's robot at psi = 0 (cumulative S)."""
    return np.repeat([50.0, 100.0, 150.0], 3)


def test_inverse_at_straight_pose_is_straight():
    back = ROBOT.config_from_tendons(_home_lengths())
    assert np.all(np.abs(back[0::2]) < 1e-12)
    _assert_same_pose(ROBOT, back, np.zeros(6))


def test_inverse_at_straight_pose_returns_exact_zero():
    """Docstring: phi = 0 at theta = 0; the home lengths must give psi = 0 exactly.

    The plant outputs psi from q (the exact inverse) and the paper's null-space
    term uses phi, so a spurious phi at the start pose drives the phi rates.
    """
    for offset in (0.0, 7.0):
        back = ROBOT.config_from_tendons(_home_lengths() + offset)
        np.testing.assert_array_equal(back, np.zeros(6))


@pytest.mark.parametrize("case", list(CASES))
def test_q_to_psi_to_q_exact_for_consistent_lengths(case):
    c = CASES[case]
    robot = make_robot(case)
    rng = np.random.default_rng(23)
    psi = random_configs(rng, 60, robot.n_segments)
    q = closed_form_tendons(psi, c["lengths"], c["d"], c["gamma"])
    for qi in q:
        again = robot.tendon_lengths(robot.config_from_tendons(qi))
        assert np.max(np.abs(again - qi)) <= 1e-9


@pytest.mark.parametrize("case", list(CASES))
def test_common_mode_change_is_invisible_in_psi(case):
    c = CASES[case]
    robot = make_robot(case)
    m = robot.tendons_per_segment
    rng = np.random.default_rng(29)
    for _ in range(20):
        n = robot.n_segments
        psi = np.empty(2 * n)
        # Well away from theta = 0 so that phi is meaningful and comparable.
        psi[0::2] = rng.uniform(0.2, 3.0, n) * rng.choice([-1.0, 1.0], n)
        psi[1::2] = rng.uniform(-math.pi, math.pi, n)
        q = closed_form_tendons(psi, c["lengths"], c["d"], c["gamma"])[0]
        base = robot.config_from_tendons(q)
        for k in range(n):
            shifted = q.copy()
            shifted[k * m : (k + 1) * m] += rng.uniform(-5.0, 5.0)
            moved = robot.config_from_tendons(shifted)
            np.testing.assert_allclose(moved[0::2], base[0::2], rtol=0, atol=1e-10)
            dphi = np.angle(np.exp(1j * (moved[1::2] - base[1::2])))
            assert np.max(np.abs(dphi)) <= 1e-10
            _assert_same_pose(robot, base, moved)


def test_inverse_absorbs_arbitrary_lengths_as_common_mode_three_tendons():
    """With m = 3 any q is a bending plus a per-segment common mode."""
    rng = np.random.default_rng(31)
    for _ in range(20):
        q = rng.uniform(40.0, 180.0, 9)
        resid = q - ROBOT.tendon_lengths(ROBOT.config_from_tendons(q))
        for k in range(3):
            block = resid[3 * k : 3 * k + 3]
            assert np.ptp(block) <= 1e-9


def test_inverse_is_least_squares_per_segment_four_tendons():
    """With m = 4 the residual of each segment, minus its mean, is orthogonal to cos, sin."""
    case = CASES["four_segments_four_tendons"]
    robot = make_robot("four_segments_four_tendons")
    gamma = case["gamma"]
    rng = np.random.default_rng(37)
    for _ in range(20):
        q = rng.uniform(20.0, 200.0, robot.n_tendons)
        resid = q - robot.tendon_lengths(robot.config_from_tendons(q))
        for k in range(robot.n_segments):
            r = resid[4 * k : 4 * k + 4]
            r = r - r.mean()
            assert abs(np.dot(r, np.cos(gamma[k]))) <= 1e-9
            assert abs(np.dot(r, np.sin(gamma[k]))) <= 1e-9


# --------------------------------------------------------------------------
# Fixed facts of the paper's robot and structural properties
# --------------------------------------------------------------------------
def test_home_pose():
    home = np.zeros(6)
    np.testing.assert_allclose(ROBOT.tip(home), [0.0, 0.0, 150.0], rtol=0, atol=1e-12)
    np.testing.assert_allclose(ROBOT.forward(home), _translation(150.0), rtol=0, atol=1e-12)
    np.testing.assert_allclose(
        ROBOT.tendon_lengths(home), np.repeat([50.0, 100.0, 150.0], 3), atol=1e-12
    )
    np.testing.assert_array_equal(ROBOT.home(), home)


def _translation(z: float) -> np.ndarray:
    """Homogeneous transform of a pure translation along z."""
    t = np.eye(4)
    t[2, 3] = z
    return t


def test_default_hole_angles_follow_spec():
    np.testing.assert_allclose(ROBOT.gamma, CASES["default"]["gamma"], rtol=0, atol=1e-15)


def test_tendon_limits_of_paper_robot():
    lo, hi = ROBOT.tendon_limits()
    assert lo.shape == (9,) and hi.shape == (9,)
    np.testing.assert_allclose(lo, np.repeat([37.434, 74.867, 112.301], 3), rtol=0, atol=1e-3)
    np.testing.assert_allclose(hi, np.repeat([62.566, 125.133, 187.699], 3), rtol=0, atol=1e-3)


def test_tendon_lengths_sum_segments_left_to_right(monkeypatch):
    """The base length is the plain running sum of fmu/model.c, whatever sum() does.

    From Python 3.12 on, sum() of floats is compensated and can differ from
    the C model's left-to-right sum by an ulp; emulate that with math.fsum.
    """
    import tdcr_sys.robot as robot_module

    lengths = (10.1, 20.2, 30.3)
    plain = [lengths[0], lengths[0] + lengths[1], lengths[0] + lengths[1] + lengths[2]]
    assert math.fsum(lengths) != plain[2]  # the case where the two differ
    monkeypatch.setattr(robot_module, "sum", math.fsum, raising=False)
    robot = Robot(segment_lengths=lengths)
    np.testing.assert_array_equal(robot.tendon_lengths(np.zeros(6)), np.repeat(plain, 3))


def test_tendon_limits_follow_theta_max():
    robot = Robot(theta_max=math.pi / 2)
    lo, hi = robot.tendon_limits()
    k = np.repeat([1, 2, 3], 3)
    np.testing.assert_allclose(lo, 50.0 * k - k * 4.0 * math.pi / 2, rtol=0, atol=1e-12)
    np.testing.assert_allclose(hi, 50.0 * k + k * 4.0 * math.pi / 2, rtol=0, atol=1e-12)


@pytest.mark.parametrize("case", list(CASES))
def test_common_mode_sum_is_constant(case):
    robot = make_robot(case)
    c = CASES[case]
    m = robot.tendons_per_segment
    cum = np.cumsum(c["lengths"])
    rng = np.random.default_rng(41)
    for psi in random_configs(rng, 50, robot.n_segments):
        q = robot.tendon_lengths(psi)
        sums = q.reshape(robot.n_segments, m).sum(axis=1)
        np.testing.assert_allclose(sums, m * cum, rtol=0, atol=1e-11)


@pytest.mark.parametrize("case", list(CASES))
def test_tendon_jacobian_block_lower_triangular(case):
    robot = make_robot(case)
    n, m = robot.n_segments, robot.tendons_per_segment
    rng = np.random.default_rng(43)
    for psi in random_configs(rng, 30, n):
        jq = robot.tendon_jacobian(psi)
        assert jq.shape == (n * m, 2 * n)
        for k in range(n):
            assert np.all(jq[k * m : (k + 1) * m, 2 * (k + 1) :] == 0.0)
        # The diagonal blocks carry the segment's own bending: d/dtheta is never all zero.
        for k in range(n):
            assert np.any(jq[k * m : (k + 1) * m, 2 * k] != 0.0)


def test_wrap_angle():
    a = np.array([-10.0, -math.pi, -3.0, 0.0, 3.0, math.pi, 7.0, 1e6])
    w = wrap_angle(a)
    assert np.all((w > -math.pi) & (w <= math.pi))
    assert np.max(np.abs(np.angle(np.exp(1j * (w - a))))) < 1e-9
    assert wrap_angle(-math.pi) == math.pi
    assert wrap_angle(math.pi) == math.pi
    assert isinstance(wrap_angle(0.5), float)


def test_wrap_angle_just_above_pi_stays_in_range():
    """pi + 1 ulp wraps to pi (or just below), never to -pi outside (-pi, pi]."""
    above = np.nextafter(math.pi, 4.0)
    for a in (above, np.array([above, -math.pi, 3.0 * math.pi]), above + TWO_PI):
        w = np.asarray(wrap_angle(a))
        assert np.all((w > -math.pi) & (w <= math.pi)), (a, w)
        assert np.max(np.abs(np.angle(np.exp(1j * (w - a))))) < 1e-9


# --------------------------------------------------------------------------
# Other robots, immutability, validation
# --------------------------------------------------------------------------
@pytest.mark.parametrize(
    ("lengths", "m"), [((60.0, 40.0), 3), ((20.0, 30.0, 40.0, 50.0), 3), ((30.0, 30.0), 5)]
)
def test_other_segment_counts(lengths, m):
    robot = Robot(segment_lengths=lengths, tendons_per_segment=m)
    n = len(lengths)
    psi = np.zeros(2 * n)
    np.testing.assert_allclose(robot.tip(psi), [0.0, 0.0, sum(lengths)], rtol=0, atol=1e-12)
    assert robot.n_segments == n and robot.n_config == 2 * n and robot.n_tendons == n * m
    assert robot.forward(psi).shape == (4, 4)
    assert robot.task_jacobian(psi).shape == (3, 2 * n)
    tip, jac = robot.tip_and_jacobian(psi)
    assert tip.shape == (3,) and jac.shape == (3, 2 * n)
    assert robot.tendon_lengths(psi).shape == (n * m,)
    assert robot.tendon_jacobian(psi).shape == (n * m, 2 * n)
    assert robot.config_from_tendons(robot.tendon_lengths(psi)).shape == (2 * n,)
    lo, hi = robot.tendon_limits()
    assert lo.shape == hi.shape == (n * m,)
    assert robot.backbone(psi, 3).shape == (3 * n + 1, 3)
    # Default hole pattern spreads all n*m holes evenly around the disc.
    gaps = np.diff(np.sort(np.mod(robot.gamma.ravel(), TWO_PI)))
    np.testing.assert_allclose(gaps, TWO_PI / (n * m), rtol=0, atol=1e-12)


def test_robot_is_immutable():
    robot = Robot()
    for name, value in [("d", 3.0), ("segment_lengths", (1.0,)), ("theta_max", 1.0)]:
        with pytest.raises(dataclasses.FrozenInstanceError):
            setattr(robot, name, value)
    with pytest.raises(dataclasses.FrozenInstanceError):
        robot.new_attribute = 1
    # A mutable argument is copied, so changing it later cannot change the robot.
    lengths = [40.0, 50.0, 60.0]
    robot = Robot(segment_lengths=lengths)
    lengths[0] = 1.0
    assert robot.segment_lengths == (40.0, 50.0, 60.0)
    assert isinstance(robot.segment_lengths, tuple)


NAN, INF = float("nan"), float("inf")

INVALID = [
    (dict(segment_lengths=(50.0, 0.0, 50.0)), r"segment_lengths"),
    (dict(segment_lengths=(50.0, -1.0, 50.0)), r"segment_lengths"),
    (dict(segment_lengths=()), r"segment_lengths"),
    (dict(segment_lengths=[]), r"segment_lengths"),
    (dict(segment_lengths=(50.0, NAN, 50.0)), r"segment_lengths"),
    (dict(segment_lengths=(INF, 50.0, 50.0)), r"segment_lengths"),
    # lengths whose squares overflow gave inf/NaN tips and "ok" runs with inf errors
    (dict(segment_lengths=(1e300, 1e300, 1e300)), r"segment_lengths must all be in \(0, 1e\+06\]"),
    (dict(segment_lengths=(1e308, 1e308, 1e308)), r"segment_lengths"),
    (dict(segment_lengths=(50.0, 2e6, 50.0)), r"segment_lengths"),
    (dict(disc_radius=1e300, d=1.0), r"disc_radius"),
    (dict(d=5.0), r"^d\b"),
    (dict(d=6.0), r"^d\b"),
    (dict(d=0.0), r"^d\b"),
    (dict(d=-1.0), r"^d\b"),
    (dict(d=NAN), r"^d\b"),
    (dict(d=INF), r"^d\b"),
    (dict(disc_radius=NAN), r"disc_radius"),
    (dict(disc_radius=INF), r"disc_radius"),
    (dict(disc_radius=0.0), r"disc_radius"),
    (dict(hole_angles=((0.0, 1.0, 1.0), (2.0, 3.0, 4.0), (5.0, 6.0, 0.5))), r"hole[ _]angles"),
    (dict(hole_angles=((0.0, 1.0, 2.0), (TWO_PI, 3.0, 4.0), (5.0, 6.0, 0.5))), r"hole[ _]angles"),
    (dict(hole_angles=((0.0, 1.0, NAN), (2.0, 3.0, 4.0), (5.0, 6.0, 0.5))), r"hole_angles"),
    (dict(hole_angles=((0.0, 1.0, INF), (2.0, 3.0, 4.0), (5.0, 6.0, 0.5))), r"hole_angles"),
    (dict(hole_angles=((0.0, 1.0, 2.0), (3.0, 4.0, 5.0))), r"hole_angles"),
    (dict(segment_offset=2.0 * math.pi / 3.0), r"hole"),
    (dict(segment_offset=TWO_PI), r"hole"),
    (dict(segment_offset=0.0), r"hole"),
    (dict(segment_offset=NAN), r"segment_offset"),
    (dict(segment_offset=INF), r"segment_offset"),
    (dict(theta_max=0.0), r"theta_max"),
    (dict(theta_max=-1.0), r"theta_max"),
    (dict(theta_max=math.pi + 1e-9), r"theta_max"),
    (dict(theta_max=4.0), r"theta_max"),
    (dict(theta_max=NAN), r"theta_max"),
    (dict(theta_max=INF), r"theta_max"),
    (dict(tendons_per_segment=2), r"tendons_per_segment"),
    (dict(tendons_per_segment=0), r"tendons_per_segment"),
    (dict(tendons_per_segment=NAN), r"tendons_per_segment"),
    (dict(tendons_per_segment=INF), r"tendons_per_segment"),
]


@pytest.mark.parametrize(("kwargs", "pattern"), INVALID, ids=[repr(k) for k, _ in INVALID])
def test_invalid_parameters_raise_value_error_naming_them(kwargs, pattern):
    with pytest.raises(ValueError, match=pattern):
        Robot(**kwargs)


def test_shared_holes_let_segments_repeat_one_hole_pattern():
    """The public reference's two-segment robot: holes at 90, -30, 210 degrees twice."""
    holes = [[math.radians(a) for a in (90.0, -30.0, 210.0)]] * 2
    with pytest.raises(ValueError, match=r"hole[ _]angles"):
        Robot(segment_lengths=(200.0, 200.0), d=10.0, disc_radius=12.5, hole_angles=holes)
    robot = Robot(
        segment_lengths=(200.0, 200.0),
        d=10.0,
        disc_radius=12.5,
        hole_angles=holes,
        shared_holes=True,
    )
    assert Robot.from_dict(robot.as_dict()) == robot
    assert robot.as_dict()["shared_holes"] is True and "shared_holes" not in Robot().as_dict()
    # the kinematics stay exact: lengths of a pose invert to the pose
    psi = np.array([0.4, 0.3, 0.7, -1.2])
    back = robot.config_from_tendons(robot.tendon_lengths(psi))
    assert np.allclose(robot.forward(back), robot.forward(psi), atol=1e-12)
    # a segment's own holes must still differ
    with pytest.raises(ValueError, match=r"within each segment"):
        Robot(segment_lengths=(50.0, 50.0), hole_angles=[[0.0, 0.0, 2.0]] * 2, shared_holes=True)
    with pytest.raises(ValueError, match=r"shared_holes"):
        Robot(shared_holes=1)


def test_coinciding_segment_offset_message_names_segment_offset():
    with pytest.raises(ValueError, match=r"segment_offset"):
        Robot(segment_offset=2.0 * math.pi / 3.0)


# Values that are not real numbers must be refused, naming the parameter,
# not converted ("4" -> 4.0, True -> 1 rad) or failing inside numpy.
NOT_NUMBERS = [
    (dict(d="4"), r"^d\b"),
    (dict(d="abc"), r"^d\b"),
    (dict(d=np.bool_(True)), r"^d\b"),
    (dict(disc_radius="5"), r"disc_radius"),
    (dict(theta_max=1j), r"theta_max"),
    (dict(segment_lengths=("50", "50", "50")), r"segment_lengths"),
    (dict(segment_lengths=(True, True)), r"segment_lengths"),
    (dict(segment_lengths=None), r"segment_lengths must be .*real"),
    (dict(segment_lengths=[[50.0], [50.0, 50.0]]), r"segment_lengths"),
    (dict(segment_offset=True), r"segment_offset"),
    (dict(segment_offset="0.3"), r"segment_offset"),
    (dict(segment_offset=np.array([0.1, 0.2])), r"segment_offset"),
    (dict(hole_angles=[[0.0, 1.0, 2.0], [3.0, 4.0], [5.0, 6.0, 0.5]]), r"hole_angles"),
    (dict(hole_angles=[["0", "1", "2"], ["3", "4", "5"], ["6", "0.5", "1.5"]]), r"hole_angles"),
]


@pytest.mark.parametrize(("kwargs", "pattern"), NOT_NUMBERS, ids=[repr(k) for k, _ in NOT_NUMBERS])
def test_non_numeric_parameters_raise_value_error_naming_them(kwargs, pattern):
    with pytest.raises(ValueError, match=pattern):
        Robot(**kwargs)


def test_numpy_scalars_are_accepted():
    robot = Robot(d=np.float32(4.0), theta_max=np.float64(math.pi), segment_offset=np.float64(0.3))
    assert robot.d == 4.0 and isinstance(robot.d, float)


@pytest.mark.parametrize(
    "robot",
    [
        Robot(),
        Robot(segment_lengths=(40.0, 70.0), d=3.0, disc_radius=4.0, segment_offset=0.3),
        make_robot("four_segments_four_tendons"),
        Robot(theta_max=2.0),
    ],
)
def test_as_dict_from_dict_round_trip_gives_an_equal_robot(robot):
    """A robot read back from its as_dict (e.g. a summary.json) is the same robot."""
    again = Robot.from_dict(json.loads(json.dumps(robot.as_dict())))
    assert again == robot
    assert hash(again) == hash(robot)
    np.testing.assert_array_equal(again.gamma, robot.gamma)
    # Robots whose geometry differs stay unequal.
    assert Robot(segment_offset=0.3) != Robot()
    assert Robot(d=3.0) != Robot()


PSI_METHODS = [
    "tip",
    "forward",
    "task_jacobian",
    "tip_and_jacobian",
    "tendon_lengths",
    "tendon_jacobian",
    "backbone",
]
BAD_PSI = [np.zeros(5), np.zeros(7), np.zeros((6, 1)), np.zeros((1, 6)), 0.0, [0.0] * 5, [0.0] * 7]


@pytest.mark.parametrize("method", PSI_METHODS)
@pytest.mark.parametrize("psi", BAD_PSI, ids=lambda p: f"shape{np.shape(p)}")
def test_wrong_psi_shape_raises(method, psi):
    with pytest.raises(ValueError, match=r"psi"):
        getattr(ROBOT, method)(psi)


@pytest.mark.parametrize("psi", BAD_PSI, ids=lambda p: f"shape{np.shape(p)}")
def test_segment_transform_wrong_psi_shape_raises(psi):
    with pytest.raises(ValueError, match=r"psi"):
        ROBOT.segment_transform(psi, 0)


# Lists that are not a flat list of numbers must fail like the arrays of the
# same shape do (the list fast path must not hand them to math unchecked).
BAD_PSI_LISTS = [[[0.0]] * 6, [[0.1, 0.2]] * 6, ["0.1"] * 6, [None] * 6, [0.1j] * 6]


@pytest.mark.parametrize("method", PSI_METHODS)
@pytest.mark.parametrize("psi", BAD_PSI_LISTS, ids=repr)
def test_bad_psi_list_raises_value_error_naming_psi(method, psi):
    with pytest.raises(ValueError, match=r"psi"):
        getattr(ROBOT, method)(psi)


@pytest.mark.parametrize("method", PSI_METHODS)
def test_psi_as_list_tuple_or_integer_array_gives_the_same_result(method):
    psi = [1, 0, 0, 2, 1, -1]
    ref = getattr(ROBOT, method)(np.array(psi, dtype=float))
    ref = ref if isinstance(ref, tuple) else (ref,)
    for variant in (psi, tuple(psi), np.array(psi), [float(x) for x in psi]):
        got = getattr(ROBOT, method)(variant)
        got = got if isinstance(got, tuple) else (got,)
        for a, b in zip(got, ref, strict=True):
            np.testing.assert_array_equal(a, b)


@pytest.mark.parametrize("q", [["50"] * 9, [50j] * 9])
def test_non_numeric_q_raises(q):
    with pytest.raises(ValueError, match=r"\bq\b"):
        ROBOT.config_from_tendons(q)


@pytest.mark.parametrize(
    "q", [np.zeros(8), np.zeros(10), np.zeros((9, 1)), np.zeros((3, 3)), [50.0] * 8, 1.0]
)
def test_wrong_q_shape_raises(q):
    with pytest.raises(ValueError, match=r"\bq\b"):
        ROBOT.config_from_tendons(q)


def test_bad_segment_index_and_sampling_raise():
    with pytest.raises(ValueError, match=r"\bk\b"):
        ROBOT.segment_transform(np.zeros(6), 3)
    with pytest.raises(ValueError, match=r"\bk\b"):
        ROBOT.segment_transform(np.zeros(6), -1)
    with pytest.raises(ValueError, match=r"points_per_segment"):
        ROBOT.backbone(np.zeros(6), 0)


@pytest.mark.parametrize("k", [1.0, True, "1", None])
def test_segment_index_must_be_an_integer(k):
    with pytest.raises(ValueError, match=r"\bk\b"):
        ROBOT.segment_transform(np.zeros(6), k)


@pytest.mark.parametrize("points", [2.5, 2.0, True, "3", None])
def test_points_per_segment_must_be_an_integer(points):
    with pytest.raises(ValueError, match=r"points_per_segment"):
        ROBOT.backbone(np.zeros(6), points)


def test_numpy_integer_indices_are_accepted():
    assert ROBOT.segment_transform(np.zeros(6), np.int64(1))[2, 3] == 50.0
    assert ROBOT.backbone(np.zeros(6), np.int32(2)).shape == (7, 3)


# --------------------------------------------------------------------------
# Property-based tests
# --------------------------------------------------------------------------
thetas = st.floats(-math.pi, math.pi, allow_nan=False)
phis = st.floats(-100.0, 100.0, allow_nan=False)
any_finite = st.floats(allow_nan=False, allow_infinity=False)


def _psi(theta_strategy, phi_strategy, n: int = 3):
    """Strategy for a configuration vector of n segments."""
    return st.lists(st.tuples(theta_strategy, phi_strategy), min_size=n, max_size=n).map(
        lambda pairs: np.array([x for pair in pairs for x in pair])
    )


@HYPOTHESIS
@given(_psi(thetas, phis))
def test_property_round_trip_pose(psi):
    # phi up to 100 rad: for far larger phi the tendon map's gamma - phi
    # rounding (~eps |phi|) alone moves the pose by more than 1e-9 mm.
    back = ROBOT.config_from_tendons(ROBOT.tendon_lengths(psi))
    _assert_same_pose(ROBOT, psi, back)


@HYPOTHESIS
@given(_psi(st.floats(-10.0, 10.0), st.floats(-1e9, 1e9)))
def test_property_common_mode_sum(psi):
    q = ROBOT.tendon_lengths(psi)
    # Forming gamma - phi in floats costs up to ulp(phi) of angle per tendon,
    # so the exact cancellation of the three cosines holds to
    # ~eps |theta| d |phi|; large phi is kept to exercise that bound.
    slack = np.cumsum(1e-15 * np.abs(psi[0::2]) * 4.0 * (np.abs(psi[1::2]) + TWO_PI))
    err = np.abs(q.reshape(3, 3).sum(axis=1) - [150.0, 300.0, 450.0])
    assert np.all(err <= 1e-11 + slack), (err, slack)


@HYPOTHESIS
@given(_psi(thetas, st.floats(-10.0, 10.0)))
def test_property_jacobians_match_finite_differences(psi):
    jac = ROBOT.task_jacobian(psi)
    assert jacobian_error(jac, fd_jacobian(ROBOT.tip, psi, 1e-6)) <= 1e-6
    jq = ROBOT.tendon_jacobian(psi)
    assert jacobian_error(jq, fd_jacobian(ROBOT.tendon_lengths, psi, 1e-6)) <= 1e-6


@HYPOTHESIS
@given(_psi(any_finite, any_finite))
def test_property_kinematics_finite_for_any_finite_psi(psi):
    assert np.all(np.isfinite(ROBOT.tip(psi)))
    assert np.all(np.isfinite(ROBOT.forward(psi)))
    assert np.all(np.isfinite(ROBOT.task_jacobian(psi)))
    # The rotation stays a rotation even for absurd angles.
    rot = ROBOT.forward(psi)[:3, :3]
    assert np.max(np.abs(rot.T @ rot - np.eye(3))) < 1e-12


@HYPOTHESIS
@given(_psi(st.floats(-1e100, 1e100), any_finite))
def test_property_tendon_maps_finite_for_any_finite_phi(psi):
    # theta is bounded only so that theta * d * n stays representable; the
    # true tendon length would overflow a float otherwise.
    q = ROBOT.tendon_lengths(psi)
    assert np.all(np.isfinite(q))
    assert np.all(np.isfinite(ROBOT.tendon_jacobian(psi)))
    assert np.all(np.isfinite(ROBOT.config_from_tendons(q)))


@pytest.mark.parametrize("bad", [float("nan"), float("inf"), -float("inf")])
@pytest.mark.parametrize("as_list", [True, False])
def test_non_finite_configurations_are_refused(bad, as_list):
    """NaN or inf in psi is an error naming psi, not a NaN tip or a math domain error."""
    psi = [0.1, 0.2, bad, 0.4, 0.5, 0.6]
    arg = psi if as_list else np.array(psi)
    for call in (ROBOT.tip, ROBOT.forward, ROBOT.task_jacobian, ROBOT.tendon_lengths):
        with pytest.raises(ValueError, match=r"psi must be finite"):
            call(arg)


def test_huge_finite_angles_take_the_full_check_and_stay_finite():
    assert np.all(np.isfinite(ROBOT.tip([1e308] * 6)))


@pytest.mark.parametrize("q", [[1e308] * 9, [float("nan")] + [50.0] * 8])
def test_tendon_lengths_that_cannot_give_a_configuration_are_refused(q):
    with pytest.raises(ValueError, match=r"\bq\b"):
        ROBOT.config_from_tendons(q)


# --------------------------------------------------------------------------
# The chain shared by the plant and the IK (Robot.tip_shared and Robot.chain_shared):
# the reference is the plain chain of the same robot, computed afresh.


def _bits(values) -> bytes:
    """The bytes of nested float tuples (tells -0.0 from 0.0, unlike ==)."""
    return np.array(values, dtype=float).tobytes()


def _chain_cases():
    rng = np.random.default_rng(11)
    cases = [[0.0] * 6, [-0.0, 0.3, 0.0, -0.0, 1e-4, -2.0], [2e-3, -1.0, 0.4, 3.1, 1.5, -0.2]]
    cases += [rng.uniform(-3.0, 3.0, 6).tolist() for _ in range(5)]
    return cases


def test_shared_chain_is_the_plain_chain_bit_for_bit_in_any_call_order():
    robot = Robot()
    cases = _chain_cases()
    rng = np.random.default_rng(12)
    # tip and Jacobian requests at the same, at other and at sign-of-zero psi
    for _ in range(60):
        p = list(cases[int(rng.integers(len(cases)))])
        if rng.random() < 0.5:
            tip = robot.tip_shared(p)
            assert _bits(tip) == _bits(robot.chain(list(p), False)[1])
        else:
            _, tip, cols = robot.chain_shared(p)
            ref = robot.chain(list(p), True)
            assert _bits(tip) == _bits(ref[1])
            assert _bits(cols) == _bits(ref[2])


def test_shared_chain_is_computed_once_per_psi_and_keyed_by_its_bits(monkeypatch):
    robot = Robot()
    calls = []
    plain = Robot.chain

    def counted(self, p, jacobian, rotation=True):
        calls.append((list(p), jacobian))
        return plain(self, p, jacobian, rotation)

    monkeypatch.setattr(Robot, "chain", counted)
    # the memo is process-wide: start from an empty one, whatever ran before
    monkeypatch.setattr(robot_module._MEMO, "entry", None)
    monkeypatch.setattr(robot_module._MEMO, "wanted", None)
    p = [0.5, 0.0, 0.3, 1.0, 0.2, -0.5]
    minus = [0.5, -0.0, 0.3, 1.0, 0.2, -0.5]  # == p, other bits
    for _ in range(3):
        robot.tip_shared(list(p))
        robot.chain_shared(list(p))
    # one warm-up step with two passes, then one pass (with the Jacobian) a step
    assert [j for _, j in calls] == [False, True, True, True]
    del calls[:]
    robot.tip_shared(list(p))
    robot.chain_shared(list(minus))
    assert len(calls) == 2 and math.copysign(1.0, calls[1][0][1]) == -1.0


def test_shared_chain_is_reused_only_for_the_same_segment_lengths():
    same = (Robot(), Robot(d=4.3, segment_offset=0.2))
    other = Robot(segment_lengths=(49.0, 51.0, 50.0))
    p = [0.7, 0.3, 0.5, -1.0, 0.2, 2.0]
    for plant, model in (same, (same[0], other)):
        for _ in range(3):
            tip = plant.tip_shared(list(p))
            cols = model.chain_shared(list(p))[2]
        assert _bits(tip) == _bits(plant.chain(p, False)[1])
        assert _bits(cols) == _bits(model.chain(p, True)[2])
    # and a differing model actually differs (the check above can fail)
    assert _bits(other.chain(p, True)[2]) != _bits(same[0].chain(p, True)[2])


def test_chain_without_rotation_has_the_same_tip_and_columns():
    robot = Robot(segment_lengths=(40.0, 60.0, 30.0, 20.0))
    rng = np.random.default_rng(13)
    for _ in range(5):
        p = rng.uniform(-2.0, 2.0, 8).tolist()
        full = robot.chain(p, True)
        bare = robot.chain(p, True, False)
        assert bare[0] is None
        assert _bits(bare[1]) == _bits(full[1]) and _bits(bare[2]) == _bits(full[2])
        assert _bits(robot.chain(p, False, False)[1]) == _bits(full[1])
        assert robot.chain(p, False)[2] == []
        assert np.allclose(robot.forward(p)[:3, :3], full[0], rtol=0, atol=1e-15)


def test_the_longest_robot_stays_finite():
    """At MAX_LENGTH_MM (1 km segments) the kinematics are still far from overflow."""
    from tdcr_sys.robot import MAX_LENGTH_MM

    robot = Robot(segment_lengths=(MAX_LENGTH_MM,) * 3)
    rng = np.random.default_rng(3)
    for psi in [np.zeros(6), *rng.uniform(-3, 3, (20, 6))]:
        psi[0::2] = np.abs(psi[0::2])
        assert np.all(np.isfinite(robot.tip(psi)))
        assert np.all(np.isfinite(robot.task_jacobian(psi)))
        assert np.all(np.isfinite(robot.tendon_lengths(psi)))
