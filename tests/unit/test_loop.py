"""The interconnected loop: wiring by name, the signal-flow evaluator, replacement, errors."""

import math

import control as ct
import numpy as np
import pytest

from tdcr_sys import blocks
from tdcr_sys.errors import NonFiniteError
from tdcr_sys.loop import LoopEvaluator, closed_loop, initial_state
from tdcr_sys.robot import Robot
from tdcr_sys.simulate import simulate

BLOCKS = ["trajectory", "controller", "ik", "tendon_map", "motor", "plant"]


def test_loop_has_the_six_named_blocks_and_outputs():
    sys = closed_loop()
    assert isinstance(sys, ct.InterconnectedSystem)
    assert [s.name for s in sys.syslist] == BLOCKS
    assert sys.ninputs == 0 and sys.nstates == 9 and sys.dt == 1e-3
    for sig, n in [
        ("p", 3),
        ("p_d", 3),
        ("e", 3),
        ("psi", 6),
        ("q", 9),
        ("q_dot_cmd", 9),
        ("q_dot", 9),
        ("omega", 9),
    ]:
        for i in range(n):
            assert f"{sig}[{i}]" in sys.output_labels
    assert ct.isctime(closed_loop(dt=0))


def test_every_block_input_has_exactly_one_source_of_the_same_name():
    sys = closed_loop()
    cmap = sys.connect_map
    out_names = [f"{s.name}.{lab}" for s in sys.syslist for lab in s.output_labels]
    row = 0
    for s in sys.syslist:
        for lab in s.input_labels:
            src = np.nonzero(cmap[row])[0]
            assert len(src) == 1 and cmap[row, src[0]] == 1.0, (s.name, lab)
            assert out_names[src[0]].split(".", 1)[1] == lab
            row += 1


@pytest.mark.parametrize(
    "scenario, disturbance, dt",
    [("circle", "none", 1e-3), ("circle", "differential", 1e-3), ("spiral", "paper", 2e-3)],
)
def test_evaluator_is_bit_identical_to_input_output_response(scenario, disturbance, dt):
    steps = 300
    res = simulate(scenario, disturbance, dt=dt, duration=steps * dt)
    ref = simulate(scenario, disturbance, dt=dt, duration=steps * dt, engine="control")
    assert np.array_equal(res.outputs["p"], ref.outputs["p"])
    assert np.array_equal(res.states, ref.states)
    assert np.array_equal(res.response.outputs, ref.response.outputs)


def test_continuous_rhs_and_output_equal_python_control():
    sys = closed_loop(dt=0, disturbance="paper")
    ev = LoopEvaluator(sys)
    rng = np.random.default_rng(3)
    for _ in range(5):
        psi = rng.uniform(0.2, 1.2, 6)
        x = sys.robot.tendon_lengths(psi)
        t = float(rng.uniform(0, 30))
        assert np.array_equal(ev.rhs(t, x), sys._rhs(t, x, np.zeros(0)))
        assert np.array_equal(ev.output(t, x), sys._out(t, x, np.zeros(0)))


def numpy_plant(nan_after=None, declared=True):
    """A plant written here in numpy with the loop's signal names (discrete, 1 ms).

    With ``nan_after`` (s) its p[1] output turns NaN from that time on.  With
    ``declared`` it is a :class:`tdcr_sys.blocks.Block` that declares it has no
    feedthrough, else a plain python-control system that says nothing.
    """
    robot = Robot()

    def out(t, x, u, params):
        psi = robot.config_from_tendons(x)
        p = robot.tip(psi)
        if nan_after is not None and t >= nan_after:
            p[1] = np.nan
        return np.concatenate([p, psi, x])

    kwargs = dict(
        inputs=blocks.signal("q_dot", 9),
        outputs=blocks.signal("p", 3) + blocks.signal("psi", 6) + blocks.signal("q", 9),
        states=blocks.signal("q", 9),
        dt=1e-3,
        name="plant",
    )
    if declared:
        return blocks.Block(lambda t, x, u, params: x + 1e-3 * u, out, feedthrough=False, **kwargs)
    return ct.nlsys(lambda t, x, u, params: x + 1e-3 * u, out, **kwargs)


