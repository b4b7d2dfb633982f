"""The fixed-step integrators the FMU adapter steps a component's states with (inputs held).

* ``rk4``: classical Runge-Kutta, explicit; its sub-step is bounded by the component's stiffest
  mode (``substep_limit``), whatever the accuracy needs.
* ``ros2``: the two-stage linearly implicit Rosenbrock method ROS2 of Verwer, Spee, Blom and
  Hundsdorfer (SIAM J. Sci. Comput. 20 (1999) 1456-1480)::

      W = I - gamma h J,   gamma = 1 + 1/sqrt(2)
      W k1 = f(x)
      W k2 = f(x + h k1) - 2 k1
      x_new = x + 3/2 h k1 + 1/2 h k2

  It is second order for *any* matrix ``J`` (a W-method: with J = 0 it is Heun's method) and
  L-stable when ``J`` is the exact Jacobian, so ``J`` need only hold the stiff part of the
  dynamics: the component supplies it with its derivatives, ``f_with_jacobian(t, x, u) ->
  (f, components.jacobian.StiffJacobian)`` (``f_with_jacobian(t, x, u, False) -> (f, pattern)``
  the derivatives and the Jacobian's ``pattern`` only): 2 x 2 blocks on pairs of states (a wheel and its tyre) coupled to one hub
  state (the body), solved in plain floats by a Schur complement on the hub; every other state is
  integrated explicitly. The sub-step is then bounded by accuracy alone
  (``integrator_step``), not by the stiff modes, which it damps instead of resolving. Where a
  non-smooth law (a brake that starts to hold a wheel) switches branch within a step, the
  linearisation does not hold across the step: ``ros2`` reports it (the Jacobian's ``pattern``
  differs at the second stage) and the adapter takes that step with RK4 sub-steps instead.

The inputs are held over the step and ``f`` is taken as autonomous within it (the
non-autonomous correction term of ROS2 is omitted: the components' ``f`` depend on time only
through their held inputs and modes).
"""
from __future__ import annotations

import math

#: ROS2's gamma (the L-stable root of 1 - 2 gamma + gamma^2 / 2 = 0).
ROS2_GAMMA = 1.0 + 1.0 / math.sqrt(2.0)

RK4, ROS2 = 0, 1
NAMES = {RK4: "RK4 (explicit)", ROS2: "ROS2 (linearly implicit, the component's stiff Jacobian)"}


def rk4(f, t, x, u, dt):
    """One classical Runge-Kutta step with the inputs held (plain floats: fast for small systems)."""
    n = len(x)
    if n == 0:
        return x
    h2 = 0.5 * dt
    k1 = f(t, x, u)
    k2 = f(t + h2, [x[i] + h2 * k1[i] for i in range(n)], u)
    k3 = f(t + h2, [x[i] + h2 * k2[i] for i in range(n)], u)
    k4 = f(t + dt, [x[i] + dt * k3[i] for i in range(n)], u)
    h6 = dt / 6.0
    return [x[i] + h6 * (k1[i] + 2.0 * (k2[i] + k3[i]) + k4[i]) for i in range(n)]


def ros2(f_with_jacobian, t, x, u, dt):
    """One ROS2 step (module docstring) with ``J`` = the ``StiffJacobian`` that ``f_with_jacobian``
    returns with the derivatives; ``None`` where the Jacobian's ``pattern`` differs at the second
    stage (a non-smooth law switched branch within the step: the caller integrates it explicitly)."""
    n = len(x)
    if n == 0:
        return x
    k1, jac = f_with_jacobian(t, x, u)
    stage = _StageMatrix(jac, ROS2_GAMMA * dt)
    k1 = stage.solve(list(k1))
    f2, pattern = f_with_jacobian(t + dt, [x[i] + dt * k1[i] for i in range(n)], u, False)
    if pattern != jac.pattern:
        return None
    k2 = stage.solve([f2[i] - 2.0 * k1[i] for i in range(n)])
    a, b = 1.5 * dt, 0.5 * dt
    return [x[i] + a * k1[i] + b * k2[i] for i in range(n)]


def _singular(where: str) -> ArithmeticError:
    return ArithmeticError(f"singular implicit stage matrix (I - gamma h J) at {where}")


