"""One progress bar for every long-running command (tqdm on stderr).

Bars appear only when asked for (the CLI asks when stderr is a terminal)
and only for runs longer than two seconds, so that short runs and logs
stay clean.
"""

from __future__ import annotations

import sys

__all__ = ["progress_bar"]


def progress_bar(total: int, enabled: bool, unit: str, desc: str | None = None, leave=False):
    """A tqdm bar over ``total`` items, or ``None`` when not ``enabled``.

    Parameters
    ----------
    total : int
        Number of items (steps, cases); 0 gives no bar.
    enabled : bool
        Whether to show a bar at all.
    unit : str
        Name of one item (``"step"``, ``"case"``).
    desc : str, optional
        Text before the bar.
    leave : bool, optional
        Keep the finished bar on screen.
    """
    if not enabled or total == 0:
        return None
    from tqdm import tqdm

    return tqdm(
        total=total,
        unit=unit,
        desc=desc,
        mininterval=0.5 if sys.stderr.isatty() else 5.0,
        delay=2.0,
        dynamic_ncols=True,
        leave=leave,
    )
