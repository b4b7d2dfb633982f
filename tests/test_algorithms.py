"""Algorithms: extrapolation weights, Gauss-Seidel order, convergence order, step control, multi-rate.

The convergence tests run the two-inertia system with a shaft compliance
(benchmarks/two_inertia.py: TorqueSource -> Inertia -> Spring -> Inertia,
our bench FMUs) against its analytic solution.
"""
from __future__ import annotations

import math
import sys
from fractions import Fraction
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "benchmarks"))
import two_inertia  # noqa: E402

from powertrain_cosim.cosim.algorithms import (ALGORITHMS, CouplingAlgorithm, algorithm_for, end_weights, mean_weights,  # noqa: E402
                              register, step_groups, strongly_connected)
from powertrain_cosim.cosim.errors import ScenarioError  # noqa: E402
from powertrain_cosim.cosim.events import ScenarioManager  # noqa: E402
from powertrain_cosim.cosim.master import run  # noqa: E402
from powertrain_cosim.cosim.spec import Connection, RefineSpec  # noqa: E402
from powertrain_cosim.cosim.system import System  # noqa: E402


@pytest.fixture(scope="module")
def paths(fmu_path):
    return {n: fmu_path(n) for n in ("TorqueSource", "Inertia", "Spring")}


# --------------------------------------------------------------------------- weights
@pytest.mark.parametrize("taus, expected", [
    ((0.0,), (1,)),
    ((-1.0, 0.0), (Fraction(-1, 2), Fraction(3, 2))),                                  # Adams-Bashforth 2
    ((-2.0, -1.0, 0.0), (Fraction(5, 12), Fraction(-16, 12), Fraction(23, 12))),       # Adams-Bashforth 3
    ((0.0, 1.0), (Fraction(1, 2), Fraction(1, 2))),                                    # trapezoid
    ((-1.0, 0.0, 1.0), (Fraction(-1, 12), Fraction(8, 12), Fraction(5, 12))),          # Adams-Moulton 3
])
def test_step_mean_weights_are_the_adams_coefficients(taus, expected):
    w = mean_weights(taus)
    assert w == pytest.approx([float(e) for e in expected], abs=1e-14)


def test_end_weights_extrapolate_polynomials_exactly():
    # a quadratic through the points at -2, -1, 0 is reproduced at +1
    w = end_weights((-2.0, -1.0, 0.0))
    f = lambda x: 3 * x * x - 2 * x + 1  # noqa: E731
    assert sum(wk * f(x) for wk, x in zip(w, (-2, -1, 0))) == pytest.approx(f(1), abs=1e-12)


# --------------------------------------------------------------------------- order
def _fake_system(spec):
    """{name: {output: set(feedthrough inputs)}} -> an object step_groups accepts."""
    insts = {n: SimpleNamespace(name=n, feedthrough=ft) for n, ft in spec.items()}

    class S:
        def __iter__(self):
            return iter(insts.values())

        def __getitem__(self, k):
            return insts[k]
    return S()


def test_gauss_seidel_steps_inertias_before_compliances(paths):
    """From the FMUs' ModelStructure: the inertias (no feedthrough) go first, the spring last."""
    sc = two_inertia.scenario(paths, "gauss-seidel")
    system = System(sc)
    try:
        groups = step_groups(system, sc.connections, "gauss-seidel")
    finally:
        system.close()
    flat = [g[0] for g in groups]
    assert all(len(g) == 1 for g in groups)  # no algebraic loop in this chain
    assert flat.index("j1") < flat.index("spring") and flat.index("j2") < flat.index("spring")
    assert flat.index("j1") < flat.index("src")  # the source's power output feeds through from w
    assert step_groups(system, sc.connections, "jacobi") == [["src", "j1", "spring", "j2"]]


