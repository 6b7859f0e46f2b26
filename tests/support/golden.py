"""A recorded set of the command line's outputs, as hashes: what a refactoring must not change.

:func:`record` runs a fixed list of ``tdcr-sys`` commands (:data:`COMMANDS`)
in this process, each into its own folder, and hashes everything they
print and write: result files, ``summary.json``, figures, reports, FMU and
SSP members, diagrams.  What varies from run to run and is not a result is
left out by one rule each (:func:`_normalized_text`, :func:`_summary`):
wall times, and the binaries inside FMUs (the compiler's output, checked by
the FMU tests themselves).  ``tests/data/golden_outputs.json`` holds the
record of the code as it was; ``tests/system/test_golden.py`` holds today's
outputs equal to it.  A deliberate change of an output re-records the file
(``python tests/support/golden.py --write``) in the commit that makes it,
saying why.
"""

from __future__ import annotations

import hashlib
import io
import json
import re
import sys
import zipfile
from pathlib import Path

DATA = Path(__file__).resolve().parents[1] / "data" / "golden_outputs.json"
EXAMPLES = Path(__file__).resolve().parents[2] / "examples"

# name -> arguments after ``tdcr-sys``; "{out}" is the command's own folder.
# Short runs (seconds each) that still reach every layer: both engines and
# solvers, the companion run, the stability studies and analyses, a study
# and its report, the FMUs, the SSP and the diagrams.
COMMANDS = {
    "info": ["info"],
    "scenarios": ["scenarios"],
    "simulate_circle": [
        "simulate",
        "--scenario",
        "circle",
        "--duration",
        "3",
        "--dpi",
        "50",
        "--out",
        "{out}",
    ],
    "simulate_spiral_compiled": [
        "simulate",
        "--scenario",
        "spiral",
        "--disturbance",
        "paper",
        "--engine",
        "compiled",
        "--duration",
        "6",
        "--no-companion",
        "--dpi",
        "50",
        "--out",
        "{out}",
    ],
    "simulate_adaptive": [
        "simulate",
        "--scenario",
        "circle",
        "--solver",
        "adaptive",
        "--duration",
        "1",
        "--no-companion",
        "--dpi",
        "50",
        "--out",
        "{out}",
    ],
    "simulate_bent_differential": [
        "simulate",
        "--scenario",
        "circle",
        "--disturbance",
        "differential",
        "--duration",
        "2",
        "--psi-s",
        "0.3",
        "0.2",
        "0.2",
        "1.0",
        "0.1",
        "2.0",
        "--objective",
        "min-bending",
        "--kp",
        "20",
        "--no-companion",
        "--figure-format",
        "png",
        "--dpi",
        "50",
        "--out",
        "{out}",
    ],
    "stability_json": ["stability", "--json"],
    "stability_discrete": ["stability", "--dt", "0.001"],
    "stability_studies": [
        "stability",
        "--dt",
        "0.001",
        "--study",
        "gains",
        "--study",
        "path",
        "--sweep-points",
        "7",
        "--path-points",
        "3",
        "--plot",
        "{out}",
        "--dpi",
        "50",
    ],
    "stability_saturation": [
        "stability",
        "--study",
        "saturation",
        "--plot",
        "{out}",
        "--dpi",
        "50",
        "--json",
    ],
    "stability_frequency": [
        "stability",
        "--frequency",
        "--dt",
        "0.001",
        "--plot",
        "{out}",
        "--dpi",
        "50",
    ],
    "stability_disturbance": [
        "stability",
        "--disturbance",
        "--dist-cases",
        "circle",
        "constant",
        "--dist-duration",
        "4",
        "--plot",
        "{out}",
        "--dpi",
        "50",
    ],
    "stability_robustness": [
        "stability",
        "--robustness",
        "d,tau",
        "--linearity",
        "tip",
        "--plot",
        "{out}",
        "--dpi",
        "50",
    ],
    "study": [
        "study",
        "run",
        str(EXAMPLES / "kp_speed_grid.toml"),
        "--engine",
        "compiled",
        "--workers",
        "1",
        "--no-progress",
        "--out",
        "{out}",
    ],
    "fmu_plant": ["fmu", "build", "--out", "{out}/tdcr_plant.fmu"],
    "fmu_controller": [
        "fmu",
        "build",
        "--model",
        "controller",
        "--fmi-version",
        "3.0",
        "--out",
        "{out}/tdcr_controller.fmu",
    ],
    "ssp": ["fmu", "build-ssp", "--out", "{out}/tdcr_loop.ssp"],
    "diagram": ["diagram", "--out", "{out}"],
}

