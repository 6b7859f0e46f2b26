"""Micro-benchmark of the kinematics in ``tdcr_sys.robot``.

Times the per-call cost (microseconds, median of several ``timeit``
repeats) of the maps a control step needs, at one random configuration of
the paper's robot, and of a plain numpy-array implementation of the tip and
task Jacobian as a baseline.  One control step (tip and Jacobian, tendon
Jacobian, inverse tendon map) has a budget of 40 us so that the 30 001
steps of the circle run stay well inside the simulation's time target.

Run as ``python bench/bench_kinematics.py [--repeat R] [--seed S]``.  It
prints figures only.
"""

from __future__ import annotations

import argparse
import math
import platform
import statistics
import timeit

import numpy as np

from tdcr_sys import Robot

TARGET_US = 40.0


def numpy_bending(t: float) -> tuple[float, float, float, float, float]:
    """``(1-cos t)/t``, ``sin t / t``, their derivatives and ``1 - cos t``.

    Same series switch as the module, so the baseline does the same
    arithmetic and only the data layout differs.

    Parameters
    ----------
    t : float
        Bending angle, rad.

    Returns
    -------
    tuple of float
    """
    if abs(t) < 1e-2:
        t2 = t * t
        f1 = t * (0.5 - t2 * (1.0 / 24.0 - t2 * (1.0 / 720.0 - t2 / 40320.0)))
        f2 = 1.0 - t2 * (1.0 / 6.0 - t2 * (1.0 / 120.0 - t2 / 5040.0))
        df1 = 0.5 - t2 * (0.125 - t2 * (1.0 / 144.0 - t2 / 5760.0))
        df2 = -t * (1.0 / 3.0 - t2 * (1.0 / 30.0 - t2 / 840.0))
        return f1, f2, df1, df2, t * f1
    vc = 2.0 * np.sin(0.5 * t) ** 2
    s = np.sin(t)
    f1 = vc / t
    f2 = s / t
    return f1, f2, (s - f1) / t, (np.cos(t) - f2) / t, vc


def numpy_tip_and_jacobian(psi: np.ndarray, lengths) -> tuple[np.ndarray, np.ndarray]:
    """Tip position and task Jacobian built from small numpy arrays (baseline).

    Parameters
    ----------
    psi : ndarray, shape (2n,)
        Configuration, rad.
    lengths : sequence of float
        Segment arc lengths, mm.

    Returns
    -------
    tip : ndarray, shape (3,)
    jac : ndarray, shape (3, 2n)
    """
    n = len(lengths)
    segs = []
    for k in range(n):
        theta, phi, length = psi[2 * k], psi[2 * k + 1], lengths[k]
        f1, f2, df1, df2, vc = numpy_bending(theta)
        cp, sp = np.cos(phi), np.sin(phi)
        st, ct = np.sin(theta), np.cos(theta)
        # eqs. 2-3, with 1 - cos written as vc to keep tiny-theta digits.
        rot = np.array(
            [
                [1.0 - cp * cp * vc, -sp * cp * vc, cp * st],
                [-sp * cp * vc, 1.0 - sp * sp * vc, sp * st],
                [-cp * st, -sp * st, ct],
            ]
        )
        pos = length * np.array([cp * f1, sp * f1, f2])
        d_rot_t = np.array(
            [
                [-cp * cp * st, -sp * cp * st, cp * ct],
                [-sp * cp * st, -sp * sp * st, sp * ct],
                [-cp * ct, -sp * ct, -st],
            ]
        )
        d_pos_t = length * np.array([cp * df1, sp * df1, df2])
        c2 = (cp * cp - sp * sp) * vc
        d_rot_p = np.array(
            [
                [2.0 * sp * cp * vc, -c2, -sp * st],
                [-c2, -2.0 * sp * cp * vc, cp * st],
                [sp * st, -cp * st, 0.0],
            ]
        )
        d_pos_p = length * f1 * np.array([-sp, cp, 0.0])
        segs.append((rot, pos, d_rot_t, d_pos_t, d_rot_p, d_pos_p))
    r = np.zeros(3)
    r_after = [None] * n
    for k in range(n - 1, -1, -1):
        r_after[k] = r
        r = segs[k][1] + segs[k][0] @ r
    jac = np.empty((3, 2 * n))
    rot = np.eye(3)
    for k, (seg_rot, _, d_rot_t, d_pos_t, d_rot_p, d_pos_p) in enumerate(segs):
        jac[:, 2 * k] = rot @ (d_pos_t + d_rot_t @ r_after[k])
        jac[:, 2 * k + 1] = rot @ (d_pos_p + d_rot_p @ r_after[k])
        rot = rot @ seg_rot
    return r, jac


def per_call_us(fun, repeat: int) -> float:
    """Median wall time of one call of ``fun``, microseconds.

    Parameters
    ----------
    fun : callable
        Called without arguments.
    repeat : int
        Number of timing repeats; each runs enough calls for ~0.2 s.

    Returns
    -------
    float
    """
    timer = timeit.Timer(fun)
    number, _ = timer.autorange()
    times = timer.repeat(repeat=repeat, number=number)
    return statistics.median(times) / number * 1e6


def main(argv=None) -> None:
    """Run the benchmark and print the figures."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=7, help="timing repeats (median)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the configuration")
    args = parser.parse_args(argv)

    robot = Robot()
    rng = np.random.default_rng(args.seed)
    psi = np.empty(robot.n_config)
    psi[0::2] = rng.uniform(0.1, 0.5 * math.pi, robot.n_segments)
    psi[1::2] = rng.uniform(-math.pi, math.pi, robot.n_segments)
    q = robot.tendon_lengths(psi)

    def control_step():
        robot.tip_and_jacobian(psi)
        robot.tendon_jacobian(psi)
        robot.config_from_tendons(q)

    cases = [
        ("tip", lambda: robot.tip(psi)),
        ("task_jacobian", lambda: robot.task_jacobian(psi)),
        ("tip_and_jacobian", lambda: robot.tip_and_jacobian(psi)),
        ("tendon_lengths", lambda: robot.tendon_lengths(psi)),
        ("tendon_jacobian", lambda: robot.tendon_jacobian(psi)),
        ("config_from_tendons", lambda: robot.config_from_tendons(q)),
        ("control step", control_step),
    ]

    print(f"python {platform.python_version()}, numpy {np.__version__}, {platform.machine()}")
    print(f"psi = {np.array2string(psi, precision=4)}")
    print(f"median of {args.repeat} repeats, microseconds per call")
    results = {}
    for name, fun in cases:
        results[name] = per_call_us(fun, args.repeat)
        print(f"  {name:<22s} {results[name]:8.2f} us")

    baseline = per_call_us(lambda: numpy_tip_and_jacobian(psi, robot.segment_lengths), args.repeat)
    tip_np, jac_np = numpy_tip_and_jacobian(psi, robot.segment_lengths)
    tip_mod, jac_mod = robot.tip_and_jacobian(psi)
    print(f"  {'numpy baseline tip+J':<22s} {baseline:8.2f} us")
    print(
        f"numpy baseline / tip_and_jacobian = {baseline / results['tip_and_jacobian']:.2f}x "
        f"(baseline agrees to {np.max(np.abs(tip_np - tip_mod)):.1e} mm, "
        f"{np.max(np.abs(jac_np - jac_mod)):.1e} mm/rad)"
    )
    step = results["control step"]
    verdict = "meets" if step <= TARGET_US else "misses"
    print(f"control step {step:.2f} us {verdict} the target of <= {TARGET_US:.0f} us")


if __name__ == "__main__":
    main()