def test_algebraic_loop_is_one_group_stepped_together():
    # a.y depends on a.u, b.y on b.u, a.y -> b.u and b.y -> a.u: a loop; c only consumes b
    system = _fake_system({"a": {"y": {"u"}}, "b": {"y": {"u"}}, "c": {"y": {"u"}}})
    conns = [Connection(("a", "y"), ("b", "u")), Connection(("b", "y"), ("a", "u")),
             Connection(("b", "y"), ("c", "u"))]
    assert step_groups(system, conns, "gauss-seidel") == [["a", "b"], ["c"]]
    # without feedthrough in c's input the edge b -> c imposes nothing, and c keeps its place
    assert strongly_connected(["c", "a", "b"], {"a": {"b"}, "b": {"a"}, "c": set()}) == [["c"], ["a", "b"]]


# --------------------------------------------------------------------------- convergence
STEPS = (1e-3, 5e-4, 2.5e-4)


@pytest.mark.parametrize("method", ["jacobi", "gauss-seidel"])
@pytest.mark.parametrize("order", [0, 1, 2])
def test_two_inertia_converges_at_the_expected_order(paths, method, order):
    """Observed order of the max speed error over 0.1 s (2.6 periods of the 163 rad/s mode).

    Expected (cosim.algorithms docstring): 1 for extrapolation order 0, 2 for orders 1 and 2 (the
    FMUs hold inputs constant over a step, which caps the order at 2). Bounds: the pre-asymptotic
    order-0 Jacobi values are 1.5 and 1.25 at these steps (tending to 1), the second-order ones
    1.99-2.07 (docs/convergence.md), so [0.8, 1.7] and [1.8, 2.3] leave margin but fail at the
    wrong order.
    """
    errors = [two_inertia.max_error(run(two_inertia.scenario(paths, method, order, h)).result) for h in STEPS]
    orders = [math.log2(errors[i] / errors[i + 1]) for i in range(len(errors) - 1)]
    lo, hi = (0.8, 1.7) if order == 0 else (1.8, 2.3)
    assert lo <= orders[-1] <= hi, (errors, orders)
    assert errors[-1] < errors[0]


def test_extrapolation_beats_zero_order_hold(paths):
    """At 0.25 ms the order-1 error is at least 4x below order 0 (measured: 38x Jacobi, 5x Gauss-Seidel)."""
    for method in ("jacobi", "gauss-seidel"):
        e0 = two_inertia.max_error(run(two_inertia.scenario(paths, method, 0, 2.5e-4)).result)
        e1 = two_inertia.max_error(run(two_inertia.scenario(paths, method, 1, 2.5e-4)).result)
        assert e1 * 4 < e0, (method, e0, e1)


def test_power_bond_residual_is_a_coupling_error_that_vanishes(paths):
    """The energy residual of every bond falls (about first order) with order-0 Jacobi, and order 1
    cuts it by more than 10x: it measures the coupling error. Measured at 1, 0.5, 0.25 ms for the
    j1 -> spring bond: -22, -4.5, -1.5 J (order 0, energy created: Jacobi pumps the oscillator)."""
    res = {0: [], 1: []}
    for order in (0, 1):
        for h in (1e-3, 5e-4, 2.5e-4):
            r = run(two_inertia.scenario(paths, "jacobi", order, h))
            res[order].append([abs(b.residual) for b in r.bonds])
    for bond in range(3):
        r0 = [x[bond] for x in res[0]]
        assert r0[0] > 1.6 * r0[1] > 2.56 * r0[2], r0
        assert res[1][-1][bond] * 10 < r0[-1]


# --------------------------------------------------------------------------- rollback
def _stepper(scenario):
    system = System(scenario)
    manager = ScenarioManager(system, scenario)
    stepper = algorithm_for(system, scenario, manager)
    system.start(scenario.start_time, scenario.stop_time)
    stepper.resolve()
    manager.start()
    stepper.initialize(0.0, scenario.algorithm.step)
    return system, stepper


