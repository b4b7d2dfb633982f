"""Co-simulation algorithms: how the instances advance together (libcosim's "algorithm" part).

**Coupling.** Every connection ``target = factor * source + offset`` reads
the source instance's exchanged history: (time, values) at its last
communication points. An FMU holds its inputs constant over a step (FMI 2.0
CS without ``canInterpolateInputs``), so the value sent for a step
``[t, t+H]`` is the *mean over the step* of the polynomial of order
``extrapolation`` (0, 1 or 2) through the source's latest points:

* order 0: the latest value (classic zero-order hold);
* order 1 and 2, points at ``t, t-h(, t-2h)``: Adams-Bashforth weights
  (3/2, -1/2), (23/12, -16/12, 5/12);
* in Gauss-Seidel, a source that has already stepped to ``t+H`` adds that
  point: trapezoid (1/2, 1/2) and Adams-Moulton (5/12, 8/12, -1/12).

The step mean (not the value at ``t``) is what makes extrapolation pay with
inputs held: the local coupling error falls from O(h^2) to O(h^3), so the
global error converges at first order for order 0 and at second order for
orders 1 and 2 (order 2 cannot do better while the FMUs hold inputs
constant; its constant is smaller). ``docs/convergence.md`` measures it.
Signals follow the same rule: evaluated at ``t`` for order 0 and at the
step midpoint (their step mean to second order) otherwise. An extrapolated
value keeps to its target input's declared ``min``/``max`` while the
source's latest value does (``cosim.coupling.within_range``): a brake pedal
released to 0 is not sent as -0.02 for the FMU to refuse.

**Order.** Jacobi steps every instance from the values at ``t``.
Gauss-Seidel steps in an order derived from the connection graph and the
FMUs' ``ModelStructure`` output dependencies: an instance ``B`` goes after
``A`` when an output of ``A`` feeds an input of ``B`` that has *direct
feedthrough* to an output of ``B`` (B's outputs at ``t+H`` then see A's new
values). Inertias (no feedthrough) step first, compliances and algebraic
couplings after them, so every feedthrough output is consistent at each
communication point. Strongly connected components of that graph (algebraic
loops across FMUs) step together, Jacobi inside; with ``loops: sweep`` a
loop is swept instead, one instance after another in the scenario's order
with the newest values of those already stepped, except the members of a
``jacobi_groups`` entry, which step together (``benchmarks/coupling_schemes.py``
and ``docs/design/0003-gauss-seidel-sweep-ordering.md``: on the drive line, engine + converter +
gearbox together, then the differential, then the car, is accurate and stable
to 4 ms where Jacobi is stable to ~3 ms and under-damps the shuffle).

**Shadow inertias** (``shadow_inertias``, ``components.shadow``): the compliances that take
``<port>.J`` and ``<port>.a`` from an inertia step first, one after another in the scenario's
order (integrating a shadow of each inertia over the step), then everything else in the order above
with their step-mean torques. Before a compliance steps, an inertia it shadows that takes a torque
from a compliance already stepped is read again at ``t`` with that torque (its ``<port>.a`` feeds
through from the torques at its other ports: ``shadow_refreshes``); coupled to each other only
through the values at ``t``, the converter and the differential, both stiff against the small
gearbox inertia between them, grew an oscillation at 10 ms (HWFET, lock-up engaged in 3rd). They
are not refreshed at the step start (their torque outputs are the means over the step just taken)
and, under multi-rate, publish at once (the inertias step with them over the same interval).

**Signals through feedthrough.** An output that depends directly on an
input driven by a signal or changed by events (a TorqueSource's torque on
its ``tau_set``) is read again at the start of each step, after the signals
and events for that step are applied, so its consumers see the command of
the current step, not of the previous one.

**Multi-rate.** An instance with ``step_multiple = m`` steps once every
``m`` base steps, over ``m*h``; its new values are *published* at the end of
its step (consumers in between extrapolate from its published history),
so it never hands out values from its future.

**Algorithms** (:data:`ALGORITHMS`): :class:`Jacobi` and :class:`GaussSeidel` differ only in
the stepping order; both implement :class:`CouplingAlgorithm`'s protocol, which the step-size control
(``cosim.step_control``) and the master drive. A new algorithm is one subclass passed to
:func:`register`. Each keeps one :class:`cosim.coupling.Coupling` per instance.
"""
from __future__ import annotations

