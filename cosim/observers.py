"""Observers of a run: what watches the co-simulation without changing it (libcosim's "observer" part).

Every observer implements one protocol, called by the master:

* ``started(t, couplings)``: the values at the start are published; ``couplings`` maps each
  instance name to its :class:`cosim.coupling.Coupling` (what the algorithm published);
* ``step_complete(t, dt)``: a communication step of ``dt`` ending at ``t`` was accepted (called only
  when ``watches_steps()`` is true after ``started``: an observer with no per-step work is skipped);
* ``finished(t)``: the run ended at ``t`` (a stop condition, the stop time, an interruption).

They read published values only: an instance's published outputs (``Coupling.pub``), the inputs the
master sent it (``Instance.in_list``), and variables read at output points only
(``Instance.pull_extra``). The observers are the results (:class:`Results`, writing
``cosim.recorder.Recorder``), the power bonds (``cosim.bonds.BondMeter``), the energy account
(``cosim.energy.EnergyProbe``), the stop conditions (:class:`StopConditions`) and the progress bar
(:class:`Progress`).
"""
from __future__ import annotations

import math
import sys
import time as _time

from .conditions import crossing, holds
from .recorder import Recorder


class Observer:
    """The protocol (each method does nothing by default)."""

    def started(self, t: float, couplings: dict) -> None:
        pass

    def step_complete(self, t: float, dt: float) -> None:
        pass

    def finished(self, t: float) -> None:
        pass

    def watches_steps(self) -> bool:
        """Whether :meth:`step_complete` has work in this run (after :meth:`started`): the master calls it
        after every step only then."""
        return type(self).step_complete is not Observer.step_complete


class Probe:
    """One variable's value at the current communication point, for the results and stop conditions.

    Declared before ``System.start`` (it asks the instance to read the variable: after every step when
    ``per_step`` or when it is not a Real, else only at output points), bound after it
    (:meth:`getter`). An input reads what the master sent.
    """

    def __init__(self, inst, name: str, per_step: bool):
        self.inst, self.name = inst, name
        v = inst.var(name)
        if v.causality == "input" and name in inst.inputs:
            self.kind = "input"
        elif per_step or v.type != "Real" or name in inst.observed_names:
            inst.observe(name)
            self.kind = "published"
        else:
            inst.record_extra(name)
            self.kind = "extra"

    def getter(self, couplings: dict, extras: dict):
        """A zero-argument function returning the value; ``extras[name]`` holds each instance's values
        read at the current output point."""
        inst, name = self.inst, self.name
        if self.kind == "input":
            slot = inst.inputs.index(name)
            return lambda: inst.in_list[slot]
        if self.kind == "published":
            c, i = couplings[inst.name], inst.index_of(name)
            return lambda: c.pub[i]
        i = inst.extra.index(name)
        return lambda: extras[inst.name][i]


class StopConditions(Observer):
    """The scenario's ``stop: when:`` conditions, tested after every accepted step; ``fired`` lists
    ``(condition text, time)`` of those that held at the first communication point any did, ``crossed``
    the time each of them crossed its threshold inside the step, linear between the two points
    (``cosim.conditions``)."""

    def __init__(self, system, conditions):
        self.fired: list = []
        self.crossed: dict = {}
        self._probes = [(c, Probe(system[c.variable[0]], c.variable[1], True)) for c in conditions]
        self._tests = []
        self._last = []
        self._t = 0.0

    def started(self, t, couplings):
        self._tests = [(c.text, c.op, float(c.threshold), probe.getter(couplings, {}))
                       for c, probe in self._probes]
        self._last = [get() for _, _, _, get in self._tests]
        self._t = t

    def watches_steps(self) -> bool:
        return bool(self._tests)

    def step_complete(self, t, dt):
        values = [get() for _, _, _, get in self._tests]
        fired = [(k, text) for k, (text, op, thr, _) in enumerate(self._tests) if holds(op, values[k], thr)]
        if fired:
            self.fired = [(text, t) for _, text in fired]
            self.crossed = {text: crossing(self._t, self._last[k], t, values[k], self._tests[k][2])
                            for k, text in fired}
        self._last, self._t = values, t

class Results(Observer):
    """The recorded variables at the output interval (every step by default), at the stop point and at
    the end, written by a :class:`cosim.recorder.Recorder` (to ``csv_path`` as the run goes)."""

    def __init__(self, system, variables, interval, t_stop: float, step: float, stops: StopConditions):
        self.system, self.interval, self.t_stop, self.stops = system, interval, t_stop, stops
        self.eps = 1e-9 * step
        self._probes = [(f"{i}.{v}", Probe(system[i], v, False)) for i, v in variables]
        self.recorder = None
        self._extras = {}
        self._extra_instances = []
        self.t0 = 0.0
        self.n_out = 1

    def open(self, csv_path, couplings):
        """Bind the columns (after ``System.start``) and open the CSV."""
        self._extra_instances = [inst for inst in self.system if inst.n_extra]
        self._extras = {inst.name: [] for inst in self._extra_instances}
        self.recorder = Recorder([(name, p.getter(couplings, self._extras)) for name, p in self._probes], csv_path)

    def next_sample(self) -> float:
        """The next output point (``inf`` without an interval): the step-size control ends a step there."""
        return self.t0 + self.n_out * self.interval if self.interval is not None else math.inf

    def _sample(self, t):
        for inst in self._extra_instances:
            self._extras[inst.name] = inst.pull_extra(t)
        self.recorder.sample(t)

    def started(self, t, couplings):
        self.t0 = t
        self._sample(t)

    def step_complete(self, t, dt):
        interval, eps = self.interval, self.eps
        if interval is None or t >= self.t0 + self.n_out * interval - eps or t >= self.t_stop - eps:
            self._sample(t)
            if interval is not None:
                while self.t0 + self.n_out * interval <= t + eps:
                    self.n_out += 1
        elif self.stops.fired:      # the results end at the stop point
            self._sample(t)

    def finished(self, t):
        if self.recorder.rows and self.recorder.rows[-1][0] < t:  # the results end where the run stopped
            self._sample(t)

    def close(self):
        if self.recorder is not None:
            self.recorder.close()

    def result(self):
        return self.recorder.result() if self.recorder is not None else None


class Progress(Observer):
    """A progress bar on stderr (tqdm): the simulated time reached, its rate and the time left; redrawn
    at most every 0.5 s of wall time (a check of the clock per step, not a redraw)."""

    def __init__(self, t0: float, t1: float):
        from tqdm import tqdm

        self.t0 = t0
        self.bar = tqdm(total=max(t1 - t0, 0.0), unit="s", desc="simulated", file=sys.stderr, leave=True,
                        bar_format="{desc}: {percentage:5.1f}%|{bar:30}| {n:.4g}/{total:.4g} s "
                                   "[{elapsed}<{remaining}, {rate_fmt}]")
        self.next = _time.perf_counter() + 0.5
        self.closed = False

    def step_complete(self, t, dt):
        now = _time.perf_counter()
        if now >= self.next:
            self.next = now + 0.5
            self.bar.n = t - self.t0
            self.bar.refresh()

    def finished(self, t):
        if not self.closed:
            self.closed = True
            self.bar.n = t - self.t0
            self.bar.close()