def test_get_set_state_rollback_replays_bit_identically(paths):
    """Save all FMU states at t = 20 ms, run 30 steps, restore, run them again: the same bits."""
    sc = two_inertia.scenario(paths, "gauss-seidel", 2, 1e-3)
    system, stepper = _stepper(sc)
    try:
        h = 1e-3
        for k in range(20):
            stepper.advance(k * h, h, k)
        states = system.save_state()
        snap = stepper.snapshot()

        def replay():
            rows = []
            for k in range(20, 50):
                stepper.advance(k * h, h, k)
                rows.append([list(inst.cur) for inst in system] + [inst.get_value("phi") for inst in
                                                                   (system["j1"], system["j2"])])
            return rows

        first = replay()
        system.restore_state(states)
        stepper.restore(snap)
        second = replay()
        assert first == second  # exact equality of every float
        assert first[0] != first[-1]  # and the system did move
        system.free_states(states)
    finally:
        system.close()


def test_adaptive_step_control_meets_its_tolerance_with_rollback(paths):
    """Step doubling is not needed: the coupling-defect estimate alone keeps the error near the fixed
    1 ms run's at a fraction of the steps when the tolerance is loose, and below it when tight."""
    fixed = run(two_inertia.scenario(paths, "jacobi", 1, 2.5e-4))
    e_fixed = two_inertia.max_error(fixed.result)
    tight = run(two_inertia.scenario(paths, "jacobi", 1, 1e-3, interval=None,
                                     adaptive={"tolerance": 1e-4, "min_step": 1e-6, "max_step": 5e-3}))
    loose = run(two_inertia.scenario(paths, "jacobi", 1, 1e-3, interval=None,
                                     adaptive={"tolerance": 1e-2, "min_step": 1e-6, "max_step": 5e-3}))
    e_tight, e_loose = two_inertia.max_error(tight.result), two_inertia.max_error(loose.result)
    assert tight.rejected_steps > 0  # it did roll back
    assert e_tight < e_loose  # tolerance controls the error
    assert loose.steps < tight.steps
    assert e_tight < 2 * e_fixed or tight.steps < fixed.steps
    steps = np.diff(tight.result["time"])
    assert steps.min() >= 1e-6 * (1 - 1e-9) and steps.max() <= 5e-3 * (1 + 1e-9)
    assert tight.result["time"][-1] == pytest.approx(0.1, abs=1e-12)


def test_adaptive_refuses_an_fmu_without_get_set_state(tmp_path, fmu_path):
    from test_third_party_fmu import actuator_scenario, build_lag_fmu

    fmu = build_lag_fmu(tmp_path, rollback=False)
    sc = actuator_scenario(fmu, fmu_path("Inertia"), adaptive={"tolerance": 1e-4, "min_step": 1e-6,
                                                               "max_step": 1e-2})
    with pytest.raises(ScenarioError) as info:
        run(sc)
    msg = str(info.value)
    assert "lag" in msg and "canGetAndSetFMUstate" in msg and "fixed step" in msg


# --------------------------------------------------------------------------- multi-rate
def test_multi_rate_component_steps_at_its_multiple(paths):
    """j2 steps every 2nd base step: its speed is held between its steps, and the run still converges."""
    errors = []
    for h in (1e-3, 5e-4, 2.5e-4):
        r = run(two_inertia.scenario(paths, "jacobi", 0, h, step_multiples={"j2": 2}))
        w2 = r.result["j2.flange_a.w"]
        # rows at t = 0, h, 2h, ...: j2's value from its step [2kh, 2(k+1)h] is published at 2(k+1)h
        assert np.all(w2[0:-1:2] == w2[1::2])
        assert np.all(w2[3:-1:2] != w2[4::2])  # (its first step sees no spring torque yet)
        errors.append(two_inertia.max_error(r.result))
    order = math.log2(errors[1] / errors[2])
    assert 0.8 <= order <= 1.7, errors
    single = two_inertia.max_error(run(two_inertia.scenario(paths, "jacobi", 0, 2.5e-4)).result)
    assert errors[-1] > single  # slower coupling of j2 costs accuracy