from .conditions import holds
from .coupling import Coupling, Link, within_range
from .fmu_file import declared_range

#: cache of step-mean / end-point weights by normalised point times
_MEAN_W: dict = {}
_END_W: dict = {}


def _lagrange_weights(taus: tuple, mean: bool) -> tuple:
    """Weights ``w_k`` with sum_k w_k y_k = the Lagrange polynomial through (tau_k, y_k)
    averaged over tau in [0, 1] (``mean``) or evaluated at tau = 1."""
    n = len(taus)
    weights = []
    for k in range(n):
        # coefficients of prod_{j != k} (tau - tau_j) / (tau_k - tau_j), lowest power first
        coef = [1.0]
        denom = 1.0
        for j in range(n):
            if j == k:
                continue
            coef = [0.0] + coef  # multiply by tau
            for i in range(len(coef) - 1):
                coef[i] -= taus[j] * coef[i + 1]
            denom *= taus[k] - taus[j]
        if mean:
            value = sum(c / (p + 1) for p, c in enumerate(coef))
        else:
            value = sum(coef)
        weights.append(value / denom)
    return tuple(weights)


def _cached_weights(cache: dict, taus: tuple, mean: bool) -> tuple:
    key = tuple(round(x, 9) for x in taus)
    w = cache.get(key)
    if w is None:
        w = cache[key] = _lagrange_weights(key, mean)
    return w


def mean_weights(taus: tuple) -> tuple:
    return _cached_weights(_MEAN_W, taus, True)


def end_weights(taus: tuple) -> tuple:
    return _cached_weights(_END_W, taus, False)


# --------------------------------------------------------------------------- ordering
def _shadow_output(name: str, outputs) -> bool:
    """``<port>.a`` of an inertia (with ``<port>.J``): exchanged only by the shadow-inertia coupling,
    which orders the instances itself (``shadow_first``)."""
    return name.endswith(".a") and name[:-2] + ".J" in outputs


def feedthrough_edges(system, connections) -> dict:
    """``A -> {B}`` when an output of A feeds an input of B with direct feedthrough in B (the shadow
    inertias' free accelerations left out)."""
    edges = {inst.name: set() for inst in system}
    for c in connections:
        (a, _), (b, var) = c.source, c.target
        if a == b:
            continue
        target = system[b]
        if any(var in deps for name, deps in target.feedthrough.items()
               if not _shadow_output(name, target.feedthrough)):
            edges[a].add(b)
    return edges


def strongly_connected(nodes: list, edges: dict) -> list:
    """Tarjan's SCCs, returned in topological order of the condensation (sources first);
    ties keep the order of ``nodes``."""
    index, low, on_stack, stack, sccs = {}, {}, set(), [], []
    counter = [0]

    def visit(v):
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on_stack.add(v)
        for w in sorted(edges.get(v, ()), key=nodes.index):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            scc = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                scc.append(w)
                if w == v:
                    break
            sccs.append(sorted(scc, key=nodes.index))

    for v in nodes:
        if v not in index:
            visit(v)
    sccs.reverse()  # Tarjan emits sinks first
    # stable topological order: Kahn's algorithm on the condensation, ties by first member position
    comp = {v: i for i, scc in enumerate(sccs) for v in scc}
    succ = {i: set() for i in range(len(sccs))}
    indeg = {i: 0 for i in range(len(sccs))}
    for v, ws in edges.items():
        for w in ws:
            a, b = comp[v], comp[w]
            if a != b and b not in succ[a]:
                succ[a].add(b)
                indeg[b] += 1
    ready = sorted((i for i in indeg if indeg[i] == 0), key=lambda i: nodes.index(sccs[i][0]))
    order = []
    while ready:
        i = ready.pop(0)
        order.append(sccs[i])
        for j in succ[i]:
            indeg[j] -= 1
            if indeg[j] == 0:
                ready.append(j)
        ready.sort(key=lambda i: nodes.index(sccs[i][0]))
    return order


