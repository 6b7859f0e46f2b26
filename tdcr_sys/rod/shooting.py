"""The multiple-shooting system of the rod statics: unknowns, residuals, Jacobian.

The backbone is cut into *intervals* (``intervals_per_segment`` per
segment for the continuous tendon model; the pieces between the discs for
the discrete one).  The unknowns are the strains ``(v, u)`` at the start
of every interval (the first is the base), the local gravity vector at the
start of every interval but the first (with gravity), and the tensions
(when the tendon displacements are given).  Every interval is integrated
from its own start, all of them in one vectorised pass
(:func:`tdcr_sys.rod.ode.integrate`); the residuals are

* continuity between intervals: of the rod's internal wrench inside a
  segment, and at the end of a segment (or at every disc of the discrete
  model) of the wrench of rod *plus* tendons, which is continuous where
  tendons end because their pull is internal to the robot;
* of the local gravity vector (with gravity);
* at the tip, the wrench of rod plus tendons against the tip load;
* per tendon, the complementarity of tension and slack (displacement
  mode): ``T >= 0``, ``gap = l_cmd (1 + T/(E_t A_t)) - L_path >= 0``,
  ``T gap = 0``, as the Fischer-Burmeister equation
  ``a + b - sqrt(a^2 + b^2) = 0`` in the scaled ``a = T/T_ref``,
  ``b = gap/d``.

The Jacobian is by forward differences, every column's intervals being
further rows of the same vectorised integration; the intervals a column
does not touch are reused.  Rows that change only the tensions of the
discrete model reuse the unperturbed integration (its pieces carry no
tendon load).  Everything is scaled: forces by ``EI/L^2``, moments by
``EI/L``, tensions by ``EI/(L d)``, gravity by 9.81 m/s^2.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from tdcr_sys.rod import ode
from tdcr_sys.rod.model import RodModel

__all__ = ["Loads", "System", "Evaluation", "G_REF"]

G_REF = 9.81  # m/s^2, scale of the gravity unknowns
_UNSTRAINED = np.array([0.0, 0.0, 1.0, 0.0, 0.0, 0.0])  # (v, u) of the unloaded rod
_FD_STEP = 1e-7  # forward-difference step, relative to max(1, |x|) in scaled units
# ... but at least this strain for the force unknowns: the strains v = e3 + n/K_se
# are stored beside 1, so a smaller step would keep too few of its digits
_FD_STRAIN = 1e-8


@dataclass(frozen=True)
class Loads:
    """What acts on the robot: the actuation and the external loads.

    Parameters
    ----------
    tensions : ndarray, shape (n m,), or None
        Tendon tensions, N (tension mode).
    lengths : ndarray, shape (n m,), or None
        Commanded free tendon lengths, mm (displacement mode):
        ``straight length - displacement``.
    force : ndarray, shape (3,)
        Tip force at the tip disc's centre, base frame, N.
    moment : ndarray, shape (3,)
        Tip moment, base frame, N*mm.
    gravity : ndarray, shape (3,)
        Gravitational acceleration, base frame, m/s^2.
    """

    tensions: np.ndarray | None
    lengths: np.ndarray | None
    force: np.ndarray
    moment: np.ndarray
    gravity: np.ndarray

    def blend(self, other: Loads, lam: float) -> Loads:
        """The loads ``self + lam (other - self)`` (``lam`` in [0, 1]).

        Parameters
        ----------
        other : Loads
            The loads at ``lam = 1`` (same mode).
        lam : float
            Fraction of the way.
        """

        def mix(a, b):
            return None if a is None else a + lam * (b - a)

        return Loads(
            mix(self.tensions, other.tensions),
            mix(self.lengths, other.lengths),
            mix(self.force, other.force),
            mix(self.moment, other.moment),
            mix(self.gravity, other.gravity),
        )

    def external_scaled(self, lam: float) -> Loads:
        """The same actuation with the tip loads and gravity times ``lam``.

        Parameters
        ----------
        lam : float
            Factor of the external loads.
        """
        return replace(
            self, force=lam * self.force, moment=lam * self.moment, gravity=lam * self.gravity
        )


@dataclass
class Evaluation:
    """The integrated intervals at one point and the residual pieces, per column.

    Column 0 is the point itself; columns ``1..`` (only after a Jacobian
    evaluation) the forward-difference perturbations, one per unknown.

    Attributes
    ----------
    x : ndarray
        The scaled unknowns.
    cont : ndarray, shape (C, n_cont)
        Scaled continuity residuals (wrench, then gravity).
    w_tip : ndarray, shape (C, 6)
        Wrench of rod plus tendons at the tip, body frame, N and N*mm.
    rot_tip : ndarray, shape (C, 3, 3)
        Tip rotation.
    lengths : ndarray, shape (C, T)
        Tendon path lengths, mm.
    rows : dict
        Per-row integration results of the point's own rows (``y0``, ``y``,
        ``rot``, ``pos``), for the pose and post-processing.
    steps : ndarray or None
        The forward-difference step of every unknown (scaled units).
    tip : ndarray or None
        The tip position (mm), once computed (:func:`~tdcr_sys.rod.continuation.pose_chain`).
    """

    x: np.ndarray
    cont: np.ndarray
    w_tip: np.ndarray
    rot_tip: np.ndarray
    lengths: np.ndarray
    rows: dict
    steps: np.ndarray | None = None
    tip: np.ndarray | None = None


class System:
    """The multiple-shooting equations of one model, discretisation and mode.

    Parameters
    ----------
    model : RodModel
        The robot.
    steps_per_segment : int
        RK4 steps per segment (a multiple of the intervals per segment).
    intervals_per_segment : int
        Shooting intervals per segment (continuous model; the discrete
        model has one per disc).
    mode : str
        ``"tension"`` or ``"displacement"``.
    gravity : bool
        Whether gravity unknowns are carried.
    """

    def __init__(self, model: RodModel, steps_per_segment, intervals_per_segment, mode, gravity):
        self.model = model
        self.mode = mode
        self.gravity = bool(gravity)
        self.discrete = model.tendon_model == "discrete"
        kse, kbt = model.stiffness()
        self.tab = ode.Tables(model.holes(), kse, kbt)
        self.kdiag6 = np.concatenate([kse, kbt])
        n, t = model.n_segments, model.n_tendons
        self.n_tendons = t
        per = model.discs_per_segment if self.discrete else intervals_per_segment
        self.steps = steps_per_segment // per
        self.n_int = m = n * per
        self.seg = np.repeat(np.arange(n), per)
        lengths = model.segment_lengths
        self.h = (lengths[self.seg] / (per * self.steps))[:, None]
        self.s0 = np.concatenate([[0.0], np.cumsum(lengths[self.seg] / per)])[:-1]
        self.mu = model.mass_per_length()[self.seg][:, None]
        self.mask = (model.tendon_segments()[None, :] >= self.seg[:, None]).astype(float)
        self.seg_end = np.append(self.seg[1:] != self.seg[:-1], True)
        self.w_boundary = np.ones(m - 1, bool) if self.discrete else self.seg_end[:-1]
        # Rucker and Webster's joint: the rod takes the pull of the ending
        # tendons only (directions at the end of the segment)
        self.rucker_webster = not self.discrete and model.joints == "rucker-webster"
        seg_of = model.tendon_segments()
        self.ending = ((seg_of[None, :] == self.seg[:, None]) & self.seg_end[:, None]).astype(float)
        self.lstraight = model.straight_lengths()
        ei = model.bending_stiffness
        total = model.total_length
        self.f_ref, self.m_ref = ei / total**2, ei / total
        self.tau_ref = self.m_ref / model.robot.d
        self.len_ref = model.robot.d
        self.wscale = np.array([self.f_ref] * 3 + [self.m_ref] * 3)
        self.n_grav = 3 * (m - 1) if self.gravity else 0
        self.n_tau = t if mode == "displacement" else 0
        self.i_grav = 6 * m
        self.i_tau = 6 * m + self.n_grav
        self.n_x = self.i_tau + self.n_tau
        self.n_cont = 6 * (m - 1) + self.n_grav
        floor = np.zeros(self.n_x)
        floor[: 6 * m] = np.tile(np.r_[_FD_STRAIN * kse / self.f_ref, np.zeros(3)], m)
        self._fd_floor = floor
        self._rows_base = self._build_rows(False)
        self._rows_full = self._build_rows(True)
        self.rhs = ode.free_rhs if self.discrete else ode.tendon_rhs

    # ------------------------------------------------------------ layout
    def _build_rows(self, full: bool) -> dict:
        """Rows of one vectorised integration: per interval, and per perturbed unknown."""
        m = self.n_int
        interval, column = list(range(m)), [-1] * m
        index = [list(range(m))]
        if full:
            for c in range(self.n_x):
                touched = self._touched(c)
                col = list(range(m))
                for j in touched:
                    col[j] = len(interval)
                    interval.append(j)
                    column.append(c)
                index.append(col)
        interval = np.array(interval)
        column = np.array(column)
        # tension-only rows of the discrete model share their interval's integration
        tau_col = (column >= self.i_tau) & (self.n_tau > 0)
        source = np.where(tau_col & self.discrete, interval, np.arange(len(interval)))
        return {"interval": interval, "column": column, "index": np.array(index), "source": source}

    def _touched(self, c: int) -> list[int]:
        """Intervals whose integration (or tendon wrench) unknown ``c`` changes."""
        if c < self.i_grav:
            return [c // 6]
        if c < self.i_tau:
            return [1 + (c - self.i_grav) // 3]
        i = c - self.i_tau
        return [j for j in range(self.n_int) if self.mask[j, i]]

    def fd_steps(self, x: np.ndarray) -> np.ndarray:
        """Forward-difference step of every unknown (scaled units).

        Parameters
        ----------
        x : ndarray, shape (n_x,)
            The scaled unknowns.
        """
        return np.maximum(_FD_STEP * np.maximum(1.0, np.abs(x)), self._fd_floor)

    # ------------------------------------------------------------ unknowns
    def strains(self, x: np.ndarray) -> np.ndarray:
        """Start strains ``(v, u)`` of every interval, shape (M, 6).

        Parameters
        ----------
        x : ndarray, shape (..., n_x)
            The scaled unknowns: rod wrench ``(n / (EI/L^2), m / (EI/L))``.
        """
        z = x[..., : self.i_grav].reshape(x.shape[:-1] + (self.n_int, 6))
        xi = z * self.wscale / self.kdiag6
        xi[..., 2] += 1.0
        return xi

    def strain_unknowns(self, xi: np.ndarray) -> np.ndarray:
        """Inverse of :meth:`strains`: scaled unknowns of strains (M, 6), flattened.

        Parameters
        ----------
        xi : ndarray, shape (M, 6)
            Strains ``(v, u)``.
        """
        z = np.array(xi, dtype=float)
        z[:, 2] -= 1.0
        return (z * self.kdiag6 / self.wscale).ravel()

    def tensions(self, x: np.ndarray, loads: Loads) -> np.ndarray:
        """Tensions of the point, N: given (tension mode) or unknown.

        Parameters
        ----------
        x : ndarray, shape (..., n_x)
            The scaled unknowns.
        loads : Loads
            The loads (tensions of the tension mode).
        """
        if self.n_tau:
            return x[..., self.i_tau :] * self.tau_ref
        return np.broadcast_to(loads.tensions, x.shape[:-1] + (self.n_tendons,))

    def gravity_starts(self, x: np.ndarray, loads: Loads) -> np.ndarray:
        """Local gravity at every interval's start, m/s^2, shape (..., M, 3).

        Parameters
        ----------
        x : ndarray, shape (..., n_x)
            The scaled unknowns.
        loads : Loads
            The loads (gravity at the base).
        """
        lead = x.shape[:-1]
        out = np.zeros(lead + (self.n_int, 3))
        out[..., 0, :] = loads.gravity
        if self.gravity:
            g = x[..., self.i_grav : self.i_tau].reshape(lead + (self.n_int - 1, 3))
            out[..., 1:, :] = g * G_REF
        return out

    # ------------------------------------------------------------ evaluate
    def evaluate(self, x: np.ndarray, loads: Loads, full: bool = False, keep: bool = False):
        """Integrate every interval at ``x`` (and its perturbations with ``full``).

        Parameters
        ----------
        x : ndarray, shape (n_x,)
            The scaled unknowns.
        loads : Loads
            Actuation and external loads.
        full : bool, optional
            Also the forward-difference columns of the Jacobian.
        keep : bool, optional
            Keep the state after every step (for samples along the backbone).

        Returns
        -------
        Evaluation
        """
        rows = self._rows_full if full else self._rows_base
        steps = self.fd_steps(x)
        xs = np.broadcast_to(x, (len(rows["index"]), self.n_x)).copy()
        if full:
            xs[1 + np.arange(self.n_x), np.arange(self.n_x)] += steps
        xrow = xs[rows["column"] + 1]
        j = rows["interval"]
        xi = self.strains(xrow)[np.arange(len(j)), j]
        gam = self.gravity_starts(xrow, loads)[np.arange(len(j)), j]
        tau = self.tensions(xrow, loads) * self.mask[j]
        own = np.flatnonzero(rows["source"] == np.arange(len(j)))
        width = 9 if self.discrete else 9 + self.n_tendons
        y0 = np.zeros((len(j), width))
        y0[:, :6], y0[:, 6:9] = xi, gam
        out = ode.integrate(
            self.rhs,
            self.tab,
            y0[own],
            tau[own],
            self.mu[j[own]],
            self.mask[j[own]],
            self.h[j[own]],
            self.steps,
            keep=keep,
        )
        pos = np.searchsorted(own, rows["source"])
        per_row = {k: out[k][pos] for k in ("y", "rot", "pos")}
        per_row["y0"] = y0
        w0, w1, lengths = self._wrenches(per_row, tau, j)
        ev = self._columns(rows["index"], per_row, w0, w1, lengths, xs)
        base = rows["index"][0]
        ev.rows = {k: v[base] for k, v in per_row.items()}
        if keep:
            ev.rows.update({k: out[k][:, pos[base]] for k in ("ys", "rots", "poss")})
        ev.steps = steps
        return ev

    def _wrenches(self, r: dict, tau: np.ndarray, j: np.ndarray):
        """Wrench of rod plus tendons at each row's start and end, and its path lengths."""
        if not self.discrete:
            w0 = ode.tendon_wrench(self.tab, r["y0"][:, :6], tau)
            w1 = ode.tendon_wrench(self.tab, r["y"][:, :6], tau)
            if self.rucker_webster:
                # the jump of the rod's own wrench: the ending tendons' pull
                end = r["y"][:, :6]
                rod_end = self.kdiag6 * (end - _UNSTRAINED)
                pull = ode.tendon_wrench(self.tab, end, tau * self.ending[j]) - rod_end
                w0 = self.kdiag6 * (r["y0"][:, :6] - _UNSTRAINED)
                w1 = rod_end + pull
            return w0, w1, r["y"][:, 9:]
        holes = self.tab.holes
        chord = r["pos"][:, None, :] + np.einsum("bij,tj->bti", r["rot"], holes) - holes
        length = np.sqrt(np.einsum("bti,bti->bt", chord, chord))
        t0 = chord / length[:, :, None]
        t1 = np.einsum("bji,btj->bti", r["rot"], t0)  # chord direction in the end frame

        def total(y, t):
            rod = np.concatenate(
                [self.tab.kse * (y[:, :3] - [0, 0, 1]), self.tab.kbt * y[:, 3:6]], 1
            )
            force = np.einsum("bt,bti->bi", tau, t)
            moment = np.einsum("bt,bti->bi", tau, np.cross(holes[None], t))
            return rod + np.concatenate([force, moment], axis=1)

        return total(r["y0"], t0), total(r["y"], t1), length * self.mask[j]

    def _columns(self, index, r, w0, w1, lengths, xs) -> Evaluation:
        """Residual pieces of every column from the rows it uses."""
        y0 = r["y0"][index]  # (C, M, S)
        y1 = r["y"][index]
        a, b = index[:, 1:], index[:, :-1]
        rod = self.kdiag6 * (y0[:, 1:, :6] - y1[:, :-1, :6])
        wb = w0[a] - w1[b]
        cont = np.where(self.w_boundary[None, :, None], wb, rod) / self.wscale
        parts = [cont.reshape(len(index), -1)]
        if self.gravity:
            parts.append(((y0[:, 1:, 6:9] - y1[:, :-1, 6:9]) / G_REF).reshape(len(index), -1))
        rot = r["rot"][index[:, 0]]
        for k in range(1, self.n_int):
            rot = rot @ r["rot"][index[:, k]]
        return Evaluation(
            x=xs[0],
            cont=np.concatenate(parts, axis=1),
            w_tip=w1[index[:, -1]],
            rot_tip=rot,
            lengths=lengths[index].sum(axis=1),
            rows={},
        )

    # ------------------------------------------------------------ residual
    def gaps(self, ev: Evaluation, x: np.ndarray, loads: Loads) -> np.ndarray:
        """Slack of every tendon at column 0: ``l_cmd (1 + T/(E_t A_t)) - L_path``, mm.

        Parameters
        ----------
        ev : Evaluation
            The evaluation at ``x``.
        x : ndarray, shape (n_x,)
            The scaled unknowns.
        loads : Loads
            The commanded lengths.
        """
        tau = self.tensions(x, loads)
        return loads.lengths * (1.0 + tau / self.model.tendon_stiffness) - ev.lengths[0]

    def residual(self, ev: Evaluation, loads: Loads) -> np.ndarray:
        """The scaled residual vector at column 0 of ``ev`` under ``loads``.

        Parameters
        ----------
        ev : Evaluation
            An evaluation (its integration must match ``loads``' tensions and gravity).
        loads : Loads
            Actuation and external loads.
        """
        rot = ev.rot_tip[0]
        ext = np.concatenate([rot.T @ loads.force, rot.T @ loads.moment])
        parts = [ev.cont[0], (ev.w_tip[0] - ext) / self.wscale]
        if self.n_tau:
            a = ev.x[self.i_tau :]
            b = self.gaps(ev, ev.x, loads) / self.len_ref
            parts.append(a + b - np.sqrt(a * a + b * b))
        return np.concatenate(parts)

    def jacobian(self, ev: Evaluation) -> dict:
        """The load-independent pieces of the Jacobian from a full evaluation.

        Parameters
        ----------
        ev : Evaluation
            An evaluation with ``full=True``.

        Returns
        -------
        dict
            ``cont`` (n_cont, n_x), ``w_tip`` (6, n_x), ``rot_tip`` (n_x, 3, 3),
            ``lengths`` (T, n_x): derivatives with respect to the scaled unknowns.
        """
        s = ev.steps
        return {
            "cont": ((ev.cont[1:] - ev.cont[0]) / s[:, None]).T,
            "w_tip": ((ev.w_tip[1:] - ev.w_tip[0]) / s[:, None]).T,
            "rot_tip": (ev.rot_tip[1:] - ev.rot_tip[0]) / s[:, None, None],
            "lengths": ((ev.lengths[1:] - ev.lengths[0]) / s[:, None]).T,
        }

    def newton_matrix(self, jac: dict, ev: Evaluation, loads: Loads) -> np.ndarray:
        """The Jacobian of :meth:`residual` at column 0 of ``ev`` from stored pieces.

        Parameters
        ----------
        jac : dict
            From :meth:`jacobian` (possibly at an earlier point: a chord step).
        ev : Evaluation
            The evaluation at the current point.
        loads : Loads
            Actuation and external loads.
        """
        d_ext = np.concatenate(
            [
                np.einsum("cji,j->ic", jac["rot_tip"], loads.force),
                np.einsum("cji,j->ic", jac["rot_tip"], loads.moment),
            ]
        )
        parts = [jac["cont"], (jac["w_tip"] - d_ext) / self.wscale[:, None]]
        if self.n_tau:
            x = ev.x
            a = x[self.i_tau :]
            b = self.gaps(ev, x, loads) / self.len_ref
            rho = np.sqrt(a * a + b * b)
            safe = np.where(rho > 0.0, rho, 1.0)
            da = np.where(rho > 0.0, 1.0 - a / safe, 1.0 - math.sqrt(0.5))
            db = np.where(rho > 0.0, 1.0 - b / safe, 1.0 - math.sqrt(0.5))
            dgap = -jac["lengths"] / self.len_ref
            stretch = loads.lengths * self.tau_ref / self.model.tendon_stiffness / self.len_ref
            idx = self.i_tau + np.arange(self.n_tendons)
            dgap[np.arange(self.n_tendons), idx] += stretch
            ncp = db[:, None] * dgap
            ncp[np.arange(self.n_tendons), idx] += da
            parts.append(ncp)
        return np.concatenate(parts, axis=0)
