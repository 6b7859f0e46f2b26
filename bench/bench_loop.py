"""Wall time of the 30 s circle experiment through the interconnected model.

Prints, all measured in this run: the signal-flow evaluator on the
python-control interconnect (fixed 1 ms step), the adaptive continuous
run, python-control's own ``input_output_response`` on the same system
(a shorter run, scaled), and a plain fused loop of the same maths with no
python-control machinery (the reference the ratios are taken against).
Figures only; nothing is asserted.
"""

from __future__ import annotations

import time

import numpy as np

from tdcr_sys import Robot, simulate
from tdcr_sys.blocks import disturbance_vector, pseudo_inverse_apply
from tdcr_sys.robot import wrap_scalar
from tdcr_sys.scenarios import Circle


def fused_circle(steps: int, dt: float = 1e-3) -> float:
    """The same control law as the blocks, as one plain Python loop; returns wall time, s."""
    robot = Robot()
    traj = Circle()
    lo, hi = (a.tolist() for a in robot.tendon_limits())
    q = robot.tendon_lengths(robot.home()).tolist()
    params = {"dist_amplitude": None}
    start = time.perf_counter()
    for i in range(steps + 1):
        t = i * dt
        psi = robot.config_from_tendons_list(q)
        p = robot.chain(psi, False)[1]
        pd, vd = traj.position(t), traj.velocity(t)
        e = [pd[k] - p[k] for k in range(3)]
        v = [vd[k] + 30.0 * e[k] for k in range(3)]
        z = [0.0] * 6
        for k in range(0, 6, 2):
            z[k] = -psi[k]
            z[k + 1] = wrap_scalar(-psi[k + 1])
        cols = robot.chain(psi, True)[2]
        jac = ([c[0] for c in cols], [c[1] for c in cols], [c[2] for c in cols])
        w = [v[r] - sum(a * b for a, b in zip(jac[r], z)) for r in range(3)]
        psi_dot = [a + b for a, b in zip(pseudo_inverse_apply(jac, w), z)]
        cmd = robot.tendon_rates(psi, psi_dot)
        delta = disturbance_vector(robot, params, t)
        for k in range(9):
            rw = min(5.0, max(-5.0, cmd[k] + delta[k]))
            qd = rw - delta[k]
            if (q[k] >= hi[k] and qd > 0) or (q[k] <= lo[k] and qd < 0):
                qd = 0.0
            q[k] += dt * qd
    return time.perf_counter() - start


def main() -> None:
    """Run the benchmark and print the figures."""
    steps = 30000
    fused = min(fused_circle(steps) for _ in range(2))
    fixed = [simulate("circle", "none") for _ in range(3)]
    t_fixed = float(np.median([r.metrics["wall_time_s"] for r in fixed]))
    adaptive = simulate("circle", "none", solver="adaptive")
    t_adapt = adaptive.metrics["wall_time_s"]
    short = 1.0
    ref = simulate("circle", "none", duration=short, engine="control")
    t_ct = ref.metrics["wall_time_s"] * (30.0 / short)
    print(f"30 s circle, {steps} steps of 1 ms")
    print(
        f"  fused plain loop (reference)      {fused:7.2f} s  {steps / fused:8.0f} steps/s  1.00x"
    )
    print(
        f"  interconnect, LoopEvaluator       {t_fixed:7.2f} s  {steps / t_fixed:8.0f} steps/s"
        f"  {t_fixed / fused:.2f}x   target <= 3 s: {'met' if t_fixed <= 3.0 else 'NOT met'}"
    )
    print(
        f"  interconnect, adaptive LSODA      {t_adapt:7.2f} s  "
        f"{steps / t_adapt:8.0f} out-pts/s  {t_adapt / fused:.2f}x"
    )
    print(
        f"  interconnect, ct.input_output_response (1 s run x 30) {t_ct:7.2f} s"
        f"  {t_ct / fused:.2f}x"
    )
    gap = np.abs(fixed[0].outputs["p"][:, -1] - adaptive.outputs["p"][:, -1]).max()
    print(f"  fixed vs adaptive tip at t = 30 s: {gap:.2e} mm")


if __name__ == "__main__":
    main()
