"""The SSP writer and checker (tdcr_sys.fmi.ssp) and the master semantics (tdcr_sys.cosim).

A system of two plant FMUs coupled through their states (A.q -> B.q_dot,
B.q -> A.q_dot) has a closed-form answer for each master: the Jacobi
recursion ``a+ = a + dt b, b+ = b + dt a`` and the Gauss-Seidel one differ
in the first step, so it tells which one libcosim and Ecos run, and that
both apply the .ssd's parameter sets, independently of the controller FMU.
"""

from __future__ import annotations

import importlib.util
import shutil
import zipfile

import numpy as np
import pytest

from tdcr_sys import Robot
from tdcr_sys.cosim import jacobi_plant_block, plant_tip, run_ssp, simulate_jacobi
from tdcr_sys.errors import FmuError, ParameterError
from tdcr_sys.fmi.ssp import (
    SSD_NAME,
    Component,
    check_ssp,
    loop_connections,
    validate_ssd,
    write_ssp,
)

if shutil.which("gcc") is None:
    pytest.skip("gcc is not installed: the FMU cannot be built", allow_module_level=True)
pytest.importorskip("fmpy")
pytest.importorskip("lxml")

DT = 1e-3
PSI_A = [0.3, 0.2, 0.0, 0.0, 0.0, 0.0]
PSI_B = [0.0, 0.0, 0.1, -0.4, 0.0, 0.0]


def _coupling():
    return [("A", f"q[{i}]", "B", f"q_dot[{i}]") for i in range(9)] + [
        ("B", f"q[{i}]", "A", f"q_dot[{i}]") for i in range(9)
    ]


@pytest.fixture(scope="module")
def two_fmus(fmu2_path, tmp_path_factory):
    folder = tmp_path_factory.mktemp("two")
    b = folder / "plant_b.fmu"
    shutil.copy(fmu2_path, b)
    return fmu2_path, b


def _components(two_fmus, **extra):
    a, b = two_fmus
    pa = {f"psi_s[{i}]": x for i, x in enumerate(PSI_A)}
    pb = {f"psi_s[{i}]": x for i, x in enumerate(PSI_B)}
    return [Component("A", a, pa | extra), Component("B", b, pb)]


@pytest.fixture(scope="module")
def two_ssp(two_fmus, tmp_path_factory):
    out = tmp_path_factory.mktemp("ssp") / "two.ssp"
    return write_ssp(out, _components(two_fmus), _coupling(), dt=DT, stop_time=0.01)


def test_written_package_holds_the_ssd_and_both_fmus(two_ssp, two_fmus):
    with zipfile.ZipFile(two_ssp) as zf:
        names = set(zf.namelist())
        text = zf.read(SSD_NAME).decode()
        assert zf.read("resources/plant_b.fmu") == two_fmus[1].read_bytes()
    assert names == {SSD_NAME, "resources/tdcr_plant.fmu", "resources/plant_b.fmu"}
    validate_ssd(text)  # SSP 1.0 schema
    assert text.count("<ssd:Connection ") == 18
    from fmpy.ssp.ssd import read_ssd  # a reader of its own, validating too

    ssd = read_ssd(str(two_ssp), validate=True)
    assert [c.name for c in ssd.system.elements] == ["A", "B"]
    assert len(ssd.system.connections) == 18
    info = check_ssp(two_ssp)
    assert info == {
        "components": {"A": "resources/tdcr_plant.fmu", "B": "resources/plant_b.fmu"},
        "connections": 18,
        "parameters": {"A": 6, "B": 6},
    }


def test_schema_refuses_a_broken_ssd(two_ssp):
    with zipfile.ZipFile(two_ssp) as zf:
        text = zf.read(SSD_NAME).decode()
    validate_ssd(text)
    with pytest.raises(ParameterError, match="SSP 1.0 schema"):
        validate_ssd(text.replace('version="1.0" name="tdcr_loop"', 'name="tdcr_loop"'))
    with pytest.raises(ParameterError, match="SSP 1.0 schema"):
        validate_ssd(text.replace("<ssc:Real/>", "<ssc:Float64/>", 1))
    with pytest.raises(ParameterError, match="well-formed"):
        validate_ssd(text[:-40])


def test_missing_fmu_is_refused(two_fmus, tmp_path):
    comps = _components(two_fmus)
    comps[1].fmu = tmp_path / "nowhere.fmu"
    with pytest.raises(FmuError, match="component 'B' is missing"):
        write_ssp(tmp_path / "x.ssp", comps, _coupling())
    assert not (tmp_path / "x.ssp").exists()