def test_replacing_the_plant_needs_no_other_change():
    """A plant written here in numpy, with the same signal names, gives the same run."""
    mine = numpy_plant()
    a = simulate("circle", duration=0.5, plant=mine)
    b = simulate("circle", duration=0.5)
    assert np.allclose(a.outputs["p"], b.outputs["p"], atol=1e-9)
    # without the declaration it is still evaluated correctly, by python-control's
    # fixed point (with a warning), in both engines
    mine = numpy_plant(declared=False)
    c = simulate("circle", duration=0.2, plant=mine, engine="control")
    assert np.allclose(c.outputs["p"], b.outputs["p"][:, :201], atol=1e-9)
    with pytest.warns(UserWarning, match=r"Block\(\.\.\., feedthrough=False\)"):
        d = simulate("circle", duration=0.2, plant=mine)
    assert np.array_equal(d.outputs["p"], c.outputs["p"])


def test_parameters_are_validated_by_name_and_value():
    with pytest.raises(ValueError, match="unknown parameter.*kpp"):
        closed_loop(kpp=3)
    with pytest.raises(ValueError, match="kp"):
        closed_loop(kp=-1)
    with pytest.raises(ValueError, match="k0"):
        closed_loop(k0=float("nan"))
    with pytest.raises(ValueError, match="omega_max"):
        closed_loop(omega_max=0)
    with pytest.raises(ValueError, match="psi0"):
        closed_loop(psi0=[0, 0, 0])
    with pytest.raises(ValueError, match="objective"):
        closed_loop(objective="max-bending")
    with pytest.raises(ValueError, match="scenario"):
        closed_loop("square")
    with pytest.raises(ValueError, match="disturbance"):
        closed_loop(disturbance="wind")
    with pytest.raises(ValueError, match="segment_lengths"):
        closed_loop(segment_lengths=[50, -1, 50])


def test_params_change_the_running_system():
    sys = closed_loop(trajectory=[40.0, 10.0, 120.0])
    x0 = initial_state(sys)
    a = LoopEvaluator(sys).output(0.0, x0)
    b = LoopEvaluator(sys, params={"kp": 5.0}).output(0.0, x0)
    i = sys.output_labels.index("q_dot_cmd[0]")
    assert a[i] != b[i]
    with pytest.raises(ValueError, match="unknown parameter.*kpp"):
        LoopEvaluator(sys, params={"kpp": 5.0})
    with pytest.raises(ValueError, match="kp must be >= 0"):
        LoopEvaluator(sys, params={"kp": -5.0})


def test_non_finite_value_names_block_signal_and_time():
    bad = numpy_plant(nan_after=0.0105)
    with pytest.raises(NonFiniteError, match=r"'plant'.*'p\[1\]'.*t = 0\.011"):
        simulate("circle", duration=0.1, plant=bad)


def test_evaluators_on_one_system_keep_their_own_parameters():
    """python-control stores merged parameters on the shared block objects."""
    sys = closed_loop(trajectory=[40.0, 10.0, 120.0])
    x0 = initial_state(sys)
    a = LoopEvaluator(sys)
    ya = a.output(0.0, x0)
    b = LoopEvaluator(sys, params={"kp": 5.0})
    yb = b.output(0.0, x0)
    assert not np.array_equal(ya, yb)
    assert np.array_equal(a.output(0.0, x0), ya)
    # nor does a python-control call with other parameters change an evaluator
    sys.output(0.0, x0, [], params={"kp": 7.0})
    assert np.array_equal(a.output(0.0, x0), ya)
    assert np.array_equal(b.output(0.0, x0), yb)
    assert np.array_equal(b.rhs(0.0, x0), LoopEvaluator(sys, params={"kp": 5.0}).rhs(0.0, x0))


@pytest.mark.parametrize(
    "kwargs, needle",
    [
        ({"kp": "fast"}, "kp must be"),
        ({"kp": [[1, 2], [3]]}, "kp must be"),
        ({"psi0": "straight"}, "psi0 must be"),
        ({"psi0": [[0, 1], [2]]}, "psi0 must be"),
        ({"dist_amplitude": "k"}, "dist_amplitude must be"),
        ({"dist_weights": [[1, 0], [1]]}, "dist_weights must be"),
        ({"dist_weights": 1j}, "dist_weights must be"),
        ({"trajectory": "circle"}, "trajectory must be"),
        ({"trajectory": object()}, "trajectory must be"),
    ],
)
def test_non_numeric_vector_parameters_are_named(kwargs, needle):
    with pytest.raises(ValueError, match=needle):
        closed_loop(**kwargs)