# Commands whose printed round-off varies from run to run of the same code:
# their text is compared by :func:`same_text` with a tolerance and their
# figures are not hashed.  ``stability --frequency --dt 0.001`` was one while
# the reports printed the linearization's round-off (an eigenvalue
# "0.97-2.0e-11j" or "0.97": numpy's sums depend on where an array lies in
# memory); with the round-off no longer printed, its text and figures were the
# same in separate processes and after other commands in one process.
# The disturbance analysis starts from the same refined equilibrium: its
# gains move by 1e-9 with that round-off, enough for matplotlib's path
# simplification to draw other pixels.
NOISY = {"stability_disturbance"}
# Below this magnitude two printed numbers are the same round-off of 0.
ROUND_OFF = 1e-6

# commands that read another command's folder: name -> (source, arguments)
FOLLOW_UPS = {
    "study_report": ("study", ["study", "report", "{src}", "--dpi", "50"]),
}

_WALL = re.compile(r"(wall[ _]time[^\n]*?|took |in )(\d+(\.\d+)?(e[-+]?\d+)?)( ?m?s)")
_BINARY_SUFFIXES = (".so", ".dll", ".dylib")


def _sha(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


def _normalized_text(text: str, folder: str) -> str:
    """Printed text without wall times and without the run's own folder."""
    text = text.replace(folder, "{out}")
    lines = [ln for ln in text.splitlines() if "wall_time" not in ln]
    return _WALL.sub(lambda m: m.group(1) + "T" + m.group(5), "\n".join(lines))


def _summary(obj):
    """A JSON document without its wall times and elapsed times (at any depth)."""
    if isinstance(obj, dict):
        return {k: _summary(v) for k, v in obj.items() if "wall_time" not in k and k != "elapsed_s"}
    if isinstance(obj, list):
        return [_summary(v) for v in obj]
    return obj


def _table_text(path: Path) -> str:
    """A study's table as CSV text, without its wall-time columns."""
    import pyarrow.csv as pcsv
    import pyarrow.parquet as pq

    table = pq.read_table(path) if path.suffix == ".parquet" else pcsv.read_csv(path)
    keep = [c for c in table.column_names if "wall_time" not in c and c != "elapsed_s"]
    return "\n".join(f"{c}={table.column(c).to_pylist()!r}" for c in keep)


def _file_hashes(path: Path, base: Path, folder: str) -> dict:
    rel = str(path.relative_to(base))
    data = path.read_bytes()
    if path.suffix == ".json":
        doc = _summary(json.loads(data))
        return {rel: _sha(json.dumps(doc, sort_keys=True).replace(folder, "{out}").encode())}
    if path.suffix == ".jsonl":
        docs = [_summary(json.loads(ln)) for ln in data.decode().splitlines() if ln.strip()]
        return {rel: _sha(json.dumps(docs, sort_keys=True).replace(folder, "{out}").encode())}
    if path.suffix in (".csv", ".parquet") and path.name.startswith("results"):
        return {rel: _sha(_table_text(path).encode())}
    if path.suffix in (".fmu", ".ssp"):
        out = {}
        with zipfile.ZipFile(io.BytesIO(data)) as z:
            for info in sorted(z.infolist(), key=lambda i: i.filename):
                if info.is_dir():
                    continue
                if info.filename.endswith(_BINARY_SUFFIXES):
                    out[f"{rel}!{info.filename}"] = "binary"
                    continue
                member = z.read(info)
                if info.filename.endswith((".fmu",)):
                    inner = Path(info.filename)
                    with zipfile.ZipFile(io.BytesIO(member)) as zi:
                        for ii in sorted(zi.infolist(), key=lambda i: i.filename):
                            if ii.is_dir():
                                continue
                            key = f"{rel}!{inner}!{ii.filename}"
                            if ii.filename.endswith(_BINARY_SUFFIXES):
                                out[key] = "binary"
                            else:
                                out[key] = _sha(zi.read(ii))
                    continue
                out[f"{rel}!{info.filename}"] = _sha(member)
        return out
    if path.suffix in (".txt", ".md", ".csv", ".svg", ".dot", ".mmd") and path.stat().st_size < 1e8:
        text = data.decode("utf-8", errors="replace")
        if path.suffix in (".txt", ".md"):
            text = _normalized_text(text, folder)
        return {rel: _sha(text.encode())}
    return {rel: _sha(data)}


def _folder_hashes(base: Path, folder: str) -> dict:
    out = {}
    if not base.exists():
        return out
    for path in sorted(base.rglob("*")):
        if path.is_file() and not path.name.startswith("."):
            if path.name.endswith((".lock",)) or "journal" in path.name:
                continue
            out.update(_file_hashes(path, base, folder))
    return out


def _run(name: str, argv: list, root: Path, fmt: dict) -> dict:
    from support.cli import run_main

    folder = root / name
    args = [a.format(out=folder, **fmt) for a in argv]
    if not any("{out}" in a for a in argv):
        folder.mkdir(parents=True, exist_ok=True)
    rc, out, err = run_main(args)
    out = out.replace(str(root), "{root}")
    entry = {
        "exit": rc,
        # the text itself, so that a difference shows as a diff
        "stdout": _normalized_text(out, str(folder)).splitlines(),
        "stderr_lines": len([ln for ln in err.splitlines() if ln.strip()]),
    }
    files = _folder_hashes(folder, str(folder))
    if name in NOISY:
        files = {
            k: "noisy" if k.endswith((".png", ".pdf", ".svg")) else v for k, v in files.items()
        }
    entry["files"] = files
    return entry


_NUMBER = re.compile(
    r"[-+]?(?:\d+\.?\d*|\.\d+)(?:e[-+]?\d+)?(?:[-+](?:\d+\.?\d*|\.\d+)(?:e[-+]?\d+)?j)?"
)


def _numbers(line: str) -> tuple[str, list]:
    """A line's text with its numbers taken out, and the numbers (complex where written so)."""
    nums = []

    def take(m):
        tok = m.group(0)
        nums.append(complex(tok) if tok.endswith("j") else complex(float(tok), 0.0))
        return "#"

    return _NUMBER.sub(take, line), nums


def same_text(a: list, b: list, tol: float = 1e-9) -> list:
    """The lines of ``b`` that differ from ``a`` beyond round-off (an empty list: the same).

    Lines compare equal when their words are the same apart from numbers, and
    each pair of numbers differs by at most ``tol`` (absolute, or relative
    for numbers above 1) or both are below :data:`ROUND_OFF` (round-off of
    an exact 0, e.g. 6.5e-14 and 6.9e-14); a complex number whose
    imaginary part is below ``tol`` equals its real part written alone.
    """
    bad = []
    if len(a) != len(b):
        return [f"{len(b)} lines instead of {len(a)}"]
    for x, y in zip(a, b):
        if x == y:
            continue
        (tx, nx), (ty, ny) = _numbers(x), _numbers(y)
        # columns move when a number is written shorter: compare words
        ok = tx.split() == ty.split() and len(nx) == len(ny)
        ok = ok and all(
            abs(u - v) <= tol * max(1.0, abs(u)) or max(abs(u), abs(v)) < ROUND_OFF
            for u, v in zip(nx, ny)
        )
        if not ok:
            bad.append(f"{x!r} -> {y!r}")
    return bad


def record(root: Path) -> dict:
    """Run :data:`COMMANDS` and :data:`FOLLOW_UPS` under ``root``; their hashes by name.

    Parameters
    ----------
    root : Path
        An empty folder; each command writes into ``root / name``.
    """
    import matplotlib

    root = Path(root)
    res = {"matplotlib": matplotlib.__version__, "outputs": {}}
    for name, argv in COMMANDS.items():
        res["outputs"][name] = _run(name, argv, root, {})
    for name, (src, argv) in FOLLOW_UPS.items():
        res["outputs"][name] = _run(name, argv, root, {"src": root / src})
        # the report writes into the study's folder: its new files are its own
        res["outputs"][name]["files"] = {
            k: v
            for k, v in _folder_hashes(root / src, str(root / src)).items()
            if k not in res["outputs"][src]["files"]
        }
    return res


if __name__ == "__main__":
    import tempfile

    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
    with tempfile.TemporaryDirectory() as tmp:
        rec = record(Path(tmp))
    if "--write" in sys.argv:
        DATA.parent.mkdir(exist_ok=True)
        DATA.write_text(json.dumps(rec, indent=1, sort_keys=True) + "\n")
        print(f"wrote {DATA}")
    else:
        print(json.dumps(rec, indent=1, sort_keys=True))