def test_connection_to_a_variable_that_does_not_exist_is_refused(two_fmus, tmp_path):
    bad = _coupling()
    bad[3] = ("A", "q[3]", "B", "q_dott[3]")
    with pytest.raises(ParameterError, match=r"component 'B'.*no variable 'q_dott\[3\]'"):
        write_ssp(tmp_path / "x.ssp", _components(two_fmus), bad)
    bad[3] = ("A", "q[3]", "C", "q_dot[3]")
    with pytest.raises(ParameterError, match="component 'C'"):
        write_ssp(tmp_path / "x.ssp", _components(two_fmus), bad)
    bad[3] = ("A", "q[3]", "B", "q[3]")  # an output as the end of a connection
    with pytest.raises(ParameterError, match="causality 'output', a connection needs an input"):
        write_ssp(tmp_path / "x.ssp", _components(two_fmus), bad)
    bad[3] = ("A", "q[4]", "B", "q_dot[4]")  # B.q_dot[4] then has two sources
    with pytest.raises(ParameterError, match="connected twice"):
        write_ssp(tmp_path / "x.ssp", _components(two_fmus), bad)
    assert not (tmp_path / "x.ssp").exists()


def test_unknown_or_mistyped_parameter_is_refused(two_fmus, tmp_path):
    with pytest.raises(ParameterError, match="no parameter 'psi_z'"):
        write_ssp(tmp_path / "x.ssp", _components(two_fmus, psi_z=1.0), _coupling())
    with pytest.raises(ParameterError, match="causality 'output'"):
        write_ssp(tmp_path / "x.ssp", _components(two_fmus, **{"p[0]": 1.0}), _coupling())
    with pytest.raises(ParameterError, match="is a Real"):
        write_ssp(tmp_path / "x.ssp", _components(two_fmus, d="3"), _coupling())
    with pytest.raises(ParameterError, match="finite"):
        write_ssp(tmp_path / "x.ssp", _components(two_fmus, d=float("nan")), _coupling())
    with pytest.raises(ParameterError, match="is a Real"):
        write_ssp(tmp_path / "x.ssp", _components(two_fmus, d=True), _coupling())
    out = write_ssp(tmp_path / "int.ssp", _components(two_fmus, d=4), _coupling())
    with zipfile.ZipFile(out) as zf:  # an int for a Real parameter is written as a Real
        assert '<ssv:Parameter name="d"><ssv:Real value="4.0"/>' in zf.read(SSD_NAME).decode()


def test_check_refuses_a_tampered_package(two_ssp, tmp_path):
    def tampered(name, edit):
        out = tmp_path / name
        with zipfile.ZipFile(two_ssp) as src, zipfile.ZipFile(out, "w") as dst:
            for item in src.infolist():
                data = edit(item.filename, src.read(item))
                if data is not None:
                    dst.writestr(item, data)
        return out

    no_fmu = tampered("a.ssp", lambda n, d: None if n.endswith("plant_b.fmu") else d)
    with pytest.raises(FmuError, match="component 'B' is missing"):
        check_ssp(no_fmu)
    renamed = tampered(
        "b.ssp",
        lambda n, d: (
            d.replace(b'endConnector="q_dot[2]"', b'endConnector="qdot[2]"') if n == SSD_NAME else d
        ),
    )
    with pytest.raises(ParameterError, match=r"no variable 'qdot\[2\]'"):
        check_ssp(renamed)
    outside = tampered(
        "d.ssp",
        lambda n, d: (
            d.replace(b'source="resources/plant_b.fmu"', b'source="../plant_b.fmu"')
            if n == SSD_NAME
            else d
        ),
    )
    with pytest.raises(ParameterError, match="points outside the package"):
        check_ssp(outside)
    no_ssd = tampered("c.ssp", lambda n, d: None if n == SSD_NAME else d)
    with pytest.raises(ParameterError, match="holds no SystemStructure.ssd"):
        check_ssp(no_ssd)


def test_loop_connections_join_plant_and_controller_by_name():
    conns = loop_connections()
    assert len(conns) == 3 + 6 + 9 + 9
    assert ("plant", "psi[5]", "controller", "psi[5]") in conns
    assert ("controller", "q_dot[8]", "plant", "q_dot[8]") in conns
    assert len({c[3] for c in conns if c[2] == "plant"}) == 9


# ------------------------------------------------- the masters' semantics