@pytest.mark.parametrize("m", [3, 4, 5])
def test_paper_disturbance_stays_uniform_on_any_tendon_count(m):
    """The paper preset is common-mode (invisible in psi) whatever the tendons per segment."""
    robot = Robot(tendons_per_segment=m)
    paper = closed_loop("circle", "paper", robot=robot).params
    assert paper["dist_weights"] == [[1.0] * m] * 3
    diff = closed_loop("circle", "differential", robot=robot).params
    assert diff["dist_weights"] == [[1.0] + [0.0] * (m - 1)] * 3
    # Uncompensated and open loop, the uniform disturbance must not move the tip
    # (from a bent start: near straight, round-off alone is amplified to mm).
    psi_s = [0.6, 0.4, 0.7, 2.0, 0.5, -1.0]
    run = {
        d: simulate("circle", d, robot=robot, psi_s=psi_s, kp=0.0, compensation=0.0, duration=2.0)
        for d in ("none", "paper")
    }
    gap = np.abs(run["paper"].outputs["p"] - run["none"].outputs["p"]).max()
    assert gap < 1e-6
    assert np.abs(run["paper"].outputs["q"] - run["none"].outputs["q"]).max() > 1.0


@pytest.mark.parametrize(
    "kp",
    [
        -np.eye(3),  # negative definite: positive feedback
        np.diag([30.0, 30.0, -1.0]),  # one growing axis
        [[0.0, 10.0, 0.0], [10.0, 0.0, 0.0], [0.0, 0.0, 1.0]],  # indefinite, zero diagonal
    ],
)
def test_matrix_gain_must_be_positive_semidefinite(kp):
    with pytest.raises(ValueError, match="kp must be positive semidefinite"):
        closed_loop("circle", kp=kp)


def test_positive_semidefinite_matrix_gains_are_accepted():
    skew = [[30.0, 5.0, 0.0], [-5.0, 30.0, 0.0], [0.0, 0.0, 30.0]]  # rotation part decays too
    for kp in (np.diag([30.0, 10.0, 0.0]), skew):
        assert closed_loop("circle", kp=kp).params["kp"] == np.asarray(kp, dtype=float).tolist()


@pytest.mark.parametrize(
    "kwargs, needle",
    [
        ({"plant": "abc"}, "plant must be a python-control system"),
        ({"plant": 3.0}, "plant must be a python-control system"),
        ({"robot": "abc"}, "robot must be a tdcr_sys.Robot"),
        ({"robot": {"d": 4.0}}, "robot must be a tdcr_sys.Robot"),
    ],
)
def test_closed_loop_names_wrong_object_types(kwargs, needle):
    with pytest.raises(ValueError, match=needle):
        closed_loop("circle", **kwargs)


# --------------------------------------------------------------------------
# The evaluator's shortcuts against what they replace: the plant and the IK
# sharing one chain, one-hot connections gathered instead of multiplied.


def _no_shared_chain(monkeypatch):
    """Every block computes its own chain (the memo's calls made plain)."""
    monkeypatch.setattr(Robot, "tip_shared", lambda self, p: self.chain(p, False)[1])
    monkeypatch.setattr(Robot, "chain_shared", lambda self, p: self.chain(p, True))


def _run(sys, steps):
    ev = LoopEvaluator(sys)
    x = initial_state(sys)
    ys = []
    for k in range(steps):
        y, x = ev.step(k * 1e-3, x)
        ys.append(y)
    return np.array(ys).tobytes() + x.tobytes()


@pytest.mark.parametrize(
    "model",
    [None, Robot(d=4.3, segment_offset=0.2), Robot(d=4.3, segment_lengths=(49.0, 51.0, 50.0))],
    ids=["same-robot", "same-lengths", "other-lengths"],
)
def test_shared_chain_gives_the_numbers_of_separate_chains(model, monkeypatch):
    shared = _run(closed_loop("circle", "paper", model_robot=model), 150)
    with monkeypatch.context() as m:
        _no_shared_chain(m)
        separate = _run(closed_loop("circle", "paper", model_robot=model), 150)
    assert shared == separate
    if model is not None:
        assert shared != _run(closed_loop("circle", "paper"), 150)


