"""Package-wide rules: documented arguments, module and function sizes, light command line.

The docstring check follows python-control's ``tests/docstrings_test.py``: each
public function, class and method is parsed with ``numpydoc.docscrape`` and every
argument of its signature must appear in its Parameters section.
"""

import ast
import importlib
import inspect
import pkgutil
import subprocess
import sys
import warnings
from pathlib import Path

import pytest
from numpydoc.docscrape import NumpyDocString

import tdcr_sys

PACKAGE = Path(tdcr_sys.__file__).parent
# python -m entry points run the command when imported
MODULES = sorted(
    name
    for _, name, _ in pkgutil.walk_packages(tdcr_sys.__path__, prefix="tdcr_sys.")
    if not name.endswith("__main__")
)
MAX_MODULE_LINES = 800
MAX_FUNCTION_LINES = 100


def public_members(module):
    names = getattr(module, "__all__", None) or [n for n in vars(module) if not n.startswith("_")]
    for name in names:
        obj = getattr(module, name, None)
        if (inspect.isfunction(obj) or inspect.isclass(obj)) and obj.__module__ == module.__name__:
            yield name, obj


def public_methods(cls):
    for name, obj in vars(cls).items():
        if name.startswith("_"):
            continue
        if isinstance(obj, (staticmethod, classmethod)):
            obj = obj.__func__
        if inspect.isfunction(obj):
            yield f"{cls.__name__}.{name}", obj


def documented_parameters(doc: str) -> tuple[set, list]:
    """Names in the Parameters and Other Parameters sections, and numpydoc's warnings."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        parsed = NumpyDocString(doc)
    names = set()
    for section in ("Parameters", "Other Parameters", "Attributes"):
        for param in parsed[section]:
            for name in param.name.split(","):
                names.add(name.strip().lstrip("*"))
    return names, [str(w.message) for w in caught]


def signature_arguments(func):
    if func is None:
        return []
    try:
        sig = inspect.signature(func)
    except (TypeError, ValueError):
        return []
    return [
        a.name
        for a in sig.parameters.values()
        if a.name not in ("self", "cls") and not a.name.startswith("_")
    ]


def check(label: str, obj, func) -> list[str]:
    doc = inspect.getdoc(obj) or ""
    if not doc:
        return [f"{label}: no docstring"]
    args = signature_arguments(func)
    names, problems = documented_parameters(doc)
    out = [f"{label}: numpydoc: {p}" for p in problems]
    missing = [a for a in args if a not in names]
    out += [f"{label}: argument {a!r} not in its Parameters section" for a in missing]
    return out


@pytest.mark.parametrize("modname", MODULES)
def test_public_api_is_documented(modname):
    module = importlib.import_module(modname)
    assert module.__doc__, f"{modname} has no module docstring"
    problems = []
    for name, obj in public_members(module):
        if inspect.isclass(obj):
            own_init = "__init__" in vars(obj)  # an inherited constructor is documented upstream
            problems += check(name, obj, obj if own_init else None)
            for mname, meth in public_methods(obj):
                problems += check(mname, meth, meth)
        else:
            problems += check(name, obj, obj)
    assert not problems, "\n".join(problems)


def _sources():
    return sorted(PACKAGE.rglob("*.py"))


def test_no_module_is_over_its_size():
    big = [
        f"{p.relative_to(PACKAGE.parent)}: {n} lines"
        for p in _sources()
        if (n := len(p.read_text().splitlines())) > MAX_MODULE_LINES
    ]
    assert not big, f"modules over {MAX_MODULE_LINES} lines: {big}"


def test_no_function_is_over_its_size():
    long = []
    for path in _sources():
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                n = node.end_lineno - node.lineno + 1
                if n > MAX_FUNCTION_LINES:
                    where = f"{path.relative_to(PACKAGE.parent)}:{node.lineno}"
                    long.append(f"{where} {node.name}: {n}")
    assert not long, f"functions over {MAX_FUNCTION_LINES} lines: {long}"


HEAVY = ("control", "scipy", "matplotlib")


@pytest.mark.parametrize(
    "argv",
    [["--help"], ["scenarios"]]
    + [[cmd, "--help"] for cmd in ("info", "scenarios", "simulate", "stability", "statics", "fmu")]
    + [["diagram", "--help"], ["study", "--help"], ["study", "run", "--help"]],
)
def test_command_line_help_imports_no_numerics_library(argv):
    """Every command's --help, and `scenarios`, run without control, scipy or matplotlib."""
    code = (
        "import sys\n"
        "from tdcr_sys.cli.main import main\n"
        "try:\n"
        f"    main({argv!r})\n"
        "except SystemExit:\n"
        "    pass\n"
        f"heavy = sorted({{m.split('.')[0] for m in sys.modules}} & set({HEAVY!r}))\n"
        "print('HEAVY', heavy, file=sys.stderr)\n"
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip(), "the command printed nothing"
    assert "HEAVY []" in proc.stderr, proc.stderr.splitlines()[-1]


def test_library_import_does_not_choose_a_matplotlib_backend():
    """Importing and plotting leave pyplot's backend to the user."""
    code = (
        "import matplotlib\n"
        "matplotlib.use('svg')\n"
        "import tdcr_sys.plotting.simulation, tdcr_sys.plotting.style\n"
        "print(matplotlib.get_backend())\n"
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip() == "svg"


def test_every_raise_in_the_package_is_a_tdcr_error():
    """No plain ValueError/RuntimeError/TypeError raised on purpose (the CLI maps TdcrError)."""
    # (a KeyError from a mapping's lookup is that protocol's own error and stays)
    plain = ("ValueError", "RuntimeError", "TypeError", "Exception")
    found = []
    for path in _sources():
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Raise) and isinstance(node.exc, ast.Call):
                name = getattr(node.exc.func, "id", None)
                if name in plain:
                    found.append(f"{path.relative_to(PACKAGE.parent)}:{node.lineno} {name}")
    assert not found, found


def test_public_simulate_stays_the_function_after_its_module_is_imported():
    code = (
        "import tdcr_sys.simulate\n"
        "from tdcr_sys import simulate\n"
        "import tdcr_sys\n"
        "assert callable(simulate) and tdcr_sys.simulate is simulate, simulate\n"
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr
