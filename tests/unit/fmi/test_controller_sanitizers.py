"""Misuse of the controller FMU's C API under AddressSanitizer and UndefinedBehaviorSanitizer:
NULL arrays, unknown and mistyped value references, parameters out of range, bad resource
locations, steps back in time, past stopTime and past the path's end, calls out of order,
for FMI 2.0 and 3.0: error statuses, no memory error, no undefined behaviour, no leak.
"""

from __future__ import annotations

import shutil
import subprocess
import textwrap

import pytest
from support.fmu import unzip, waypoint_file_fmu

from tdcr_sys.fmi.build import FMI_HEADER_DIR

if shutil.which("gcc") is None:
    pytest.skip("gcc is not installed: the FMU cannot be built", allow_module_level=True)

COMMON = """
#include <math.h>
#include <stdio.h>
static int errors = 0;
#define EXPECT_ERROR(call) errors += ((call) == 3) ? 0 : 1000
"""

FMI2_DRIVER = COMMON + textwrap.dedent(
    """
    #include "fmi2.c"
    static void logger(fmi2ComponentEnvironment e, fmi2String n, fmi2Status s, fmi2String c,
                       fmi2String m, ...) { (void)e; (void)n; (void)s; (void)c; (void)m; }
    int main(int argc, char **argv) {
        fmi2CallbackFunctions cb = {logger, calloc, free, NULL, NULL};
        fmi2ValueReference bad[3] = {0, 100000, CVR_COUNT}, ivr[2] = {CVR_TRAJECTORY,
                                                                     CVR_N_WAYPOINTS};
        double v[3] = {1.0, 2.0, NAN}, out[CVR_HOLD + 9];
        fmi2ValueReference all[CVR_HOLD + 9];
        int iv[2] = {3, 40};
        for (int i = 0; i < CVR_HOLD + 9; i++) all[i] = (fmi2ValueReference)i;
        for (int round = 0; round < 2; round++) {
            iv[0] = 3;
            iv[1] = 40;
            fmi2Component c = fmi2Instantiate("c", round ? fmi2ModelExchange : fmi2CoSimulation,
                                              TDCR_GUID, argv[1], &cb, 0, 0);
            if (c == NULL) return 1;
            EXPECT_ERROR(fmi2GetReal(c, bad, 3, v));  /* no getter before initialization */
            EXPECT_ERROR(fmi2SetReal(c, bad, 3, v));
            EXPECT_ERROR(fmi2SetReal(c, NULL, 3, v));
            EXPECT_ERROR(fmi2SetInteger(c, bad, 1, iv));
            EXPECT_ERROR(fmi2SetString(c, bad, 1, NULL));
            if (fmi2SetInteger(c, ivr, 2, iv) != 0) return 2; /* 40 waypoints: too many */
            fmi2SetupExperiment(c, 0, 0, 0.0, 1, 1.0);
            fmi2EnterInitializationMode(c);
            EXPECT_ERROR(fmi2ExitInitializationMode(c));
            iv[0] = 4;
            fmi2SetInteger(c, ivr, 1, iv); /* the resource file */
            if (fmi2ExitInitializationMode(c) != 0) return 3;
            if (fmi2GetReal(c, all, CVR_HOLD + 9, out) != 0) return 4;
            EXPECT_ERROR(fmi2SetInteger(c, ivr, 1, iv)); /* fixed after initialization */
            EXPECT_ERROR(fmi2GetInteger(c, all, 1, iv));
            EXPECT_ERROR(fmi2GetBoolean(c, NULL, 1, NULL));
            if (round == 0) {
                if (fmi2DoStep(c, 0.0, 0.5, 1) != 0) return 5;
                EXPECT_ERROR(fmi2DoStep(c, 0.0, 0.5, 1));  /* back in time */
                EXPECT_ERROR(fmi2DoStep(c, 0.5, -1.0, 1));
                EXPECT_ERROR(fmi2DoStep(c, 0.5, 5.0, 1));  /* past stopTime */
                EXPECT_ERROR(fmi2SetTime(c, 0.3));         /* ME only */
            } else {
                EXPECT_ERROR(fmi2DoStep(c, 0.0, 0.5, 1));  /* CS only */
                fmi2EnterContinuousTimeMode(c);
                if (fmi2GetDerivatives(c, NULL, 0) != 0) return 6;
                if (fmi2GetContinuousStates(c, NULL, 0) != 0) return 7;
                fmi2SetTime(c, 2.5);                       /* past the last waypoint */
                EXPECT_ERROR(fmi2GetReal(c, &all[CVR_P_D], 3, out)); /* outputs */
            }
            fmi2Terminate(c);
            fmi2Reset(c);
            fmi2FreeInstance(c);
        }
        if (fmi2Instantiate("x", fmi2CoSimulation, "{bad}", argv[1], &cb, 0, 0) != NULL) return 8;
        fmi2Component c = fmi2Instantiate("y", fmi2CoSimulation, TDCR_GUID, "file:///no%2", &cb,
                                          0, 0);
        fmi2SetInteger(c, ivr, 1, iv);
        fmi2EnterInitializationMode(c);
        EXPECT_ERROR(fmi2ExitInitializationMode(c)); /* no such file */
        fmi2FreeInstance(c);
        fmi2FreeInstance(NULL);
        printf("errors %d\\n", errors);
        return errors != 0;
    }
    """
)