class _StageMatrix:
    """``(I - c J)``, factored once per step (a Schur complement on the hub; LU with partial
    pivoting of a dense block), solved for each stage."""

    __slots__ = ("pairs", "hub", "schur", "tails", "c", "dense")

    def __init__(self, jac, c):
        hub = jac.hub
        pairs = []
        schur = 1.0 - c * jac.hub_diagonal
        for p in jac.pairs:
            (j11, j12), (j21, j22) = p.block
            a, b, cc, d = 1.0 - c * j11, -c * j12, -c * j21, 1.0 - c * j22
            det = a * d - b * cc
            if det == 0.0 or not math.isfinite(det):
                raise _singular(f"states {p.i}, {p.j}")
            inv = (d / det, -b / det, -cc / det, a / det)
            # A^-1 times the hub column, and the hub row, of (I - c J)
            ci, cj = -c * p.to_hub[0], -c * p.to_hub[1]
            yi, yj = inv[0] * ci + inv[1] * cj, inv[2] * ci + inv[3] * cj
            ri, rj = -c * p.from_hub[0], -c * p.from_hub[1]
            schur -= ri * yi + rj * yj
            pairs.append((p.i, p.j, inv, yi, yj, ri, rj))
        if hub is not None and (schur == 0.0 or not math.isfinite(schur)):
            raise _singular(f"the hub state {hub}")
        self.pairs, self.hub, self.schur, self.tails, self.c = pairs, hub, schur, jac.tails, c
        self.dense = _DenseLU(jac.dense[0], jac.dense[1], c) if jac.dense is not None else None

    def solve(self, vec):
        """``(I - c J)^-1 vec``, in place."""
        self._solve_arrow(vec)
        if self.dense is not None:
            self.dense.solve(vec)
        c = self.c
        for k, row in self.tails:          # (I - cJ) on an accumulator row: k_e = r_e + c sum J_ej k_j
            acc = 0.0
            for j, value in row:
                acc += value * vec[j]
            vec[k] += c * acc
        return vec

    def _solve_arrow(self, vec):
        hub = self.hub
        rest = vec[hub] if hub is not None else 0.0
        for i, j, inv, _, _, ri, rj in self.pairs:
            zi = inv[0] * vec[i] + inv[1] * vec[j]
            zj = inv[2] * vec[i] + inv[3] * vec[j]
            vec[i], vec[j] = zi, zj
            rest -= ri * zi + rj * zj
        if hub is None:
            return
        y_hub = rest / self.schur
        vec[hub] = y_hub
        for i, j, _, yi, yj, _, _ in self.pairs:
            vec[i] -= yi * y_hub
            vec[j] -= yj * y_hub


class _DenseLU:
    """``(I - c J_b)`` on one block of states, LU-factored with partial pivoting (plain floats)."""

    __slots__ = ("idx", "lu", "perm")

    def __init__(self, indices, rows, c):
        m = len(indices)
        a = [[-c * value for value in row] for row in rows]
        for i in range(m):
            a[i][i] += 1.0
        perm = list(range(m))
        for k in range(m):
            p, best = k, abs(a[k][k])
            for i in range(k + 1, m):
                if abs(a[i][k]) > best:
                    p, best = i, abs(a[i][k])
            if best == 0.0 or not math.isfinite(best):
                raise _singular(f"state {indices[k]}")
            if p != k:
                a[k], a[p] = a[p], a[k]
                perm[k], perm[p] = perm[p], perm[k]
            pivot = a[k]
            inv = 1.0 / pivot[k]
            for i in range(k + 1, m):
                row = a[i]
                factor = row[k] * inv
                row[k] = factor
                if factor != 0.0:
                    for j in range(k + 1, m):
                        row[j] -= factor * pivot[j]
        self.idx, self.lu, self.perm = indices, a, perm

    def solve(self, vec):
        idx, a = self.idx, self.lu
        m = len(idx)
        y = [vec[idx[p]] for p in self.perm]
        for i in range(1, m):
            row, acc = a[i], y[i]
            for j in range(i):
                acc -= row[j] * y[j]
            y[i] = acc
        for i in range(m - 1, -1, -1):
            row, acc = a[i], y[i]
            for j in range(i + 1, m):
                acc -= row[j] * y[j]
            y[i] = acc / row[i]
        for i, k in enumerate(idx):
            vec[k] = y[i]
