"""The stiff part of a component's Jacobian, as a component hands it to a linearly implicit integrator.

A component that offers ``f_with_jacobian(t, x, u) -> (f, StiffJacobian)`` can be integrated
with the FMU adapter's ROS2 (``fmu_adapter.integrators``), which needs only the columns of the
stiff states, in one of two forms: an arrowhead (2 x 2 blocks on disjoint pairs of states, a
wheel and its tyre's slip state, all coupled to one hub state, the body speed: analytic, cheap)
or one dense block (the differential's exact Jacobian; ``numerical`` builds one by forward
differences, one ``f`` per stiff state, which the tests use as the reference). Either way
with the rows of the other states on the stiff columns (``tails``: the energy accumulators
``dE/dt = P(x)``), so that the energy books follow the damped stiff modes as the states do.
"""
from __future__ import annotations

import math
from typing import NamedTuple


class Pair(NamedTuple):
    """Two states ``i``, ``j`` of a ``StiffJacobian``: their 2 x 2 block ``((jii, jij), (jji, jjj))``,
    their column to the hub state ``(J[i][hub], J[j][hub])`` and its row ``(J[hub][i], J[hub][j])``."""

    i: int
    j: int
    block: tuple
    to_hub: tuple = (0.0, 0.0)
    from_hub: tuple = (0.0, 0.0)


class StiffJacobian(NamedTuple):
    """The stiff part of a Jacobian as an arrowhead: 2 x 2 blocks on disjoint pairs of states
    (a wheel and its tyre's slip), all coupled to one ``hub`` state (the body speed) with the hub's
    own diagonal entry ``hub_diagonal``; ``hub=None``: the blocks alone. ``tails``: rows
    ``(k, ((j, J[k][j]), ...))`` of accumulator states ``k`` (no derivative depends on them) on the
    states of the blocks and the hub. Every other entry is 0 (those states are integrated
    explicitly). ``pattern``: which branch each non-smooth law is on (a brake holding or slipping,
    a tyre force below or at its peak), where a switch changes the stiff dynamics: a step over
    which it changes is taken again with the explicit integrator's sub-steps."""

    pairs: tuple
    hub: object = None
    hub_diagonal: float = 0.0
    tails: tuple = ()
    pattern: int = 0
    dense: object = None


def fastest_eigenvalue(damping_rate: float, omega: float) -> float:
    """|mu|max of ``x'' + damping_rate x' + omega^2 x = 0`` (what bounds an explicit sub-step)."""
    half = 0.5 * damping_rate
    return half + math.sqrt(half * half - omega * omega) if half > omega else omega


#: Relative perturbation of the forward differences (about sqrt of the double precision epsilon).
FD_STEP = 1.5e-8


def numerical(f, t, x, u, stiff, f0=None, pattern=0) -> StiffJacobian:
    """The columns ``stiff`` (state indices) of the Jacobian of ``f`` by forward differences, as a
    dense block on ``stiff`` plus the other states' rows as tails (``f0`` = ``f(t, x, u)`` if known)."""
    if f0 is None:
        f0 = f(t, x, u)
    n = len(x)
    cols = []
    for j in stiff:
        d = FD_STEP * max(1.0, abs(x[j]))
        xp = list(x)
        xp[j] += d
        fp = f(t, xp, u)
        cols.append([(fp[k] - f0[k]) / d for k in range(n)])
    rows = tuple(tuple(col[k] for col in cols) for k in stiff)
    members = set(stiff)
    tails = tuple((k, tuple((j, col[k]) for j, col in zip(stiff, cols) if col[k] != 0.0))
                  for k in range(n) if k not in members)
    return StiffJacobian((), None, 0.0, tuple((k, row) for k, row in tails if row), pattern,
                         (tuple(stiff), rows))
