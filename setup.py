"""Packaging beside pyproject.toml: the C sources of fmu/ travel inside the package.

The repository keeps the C sources at its top (``fmu/``); the built
distribution carries them as the package data ``tdcr_sys/_csrc`` so that an
installed package builds FMUs and its compiled engine without a checkout
(``tdcr_sys.csources.source_dir`` finds either).  Everything else is in
pyproject.toml.
"""

from setuptools import find_packages, setup

# (fmu/include/, the standard FMI headers, is a folder of its own: setuptools
# wants it named as a package to carry it without a warning)
CSRC = ["tdcr_sys._csrc", "tdcr_sys._csrc.include"]

setup(
    packages=find_packages(include=["tdcr_sys", "tdcr_sys.*"]) + CSRC,
    package_dir={"tdcr_sys._csrc": "fmu"},
    package_data={"tdcr_sys._csrc": ["*.c", "*.h"], "tdcr_sys._csrc.include": ["*.h"]},
)
