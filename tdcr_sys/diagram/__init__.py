"""Block diagrams of the closed loop (the paper's Fig. 3), drawn from the live model.

Nothing here describes the wiring by hand: :func:`wiring` walks a
python-control :class:`~control.InterconnectedSystem` (its subsystems,
their signal labels and python-control's connection maps) and the writers
turn that into

* Graphviz DOT (:func:`to_dot`), laid out and rendered to SVG and PNG by
  the ``graphviz-pure`` wheel (:func:`render`);
* a Mermaid flowchart (:func:`to_mermaid`) for the README;
* a connection table (:func:`connection_table`), in signal-flow order.

Three diagrams (:data:`DIAGRAM_NAMES`: the loop, the loop with the plant
as an FMU, the plant alone) are generated into the repository's
``diagrams/`` by ``tdcr-sys diagram``; every file is deterministic, so
:func:`stale_files` can compare the committed ones with the model byte for
byte.

Modules, one layer each:

``walk``
    The model walk: :class:`Block`, :class:`Connection`, :class:`Wiring`.
``systems``
    The interconnects drawn, and the FMU stand-in.
``style``
    What the DOT and Mermaid writers draw alike.
``dot``, ``mermaid``, ``table``
    The writers.
``renderer``
    DOT to SVG and PNG.
``output``
    The files of ``diagrams/`` and the freshness check.
"""

from tdcr_sys.diagram.dot import to_dot
from tdcr_sys.diagram.mermaid import to_mermaid
from tdcr_sys.diagram.output import (
    DIAGRAM_NAMES,
    diagram_sources,
    generate,
    stale_files,
    write_diagrams,
)
from tdcr_sys.diagram.renderer import RENDERER, RENDERER_VERSION, render
from tdcr_sys.diagram.style import REGENERATE_COMMAND
from tdcr_sys.diagram.systems import (
    FMU_CAPTION,
    FMU_FILE,
    fmu_loop_system,
    fmu_plant_standin,
    loop_system,
    plant_system,
)
from tdcr_sys.diagram.table import connection_table
from tdcr_sys.diagram.walk import CAPTIONS, Block, Connection, Wiring, group_labels, wiring

__all__ = [
    "Block",
    "Connection",
    "Wiring",
    "wiring",
    "group_labels",
    "to_dot",
    "to_mermaid",
    "connection_table",
    "loop_system",
    "fmu_loop_system",
    "plant_system",
    "fmu_plant_standin",
    "diagram_sources",
    "render",
    "generate",
    "write_diagrams",
    "stale_files",
    "DIAGRAM_NAMES",
    "REGENERATE_COMMAND",
    "RENDERER",
    "RENDERER_VERSION",
    "FMU_FILE",
    "FMU_CAPTION",
    "CAPTIONS",
]
