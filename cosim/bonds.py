"""Power bonds: the power crossing every torque/speed connection, seen from both sides.

For a :class:`cosim.spec.PowerBond` ``up.port -> down.port`` each side's
power over a communication step is computed from that FMU's *own*
variables: the input it held over the step (``tau`` or ``w``, what the
master sent) times the step mean of its output (trapezoid of the values at
the two communication points). With an exact coupling both sides see the
same ``tau*w``; the explicit coupling of a co-simulation makes them differ,
and the accumulated difference

    residual = E_upstream - E_downstream

is energy the coupling created (< 0) or destroyed (> 0): the coupling
error made visible. ``max_power_difference`` is the largest
``|P_up - P_down|`` over the steps. With shadow inertias
(``components.shadow``) a compliance holds neither its torque nor its speed
over the step: its side is its own step-mean port power ``<port>.P`` (also on
its ports without a shadow that publish one, the differential's half shafts).
"""
from __future__ import annotations

from dataclasses import dataclass

from .observers import Observer


@dataclass
class BondResult:
    name: str
    energy_upstream: float = 0.0    # J, as the upstream FMU saw it
    energy_downstream: float = 0.0  # J, as the downstream FMU saw it
    max_power_difference: float = 0.0  # W

    @property
    def residual(self) -> float:
        return self.energy_upstream - self.energy_downstream

    @property
    def relative_residual(self) -> float:
        scale = max(abs(self.energy_upstream), abs(self.energy_downstream))
        return self.residual / scale if scale > 0 else 0.0


def _side(system, instance: str, port: str, mean_power: bool) -> tuple:
    """``(instance, kind, input or output i, output or input j)`` for one side of a bond, declared with
    the instance: kind 0 = held input ``tau`` times the trapezoid of the output ``w``, 1 = the trapezoid of
    the output ``tau`` times the held input ``w``, 2 = the step-mean power output ``<port>.P`` of a
    compliance coupled with shadow inertias (``components.shadow``: with a shadow its torque and speed
    vary over the step)."""
    inst = system[instance]
    if mean_power:
        inst.observe(f"{port}.P")
        return inst, 2, f"{port}.P", None
    if inst.var(f"{port}.tau").causality == "input":
        inst.observe(f"{port}.w")
        return inst, 0, inst.drive(f"{port}.tau"), f"{port}.w"
    inst.observe(f"{port}.tau")
    return inst, 1, f"{port}.tau", inst.drive(f"{port}.w")


def _bound(side, couplings) -> tuple:
    """``(coupling, kind, i, j)`` with the published outputs' indices, after ``System.start``."""
    inst, kind, a, b = side
    index = inst.index_of
    if kind == 0:
        return couplings[inst.name], 0, a, index(b)
    return couplings[inst.name], kind, index(a), b


class BondMeter(Observer):
    """The power bonds' energies (an observer, ``cosim.observers``). ``mean_power``: the (instance, port)
    sides read by their step-mean power ``<port>.P`` (a compliance coupled with shadow inertias,
    ``components.shadow``)."""

    def __init__(self, system, bonds: list, mean_power=frozenset()):
        self.results = [BondResult(b.name) for b in bonds]
        self._declared = [(_side(system, *b.upstream, tuple(b.upstream) in mean_power),
                           _side(system, *b.downstream, tuple(b.downstream) in mean_power)) for b in bonds]
        self._sides = []

    def watches_steps(self) -> bool:
        return bool(self.results)

    def started(self, t, couplings):
        #: both sides of every bond, upstream then downstream, in the order of ``results``
        self._sides = [_bound(side, couplings) for pair in self._declared for side in pair]

    def step_complete(self, t, h: float):
        """Accumulate one base step of length ``h`` (after it was accepted). A multi-rate side counts once
        per step of its own, when it publishes, over that step (``macro_step``): its held input and the
        trapezoid of its outputs over the step it took, not over the base steps in between. One loop over
        the sides, no call per side (the meter runs every base step)."""
        energy = []                     # per side: (energy, power), (0, None) while inside its own step
        for c, kind, i, j in self._sides:
            if c.step_multiple == 1:
                dt = h
            elif c.held:                # a multi-rate instance inside its own step
                energy.append((0.0, None))
                continue
            else:
                dt = c.macro_step
            if kind == 0:
                p = c.instance.in_list[i] * 0.5 * (c.pub_prev[j] + c.pub[j])
            elif kind == 1:
                p = 0.5 * (c.pub_prev[i] + c.pub[i]) * c.instance.in_list[j]
            else:
                p = c.pub[i]
            energy.append((p * dt, p))
        sides = iter(energy)
        for res, (e_up, p_up), (e_down, p_down) in zip(self.results, sides, sides):
            res.energy_upstream += e_up
            res.energy_downstream += e_down
            if p_up is not None and p_down is not None:
                d = p_up - p_down
                if d > res.max_power_difference or -d > res.max_power_difference:
                    res.max_power_difference = abs(d)
