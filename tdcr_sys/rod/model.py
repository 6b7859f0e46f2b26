"""Parameters of the Cosserat-rod model of a TDCR: robot geometry, backbone, tendons.

:class:`RodModel` adds to a :class:`tdcr_sys.robot.Robot` (segment lengths,
hole radius, hole angles: the geometry of the kinematic model, validated
there) what the mechanics needs: the backbone's material and radius, the
spacer discs, the masses, the tendons' axial stiffness and how their loads
reach the backbone.  docs/model_rod.md gives the equations and the reasons
for the defaults.

Units: mm, N, N*mm; Young's modulus in GPa (as material tables give it),
density in kg/m^3, disc mass in g.  Derived stiffnesses are in N and
N*mm^2 (i.e. the modulus in N/mm^2 = MPa).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from tdcr_sys.errors import ParameterError
from tdcr_sys.robot import Robot
from tdcr_sys.validation import check_choice, check_integer, check_number

__all__ = [
    "RodModel",
    "TENDON_MODELS",
    "JOINTS",
    "DEFAULT_YOUNGS_MODULUS_GPA",
    "DEFAULT_POISSON",
    "DEFAULT_BACKBONE_RADIUS_MM",
    "DEFAULT_DISCS_PER_SEGMENT",
    "DEFAULT_DENSITY",
]

TENDON_MODELS = ("continuous", "discrete")
JOINTS = ("rucker-webster", "consistent")
# The defaults for the paper's robot (docs/model_rod.md, "Defaults"): a
# superelastic nitinol backbone of 1 mm diameter (nitinol's modulus as the
# public reference model uses it) and a spacer disc every 5 mm.
DEFAULT_YOUNGS_MODULUS_GPA = 54.0
DEFAULT_POISSON = 0.3
DEFAULT_BACKBONE_RADIUS_MM = 0.5
DEFAULT_DISCS_PER_SEGMENT = 10
DEFAULT_DENSITY = 6450.0  # nitinol, kg/m^3
_KG_PER_M3_TO_KG_PER_MM3 = 1e-9
_GPA_TO_N_PER_MM2 = 1e3


@dataclass(frozen=True)
class RodModel:
    """A tendon-driven continuum robot as a Cosserat rod with tendons.

    Immutable and validated on construction: a non-positive modulus or
    radius, a Poisson ratio outside (-1, 0.5] or a backbone thicker than
    the hole circle raise :class:`tdcr_sys.errors.ParameterError`.

    Parameters
    ----------
    robot : Robot, optional
        Geometry: segment lengths, hole radius ``d``, hole angles, tendons
        per segment (the tendon order of ``q``).  Default ``Robot()``.
    youngs_modulus : float, optional
        Young's modulus ``E`` of the backbone, GPa (> 0).  Default 54.
    poisson : float, optional
        Poisson's ratio ``nu``, in (-1, 0.5]; shear modulus
        ``G = E / (2 (1 + nu))``.  Default 0.3.
    backbone_radius : float, optional
        Radius of the solid round backbone, mm, in (0, d).  Default 0.5.
    discs_per_segment : int, optional
        Spacer discs per segment (>= 1), evenly spaced, the last at the
        segment's end; the base disc comes on top.  Default 10.
    backbone_density : float, optional
        Density of the backbone, kg/m^3 (>= 0), for gravity.  Default 6450.
    disc_mass : float, optional
        Mass of one spacer disc, g (>= 0), for gravity; spread evenly over
        its segment.  Default 0 (massless discs).
    tendon_stiffness : float, optional
        Axial stiffness ``E_t A_t`` of a tendon, N (> 0); a tendon of free
        length ``l`` under tension ``T`` stretches by ``T l / (E_t A_t)``.
        Default ``inf`` (inextensible).
    tendon_model : str, optional
        ``"continuous"`` (default): the tendon path follows the backbone and
        its load is spread along ``s`` (Rucker and Webster); ``"discrete"``:
        straight tendon pieces between the discs, forces at the discs.
    joints : str, optional
        Where tendons end at a segment's last disc (continuous model):
        ``"rucker-webster"`` (default, as published and in the public
        reference code): the backbone takes the pull of the ending tendons;
        ``"consistent"``: it also takes the kink of the tendons that run on
        (their direction changes with the strain jump there), so that the
        robot as a whole is in equilibrium exactly.
    """

    robot: Robot = field(default_factory=Robot)
    youngs_modulus: float = DEFAULT_YOUNGS_MODULUS_GPA
    poisson: float = DEFAULT_POISSON
    backbone_radius: float = DEFAULT_BACKBONE_RADIUS_MM
    discs_per_segment: int = DEFAULT_DISCS_PER_SEGMENT
    backbone_density: float = DEFAULT_DENSITY
    disc_mass: float = 0.0
    tendon_stiffness: float = math.inf
    tendon_model: str = "continuous"
    joints: str = "rucker-webster"

    def __post_init__(self):
        if not isinstance(self.robot, Robot):
            raise ParameterError(
                f"robot must be a tdcr_sys.Robot, got {type(self.robot).__name__}",
                name="robot",
                value=self.robot,
            )
        d = self.robot.d
        checks = (
            ("youngs_modulus", 0.0, None, True, "GPa"),
            ("backbone_radius", 0.0, d, True, "mm"),
            ("backbone_density", 0.0, None, False, "kg/m^3"),
            ("disc_mass", 0.0, None, False, "g"),
        )
        for name, lo, hi, lo_open, unit in checks:
            val = check_number(
                name, getattr(self, name), lo, hi, lo_open=lo_open, hi_open=True, unit=unit
            )
            object.__setattr__(self, name, val)
        nu = check_number("poisson", self.poisson, -1.0, 0.5, lo_open=True)
        object.__setattr__(self, "poisson", nu)
        discs = check_integer("discs_per_segment", self.discs_per_segment, 1, 10_000)
        object.__setattr__(self, "discs_per_segment", discs)
        stiff = self.tendon_stiffness
        if not (isinstance(stiff, float) and stiff == math.inf):
            stiff = check_number("tendon_stiffness", stiff, 0.0, lo_open=True, unit="N")
        object.__setattr__(self, "tendon_stiffness", float(stiff))
        check_choice("tendon_model", self.tendon_model, TENDON_MODELS)
        check_choice("joints", self.joints, JOINTS)

    # ------------------------------------------------------------ geometry
    @property
    def n_segments(self) -> int:
        """Number of segments ``n``."""
        return self.robot.n_segments

    @property
    def n_tendons(self) -> int:
        """Number of tendons ``n m`` (the tendon order of ``q``)."""
        return self.robot.n_tendons

    @property
    def segment_lengths(self) -> np.ndarray:
        """Arc length of each segment, mm, shape (n,)."""
        return np.array(self.robot.segment_lengths)

    @property
    def total_length(self) -> float:
        """Backbone length, mm."""
        return self.robot.total_length

    def tendon_segments(self) -> np.ndarray:
        """Segment (0-based) at whose last disc each tendon ends, shape (n m,)."""
        return np.repeat(np.arange(self.n_segments), self.robot.tendons_per_segment)

    def holes(self) -> np.ndarray:
        """Tendon positions ``d (cos gamma, sin gamma, 0)`` in the disc frame, mm, (n m, 3)."""
        g = self.robot.gamma.ravel()
        d = self.robot.d
        return np.stack([d * np.cos(g), d * np.sin(g), np.zeros_like(g)], axis=1)

    def straight_lengths(self) -> np.ndarray:
        """Tendon lengths of the straight, unloaded robot, mm, shape (n m,).

        A tendon of segment k runs over segments 1..k: ``sum_{i<=k} S_i``.
        Displacements are measured from these: ``displacement = L_straight - q``.
        """
        return np.cumsum(self.segment_lengths)[self.tendon_segments()]

    def disc_arc_lengths(self) -> np.ndarray:
        """Arc length of every disc from the base, mm: the base disc first, then each segment's."""
        out = [0.0]
        start = 0.0
        for length in self.robot.segment_lengths:
            out += [
                start + length * (j + 1) / self.discs_per_segment
                for j in range(self.discs_per_segment)
            ]
            start += length
        return np.array(out)

    # ------------------------------------------------------------ material
    @property
    def shear_modulus(self) -> float:
        """Shear modulus ``G = E / (2 (1 + nu))``, N/mm^2."""
        return self.youngs_modulus * _GPA_TO_N_PER_MM2 / (2.0 * (1.0 + self.poisson))

    def stiffness(self) -> tuple[np.ndarray, np.ndarray]:
        """``K_se = diag(GA, GA, EA)`` (N) and ``K_bt = diag(EI, EI, GJ)`` (N*mm^2), ``J = 2 I``."""
        e = self.youngs_modulus * _GPA_TO_N_PER_MM2
        g = self.shear_modulus
        r = self.backbone_radius
        area = math.pi * r * r
        inertia = 0.25 * math.pi * r**4
        kse = np.array([g * area, g * area, e * area])
        kbt = np.array([e * inertia, e * inertia, 2.0 * g * inertia])
        return kse, kbt

    @property
    def bending_stiffness(self) -> float:
        """``EI``, N*mm^2."""
        return float(self.stiffness()[1][0])

    def mass_per_length(self) -> np.ndarray:
        """Mass per length of each segment, backbone plus its discs spread out, kg/mm, (n,)."""
        area = math.pi * self.backbone_radius**2
        rod = self.backbone_density * _KG_PER_M3_TO_KG_PER_MM3 * area
        discs = self.discs_per_segment * self.disc_mass * 1e-3 / self.segment_lengths
        return rod + discs

    def as_dict(self) -> dict:
        """The model's parameters as JSON types (the robot as ``Robot.as_dict``)."""
        return {
            "robot": self.robot.as_dict(),
            "youngs_modulus_GPa": self.youngs_modulus,
            "poisson": self.poisson,
            "backbone_radius_mm": self.backbone_radius,
            "discs_per_segment": self.discs_per_segment,
            "backbone_density_kg_m3": self.backbone_density,
            "disc_mass_g": self.disc_mass,
            "tendon_stiffness_N": None
            if math.isinf(self.tendon_stiffness)
            else self.tendon_stiffness,
            "tendon_model": self.tendon_model,
            "joints": self.joints,
        }
