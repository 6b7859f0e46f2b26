"""The controller FMU's waypoint spline, built in C (fmu/controller.c), against scipy's
CubicSpline (natural for n > 2, not-a-knot for n = 2) on random waypoint sets: the same
knots and PPoly coefficients within 1e-12 relative.
"""

from __future__ import annotations

import ctypes
import shutil
import textwrap

import numpy as np
import pytest
from scipy.interpolate import CubicSpline
from support.fmu import controller_fmu, unzip

from tdcr_sys import fmi as tfmi

if shutil.which("gcc") is None:
    pytest.skip("gcc is not installed: the FMU cannot be built", allow_module_level=True)

# exports build_spline of the FMU's own sources (its functions are static)
HARNESS = textwrap.dedent(
    """
    #include <stdlib.h>
    #include "tdcr_config.h"
    #include "controller.c"

    __attribute__((visibility("default"))) int spline(int n, const double *t,
            const double *x, const double *y, const double *z, double *knots, double *coefs) {
        TdcrController *c = (TdcrController *)calloc(1, sizeof *c);
        if (c == NULL) return -2;
        const double *const yy[3] = {x, y, z};
        char msg[256];
        int rc = build_spline(c, n, t, yy, msg, sizeof msg);
        memcpy(knots, c->knots, (size_t)n * sizeof(double));
        memcpy(coefs, c->coefs, (size_t)(4 * (n - 1) * 3) * sizeof(double));
        free(c);
        return rc;
    }
    """
)


@pytest.fixture(scope="module")
def spline(tmp_path_factory):
    folder = unzip(controller_fmu("2.0", tmp_path_factory), tmp_path_factory.mktemp("spline"))
    src = folder / "sources"
    (src / "harness.c").write_text(HARNESS)
    lib = ctypes.CDLL(str(tfmi.compile_sources(src, folder / "h.so", ("harness.c",))))
    dp = np.ctypeslib.ndpointer(np.float64, flags="C_CONTIGUOUS")
    lib.spline.argtypes = [ctypes.c_int, dp, dp, dp, dp, dp, dp]
    lib.spline.restype = ctypes.c_int

    def run(t, pts):
        n = len(t)
        knots, coefs = np.empty(n), np.empty((4, n - 1, 3))
        cols = [np.ascontiguousarray(pts[:, a]) for a in range(3)]
        assert lib.spline(n, np.ascontiguousarray(t), *cols, knots, coefs) == 0
        return knots, coefs

    return run


def test_spline_equals_scipy_on_random_sets(spline):
    rng = np.random.default_rng(2024)
    sizes = [2, 2, 3, 3, 4, 5, 8, 13, 32, 100, 1000, 4096]
    for n in sizes:
        t = np.cumsum(rng.uniform(1e-3, 3.0, n)) + rng.uniform(-5.0, 5.0)
        pts = rng.uniform(-100.0, 100.0, (n, 3))
        knots, coefs = spline(t, pts)
        ref = CubicSpline(t, pts, axis=0, bc_type="natural" if n > 2 else "not-a-knot")
        assert np.array_equal(knots, ref.x)
        for k in range(4):  # each power's coefficients relative to their own size
            scale = np.max(np.abs(ref.c[k])) or 1.0
            assert np.max(np.abs(coefs[k] - ref.c[k])) <= 1e-12 * scale, (n, k)
        if n == 2:  # scipy's not-a-knot with two points: the straight line
            assert np.all(coefs[:2] == 0.0)