def swept(groups: list, jacobi_groups=()) -> list:
    """``groups`` with every algebraic loop (a group of two or more) swept: one instance after another in
    the loop's order, except the members of one of ``jacobi_groups``, which step together where the
    first of them comes."""
    out = []
    for group in groups:
        placed = set()
        for name in group:
            if name in placed:
                continue
            together = next((g for g in jacobi_groups if name in g), [name])
            part = [n for n in group if n in together]
            placed.update(part)
            out.append(part)
    return out


def shadow_first(groups: list, compliances: set) -> list:
    """``groups`` with the ``compliances`` of the shadow-inertia coupling taken out and stepped first,
    one after another (in the order of ``groups``): they integrate the inertias' shadows from the values
    at ``t`` and publish the step means of their torques, which the inertias then step with
    (``components.shadow``)."""
    first = [[n] for g in groups for n in g if n in compliances]
    rest = [[n for n in g if n not in compliances] for g in groups]
    return first + [g for g in rest if g]


def shadow_refreshes(groups: list, shadow_connections, connections) -> dict:
    """Before stepping the compliance of group ``i``: the inertias whose free acceleration it takes and
    that take a torque from a compliance stepped before it in this step. Their outputs are read again
    at ``t`` with that new torque (``<port>.a`` feeds through from the torques at their other ports),
    so the compliances are swept (Gauss-Seidel) rather than coupled to each other explicitly through
    the small inertia between them (the gearbox between the converter and the differential)."""
    out = {}
    stepped = set()
    for i, group in enumerate(groups):
        name = group[0]
        sources = {c.source[0] for c in shadow_connections if c.target[0] == name}
        refresh = sorted(n for n in sources
                         if any(c.target[0] == n and c.source[0] in stepped for c in connections))
        if refresh:
            out[i] = refresh
        stepped.add(name)
        if name not in {c.target[0] for c in shadow_connections}:
            break
    return out


