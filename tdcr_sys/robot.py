"""Constant-curvature kinematics of an n-segment tendon-driven continuum robot.

This module is the single source of truth for every kinematic equation of
the model (docs/model.md): forward kinematics (eqs. 1-5), the task Jacobian (eq. 7),
the tendon map and its Jacobian (eq. 10, with the corrected
``cos(gamma - phi)``), the tendon length limits (eq. 16) and the exact
inverse map tendon lengths -> configuration.  The blocks, the analysis and
the FMU's reference tests all call into it.

Conventions
-----------
Units are mm and rad.  The configuration is
``psi = [theta_1, phi_1, ..., theta_n, phi_n]`` and the tendon vector is
``q[m*k + j]`` = tendon ``j`` of segment ``k`` (0-based).  A tendon of
segment ``k`` runs through segments ``0..k``.

Every map is exact and smooth at and near ``theta = 0``: the 0/0 terms
``(1 - cos t)/t`` and ``sin t / t`` and their derivatives use series below
``|t| < 1e-2`` and ``1 - cos t = 2 sin^2(t/2)`` above it, so no digits are
lost for tiny ``theta``.

The per-call maths is written with plain Python floats: for 3-vectors and
3x3 matrices this is several times faster than small numpy arrays (see
``bench/bench_kinematics.py``).
"""

from __future__ import annotations

import math
import struct
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from tdcr_sys.errors import ParameterError
from tdcr_sys.segment import EYE3, bending_functions, matmul3, matvec3, segment_transform
from tdcr_sys.validation import check_array, check_bool, check_integer, check_names, check_number

__all__ = [
    "Robot",
    "ROBOT_FIELDS",
    "wrap_angle",
    "wrap_scalar",
    "bending_functions",
    "beyond_reach",
    "MAX_LENGTH_MM",
]


# Longest segment and largest disc, mm (1 km): the kinematics square lengths
# and sum them (norms, J J^T), so lengths near the float range give inf and
# NaN tips; this bound leaves 250 orders of magnitude to spare.
MAX_LENGTH_MM = 1e6

# The constructor arguments of Robot, for callers that take them as keywords.
ROBOT_FIELDS = (
    "segment_lengths",
    "d",
    "disc_radius",
    "tendons_per_segment",
    "segment_offset",
    "hole_angles",
    "theta_max",
    "shared_holes",
)


def wrap_angle(a):
    """Wrap angles (rad) to the interval (-pi, pi].

    Parameters
    ----------
    a : float or array_like
        Angle(s) in rad.

    Returns
    -------
    float or ndarray
        The same angle(s) in (-pi, pi].
    """
    w = np.pi - np.mod(np.pi - np.asarray(a, dtype=float), 2.0 * np.pi)
    # Just above pi, pi - a is a tiny negative whose mod rounds up to 2 pi,
    # which gives -pi: outside the interval; its equal there is pi.
    w = np.where(w <= -np.pi, w + 2.0 * np.pi, w)
    return float(w) if np.ndim(w) == 0 else w


def wrap_scalar(a: float) -> float:
    """Wrap one angle to (-pi, pi]; the float fast path of :func:`wrap_angle`.

    Parameters
    ----------
    a : float
        Angle, rad.
    """
    r = math.remainder(a, 2.0 * math.pi)
    return math.pi if r == -math.pi else r


def beyond_reach(point, reach: float):
    """How far a point lies from the base, if it is beyond ``reach``; else ``None``.

    The tolerance is relative (``reach * (1 + 1e-12)``), so a point exactly on
    the workspace boundary counts as reachable.  The distance is
    :func:`math.hypot`'s, which does not overflow; only for a point whose
    distance exceeds the float range is it the largest coordinate, a lower
    bound (``exact`` False).

    Parameters
    ----------
    point : ndarray, shape (3,)
        Finite tip position, mm.
    reach : float
        Largest tip distance from the base, mm.

    Returns
    -------
    (float, bool) or None
        ``(distance, exact)``, mm: the distance, or a lower bound of it when
        ``exact`` is False (then the distance is at least that).
    """
    limit = reach * (1.0 + 1e-12)
    dist = math.hypot(*(float(x) for x in point))  # scaled: no overflow below the float range
    if math.isinf(dist):
        return float(np.max(np.abs(point))), False
    return (dist, True) if dist > limit else None