def _recursions(robot, steps):
    """A's and B's q after each step: Jacobi and Gauss-Seidel (A first)."""
    qa, qb = robot.tendon_lengths(np.array(PSI_A)), robot.tendon_lengths(np.array(PSI_B))
    out = {}
    for kind in ("jacobi", "gauss-seidel"):
        a, b, rows = qa.copy(), qb.copy(), []
        for _ in range(steps):
            a_new = a + DT * b
            b = b + DT * (a if kind == "jacobi" else a_new)
            a = a_new
            rows.append(np.concatenate([a, b]))
        out[kind] = np.array(rows)
    return out


@pytest.mark.parametrize("importer", ["libcosim", "ecos"])
def test_importer_is_a_jacobi_master_that_applies_the_parameters(two_ssp, importer):
    module = {"libcosim": "libcosimpy", "ecos": "ecospy"}[importer]
    if importlib.util.find_spec(module) is None:
        pytest.skip(f"{module} is not installed")
    steps = 8
    record = [(el, [f"q[{i}]" for i in range(9)]) for el in ("A", "B")]
    run = run_ssp(two_ssp, importer, steps=steps, dt=DT, record=record, timeout=120)
    got = np.vstack([run.signal("A", "q"), run.signal("B", "q")]).T
    expected = _recursions(Robot(), steps)
    assert np.array_equal(got, expected["jacobi"])  # the FMU's q + dt q_dot, exactly
    assert np.abs(got - expected["gauss-seidel"]).max() > 1e-4
    assert np.array_equal(run.time, np.arange(1, steps + 1) * DT)


def test_run_ssp_reports_an_importer_failure(two_ssp, tmp_path):
    if importlib.util.find_spec("libcosimpy") is None:
        pytest.skip("libcosimpy is not installed")
    with pytest.raises(FmuError, match="no variables"):
        run_ssp(two_ssp, "libcosim", steps=2, record=[("A", ["nothing[0]"])], timeout=120)
    with pytest.raises(ParameterError, match="no SSP package"):
        run_ssp(tmp_path / "none.ssp", "libcosim", steps=2)


# --------------------------------------------- the Python side, same semantics


def test_jacobi_plant_outputs_the_previous_state(robot):
    block = jacobi_plant_block(robot, DT)
    q0 = robot.tendon_lengths(np.array([0.2, 0.1, 0.0, 0.3, -0.2, 0.1]))
    u = np.linspace(-2.0, 2.0, 9)
    assert np.array_equal(block._out(0.0, q0, u), block._out(0.0, q0, -u))  # no feedthrough
    y0 = np.array(block._out(0.0, q0, u))
    q1 = block._rhs(0.0, q0, u)
    assert np.array_equal(q1, q0 + DT * u)
    assert np.array_equal(np.array(block._out(DT, q1, u)), y0)  # one step late
    q2 = block._rhs(DT, q1, u)
    assert np.array_equal(np.array(block._out(2 * DT, q2, u))[9:], q1)
    assert np.array_equal(np.array(block._out(DT, q1, u)), y0)  # asked again: the same
    assert np.abs(y0[:3] - robot.tip(robot.config_from_tendons(q0))).max() <= 1e-9


def test_jacobi_loop_is_the_loop_with_a_one_step_late_measurement():
    """The controller's inputs at t_k are the plant's outputs of t_k-1; python-control agrees."""
    fast = simulate_jacobi("spiral", "paper", duration=0.3)
    tip = plant_tip(fast)
    assert np.array_equal(fast.outputs["p"][:, 1:], tip[:, :-1])
    assert np.array_equal(fast.outputs["p"][:, 0], tip[:, 0])
    ref = simulate_jacobi("spiral", "paper", duration=0.3, engine="control")
    assert np.array_equal(ref.outputs["p"], fast.outputs["p"])
    assert np.array_equal(ref.states, fast.states)


# ------------------------------------------------------------ build-ssp


@pytest.fixture(scope="module")
def loop_fmus(fmu2_path, tmp_path_factory):
    """The plant FMU and a controller FMU (the paper's circle), built once."""
    from tdcr_sys.fmi.build import build_controller_fmu

    folder = tmp_path_factory.mktemp("ctrl")
    return fmu2_path, build_controller_fmu(folder / "tdcr_controller.fmu")