def _junction_loop():
    """A loop with a summing junction, a sign-flipping and a non-finite source.

    ``src``, ``sign`` and ``junction`` are plain python-control systems (not
    Blocks: nothing refuses their NaN).  ``src`` puts out ``-0.0``, ``a``
    and ``b`` (``b`` infinite from t = 1 s); ``sign`` sees the sign of its
    zero input; ``junction`` puts out ``s = a - b + x`` (a connection with
    a -1 and a summing junction: rows that are not one-hot), as a column
    (python-control's _out reshapes it); the integrator (no feedthrough)
    closes the loop.
    """

    def src_out(t, x, u, params):
        return [-0.0, 2.0 * t - 1.0, math.inf if t >= 1.0 else 0.5 * t]

    src = ct.nlsys(None, src_out, inputs=[], outputs=["z", "a", "b"], name="src", dt=1e-3)
    sign = ct.nlsys(
        None,
        lambda t, x, u, params: [math.copysign(1.0, u[0])],
        inputs=["z"],
        outputs=["sign"],
        name="sign",
        dt=1e-3,
    )
    junction = ct.nlsys(
        None,
        lambda t, x, u, params: np.array([[u[0]], [2.0 * u[0]]]),
        inputs=["s"],
        outputs=["s_out", "s2"],
        name="junction",
        dt=1e-3,
    )
    integ = blocks.Block(
        lambda t, x, u, params: x + 1e-3 * u,
        lambda t, x, u, params: x.tolist(),
        inputs=["w"],
        outputs=["x"],
        states=["x"],
        name="integ",
        feedthrough=False,
        dt=1e-3,
    )
    return ct.interconnect(
        [src, sign, junction, integ],
        connections=[
            ["sign.z", "src.z"],
            ["junction.s", "src.a", "-src.b", "integ.x"],
            ["integ.w", "sign.sign"],
        ],
        inplist=[],
        outlist=["sign.sign", "junction.s_out", "junction.s2", "integ.x", "src.b"],
        dt=1e-3,
    )


def _products_only(ev):
    """The evaluator with every connection multiplied out (no gathers)."""
    ev._plan = [p[:2] + (None,) + p[3:] for p in ev._plan]
    ev._late_plan = [(i, None, rows, usl) for i, _, rows, usl in ev._late_plan]
    ev._out_index = None
    return ev


def _same_bits(a, b, t, x):
    ya, ua = a.evaluate(t, x)
    yb, ub = b.evaluate(t, x)
    assert ya.tobytes() == yb.tobytes()
    assert [u.tobytes() for u in ua] == [u.tobytes() for u in ub]
    assert a.output(t, x).tobytes() == b.output(t, x).tobytes()
    assert a.rhs(t, x).tobytes() == b.rhs(t, x).tobytes()
    out = a.step(t, x)
    assert out[0].tobytes() == b.step(t, x)[0].tobytes() == a.output(t, x).tobytes()


@pytest.mark.filterwarnings("ignore:invalid value encountered in matmul:RuntimeWarning")
def test_gathered_connections_are_the_connection_products_bit_for_bit():
    sys = _junction_loop()
    ev = LoopEvaluator(sys, check_finite=False)
    # the summing junction keeps its block on the product, the rest is gathered
    matrix = {p[1].name: p[2] is None for p in ev._plan}
    assert matrix == {"src": False, "sign": False, "junction": True, "integ": False}
    ref = _products_only(LoopEvaluator(sys, check_finite=False))
    for t in (0.0, 0.4, 1.0, 1.5):
        x = np.array([0.25 - t])
        _same_bits(ev, ref, t, x)
        out = ev.output(t, x)
        if t < 1.0:
            # python-control's product turns the -0.0 into +0.0: the sign is +1
            assert out[0] == 1.0
            assert out.tobytes() == sys._out(t, x, np.zeros(0)).tobytes()
            assert ev.rhs(t, x).tobytes() == sys._rhs(t, x, np.zeros(0)).tobytes()
        else:
            # after the infinite output every later product is NaN
            assert np.isnan(out[1]) and np.isnan(ev.evaluate(t, x)[1][3][0])
    with pytest.raises(NonFiniteError, match=r"'src'.*'b'.*t = 1\.5"):
        LoopEvaluator(sys).evaluate(1.5, np.array([0.0]))