class _ChainMemo:
    """The last chain evaluated by the blocks' hot paths, shared by all robots.

    The chain (tip and task Jacobian, :meth:`Robot.chain`) is a function
    of the segment lengths and psi only, and the loop asks for it twice per
    step at the same psi: the plant for its tip, the IK for its Jacobian
    (the same operations with the Jacobian's added).  ``entry`` is
    ``(segment_lengths, psi bytes, chain, with_jacobian)``, set as one
    tuple (a reader sees a whole entry); ``wanted`` holds the segment
    lengths for which a tip pass computes the Jacobian too, because the
    last Jacobian request came at the psi of the tip pass before it.  Only
    a bitwise equal psi and equal segment lengths reuse a result, so it is
    never stale and never another robot's.
    """

    __slots__ = ("entry", "wanted")

    def __init__(self):
        self.entry = None
        self.wanted = None


_MEMO = _ChainMemo()
_PACKERS: dict = {}


def _psi_key(p) -> bytes:
    """The bytes of the floats of ``p`` (distinguishes -0.0 from 0.0, unlike ==)."""
    pack = _PACKERS.get(len(p))
    if pack is None:
        pack = _PACKERS[len(p)] = struct.Struct(f"{len(p)}d").pack
    return pack(*p)


@dataclass(frozen=True)
class Robot:
    """Parameters and kinematics of an n-segment tendon-driven continuum robot.

    ``Robot()`` is the paper's robot (docs/model.md, "Robot and parameters").
    The object is immutable and validated on construction; invalid values
    raise :class:`tdcr_sys.errors.ParameterError` (a ``ValueError``) naming
    the value and what is allowed.

    Parameters
    ----------
    segment_lengths : sequence of float, optional
        Arc length ``S_k`` of each segment, mm (> 0).  Its length sets the
        number of segments ``n``.  Default ``(50, 50, 50)``.
    d : float, optional
        Radius of the tendon hole circle on the spacer discs, mm; must be
        in (0, disc_radius).  Default 4.
    disc_radius : float, optional
        Outer radius of the spacer discs, mm (> 0).  Default 5.
    tendons_per_segment : int, optional
        Tendons per segment ``m`` (>= 3).  Default 3.
    segment_offset : float, optional
        Angle between the hole pattern of consecutive segments, rad.
        Default ``2*pi/(n*m)`` (spreads all holes evenly; the paper gives no offset).
    hole_angles : array_like, optional
        Explicit ``(n, m)`` hole angles ``gamma_kj``, rad, overriding
        ``segment_offset``.  All ``n*m`` angles must be distinct modulo
        ``2*pi``.
    theta_max : float, optional
        Bending limit, rad, in (0, pi].  Default pi.
    shared_holes : bool, optional
        Let tendons of different segments sit at the same hole angle (each
        segment's own angles stay distinct), as in robots whose segments
        repeat one hole pattern.  Default False: all ``n*m`` angles distinct.
    """

    segment_lengths: tuple = (50.0, 50.0, 50.0)
    d: float = 4.0
    disc_radius: float = 5.0
    tendons_per_segment: int = 3
    # Equality compares the resolved hole angles (_gamma), not how they were
    # given, so that Robot.from_dict(robot.as_dict()) == robot.
    segment_offset: float | None = field(default=None, compare=False)
    hole_angles: tuple | None = field(default=None, compare=False)
    theta_max: float = math.pi
    shared_holes: bool = False
    _gamma: tuple = field(init=False, repr=False)
    _solve: tuple = field(init=False, repr=False, compare=False)
    _hole_cs: tuple = field(init=False, repr=False, compare=False)

    def __post_init__(self):
        lengths = check_array("segment_lengths", self.segment_lengths, what="arc lengths, mm")
        if lengths.ndim != 1 or lengths.size < 1:
            raise ParameterError(
                "segment_lengths must be a non-empty 1-D sequence of mm, "
                f"got {self.segment_lengths!r}",
                name="segment_lengths",
                value=self.segment_lengths,
            )
        if np.any(lengths <= 0) or np.any(lengths > MAX_LENGTH_MM):
            raise ParameterError(
                f"segment_lengths must all be in (0, {MAX_LENGTH_MM:g}] mm, "
                f"got {tuple(lengths.tolist())}",
                name="segment_lengths",
                value=self.segment_lengths,
                allowed=f"(0, {MAX_LENGTH_MM:g}] mm",
            )
        object.__setattr__(self, "segment_lengths", tuple(float(x) for x in lengths))
        disc = check_number(
            "disc_radius", self.disc_radius, 0.0, MAX_LENGTH_MM, lo_open=True, unit="mm"
        )
        d = check_number("d", self.d, 0.0, disc, lo_open=True, hi_open=True, unit="mm")
        theta_max = check_number("theta_max", self.theta_max, 0.0, math.pi, lo_open=True)
        for name, val in (("d", d), ("disc_radius", disc), ("theta_max", theta_max)):
            object.__setattr__(self, name, val)
        m = check_integer("tendons_per_segment", self.tendons_per_segment, 3)
        object.__setattr__(self, "tendons_per_segment", m)
        n = len(self.segment_lengths)
        if self.hole_angles is not None:
            gamma = check_array("hole_angles", self.hole_angles, (n, m), what="gamma_kj, rad")
        else:
            off = 2.0 * math.pi / (n * m) if self.segment_offset is None else self.segment_offset
            off = check_number("segment_offset", off, unit="rad")
            k = np.arange(n)[:, None]
            j = np.arange(m)[None, :]
            gamma = 2.0 * math.pi * j / m + k * off
        shared = check_bool("shared_holes", self.shared_holes)
        object.__setattr__(self, "shared_holes", shared)
        groups = gamma if shared else gamma.reshape(1, -1)
        for row in groups:
            wrapped = np.sort(np.mod(row, 2.0 * math.pi))
            gaps = np.diff(np.concatenate([wrapped, wrapped[:1] + 2.0 * math.pi]))
            if np.min(gaps) < 1e-9:
                within = "within each segment " if shared else ""
                raise ParameterError(
                    "hole angles (hole_angles, or segment_offset with the m-fold pattern) must "
                    f"be distinct modulo 2*pi {within}(two tendons cannot share a hole); "
                    f"got gamma = {np.round(gamma, 6).tolist()} rad",
                    name="hole_angles",
                    value=gamma.tolist(),
                )
        if self.hole_angles is not None:
            object.__setattr__(self, "hole_angles", tuple(tuple(map(float, r)) for r in gamma))
        object.__setattr__(self, "_gamma", tuple(tuple(float(g) for g in row) for row in gamma))
        object.__setattr__(
            self,
            "_hole_cs",
            tuple(tuple((math.cos(g), math.sin(g)) for g in row) for row in self._gamma),
        )
        # Per segment, solve [c, u, v] from its m tendons in the least-squares
        # sense; c absorbs common mode, so uniform changes never bend psi.
        solve = []
        for k in range(n):
            rows = np.array([[1.0, -self.d * math.cos(g), -self.d * math.sin(g)] for g in gamma[k]])
            pinv = np.linalg.pinv(rows)
            solve.append(tuple(tuple(float(x) for x in r) for r in pinv[1:]))
        object.__setattr__(self, "_solve", tuple(solve))

    # ------------------------------------------------------------------ sizes
    @property
    def n_segments(self) -> int:
        """Number of segments ``n``."""
        return len(self.segment_lengths)

    @property
    def n_config(self) -> int:
        """Size of the configuration vector psi (``2 n``)."""
        return 2 * self.n_segments

    @property
    def n_tendons(self) -> int:
        """Number of tendons (``n m``)."""
        return self.n_segments * self.tendons_per_segment

    @property
    def gamma(self) -> np.ndarray:
        """Hole angles ``gamma_kj``, rad, shape ``(n, m)``."""
        return np.array(self._gamma)

    @property
    def hole_directions(self) -> tuple:
        """``(cos gamma_kj, sin gamma_kj)`` of every hole, per segment (the tendon map's)."""
        return self._hole_cs

    @property
    def inverse_rows(self) -> tuple:
        """Per segment, the rows of ``(u, v)`` in the least-squares solve from its tendon lengths.

        ``numpy.linalg.pinv`` of ``[1, -d cos gamma, -d sin gamma]`` without
        its common-mode row: ``config_from_tendons`` applies them, and the C
        sources carry the very numbers.
        """
        return self._solve

    @property
    def total_length(self) -> float:
        """Total backbone length, mm."""
        return float(sum(self.segment_lengths))

    def psi_list(self, psi) -> list:
        """A configuration as a list of floats, checked (rad).

        Parameters
        ----------
        psi : array_like, shape (2n,)
            Configuration ``[theta_1, phi_1, ...]``, rad.

        Raises
        ------
        ParameterError
            For another shape or a non-finite angle.
        """
        # Fast path only for a flat list of finite floats: anything else (nested
        # lists, strings, complex, NaN) must fail here as its array would.  A
        # sum of huge finite angles may overflow: those take the full check.
        if (
            isinstance(psi, list)
            and len(psi) == self.n_config
            and all(isinstance(x, float) for x in psi)
            and math.isfinite(sum(psi))
        ):
            return psi
        what = "[theta_1, phi_1, ...], rad"
        return check_array("psi", psi, (self.n_config,), what=what).tolist()

    # ---------------------------------------------------------- kinematics
    def segment_transform(self, psi, k: int) -> np.ndarray:
        """Homogeneous transform ``T_{k-1}^k`` (4, 4) of segment ``k`` (0-based), mm.

        Parameters
        ----------
        psi : array_like, shape (2n,)
            Configuration, rad.
        k : int
            Segment index, 0-based.
        """
        p = self.psi_list(psi)
        check_integer("segment index k", k, 0, self.n_segments - 1)
        rot, pos = segment_transform(p[2 * k], p[2 * k + 1], self.segment_lengths[k], False)
        t = np.eye(4)
        t[:3, :3] = rot
        t[:3, 3] = pos
        return t

    def chain(self, p: list, jacobian: bool, rotation: bool = True):
        """Tip rotation, position and optionally the task Jacobian, as tuples.

        ``(rot, tip, cols)``: ``cols`` the Jacobian's columns (empty without
        ``jacobian``); ``rot`` None when ``rotation`` is False (the hot paths
        need no tip rotation).  The products of :func:`matvec3` and
        :func:`matmul3` are written out here, in their order: the same
        operations as those (and as fmu/kinematics.c), without their calls.

        Parameters
        ----------
        p : list of float
            Configuration, rad (not checked: the hot path; see :meth:`psi_list`).
        jacobian : bool
            Also the task Jacobian's columns (mm/rad).
        rotation : bool, optional
            Also the tip rotation.
        """
        n = self.n_segments
        lengths = self.segment_lengths
        segs = [segment_transform(p[2 * k], p[2 * k + 1], lengths[k], jacobian) for k in range(n)]
        # Backward pass: r[k] = tip position in the frame at the start of segment k.
        r0 = r1 = r2 = 0.0
        r_after = [None] * n
        for k in range(n - 1, -1, -1):
            r_after[k] = (r0, r1, r2)
            (a00, a01, a02), (a10, a11, a12), (a20, a21, a22) = segs[k][0]
            p0, p1, p2 = segs[k][1]
            r0, r1, r2 = (
                p0 + (a00 * r0 + a01 * r1 + a02 * r2),
                p1 + (a10 * r0 + a11 * r1 + a12 * r2),
                p2 + (a20 * r0 + a21 * r1 + a22 * r2),
            )
        tip = (r0, r1, r2)
        cols = []
        if not (jacobian or rotation):
            return None, tip, cols
        (c00, c01, c02), (c10, c11, c12), (c20, c21, c22) = EYE3
        last = n - 1 if rotation else n - 2
        for k in range(n):
            seg = segs[k]
            if jacobian:
                q0, q1, q2 = r_after[k]
                for d_rot, d_pos in ((seg[2], seg[3]), (seg[4], seg[5])):
                    (b00, b01, b02), (b10, b11, b12), (b20, b21, b22) = d_rot
                    w0 = d_pos[0] + (b00 * q0 + b01 * q1 + b02 * q2)
                    w1 = d_pos[1] + (b10 * q0 + b11 * q1 + b12 * q2)
                    w2 = d_pos[2] + (b20 * q0 + b21 * q1 + b22 * q2)
                    cols.append(
                        (
                            c00 * w0 + c01 * w1 + c02 * w2,
                            c10 * w0 + c11 * w1 + c12 * w2,
                            c20 * w0 + c21 * w1 + c22 * w2,
                        )
                    )
            if k > last:
                break
            (b00, b01, b02), (b10, b11, b12), (b20, b21, b22) = seg[0]
            c00, c01, c02, c10, c11, c12, c20, c21, c22 = (
                c00 * b00 + c01 * b10 + c02 * b20,
                c00 * b01 + c01 * b11 + c02 * b21,
                c00 * b02 + c01 * b12 + c02 * b22,
                c10 * b00 + c11 * b10 + c12 * b20,
                c10 * b01 + c11 * b11 + c12 * b21,
                c10 * b02 + c11 * b12 + c12 * b22,
                c20 * b00 + c21 * b10 + c22 * b20,
                c20 * b01 + c21 * b11 + c22 * b21,
                c20 * b02 + c21 * b12 + c22 * b22,
            )
        rot = ((c00, c01, c02), (c10, c11, c12), (c20, c21, c22)) if rotation else None
        return rot, tip, cols

    def tip_shared(self, p: list) -> tuple:
        """The tip (mm) of a configuration list (rad), through the memo the IK shares.

        ``chain(p, False)[1]``: the plant's hot path, which leaves its chain
        for the IK's :meth:`chain_shared` at the same psi.  Computes the
        Jacobian as well when the next :meth:`chain_shared` at this psi is
        expected (see :class:`_ChainMemo`); the tip is the same either way,
        bit for bit.

        Parameters
        ----------
        p : list of float
            Configuration, rad (not checked: the hot path).
        """
        lengths = self.segment_lengths
        full = _MEMO.wanted == lengths
        chain = self.chain(p, full, False)
        _MEMO.entry = (lengths, _psi_key(p), chain, full)
        return chain[1]

    def chain_shared(self, p: list) -> tuple:
        """``(None, tip, Jacobian columns)`` of a configuration list (rad), from the shared memo.

        ``chain(p, True, False)``, reused from the last :meth:`tip_shared` at
        this psi: the IK's hot path.  The result is shared: callers must not
        modify its list of columns.

        Parameters
        ----------
        p : list of float
            Configuration, rad (not checked: the hot path).
        """
        lengths = self.segment_lengths
        key = _psi_key(p)
        entry = _MEMO.entry
        if entry is not None and entry[1] == key and entry[0] == lengths:
            if entry[3]:
                return entry[2]
            _MEMO.wanted = lengths
        else:
            # e.g. a controller model of other segment lengths: the plant's
            # tip passes need no Jacobian
            _MEMO.wanted = None
        chain = self.chain(p, True, False)
        _MEMO.entry = (lengths, key, chain, True)
        return chain

    def tip(self, psi) -> np.ndarray:
        """Tip position ``P_0^n`` (3,), mm, of configuration ``psi`` (eq. 5).

        Parameters
        ----------
        psi : array_like, shape (2n,)
            Configuration ``[theta_1, phi_1, ...]``, rad.
        """
        return np.array(self.chain(self.psi_list(psi), False, False)[1])

    def forward(self, psi) -> np.ndarray:
        """Tip pose ``T_0^n`` (4, 4): rotation and position (mm) (eqs. 1-5).

        Parameters
        ----------
        psi : array_like, shape (2n,)
            Configuration, rad.
        """
        rot, tip, _ = self.chain(self.psi_list(psi), False)
        t = np.eye(4)
        t[:3, :3] = rot
        t[:3, 3] = tip
        return t

    def task_jacobian(self, psi) -> np.ndarray:
        """Analytic task Jacobian ``J = dP/dpsi`` (3, 2n), mm/rad (eq. 7, corrected).

        Columns are ``d/dtheta_1, d/dphi_1, ..., d/dphi_n``.

        Parameters
        ----------
        psi : array_like, shape (2n,)
            Configuration, rad.
        """
        cols = self.chain(self.psi_list(psi), True, False)[2]
        return np.array(cols).T

    def tip_and_jacobian(self, psi) -> tuple[np.ndarray, np.ndarray]:
        """Tip position (3,), mm, and task Jacobian (3, 2n), mm/rad, in one pass.

        Parameters
        ----------
        psi : array_like, shape (2n,)
            Configuration, rad.
        """
        _, tip, cols = self.chain(self.psi_list(psi), True, False)
        return np.array(tip), np.array(cols).T

    def backbone(self, psi, points_per_segment: int = 20) -> np.ndarray:
        """Points along the backbone curve, shape (n*points_per_segment + 1, 3), mm.

        Parameters
        ----------
        psi : array_like, shape (2n,)
            Configuration, rad.
        points_per_segment : int, optional
            Samples per segment (>= 1).
        """
        p = self.psi_list(psi)
        check_integer("points_per_segment", points_per_segment, 1)
        pts = [(0.0, 0.0, 0.0)]
        rot = EYE3
        origin = (0.0, 0.0, 0.0)
        for k in range(self.n_segments):
            theta, phi, length = p[2 * k], p[2 * k + 1], self.segment_lengths[k]
            for i in range(1, points_per_segment + 1):
                frac = i / points_per_segment
                _, pos = segment_transform(theta * frac, phi, length * frac, False)
                w = matvec3(rot, pos)
                pts.append((origin[0] + w[0], origin[1] + w[1], origin[2] + w[2]))
            seg_rot, seg_pos = segment_transform(theta, phi, length, False)
            w = matvec3(rot, seg_pos)
            origin = (origin[0] + w[0], origin[1] + w[1], origin[2] + w[2])
            rot = matmul3(rot, seg_rot)
        return np.array(pts)

    # --------------------------------------------------------------- tendons
    def tendon_lengths(self, psi) -> np.ndarray:
        """Tendon lengths ``L_kj`` (n*m,), mm (the tendon map with ``cos(gamma - phi)``).

        ``L_kj = sum_{i<=k} (S_i - theta_i d cos(gamma_kj - phi_i))``.

        Parameters
        ----------
        psi : array_like, shape (2n,)
            Configuration, rad.
        """
        p = self.psi_list(psi)
        d = self.d
        cs = [(math.cos(p[2 * i + 1]), math.sin(p[2 * i + 1])) for i in range(self.n_segments)]
        out = []
        base = 0.0
        for k, row in enumerate(self._hole_cs):
            # Plain running sum as fmu/model.c (sum() is compensated from 3.12 on).
            base += self.segment_lengths[k]
            for cg, sg in row:
                acc = base
                # cos(g - phi) expanded: exact for huge phi, unlike cos(g - phi)
                for i in range(k + 1):
                    acc -= p[2 * i] * d * (cg * cs[i][0] + sg * cs[i][1])
                out.append(acc)
        return np.array(out)

    def tendon_jacobian(self, psi) -> np.ndarray:
        """Tendon Jacobian ``J_q,psi = dL/dpsi`` (n*m, 2n), mm/rad (eq. 10).

        Block lower-triangular: tendons of segment k do not depend on the
        configuration of distal segments.

        Parameters
        ----------
        psi : array_like, shape (2n,)
            Configuration, rad.
        """
        p = self.psi_list(psi)
        d = self.d
        cs = [(math.cos(p[2 * i + 1]), math.sin(p[2 * i + 1])) for i in range(self.n_segments)]
        jac = np.zeros((self.n_tendons, self.n_config))
        row_i = 0
        for k, row in enumerate(self._hole_cs):
            for cg, sg in row:
                for i in range(k + 1):
                    cp, sp = cs[i]
                    jac[row_i, 2 * i] = -d * (cg * cp + sg * sp)
                    jac[row_i, 2 * i + 1] = -p[2 * i] * d * (sg * cp - cg * sp)
                row_i += 1
        return jac

    def config_from_tendons(self, q) -> np.ndarray:
        """Exact inverse of the tendon map: configuration (2n,) from lengths q, mm.

        Solved per segment, proximal first, in the variables
        ``u = theta cos phi``, ``v = theta sin phi`` in which the map is
        linear; each segment's common-mode length is absorbed, so uniform
        changes of a segment's tendons do not change psi.  Returns
        ``theta >= 0`` and ``phi`` in (-pi, pi] (``phi = 0`` at
        ``theta = 0``).

        Parameters
        ----------
        q : array_like, shape (n*m,)
            Tendon lengths, mm.
        """
        arr = check_array("q", q, (self.n_tendons,), what="tendon lengths, mm")
        psi = np.array(self.config_from_tendons_list(arr.tolist()))
        if not np.all(np.isfinite(psi)):
            # finite but huge lengths overflow the per-segment solve
            raise ParameterError(
                f"q gives a non-finite configuration: tendon lengths of about "
                f"{float(np.max(np.abs(arr))):.3g} mm are far outside the robot's "
                f"{min(self.tendon_limits()[0]):.3f}-{max(self.tendon_limits()[1]):.3f} mm",
                name="q",
                value=q,
            )
        return psi

    def config_from_tendons_list(self, q: list) -> list:
        """:meth:`config_from_tendons` on a list of floats, returning a list (no checks).

        Parameters
        ----------
        q : list of float
            Tendon lengths, mm (the hot path of the plant: not validated).
        """
        d = self.d
        m = self.tendons_per_segment
        uv = []
        psi = []
        for k, (row, (bu, bv)) in enumerate(zip(self._hole_cs, self._solve)):
            resid = []
            for (cg, sg), acc in zip(row, q[k * m : (k + 1) * m]):
                for u, v in uv:
                    acc += d * (u * cg + v * sg)
                resid.append(acc)
            # Remove the common mode first: the solve rows are orthogonal to
            # it only up to round-off, which would bend a straight pose by 1e-15
            # with an arbitrary phi.
            # Plain left-to-right sums (not sum(), which is compensated from
            # Python 3.12 on) and sqrt(u^2 + v^2) (not math.hypot, which has its
            # own algorithm): fmu/model.c does the same operations bit for bit.
            mean = 0.0
            for r in resid:
                mean += r
            mean /= len(resid)
            # u and v each sum b * (r - mean) over the tendons, in their order
            u = 0.0
            v = 0.0
            for b, c, r in zip(bu, bv, resid):
                r -= mean
                u += b * r
                v += c * r
            uv.append((u, v))
            psi.append(math.sqrt(u * u + v * v))
            # phi is undefined at theta = 0; report 0 there, not atan2(0, -0) = pi
            psi.append(math.atan2(v, u) if (u != 0.0 or v != 0.0) else 0.0)
        return psi

    def tendon_rates(self, psi, psi_dot) -> list:
        """Tendon rates ``J_q,psi(psi) psi_dot`` (n*m,), mm/s, without forming the matrix.

        Parameters
        ----------
        psi : sequence of float, length 2n
            Configuration, rad.
        psi_dot : sequence of float, length 2n
            Configuration rates, rad/s.
        """
        d = self.d
        # per segment i: cos, sin of phi_i, theta_i and the two rates; the
        # tendons of segment k sum over segments 0..k (fmu/blocks.c's order)
        segs = []
        out = []
        for k, row in enumerate(self._hole_cs):
            phi = psi[2 * k + 1]
            cp, sp = math.cos(phi), math.sin(phi)
            segs.append((cp, sp, psi[2 * k], psi_dot[2 * k], psi_dot[2 * k + 1]))
            for cg, sg in row:
                acc = 0.0
                for cp, sp, theta, rate_t, rate_p in segs:
                    acc -= d * ((cg * cp + sg * sp) * rate_t + theta * (sg * cp - cg * sp) * rate_p)
                out.append(acc)
        return out

    def tendon_limits(self) -> tuple[np.ndarray, np.ndarray]:
        """Tendon length limits (eq. 16): ``(lo, hi)``, each (n*m,), mm.

        For the tendons of segment k:
        ``sum_{i<=k} (S_i -+ d theta_max)``.
        """
        m = self.tendons_per_segment
        cum = np.cumsum(self.segment_lengths)
        k = np.arange(1, self.n_segments + 1)
        lo = np.repeat(cum - k * self.d * self.theta_max, m)
        hi = np.repeat(cum + k * self.d * self.theta_max, m)
        return lo, hi

    def home(self) -> np.ndarray:
        """The straight configuration psi = 0 (2n,), rad."""
        return np.zeros(self.n_config)

    def reach(self) -> float:
        """Largest distance of the tip from the base, mm (the straight pose)."""
        return self.total_length

    def as_dict(self) -> dict:
        """The robot parameters as plain JSON-serialisable values."""
        return {
            "segment_lengths": list(self.segment_lengths),
            "d": self.d,
            "disc_radius": self.disc_radius,
            "tendons_per_segment": self.tendons_per_segment,
            "hole_angles": [list(r) for r in self._gamma],
            "theta_max": self.theta_max,
        } | ({"shared_holes": True} if self.shared_holes else {})

    @classmethod
    def from_dict(cls, values: dict, allowed: Sequence[str] | None = None) -> Robot:
        """Build a robot from a dict of parameters, rejecting unknown keys.

        Parameters
        ----------
        values : dict
            Keys are ``Robot`` field names.
        allowed : sequence of str, optional
            Override the accepted keys.
        """
        check_names("robot parameter", values, allowed or ROBOT_FIELDS)
        return cls(**values)