def test_cli_build_ssp_writes_a_checked_package(cli, loop_fmus, tmp_path):
    plant, ctrl = loop_fmus
    out = tmp_path / "loop.ssp"
    args = ["fmu", "build-ssp", "--out", str(out), "--plant-fmu", str(plant)]
    proc = cli(
        *args, "--controller-fmu", str(ctrl), "--kp", "20", "--psi-s", *"0.1 0 0 0 0 0".split()
    )
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip() == str(out)
    assert check_ssp(out)["connections"] == 27
    with zipfile.ZipFile(out) as zf:
        text = zf.read(SSD_NAME).decode()
    assert '<ssv:Parameter name="kp"><ssv:Real value="20.0"/>' in text
    assert '<ssv:Parameter name="psi_s[0]"><ssv:Real value="0.1"/>' in text
    assert '<ssv:Parameter name="hold_at_limits"><ssv:Boolean value="true"/>' in text
    assert 'baseStepSize="0.001"' in text and 'stopTime="30.0"' in text


def test_cli_build_ssp_refuses_a_missing_fmu(cli, loop_fmus, tmp_path):
    plant, _ = loop_fmus
    out = tmp_path / "loop.ssp"
    args = ["fmu", "build-ssp", "--out", str(out), "--plant-fmu", str(plant)]
    proc = cli(*args, "--controller-fmu", str(tmp_path / "gone.fmu"))
    assert proc.returncode == 2
    assert "component 'controller' is missing" in proc.stderr and "gone.fmu" in proc.stderr
    assert not out.exists()
    proc = cli(
        "fmu",
        "build-ssp",
        "--out",
        str(out),
        "--controller-fmu",
        str(plant),
        "--plant-fmu",
        str(plant),
    )  # a plant where the controller belongs
    assert proc.returncode == 2
    assert "component 'controller': the FMU tdcr_plant.fmu has no variable" in proc.stderr
    assert not out.exists()


def test_master_clocks():
    """libcosim counts nanoseconds, Ecos adds the step: both leave k dt by ulps."""
    from tdcr_sys.cosim import master_clock

    n = 20_000
    exact_t, exact_h = master_clock("exact", n, DT)
    assert np.array_equal(exact_t, np.arange(n + 1) * DT) and np.all(exact_h == DT)
    t, h = master_clock("libcosim", n, DT)
    points = [k * 1_000_000 / 1e9 for k in range(n + 1)]  # int ns / 1e9, one by one
    assert h.tolist() == [b - a for a, b in zip(points, points[1:])]
    assert t[0] == 0.0 and t[1:].tolist() == [a + b for a, b in zip(points, h.tolist())]
    assert np.any(h != DT) and np.any(t != exact_t)
    assert np.abs(t - exact_t).max() <= 1e-14
    t, h = master_clock("ecos", n, DT)
    acc = [0.0]
    for _ in range(n):
        acc.append(acc[-1] + DT)
    assert t.tolist() == acc and np.all(h == DT) and np.any(t != exact_t)
    with pytest.raises(ParameterError, match="whole nanoseconds"):
        master_clock("libcosim", 10, 1.5e-10)
    with pytest.raises(ParameterError):
        master_clock("sundial", 10, DT)


def test_jacobi_plant_steps_by_the_masters_step_sizes(robot):
    from tdcr_sys.cosim import JacobiPlantBlock

    sizes = np.array([1e-3, 1.0000000000000002e-3, 0.9999999999999998e-3])
    block = JacobiPlantBlock(robot, DT, step_sizes=sizes)
    q = robot.tendon_lengths(np.zeros(6))
    u = np.linspace(-3.0, 3.0, 9)
    for k in range(3):
        q_next = block._rhs(k * DT, q, u)
        assert np.array_equal(q_next, q + sizes[k] * u)
        q = q_next
    assert np.array_equal(block._rhs(3 * DT, q, u), q + DT * u)  # past the clock: dt


@pytest.mark.parametrize(
    "kwargs, says",
    [
        ({"dt": 1e-320}, "steps are allowed"),
        ({"dt": 1e308}, "whole multiple of dt"),
        ({"duration": 0.0015}, "whole multiple of dt"),
        ({"duration": 1e308}, "steps are allowed"),
        ({"kp": 1e308}, "non-finite"),
        ({"out": "loop.zip"}, r"ends in \.ssp"),
    ],
)
def test_build_ssp_refuses_what_simulate_refuses_before_building(
    tmp_path, monkeypatch, kwargs, says
):
    """These made a package that simulate refuses (libcosim then aborted, exit 134):
    refused before an FMU is compiled."""
    from tdcr_sys.errors import TdcrError
    from tdcr_sys.fmi import build as fmu_build
    from tdcr_sys.fmi.ssp import build_ssp

    def no_build(*args, **kw):
        raise AssertionError("an FMU was built before the settings were checked")

    monkeypatch.setattr(fmu_build, "build_fmu", no_build)
    monkeypatch.setattr(fmu_build, "build_controller_fmu", no_build)
    kwargs = {"out": tmp_path / "loop.ssp", **kwargs}
    with pytest.raises(TdcrError, match=says):
        build_ssp(**kwargs)
    assert list(tmp_path.iterdir()) == []


