"""
FMU export and co-simulation
============================

The forward-kinematics plant as a standard FMU (FMI 2.0, ModelExchange and
CoSimulation), compiled from the C sources in the repository's ``fmu/``
folder with the system's C compiler (``gcc``).  The same FMU then replaces
the Python plant in the closed loop, stepped with ``doStep`` at 1 ms.

The command-line equivalent is::

    tdcr-sys fmu build --out build/tdcr_plant.fmu
    tdcr-sys fmu check build/tdcr_plant.fmu
    tdcr-sys simulate --scenario circle --plant fmu --fmu build/tdcr_plant.fmu
"""

import tempfile
from pathlib import Path

import numpy as np

from tdcr_sys import simulate
from tdcr_sys.fmi import FmuPlant, build_fmu, check_fmu, fmu_plant_block

folder = Path(tempfile.mkdtemp())
fmu = build_fmu(folder / "tdcr_plant.fmu")
print("built", fmu.name, f"({fmu.stat().st_size // 1024} kB)")

# %%
# Validate it
# -----------
# ``check_fmu`` runs FMPy's validation and simulates the FMU in
# ModelExchange and CoSimulation against the Python plant.
report = check_fmu(fmu)
print("FMPy validation problems:", report["problems"] or "none")
for mode, result in report["modes"].items():
    print(
        f"{mode}: ok = {result['ok']}, {result.get('steps')} steps, "
        f"largest difference from the Python plant {result.get('max_error')}"
    )
print("passed:", report["ok"])

# %%
# Step it by hand
# ---------------
# :class:`~tdcr_sys.fmi.plant.FmuPlant` wraps an FMU instance in
# CoSimulation: ``step(q_dot)`` advances by ``dt`` and returns the outputs.
q_dot = np.zeros(9)
# shorten tendon 1 of segment 1 at 5 mm/s: segment 1 bends, and segment 2,
# whose tendons keep their lengths while they run through segment 1, bends back
q_dot[0] = -5.0
with FmuPlant(fmu, dt=1e-3) as plant:
    for _ in range(200):  # 0.2 s
        y = plant.step(q_dot)  # [p (3), psi (6), q (9)]
print("tip p [mm]:      ", y[:3].round(4))
print("psi [rad]:       ", y[3:9].round(4))
print("tendons q [mm]:  ", y[9:].round(3))

# %%
# The FMU in the closed loop
# --------------------------
# ``fmu_plant_block`` makes the FMU a block with the plant's signal names;
# the other five blocks are unchanged.  Its tip equals the Python plant's.
cosim = simulate("circle", "none", duration=2.0, plant=fmu_plant_block(fmu, dt=1e-3))
python = simulate("circle", "none", duration=2.0)
diff = np.max(np.abs(cosim.outputs["p"] - python.outputs["p"]))
print("settling (FMU plant):", cosim.metrics["settling_time_s"], "s")
print("largest tip difference FMU vs Python:", diff, "mm")