def test_gathers_equal_products_on_the_paper_loop():
    sys = closed_loop("spiral", "differential", saturation="scale")
    ev, ref = LoopEvaluator(sys), _products_only(LoopEvaluator(sys))
    x = initial_state(sys, [0.4, 2.0, 0.3, -1.0, 0.2, 0.5])
    for k in range(0, 4000, 400):
        _same_bits(ev, ref, k * 1e-3, x)
        x = ev.step(k * 1e-3, x)[1]


def _plain_interconnect(loop):
    """The same blocks wired by ct.interconnect itself (implicit connections by name)."""
    return ct.interconnect(
        loop.syslist,
        inplist=[],
        outlist=list(loop.output_labels),
        outputs=list(loop.output_labels),
        params=loop.params,
        dt=loop.dt,
        name=loop.name,
    )


@pytest.mark.parametrize("dt", [1e-3, 0.0])
def test_the_loop_is_the_interconnect_python_control_builds(dt):
    loop = closed_loop("spiral", "paper", dt=dt)
    plain = _plain_interconnect(loop)
    for attr in ("connect_map", "input_map", "output_map"):
        assert np.array_equal(getattr(loop, attr), getattr(plain, attr)), attr
    assert loop.state_labels == plain.state_labels
    assert loop.output_labels == plain.output_labels


def test_the_loop_carries_no_attribute_python_control_does_not_set():
    """Its context lives in the loop's own declared fields, after whatever a run did to it."""
    from tdcr_sys.loop import ClosedLoop

    loop = closed_loop(dt=1e-3)
    plain = _plain_interconnect(loop)
    simulate_loop = simulate("circle", duration=0.01, engine="compiled").system
    ct.input_output_response(loop, np.arange(3) * 1e-3, 0, loop.initial_state())
    ct.linearize(closed_loop(dt=0), closed_loop(dt=0).initial_state([0.3, 0.1] * 3))
    for sys in (loop, simulate_loop):
        assert set(vars(sys)) <= set(vars(plain)), set(vars(sys)) - set(vars(plain))
    assert set(ClosedLoop.__slots__) == {"context", "twin"}
    assert simulate_loop.twin is not None  # the compiled engine's cache, a declared field
    assert loop.robot == Robot() and loop.model_robot is loop.robot
    assert loop.plant.kind == "cc" and loop.plant.coupling == "direct"
    assert [k for _, k in loop.context.parts] == [*BLOCKS[:5], "cc"]


def test_input_output_response_on_the_loop_equals_simulate_bit_for_bit():
    steps = 400
    res = simulate("circle", "paper", duration=steps * 1e-3, psi_s=[1e-3, 0.0] * 3)
    loop = closed_loop("circle", "paper", dt=1e-3)
    resp = ct.input_output_response(
        loop, np.arange(steps + 1) * 1e-3, 0, loop.initial_state([1e-3, 0.0] * 3)
    )
    assert np.array_equal(resp.outputs, res.response.outputs)
    assert np.array_equal(resp.states, res.states)


def test_parameters_change_without_building_the_loop_again():
    """A run with other parameters uses the same interconnection: the same result as a new loop."""
    from tdcr_sys.loop.runner import run
    from tdcr_sys.recording import Trace

    loop = closed_loop(dt=1e-3)
    other = closed_loop(dt=1e-3, kp=10.0, omega_max=0.3)
    x0 = loop.initial_state([0.2, 0.1] * 3)
    a, b = Trace(), Trace()
    run(loop, x0, 200, a, params={"kp": 10.0, "omega_max": 0.3})
    run(other, x0, 200, b)
    assert np.array_equal(a.y, b.y) and np.array_equal(a.x, b.x)
    assert loop.params["kp"] == 30.0  # the loop's own parameters are untouched
