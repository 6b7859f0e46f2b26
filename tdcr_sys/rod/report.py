"""The text of a rod statics result, as ``tdcr-sys statics`` prints it."""

from __future__ import annotations

__all__ = ["statics_text"]


def _vec(v, fmt="{:10.4f}") -> str:
    return " ".join(fmt.format(float(x)) for x in v)


def statics_text(result) -> str:
    """Tip position and frame, tensions and displacements per tendon, convergence.

    Parameters
    ----------
    result : tdcr_sys.rod.StaticsResult
        The solution to describe.

    Returns
    -------
    str
    """
    m = result.model
    per = m.robot.tendons_per_segment
    given = "tensions" if result.mode == "tension" else "displacements"
    lines = [
        f"Cosserat rod statics ({m.tendon_model} tendon model), {given} given",
        f"  backbone: E {m.youngs_modulus:g} GPa, nu {m.poisson:g}, radius "
        f"{m.backbone_radius:g} mm; {m.n_segments} segments of "
        f"{', '.join(f'{s:g}' for s in m.robot.segment_lengths)} mm, hole radius {m.robot.d:g} mm",
        f"  tip load: force [{_vec(result.tip_force_N, '{:g}')}] N, moment "
        f"[{_vec(result.tip_moment_Nmm, '{:g}')}] N*mm; "
        f"gravity [{_vec(result.gravity_m_s2, '{:g}')}] m/s^2",
        f"tip position [mm]: {_vec(result.tip_mm)}",
        "tip frame (columns: disc axes in the base frame):",
    ]
    lines += [f"  {_vec(row, '{:10.6f}')}" for row in result.tip_rotation]
    lines.append(
        f"constant-curvature tip of the same tendon lengths [mm]: {_vec(result.cc['tip_mm'])} "
        f"({result.cc['tip_distance_mm']:.4g} mm away)"
    )
    lines.append("tendon  segment  tension [N]  displacement [mm]  path length [mm]")
    for i, (t, d, length) in enumerate(
        zip(result.tensions_N, result.displacements_mm, result.path_lengths_mm)
    ):
        slack = "  slack" if result.slack[i] else ""
        lines.append(f"{i + 1:6d}  {i // per + 1:7d}  {t:11.5f}  {d:17.6f}  {length:16.6f}{slack}")
    force, moment = result.base_reaction
    lines.append(
        f"base reaction on the backbone: force [{_vec(force)}] N, moment [{_vec(moment)}] N*mm"
    )
    state = "converged" if result.converged else "NOT converged"
    lines.append(
        f"{state}: {result.iterations} Newton steps, largest scaled residual {result.residual:.3g}"
    )
    return "\n".join(lines) + "\n"