FMI3_DRIVER = COMMON + textwrap.dedent(
    """
    #include "fmi3.c"
    static void logger(fmi3InstanceEnvironment e, fmi3Status s, fmi3String c, fmi3String m) {
        (void)e; (void)s; (void)c; (void)m;
    }
    int main(int argc, char **argv) {
        fmi3ValueReference bad[2] = {7, CVR_COUNT + 5}, ivr[1] = {CVR_TRAJECTORY};
        fmi3ValueReference bvr[1] = {CVR_HOLD_AT_LIMITS}, tvr[1] = {CVR_COUNT};
        double v[2] = {NAN, 1.0}, t[1];
        fmi3Int32 four[1] = {4};
        fmi3Boolean b[1];
        fmi3Boolean flags[3];
        double last;
        for (int round = 0; round < 2; round++) {
            const char *res = round ? NULL : argv[1];
            fmi3Instance c = fmi3InstantiateCoSimulation("c", TDCR_GUID, res, 0, 1, 0, 0, NULL, 0,
                                                         NULL, logger, NULL);
            if (c == NULL) return 1;
            EXPECT_ERROR(fmi3GetFloat64(c, bad, 2, v, 2)); /* Instantiated: no getter */
            fmi3Reset(c);
            EXPECT_ERROR(fmi3SetFloat64(c, bad, 2, v, 1));
            fmi3Reset(c);
            EXPECT_ERROR(fmi3SetInt32(c, bad, 1, four, 1));
            fmi3Reset(c);
            fmi3SetInt32(c, ivr, 1, four, 1);
            fmi3EnterInitializationMode(c, 0, 0.0, 0.0, 1, 1.0);
            if (round == 1) {
                EXPECT_ERROR(fmi3ExitInitializationMode(c)); /* no resources folder */
                fmi3FreeInstance(c);
                continue;
            }
            if (fmi3ExitInitializationMode(c) != 0) return 2;
            if (fmi3GetBoolean(c, bvr, 1, b, 1) != 0 || !b[0]) return 3;
            if (fmi3DoStep(c, 0.0, 0.75, 1, &flags[0], &flags[1], &flags[2], &last) != 0) return 4;
            if (fmi3GetFloat64(c, tvr, 1, t, 1) != 0 || t[0] != 0.75) return 5;
            EXPECT_ERROR(fmi3DoStep(c, 0.75, 0.5, 1, NULL, NULL, NULL, NULL));
            fmi3Reset(c);
            EXPECT_ERROR(fmi3GetBoolean(c, NULL, 1, NULL, 1));
            fmi3FreeInstance(c);
        }
        fmi3FreeInstance(NULL);
        printf("errors %d\\n", errors);
        return errors != 0;
    }
    """
)


@pytest.mark.parametrize("version", ["2.0", "3.0"])
def test_misuse_is_clean_under_sanitizers(version, tmp_path_factory, tmp_path):
    folder = unzip(waypoint_file_fmu(version, tmp_path_factory), tmp_path / "x")
    src = folder / "sources"
    (src / "driver.c").write_text(FMI2_DRIVER if version == "2.0" else FMI3_DRIVER)
    exe = tmp_path / "driver"
    cmd = ["gcc", "-std=c99", "-g", "-O0", "-fsanitize=address,undefined"]  # -O0: 1 s, not 7
    cmd += ["-fno-sanitize-recover=undefined", "-fno-omit-frame-pointer", "-ffp-contract=off"]
    cmd += ["-I", str(src), "-I", str(FMI_HEADER_DIR), "-o", str(exe), str(src / "driver.c")]
    built = subprocess.run(cmd + ["-lm"], capture_output=True, text=True)
    if built.returncode != 0 and "asan" in built.stderr.lower():
        pytest.skip(f"gcc cannot build with the sanitizers here: {built.stderr[-300:]}")
    assert built.returncode == 0, built.stderr[-3000:]
    resources = (folder / "resources").as_uri() if version == "2.0" else f"{folder}/resources/"
    run = subprocess.run([str(exe), resources], capture_output=True, text=True, timeout=60)
    assert run.returncode == 0, run.stdout + run.stderr[-3000:]
    assert "errors 0" in run.stdout