#: the two-inertia system of the refinement tests: j2 steps every OWN base steps, refined to FINE; the
#: spring damped (10 N.m.s/rad) so that the explicit coupling at 2 ms stays smooth and j1 speeds up steadily
OWN, FINE, DAMPING = 2, 1, 10.0


def _two_inertia(paths, multiple):
    return two_inertia.scenario(paths, "jacobi", 0, 1e-3, stop=0.2, damping=DAMPING, step_multiples={"j2": multiple})


def _refined_run(paths, op, threshold, hold=0.0):
    """j2 stepping every OWN base steps, refined to FINE while ``j1.flange_a.w <op> threshold`` (and ``hold``
    after)."""
    sc = _two_inertia(paths, OWN)
    sc.algorithm.refine = RefineSpec(f"j1.flange_a.w {op} {threshold}", ("j1", "flange_a.w"), op, threshold,
                                     FINE, hold)
    return run(sc)


def _step_ends(result) -> list:
    """The rows at which j2 published a new speed (the ends of its steps)."""
    w2 = result["j2.flange_a.w"]
    return [int(i) + 1 for i in np.nonzero(np.diff(w2))[0]]


def test_refinement_that_always_holds_steps_at_its_multiple_and_one_that_never_holds_at_the_own(paths):
    """Bit-identical results and power bonds: a refinement whose condition always holds is the scenario
    with the refined step multiple, one that never holds the scenario without it."""
    for op, equal_to in ((">", FINE), ("<", OWN)):
        refined = _refined_run(paths, op, -1e9)
        plain = run(_two_inertia(paths, equal_to))
        assert refined.result.tobytes() == plain.result.tobytes()
        assert [(b.energy_upstream, b.energy_downstream) for b in refined.bonds] == \
               [(b.energy_upstream, b.energy_downstream) for b in plain.bonds]


def test_refinement_starts_at_the_first_common_step_start_where_its_condition_holds(paths):
    """j2 steps every base step from the first of its own step starts at which j1's published speed is
    above the threshold; refined while below it, it steps on its own multiple again at the first step
    start more than ``hold`` after the last one at which the condition held."""
    threshold = 20.0
    w1 = run(_two_inertia(paths, OWN)).result["j1.flange_a.w"]
    first = next(k for k in range(0, len(w1), OWN) if w1[k] > threshold)
    ends = _step_ends(_refined_run(paths, ">", threshold, hold=1.0).result)
    assert ends == [k for k in range(OWN, len(w1)) if k <= first and k % OWN == 0 or k > first]
    assert 10 < first < len(w1) - 10
    hold = 0.01
    refined = _refined_run(paths, "<", threshold, hold=hold).result
    w1, t = refined["j1.flange_a.w"], refined["time"]
    ends = _step_ends(refined)
    switch = next(j for j in range(1, len(ends)) if ends[j] - ends[j - 1] == OWN)
    start = ends[switch - 1]                           # the step start at which the own multiple was chosen
    # (the last step ends at the stop time: shorter when it starts one base step before it)
    assert set(np.diff(ends[:switch])) == {FINE} and set(np.diff(ends[switch:-1])) == {OWN} and switch > 10
    last_held = max(k for k in ends[:switch] if w1[k] < threshold)
    assert w1[start] >= threshold and t[start] > t[last_held] + hold >= t[start - FINE]


# --------------------------------------------------------------------------- a new algorithm
class _SweepInScenarioOrder(CouplingAlgorithm):
    """A toy algorithm defined here alone: every instance steps by itself, in the scenario's order, from
    the newest values of those stepped before it (a Gauss-Seidel sweep that ignores feedthrough)."""

    name = "toy-sweep"

    @staticmethod
    def step_order(system, connections) -> list:
        return [[inst.name] for inst in system]


@pytest.fixture
def toy_algorithm():
    register(_SweepInScenarioOrder)
    yield _SweepInScenarioOrder.name
    ALGORITHMS.pop(_SweepInScenarioOrder.name)


