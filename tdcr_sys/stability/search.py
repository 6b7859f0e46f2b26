"""The equilibrium search's Euler run: its recorder, its gains, why it did not settle.

:func:`tdcr_sys.stability.equilibrium.find_equilibrium` steps the
continuous loop with explicit Euler steps through the one runner
(:func:`tdcr_sys.loop.runner.run`) into :class:`_Search`, which ends the
run once the tendon rates settle or the loop chatters.
"""

from __future__ import annotations

import math

import numpy as np

from tdcr_sys.loop.runner import run
from tdcr_sys.parameters import TASK_PARAMS, orientation_task
from tdcr_sys.recording import Recording
from tdcr_sys.robot import Robot
from tdcr_sys.stability.limits import check_kp

__all__ = []

_SWITCH_RATE = 1e-6  # Euler search hands over to find_operating_point below this |q_dot|
# Largest gain used while *reaching* the equilibrium (1/s).  The set of
# equilibria (e = 0, null-space term 0) does not depend on Kp, and a
# moderate gain keeps the Euler search stable with large steps.
_SEARCH_KP_MAX = 50.0
# Chunks of the search compared when looking for chatter: 20 chunks of
# 0.5 s = 10 s of loop time.
_WINDOW = 20


class _Search(Recording):
    """The Euler search as the runner's recorder: where it is, how fast it moves, what it saw.

    After each chunk of 0.5 s of loop time it notes the tendon rate of the
    chunk's last step, the smallest bending angle and the tip error, and
    ends the run once the rates have settled or the loop chatters.
    """

    def __init__(self, robot: Robot, p_d, x, h: float, rate_rows, tip=None):
        self.robot, self.p_d, self.rows = robot, p_d, list(rate_rows)
        # the plant's tip at a state (mm): the CC tip unless the loop's plant is another
        self.tip = tip if tip is not None else cc_tip(robot)
        self.x, self.h = x, h
        self.rate = math.inf
        self.steps = 0
        self.hist = []  # per chunk: (|q_dot|, min theta, segment, |e|)
        self.chatter = False
        self._f = None
        self._n = 0

    def add(self, start: int, times, y, x) -> None:
        """Keep the tendon rates of the chunk's last step (mm/s).

        Parameters
        ----------
        start : int
            Index of the chunk's first step.
        times : ndarray
            Their times, s.
        y, x : ndarray
            Outputs and states of the chunk.
        """
        self._f = y[self.rows, -1]
        self._n = times.size

    def stop(self, state) -> bool:
        """Note the chunk's end; True once the loop has settled or chatters.

        Parameters
        ----------
        state : ndarray
            The state after the chunk (mm).
        """
        self.x = state
        self.steps += self._n
        self.rate = float(np.linalg.norm(self._f))
        psi_now = self.robot.config_from_tendons(state)
        thetas = psi_now[0::2]
        err_now = float(np.linalg.norm(self.p_d - self.tip(state)))
        self.hist.append((self.rate, float(np.min(thetas)), int(np.argmin(thetas)) + 1, err_now))
        if self.rate < _SWITCH_RATE:
            return True
        if len(self.hist) >= 3 * _WINDOW and _chattering(self.hist):
            self.chatter = True
            return True
        return False

    @property
    def window(self) -> list:
        return self.hist[-_WINDOW:]

    @property
    def lowest(self):
        """The chunk of the last 10 s with the smallest bending angle (None before any)."""
        last = self.window
        return min(last, key=lambda r: r[1]) if last else None


def cc_tip(robot: Robot):
    """``tip(q) -> ndarray (3,)``: the CC tip (mm) of tendon lengths (mm).

    Parameters
    ----------
    robot : Robot
        The CC kinematics.
    """

    def tip(q):
        return robot.tip(robot.config_from_tendons(q))

    return tip


def plant_tip(loop):
    """``tip(q) -> ndarray (3,)``: the tip (mm) of the loop's plant at its state.

    The CC plant's is :func:`cc_tip`; another plant's its own
    (:meth:`tdcr_sys.plants.base.Plant.tip`, the rod's under its steady load).

    Parameters
    ----------
    loop : ClosedLoop
        The loop.
    """
    plant = loop.plant
    if plant.kind == "cc":
        return cc_tip(loop.robot)

    def tip(q):
        col = np.asarray(q, dtype=float).reshape(-1, 1)
        return np.asarray(plant.tip(col), dtype=float)[:, 0]

    return tip


def _chattering(hist: list) -> bool:
    """The chatter of a null-space term at a straight segment: no settling to wait for.

    The tip is on target, a segment hovers near straight and the rates do
    not decay (a decaying approach halves them well within 10 s).
    """
    last = hist[-_WINDOW:]
    before = hist[-2 * _WINDOW : -_WINDOW]
    return (
        max(r[3] for r in last) < 1e-3
        and min(r[1] for r in last) < 0.05
        and max(r[0] for r in last) > 0.5 * max(r[0] for r in before)
    )


def _euler_search(loop, s: _Search, n_max: int, gains: dict) -> _Search:
    """Step the continuous loop with explicit Euler until it settles, chatters or runs out.

    Chunks of 0.5 s of loop time up to the first chunk that reaches
    ``n_max`` steps; the search runs at the ``gains`` of the search
    (``kp``, and ``ko`` of an orientation task: parameters of the same
    loop, which is not built again).
    """
    chunk = max(1, int(round(0.5 / s.h)))
    total = math.ceil(n_max / chunk) * chunk
    run(loop, s.x, total - 1, s, dt=s.h, chunk=chunk, params=gains)
    return s


def _search_gains(kp: float, task: str, params: dict) -> dict:
    """The gains of the Euler search (``kp`` at most 50; an orientation task's ``ko`` too,
    checked as Kp is: its modes -Ko take part as the task modes do), and under ``"gain"`` the
    largest requested one, which sets the search's step (:func:`search_step`)."""
    out = {"kp": min(kp, _SEARCH_KP_MAX), "gain": kp}
    if orientation_task(task):
        ko = check_kp(params.get("ko", TASK_PARAMS["controller"]["ko"]), "ko")
        out["ko"] = min(ko, _SEARCH_KP_MAX)
        out["gain"] = max(kp, ko)
    return out


def _diagnostics(robot: Robot, s: _Search) -> dict:
    """Where the search ended (the diagnostics of a NoEquilibriumError)."""
    psi_now = robot.config_from_tendons(s.x)
    low = s.lowest
    return {
        "psi": psi_now.tolist(),
        "p": s.tip(s.x).tolist(),
        "rate_mm_s": s.rate,
        "t_simulated_s": s.steps * s.h,
        "min_theta_rad_last_10s": None if low is None else low[1],
        "chatter": s.chatter,
    }


def _not_settled(robot: Robot, s: _Search, p_d, t_max: float) -> str:
    """Why a search that did not settle found no equilibrium."""
    err = float(np.linalg.norm(p_d - s.tip(s.x)))
    low = s.lowest
    if err < 1e-3 and low is not None and low[1] < 0.05:
        k = low[2]
        return (
            f"the tip is on target (|e| = {err:.1e} mm) but the null-space term keeps "
            f"moving the robot (|q_dot| up to {max(r[0] for r in s.window):.2g} mm/s after "
            f"{s.steps * s.h:.0f} s): it drives theta_{k} towards 0 (down to {low[1]:.1e} rad), "
            f"where phi_{k} is undefined and the paper's term jumps; the loop chatters "
            f"there instead of settling, so no equilibrium with e = 0 and "
            f"(I - J#J)(psi0 - psi) = 0 is reached from this start (try another start, "
            f"psi0 or objective min-bending)"
        )
    return (
        f"the loop did not settle within {t_max:g} s of simulated time "
        f"(|e| = {err:.2g} mm, |q_dot| = {s.rate:.2g} mm/s); raise t_max if it is "
        f"only slow"
    )