# --------------------------------------------------------------------------- the algorithms
class CouplingAlgorithm:
    """Fixed-step coupling with extrapolation and multi-rate: the protocol every algorithm implements.

    ``initialize(t0, h)`` makes the values at ``t0`` consistent and publishes them; ``advance(t, h, k)``
    takes base step ``k`` from ``t``; ``snapshot()`` / ``restore(snap)`` save and put back the coupling
    state (the step-size control's rollback, with the FMU states); ``couplings`` maps each instance name
    to its :class:`cosim.coupling.Coupling` (what it published: the observers read it); ``groups`` is the
    stepping order. A subclass chooses the order (:meth:`step_order`) and how many sweeps make the
    initial values consistent; register it with :func:`register` to make it a scenario's ``method``.

    ``manager`` (cosim.events.ScenarioManager) gives each instance its input modifiers (signals,
    events), applied after the coupling values are written.
    """

    #: the scenario's ``algorithm: method`` that selects the class (:data:`ALGORITHMS`)
    name = ""

    @staticmethod
    def step_order(system, connections) -> list:
        """Lists of instance names stepped together, in order."""
        raise NotImplementedError

    def initial_sweeps(self) -> int:
        """Order-0 exchanges over every instance that make the values at the start consistent."""
        return len(self.groups) + 1

    def __init__(self, system, scenario, manager):
        self.system = system
        self.manager = manager
        alg = scenario.algorithm
        self.order = int(alg.extrapolation)
        if self.order not in (0, 1, 2):
            raise ValueError(f"extrapolation order must be 0, 1 or 2, not {alg.extrapolation!r}")
        self.couplings = {inst.name: Coupling(inst, manager.modifiers_of(inst.name)) for inst in system}
        groups = self.step_order(system, scenario.connections)
        stepped = swept(groups, alg.jacobi_groups) if alg.loops == "sweep" else groups
        shadow = scenario.shadow_connections if alg.shadow_inertias else []
        #: compliances of the shadow-inertia coupling: first, swept, never refreshed at the step start
        #: (their torque outputs are the means over the step just taken)
        self.shadowed = {c.target[0] for c in shadow}
        self.pre_refresh = {}
        if shadow:
            stepped = shadow_first(stepped, self.shadowed)
            self.pre_refresh = {i: [self.couplings[n] for n in names] for i, names in
                                shadow_refreshes(stepped, shadow, scenario.connections).items()}
        self.groups = [[self.couplings[n] for n in g] for g in stepped]
        #: swept alone inside a loop: re-reading its outputs at the step start (``_reread``) would give
        #: its consumers stepped before it and after it different values of one feedthrough output
        #: (docs/design/0003-gauss-seidel-sweep-ordering.md: a damper's torque differing by d h dw/dt
        #: between its two sides)
        loop_members = {n for g in groups if len(g) > 1 for n in g}
        self.swept_alone = {g[0] for g in stepped if len(g) == 1 and g[0] in loop_members}
        self.stop_time = scenario.stop_time
        self.keep = self.order + 1  # history points kept per source
        #: (target coupling, slot, source coupling, source variable, factor, offset) until :meth:`resolve`
        self._wiring = []
        for c in list(scenario.connections) + list(shadow):
            src, dst = self.couplings[c.source[0]], self.couplings[c.target[0]]
            slot = dst.instance.drive(c.target[1])
            src.instance.observe(c.source[1])
            held = c in shadow and c.target[1].endswith(".J")  # an inertia is held, not extrapolated
            self._wiring.append((dst, slot, src, c.source[1], float(c.factor), float(c.offset), held))
        self.single_rate = all(inst.step_multiple == 1 for inst in system)
        #: multi-rate refinement (``algorithm: refine``): the condition's source and the multi-rate instances
        self.refine = alg.refine if not self.single_rate else None
        self.multi_rate = [c for c in self.couplings.values() if c.step_multiple > 1]
        self.refined_until = -float("inf")
        if self.refine is not None:
            self.couplings[self.refine.variable[0]].instance.observe(self.refine.variable[1])
        order = list(self.couplings)
        self.sources = sorted({id(w[2]): w[2] for w in self._wiring}.values(), key=lambda s: order.index(s.name))
        self.refresh = []

    def resolve(self):
        """After System.start(): the connections' source indices, and the instances whose
        modifier-driven inputs feed through to an observed output (:meth:`_reread` at each step)."""
        for dst, slot, src, var, factor, offset, held in self._wiring:
            low, high = declared_range(dst.instance.var(dst.instance.inputs[slot]))
            dst.links.append(Link(slot, src, src.instance.index_of(var), factor, offset, held, low, high))
        if self.refine is not None:
            name, var = self.refine.variable
            self.refine_source = self.couplings[name]
            self.refine_index = self.refine_source.instance.index_of(var)
        self.refresh = []
        for c in self.couplings.values():
            inst = c.instance
            driven = {inst.inputs[slot] for slot in c.modifiers.driven_slots()} if c.modifiers else set()
            if driven and inst.step_multiple == 1 and c.name not in self.swept_alone | self.shadowed and any(
                    driven & inst.feedthrough.get(name, set()) for name in inst.observed_names):
                self.refresh.append(c)

    def just_stepped(self, name: str) -> bool:
        return self.couplings[name].just_stepped

    def _reread(self, couplings, t, h):
        """The outputs of ``couplings`` at ``t`` again, from the inputs published now: for ``refresh``
        (modifier -> feedthrough -> output, so that consumers do not see a torque command through a
        TorqueSource one step late) and ``pre_refresh`` (``shadow_refreshes``)."""
        for c in couplings:
            self._exchange(c, t, h, published=True)
            c.pub = c.instance.cur
            c.hist_v[-1] = c.instance.cur

    def _exchange(self, c, t, h, published: bool):
        """Inputs of ``c`` from its sources' published (or current) outputs and its modifiers at
        ``t`` (order 0), sent to it, and its outputs read back."""
        inst = c.instance
        lst = inst.in_list
        for slot, src, idx, f, o, _, _, _ in c.links:
            lst[slot] = (src.pub if published else src.instance.cur)[idx] * f + o
        if c.modifiers is not None:
            c.modifiers.apply(lst, t, h, 0)
        inst.push(t)
        inst.pull(t)

    # ------------------------------------------------------------ history
    def _publish(self, c, t):
        cur = c.instance.cur
        c.pub_prev = c.pub if c.pub is not None else cur
        c.pub = cur
        c.hist_t.append(t)
        c.hist_v.append(cur)
        if len(c.hist_t) > self.keep:
            del c.hist_t[0], c.hist_v[0]

    def initialize(self, t0, h):
        """Consistent values at ``t0``: pull, then propagate inputs (order 0) through the graph."""
        for c in self.couplings.values():
            c.instance.pull(t0)
        for _ in range(self.initial_sweeps()):
            for c in self.couplings.values():
                self._exchange(c, t0, h, published=False)
        for c in self.couplings.values():
            c.hist_t, c.hist_v = [], []
            c.pub = None
            self._publish(c, t0)
            c.just_stepped = True
        self.manager.commit(self.just_stepped)

    # ------------------------------------------------------------ one macro step
    def _fill(self, c, t, H):
        lst = c.instance.in_list
        mods = c.modifiers
        if self.order == 0:
            for slot, src, idx, f, o, _, _, _ in c.links:
                lst[slot] = src.pub[idx] * f + o
            if mods is not None and mods.active:
                mods.apply(lst, t, H, 0)
            return
        cache = {}
        for slot, src, idx, f, o, held, low, high in c.links:
            if held:
                lst[slot] = src.pub[idx] * f + o
                continue
            w = cache.get(id(src))
            if w is None:
                ht = src.hist_t
                w = cache[id(src)] = mean_weights(tuple((x - t) / H for x in ht))
            hv = src.hist_v
            v = 0.0
            for k in range(len(w)):
                v += w[k] * hv[k][idx]
            v = v * f + o
            if not low <= v <= high:
                v = within_range(v, low, high, src.pub[idx] * f + o)
            lst[slot] = v
        if mods is not None and mods.active:
            mods.apply(lst, t, H, self.order)

    def advance(self, t, h, k=0):
        """Advance every instance due at base step ``k`` from ``t``; base step ``h``."""
        t_end = t + h
        if self.refresh:
            self._reread(self.refresh, t, h)
        if self.single_rate:
            fill = self._fill
            keep = self.keep
            for gi, group in enumerate(self.groups):
                if gi in self.pre_refresh:
                    self._reread(self.pre_refresh[gi], t, h)
                for c in group:
                    fill(c, t, h)
                    c.instance.push(t)
                for c in group:
                    inst = c.instance
                    inst.do_step(t, h)
                    inst.pull(t_end)
                    c.pub_prev = c.pub
                    c.pub = cur = inst.cur
                    ht, hv = c.hist_t, c.hist_v
                    if keep == 1:
                        ht[0] = t_end
                        hv[0] = cur
                    else:
                        ht.append(t_end)
                        hv.append(cur)
                        if len(ht) > keep:
                            del ht[0], hv[0]
            return
        if self.refine is not None:
            self._choose_multiples(t, k)
        for gi, group in enumerate(self.groups):
            due = []
            for c in group:
                if c.step_multiple == 1:
                    due.append((c, h))
                elif k == c.next_k:
                    m = c.multiple
                    c.next_k = k + m
                    due.append((c, min(m * h, self.stop_time - t)))
            if due and gi in self.pre_refresh:
                self._reread(self.pre_refresh[gi], t, h)
            for c, H in due:
                self._fill(c, t, H)
                c.instance.push(t)
            for c in group:
                c.just_stepped = False
            for c, H in due:
                c.just_stepped = True
                c.macro_step = H
                c.instance.do_step(t, H)
                c.instance.pull(t + H)
                if H == h or c.name in self.shadowed:
                    # a compliance of the shadow coupling: its step means are for the inertias that step
                    # now, over the same interval (the scenario checks they share its step_multiple)
                    self._publish(c, t_end)
                else:
                    c.pending = t + H
        for c in self.couplings.values():
            if c.pending is not None and c.pending <= t_end + 1e-9 * h:
                c.pending = None
                self._publish(c, t_end)
            elif c.step_multiple > 1 and not (c.just_stepped and (c.name in self.shadowed or c.macro_step == h)):
                c.pub_prev = c.pub  # held: no new value this base step

    def _choose_multiples(self, t, k):
        """``algorithm: refine``: at a base step where every multi-rate instance starts a step of its own
        (their values are all published), the multiple of those steps: at most the refinement's while its
        condition holds on the published values, and ``hold`` seconds after, else each one's own."""
        if any(c.next_k != k for c in self.multi_rate):
            return
        r = self.refine
        if holds(r.op, self.refine_source.pub[self.refine_index], r.threshold):
            self.refined_until = t + r.hold
        refined = t <= self.refined_until
        for c in self.multi_rate:
            c.multiple = min(c.step_multiple, r.step_multiple) if refined else c.step_multiple

    # ------------------------------------------------------------ rollback support
    def snapshot(self) -> list:
        return [(c, list(c.hist_t), list(c.hist_v), c.pub, c.pub_prev, c.pending, c.instance.exchange_state())
                for c in self.couplings.values()]

    def restore(self, snap):
        for c, ht, hv, pub, pub_prev, pending, exchange in snap:
            c.hist_t, c.hist_v, c.pub, c.pub_prev, c.pending = list(ht), list(hv), pub, pub_prev, pending
            c.instance.set_exchange_state(exchange)

    def predict(self, t, H) -> dict:
        """End-of-step prediction weights of every source's coupled values (before the step)."""
        return {src.name: end_weights(tuple((x - t) / H for x in src.hist_t)) for src in self.sources}

    def coupled_indices(self) -> dict:
        idx = {}
        for c in self.couplings.values():
            for link in c.links:
                idx.setdefault(link.source.name, set()).add(link.index)
        return {k: sorted(v) for k, v in idx.items()}