@pytest.fixture(scope="module")
def loop_ssp(loop_fmus, tmp_path_factory):
    """The loop's package with a parameter set that differs from the controller's starts."""
    from tdcr_sys.fmi.ssp import build_ssp

    plant, ctrl = loop_fmus
    out = tmp_path_factory.mktemp("loop") / "loop.ssp"
    return build_ssp(out, plant_fmu=plant, controller_fmu=ctrl, kp=20.0, psi_s=[0.1, 0, 0, 0, 0, 0])


def test_fmu_check_checks_an_ssp_package(cli, loop_ssp):
    """`fmu check x.ssp` failed with FMPy's "no item named modelDescription.xml"."""
    import json

    proc = cli("fmu", "check", str(loop_ssp), timeout=300)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert proc.stdout.splitlines()[0] == f"{loop_ssp}: OK (SSP package)"
    assert "27 connections" in proc.stdout
    report = json.loads(cli("fmu", "check", str(loop_ssp), "--json", timeout=300).stdout)
    assert report["kind"] == "ssp" and report["ok"]
    assert set(report["fmus"]) == {"plant", "controller"}
    assert report["fmus"]["plant"]["path"] == "resources/tdcr_plant.fmu"
    assert all(r["ok"] for r in report["fmus"].values())


def test_fmu_check_fails_a_broken_package(cli, loop_ssp, tmp_path):
    bad = tmp_path / "bad.ssp"
    with zipfile.ZipFile(loop_ssp) as src, zipfile.ZipFile(bad, "w") as dst:
        for item in src.infolist():
            data = src.read(item)
            if item.filename == SSD_NAME:
                data = data.replace(b'endConnector="q_dot[2]"', b'endConnector="qdot[2]"')
            dst.writestr(item, data)
    proc = cli("fmu", "check", str(bad), timeout=300)
    assert proc.returncode == 1
    assert "FAILED (SSP package)" in proc.stdout and "no variable 'qdot[2]'" in proc.stdout
    # --run is for packages
    fmu = tmp_path / "plant.fmu"
    with zipfile.ZipFile(loop_ssp) as zf:
        fmu.write_bytes(zf.read("resources/tdcr_plant.fmu"))
    proc = cli("fmu", "check", str(fmu), "--run", "libcosim")
    assert proc.returncode == 2 and "--run runs an SSP package" in proc.stderr


@pytest.mark.parametrize("importer", ["libcosim", "ecos"])
def test_fmu_check_runs_a_package_against_the_python_loop(cli, loop_ssp, importer):
    """The run follows the package's parameter set (kp 20 and the plant's psi_s, not the
    controller FMU's start values): equal to the Python Jacobi loop on the master's clock."""
    import json

    module = {"libcosim": "libcosimpy", "ecos": "ecospy"}[importer]
    if importlib.util.find_spec(module) is None:
        pytest.skip(f"{module} is not installed")
    args = ["fmu", "check", str(loop_ssp), "--run", importer, "--steps", "300", "--json"]
    proc = cli(*args, timeout=600)
    report = json.loads(proc.stdout)
    assert report["run"] == {
        "importer": importer,
        "steps": 300,
        "dt": 0.001,
        "max_error": 0.0,
        "ok": True,
    }, report["run"]
    assert proc.returncode == 0


def test_the_system_carries_omsimulators_fixed_step_master(two_ssp):
    """OMSimulator picks its master from its own annotation of the system; without one it
    refused the package and aborted. The annotation keeps the .ssd valid SSP 1.0."""
    import xml.etree.ElementTree as ET

    with zipfile.ZipFile(two_ssp) as zf:
        text = zf.read(SSD_NAME).decode()
    validate_ssd(text)
    root = ET.fromstring(text)
    ns = {
        "ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
        "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon",
    }
    system = root.find("ssd:System", ns)
    annotation = system.find("ssd:Annotations/ssc:Annotation", ns)
    assert annotation.get("type") == "org.openmodelica"
    masters = [el for el in annotation.iter() if el.tag.endswith("}FixedStepMaster")]
    assert len(masters) == 1
    assert masters[0].get("description") == "oms-ma"
    assert float(masters[0].get("stepSize")) == DT
