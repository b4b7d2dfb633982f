"""Shadow-inertia coupling (components.shadow, algorithm: shadow_inertias): a stiff spring between two
inertias in three FMUs, at a communication step the explicit coupling cannot take."""
from __future__ import annotations

import math

import numpy as np
import pytest

from components.benches import Inertia, Spring
from components.shadow import inertia_port
from cosim import load_scenario, run
from cosim.errors import ScenarioError
from cosim.master import SimulationError

J, C, W0 = 0.1, 1000.0, 10.0
OMEGA = math.sqrt(C * 2.0 / J)           # the relative mode of two equal inertias on the spring: 141 rad/s


def _two_inertias(tmp_path, step, shadow, stop=1.0):
    text = f"""
components:
  a: {{fmu: Inertia, parameters: {{J: {J}}}, start: {{w: {W0}}}}}
  spring: {{fmu: Spring, parameters: {{c: {C}}}}}
  b: {{fmu: Inertia, parameters: {{J: {J}}}}}
connections:
  - a.flange_b -> spring.flange_a
  - spring.flange_b -> b.flange_a
stop: {stop} s
algorithm: {{method: gauss-seidel, step: {step} s, shadow_inertias: {str(shadow).lower()}}}
output:
  variables: [a.w, b.w, spring.potential_energy, a.kinetic_energy, b.kinetic_energy]
"""
    path = tmp_path / "two_inertias.yaml"
    path.write_text(text)
    return load_scenario(path, log=None)


def test_two_inertias_on_a_spring_follow_the_analytic_solution_at_omega_h_2_8(tmp_path):
    """Two free inertias J on a spring c, one started at W0: the relative speed is W0 cos(omega t),
    omega = sqrt(2 c / J); momentum and energy are conserved. At h = 20 ms (omega h = 2.83, beyond the
    explicit coupling's limit) the spring's shadows of the two inertias are exact (their free
    accelerations are 0) and the inertias step with the spring's mean torque, so the co-simulation is
    the spring FMU's own RK4 solution (1 ms sub-steps, omega h = 0.14): phase error ~ 50 steps x
    (0.14)^5 / 120 per sub-step x 1000, under 1e-3 rad over 1 s, i.e. 0.01 rad/s of the 10 rad/s
    amplitude. Momentum is exact (both inertias get the same mean torque: to round-off); the energy to
    RK4's error."""
    res = run(_two_inertias(tmp_path, 0.02, True))
    r = res.result
    t, wa, wb = r["time"], r["a.w"], r["b.w"]
    assert res.stop_reason == "stop time reached" and len(t) == 51
    assert np.max(np.abs((wa - wb) - W0 * np.cos(OMEGA * t))) < 0.01
    assert np.max(np.abs(J * (wa + wb) - J * W0)) < 1e-12
    energy = r["a.kinetic_energy"] + r["b.kinetic_energy"] + r["spring.potential_energy"]
    assert np.max(np.abs(energy / (0.5 * J * W0 ** 2) - 1.0)) < 1e-4
    # the power bonds: what the spring gave (its step-mean power along its shadows) is what the inertias
    # took (the mean torque times their speed), but for the part of the torque that varies within a step
    # with the speed (the inertia, holding the mean torque, cannot see it): measured 1.4e-5 of the energy
    for bond in res.bonds:
        assert abs(bond.residual) < 1e-4 * 0.5 * J * W0 ** 2


def test_without_shadows_the_same_step_blows_up(tmp_path):
    """The counterpart: the explicit Gauss-Seidel coupling at omega h = 2.83 creates energy step by step
    (the spring holds the speeds, the inertias its torque) until a state blows up or the energy has
    grown by orders of magnitude."""
    try:
        r = run(_two_inertias(tmp_path, 0.02, False)).result
    except SimulationError:
        return
    energy = r["a.kinetic_energy"] + r["b.kinetic_energy"] + r["spring.potential_energy"]
    assert energy[-1] > 100.0 * energy[0]


def test_shadow_inertias_needs_gauss_seidel_and_a_port_that_offers_it(tmp_path):
    path = tmp_path / "bad.yaml"
    path.write_text("components:\n  a: {fmu: Inertia}\n  b: {fmu: Inertia}\n"
                    "stop: 1 s\nalgorithm: {method: gauss-seidel, step: 1 ms, shadow_inertias: true}\n")
    with pytest.raises(ScenarioError, match="shadow_inertias: no port connection offers it"):
        load_scenario(path, log=None)
    path.write_text("components:\n  a: {fmu: Inertia}\n  s: {fmu: Spring}\nconnections: [a.flange_b -> s.flange_a]\n"
                    "stop: 1 s\nalgorithm: {method: jacobi, step: 1 ms, shadow_inertias: true}\n")
    with pytest.raises(ScenarioError, match="only with method: gauss-seidel"):
        load_scenario(path, log=None)
    path.write_text("components:\n  a: {fmu: Inertia}\n  s: {fmu: Spring}\nconnections: [a.flange_b -> s.flange_a]\n"
                    "stop: 1 s\nalgorithm: {method: gauss-seidel, step: 1 ms, shadow_inertias: yes please}\n")
    with pytest.raises(ScenarioError, match="true or false"):
        load_scenario(path, log=None)


def test_a_spring_without_shadow_inputs_holds_the_speeds_as_before():
    """Unconnected ``<port>.J`` (0): no shadow, the instantaneous torque, the speeds held."""
    s = Spring(c=C, d=2.0)
    u = dict(Spring.default_inputs(), **{"flange_a.w": 3.0, "flange_b.w": 1.0})
    x = s.begin_step(0.0, 0.01, [0.01] + s.initial_state()[1:], u)
    assert s.f(0.0, x, u)[0] == 2.0
    out = s.g(0.0, x, u)
    assert out["flange_a.tau"] == out["flange_b.tau"] == pytest.approx(C * 0.01 + 2.0 * 2.0)
    assert out["flange_a.P"] == pytest.approx(out["flange_a.tau"] * 3.0)


def test_inertia_port_recovers_j_and_the_free_acceleration():
    """``inertia_port`` on the bench inertia's own equation: J, and the rate with zero port torque."""
    m = Inertia(J=0.25, d=0.5)
    x = [0.0, 4.0]
    u = {"flange_a.tau": 3.0, "flange_b.tau": 1.0}
    J_a, a_a = inertia_port(lambda v: m.f(0.0, x, v)[1], u, "flange_a.tau", "in")
    J_b, a_b = inertia_port(lambda v: m.f(0.0, x, v)[1], u, "flange_b.tau", "out")
    assert J_a == pytest.approx(0.25, rel=1e-9) and J_b == pytest.approx(0.25, rel=1e-9)
    assert a_a == pytest.approx((-1.0 - 2.0) / 0.25, rel=1e-9)
    assert a_b == pytest.approx((3.0 - 2.0) / 0.25, rel=1e-9)
    out = m.g(0.0, x, u)
    assert (out["flange_a.J"], out["flange_a.a"], out["flange_b.a"]) == pytest.approx((0.25, a_a, a_b))
