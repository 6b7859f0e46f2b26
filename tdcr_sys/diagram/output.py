"""The files of ``diagrams/``: the three diagrams' sources, their pictures, the freshness check.

Three diagrams (:data:`DIAGRAM_NAMES`, drawn from the interconnects of
:mod:`tdcr_sys.diagram.systems`) each give a DOT, a Mermaid, an SVG and a
PNG file.  Every file is deterministic, so the committed ``diagrams/`` can
be compared with the model byte for byte (:func:`stale_files`).  An
orientation task's loop (``task="pointing"`` or ``"pose"``) is one more
diagram, ``fig3_loop_<task>``, written on request (``tdcr-sys diagram
--task pointing``).
"""

from __future__ import annotations

import os
from pathlib import Path

from tdcr_sys.diagram.dot import to_dot
from tdcr_sys.diagram.mermaid import to_mermaid
from tdcr_sys.diagram.renderer import render
from tdcr_sys.diagram.systems import FMU_FILE, fmu_loop_system, loop_system, plant_system
from tdcr_sys.diagram.walk import wiring
from tdcr_sys.errors import ResultsExistError
from tdcr_sys.files import atomic_write

__all__ = ["DIAGRAM_NAMES", "diagram_sources", "generate", "write_diagrams", "stale_files"]

DIAGRAM_NAMES = ("fig3_loop", "fig3_loop_fmu", "plant")


_TASK_TITLES = {
    "pointing": "Fig. 3 for the pointing task: tip position and direction of the TDCR",
    "pose": "Fig. 3 for the pose task: tip position and frame of the TDCR",
}


def diagram_sources(dt: float = 1e-3, task: str = "position") -> dict[str, str]:
    """DOT and Mermaid sources of the three diagrams, by file name.

    Parameters
    ----------
    dt : float, optional
        Sample time of the loop the diagrams are drawn from, s.
    task : {"position", "pointing", "pose"}, optional
        ``"position"``: the three of :data:`DIAGRAM_NAMES`; an orientation
        task: its loop alone, ``fig3_loop_<task>``.

    Returns
    -------
    dict of str to str
        ``{"fig3_loop.dot": ..., "fig3_loop.mmd": ..., ...}``.
    """
    if task != "position":
        w = wiring(loop_system(dt, task))
        title = _TASK_TITLES[task]
        return {
            f"fig3_loop_{task}.dot": to_dot(w, title),
            f"fig3_loop_{task}.mmd": to_mermaid(w, title),
        }
    specs = (
        ("fig3_loop", loop_system(dt), "Fig. 3: closed-loop position control of the TDCR", ()),
        (
            "fig3_loop_fmu",
            fmu_loop_system(dt),
            f"Fig. 3 with the plant as the FMU {FMU_FILE} (co-simulation)",
            ("plant",),
        ),
        ("plant", plant_system(dt), "The plant alone: inputs, states, outputs", ()),
    )
    out = {}
    for name, sys, title, highlight in specs:
        w = wiring(sys)
        out[f"{name}.dot"] = to_dot(w, title, highlight)
        out[f"{name}.mmd"] = to_mermaid(w, title, highlight)
    return out


def generate(
    dt: float = 1e-3, render_images: bool = True, task: str = "position"
) -> dict[str, bytes]:
    """Every file of ``diagrams/`` as bytes, by file name (DOT, Mermaid, SVG, PNG).

    Parameters
    ----------
    dt : float, optional
        Sample time of the loop the diagrams are drawn from, s.
    render_images : bool, optional
        False leaves out SVG and PNG (no renderer needed).
    task : {"position", "pointing", "pose"}, optional
        Which loop's diagrams (:func:`diagram_sources`).

    Returns
    -------
    dict of str to bytes
        Sorted by file name.
    """
    files = {}
    for fname, text in diagram_sources(dt, task).items():
        files[fname] = text.encode("utf-8")
        if render_images and fname.endswith(".dot"):
            stem = fname[: -len(".dot")]
            files[f"{stem}.svg"] = render(text, "svg")
            files[f"{stem}.png"] = render(text, "png")
    return dict(sorted(files.items()))


def write_diagrams(
    out_dir: str | Path = "diagrams", overwrite: bool = True, task: str = "position"
) -> list[Path]:
    """Write the generated files into a folder, each atomically.

    Parameters
    ----------
    out_dir : str or Path, optional
        Created if missing.
    overwrite : bool, optional
        Whether existing files of the same names that differ from the model
        are replaced (True) or refused (False, before anything is written;
        a file that already holds the model's bytes is no overwrite).
    task : {"position", "pointing", "pose"}, optional
        Which loop's diagrams (:func:`diagram_sources`).

    Returns
    -------
    list of Path
        The files written.

    Raises
    ------
    ResultsExistError
        If ``overwrite`` is False and a file would change.
    """
    files = generate(task=task)  # first, so that a missing renderer leaves nothing half-written
    out = Path(out_dir)
    if not overwrite:
        changed = [
            fname
            for fname, data in files.items()
            if os.path.lexists(out / fname)
            and (not (out / fname).is_file() or (out / fname).read_bytes() != data)
        ]
        if changed:
            raise ResultsExistError(
                f"{str(out)!r} already holds diagram files that differ from the model "
                f"({', '.join(changed)}); use --force to overwrite"
            )
    out.mkdir(parents=True, exist_ok=True)
    return [atomic_write(out / fname, data) for fname, data in files.items()]


def stale_files(out_dir: str | Path = "diagrams", render_images: bool = True) -> list[str]:
    """Names of the generated files that are missing or differ in a folder.

    Parameters
    ----------
    out_dir : str or Path, optional
        The folder to compare with the model.
    render_images : bool, optional
        False compares DOT and Mermaid only.

    Returns
    -------
    list of str
        File names, empty when the folder matches the model.
    """
    out = Path(out_dir)
    stale = []
    for fname, data in generate(render_images=render_images).items():
        path = out / fname
        if not path.is_file() or path.read_bytes() != data:
            stale.append(fname)
    return stale
