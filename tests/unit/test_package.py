"""Every public function and class has a docstring that documents each of its arguments.

In the spirit of python-control's ``tests/docstrings_test.py``.
"""

import importlib
import inspect
import pkgutil
import re

import pytest

import tdcr_sys

MODULES = sorted(name for _, name, _ in pkgutil.iter_modules(tdcr_sys.__path__, prefix="tdcr_sys."))


def public_members(module):
    names = getattr(module, "__all__", None) or [n for n in vars(module) if not n.startswith("_")]
    for name in names:
        obj = getattr(module, name, None)
        if (inspect.isfunction(obj) or inspect.isclass(obj)) and obj.__module__ == module.__name__:
            yield name, obj


def documented(doc: str, arg: str) -> bool:
    # the name as a word: "arg : type" in a numpy Parameters section, or in the text
    return bool(re.search(rf"(?<![\w.]){re.escape(arg)}(?!\w)", doc))


@pytest.mark.parametrize("modname", MODULES)
def test_public_api_is_documented(modname):
    module = importlib.import_module(modname)
    assert module.__doc__, f"{modname} has no module docstring"
    problems = []
    for name, obj in public_members(module):
        doc = inspect.getdoc(obj) or ""
        if not doc:
            problems.append(f"{name}: no docstring")
            continue
        func = obj.__init__ if inspect.isclass(obj) else obj
        if inspect.isclass(obj) and func is object.__init__:
            continue
        try:
            sig = inspect.signature(obj)
        except (TypeError, ValueError):
            continue
        for arg in sig.parameters.values():
            if arg.name in ("self", "cls") or arg.name.startswith("_"):
                continue
            if not documented(doc, arg.name):
                problems.append(f"{name}: argument {arg.name!r} not documented")
    assert not problems, "\n".join(problems)
