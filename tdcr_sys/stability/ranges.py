"""The result common to the studies that find ranges at one operating point.

:class:`RangeStudy` holds the loop (sample time, gains) and one range per
name; :class:`tdcr_sys.stability.robustness.RobustnessStudy` (stable ranges
of model errors) and :class:`tdcr_sys.stability.agreement.AgreementStudy`
(where the linearization agrees with the nonlinear loop) are its kinds.
"""

from __future__ import annotations

from dataclasses import dataclass

from tdcr_sys.protocol import Result

__all__ = ["RangeStudy"]


@dataclass
class RangeStudy(Result):
    """Ranges found at one operating point: the loop and one range per name.

    The common part of :class:`RobustnessStudy` and
    :class:`tdcr_sys.stability.agreement.AgreementStudy`.

    Attributes
    ----------
    dt : float
        Sample time of the analysed loop, s (0 = continuous).
    kp, k0 : float
        Gains, 1/s.
    ranges : dict
        Name -> a range with ``to_dict()``.
    """

    dt: float
    kp: float
    k0: float
    ranges: dict

    def to_dict(self) -> dict:
        """JSON-ready: the loop and each range."""
        return {
            "dt": self.dt,
            "kp": self.kp,
            "k0": self.k0,
            "ranges": {k: r.to_dict() for k, r in self.ranges.items()},
        }

    def plot(self, folder, formats=("png",), dpi=None) -> list:
        """Deprecated: the same as :meth:`save`.

        Parameters
        ----------
        folder, formats, dpi
            As for :meth:`save`.

        Returns
        -------
        list of Path
        """
        return self.save(folder, formats, dpi)