#: ``algorithm: method`` -> the class that implements it (:func:`register` adds one)
ALGORITHMS: dict = {}


def register(cls):
    """Make ``cls`` (a :class:`CouplingAlgorithm` with a ``name``) selectable as a scenario's method."""
    if not (isinstance(cls, type) and issubclass(cls, CouplingAlgorithm) and cls.name):
        raise TypeError(f"{cls!r}: an algorithm is a CouplingAlgorithm subclass with a name")
    ALGORITHMS[cls.name] = cls
    return cls


@register
class Jacobi(CouplingAlgorithm):
    """Every instance steps from the values at ``t``."""

    name = "jacobi"

    @staticmethod
    def step_order(system, connections) -> list:
        return [[inst.name for inst in system]]

    def initial_sweeps(self) -> int:
        return 3


@register
class GaussSeidel(CouplingAlgorithm):
    """Instances step in the order of the connection graph's direct feedthrough (module docstring)."""

    name = "gauss-seidel"

    @staticmethod
    def step_order(system, connections) -> list:
        return strongly_connected([inst.name for inst in system], feedthrough_edges(system, connections))


def step_groups(system, connections, method: str) -> list:
    """Lists of instance names stepped together, in order, by the algorithm ``method``."""
    try:
        return ALGORITHMS[method].step_order(system, connections)
    except KeyError:
        raise ValueError(f"unknown algorithm method {method!r}; use {' or '.join(map(repr, ALGORITHMS))}") from None


def algorithm_for(system, scenario, manager) -> CouplingAlgorithm:
    """The scenario's algorithm (``algorithm: method``), built for ``system``."""
    method = scenario.algorithm.method
    if method not in ALGORITHMS:
        raise ValueError(f"unknown algorithm method {method!r}; use {' or '.join(map(repr, ALGORITHMS))}")
    return ALGORITHMS[method](system, scenario, manager)