def test_an_algorithm_defined_in_a_test_runs_a_scenario(paths, toy_algorithm, tmp_path):
    """Registered from this file only, the toy algorithm is a scenario's method: the loader takes it, the
    master steps in its order, and the two-inertia system converges to its analytic solution at first
    order (order-0 coupling: halving the step about halves the error)."""
    errors = []
    for h in (1e-3, 5e-4):
        result = run(two_inertia.scenario(paths, toy_algorithm, 0, h))
        assert result.order == [["src"], ["j1"], ["spring"], ["j2"]]
        errors.append(two_inertia.max_error(result.result))
    assert 1.6 < errors[0] / errors[1] < 2.5, errors
    scenario = tmp_path / "toy.yaml"
    scenario.write_text(f"extends: {ROOT / 'tests/scenarios/bench.yaml'}\n"
                        f"algorithm: {{method: {toy_algorithm}, step: 1 ms}}\n")
    from powertrain_cosim.cosim.scenario import load_scenario

    assert run(load_scenario(scenario, log=lambda _: None)).order == [["src"], ["shaft"], ["dyno"]]


def test_an_algorithm_defined_in_a_test_is_in_the_generated_schema(toy_algorithm):
    from powertrain_cosim.cosim.scenario_format import scenario_schema

    methods = scenario_schema()["properties"]["algorithm"]["properties"]["method"]["enum"]
    assert methods == list(ALGORITHMS) and toy_algorithm in methods


def test_an_unknown_method_names_the_registered_ones(tmp_path):
    scenario = tmp_path / "typo.yaml"
    scenario.write_text(f"extends: {ROOT / 'tests/scenarios/bench.yaml'}\nalgorithm: {{method: gauss-siedel}}\n")
    from powertrain_cosim.cosim.scenario import load_scenario

    with pytest.raises(ScenarioError, match="did you mean 'gauss-seidel'.*jacobi, gauss-seidel"):
        load_scenario(scenario, log=lambda _: None)


# --------------------------------------------------------------------------- extrapolation within range
@pytest.mark.parametrize("value, latest, expected", [
    (-0.02, 0.0, 0.0),          # a pedal released to 0, extrapolated below it
    (1.03, 1.0, 1.0),           # pressed to its end
    (0.4, 0.5, 0.4),            # inside the range: unchanged
    (-0.5, -0.4, -0.5),         # the source itself is out of range: sent as extrapolated, the target refuses it
    (math.inf, 1.0, 1.0),
])
def test_an_extrapolated_input_keeps_to_the_declared_range_its_source_is_in(value, latest, expected):
    from powertrain_cosim.cosim.coupling import within_range

    assert within_range(value, 0.0, 1.0, latest) == expected
    assert math.isnan(within_range(math.nan, 0.0, 1.0, latest))   # NaN still reaches the FMU, which refuses it


@pytest.mark.slow
def test_first_order_extrapolation_of_the_brake_pedal_does_not_stop_the_udds(tmp_path, fmu_path):
    """The UDDS's first 30 s at extrapolation 1: the driver's brake pedal (declared 0..1 on the car)
    releasing to 0 was extrapolated to -0.037 at t = 20.08 s, which the car refused (Discard: the run
    stopped). Now it runs to the end, the brake within its range."""
    for name in ("MeanValueEngine", "TorqueConverter", "AutomaticTransmission", "BevelDifferential", "Vehicle",
                 "Driver"):
        fmu_path(name)
    (tmp_path / "x1.yaml").write_text(f"extends: {ROOT / 'scenarios' / 'udds.yaml'}\ncycle: {{phases: []}}\n"
                                      "stop: 30 s\nalgorithm: {extrapolation: 1}\n")
    from powertrain_cosim.cosim import load_scenario

    result = run(load_scenario(tmp_path / "x1.yaml", build=False), None)
    assert result.stop_reason == "stop time reached" and result.stop_time == pytest.approx(30.0)
    brake = result.result["driver.brake"]
    assert brake.min() >= 0.0 and brake.max() > 0.2    # the hold brake held the car, then released
