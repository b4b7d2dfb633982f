"""The co-simulation master: runs a loaded :class:`cosim.spec.Scenario`.

    from powertrain_cosim.cosim.master import run
    res = run(scenario, csv_path=Path("out.csv"))
    res.result["vehicle.speed"], res.stop_reason, res.bonds

Separation of concerns after libcosim: the *system* (``cosim.system``, ``cosim.instance``: FMU
instances and their fast exchange), the *algorithm* (``cosim.algorithms``:
Jacobi / Gauss-Seidel, extrapolation, multi-rate, with its per-instance
coupling state, ``cosim.coupling``), the *steps* (``cosim.step_control``:
fixed, or step-size control with rollback), the *modifiers*
(``cosim.events``: signals and timed events on inputs) and the *observers*
(``cosim.observers``: results and CSV as the run goes, power bonds, the
energy account, stop conditions, progress). The master wires them and runs
one loop; it knows nothing of YAML.

A failing FMU (Discard, Error, Fatal, or a NaN output) raises
:class:`SimulationError` naming the instance, the FMI call, the status, the
FMU's log message and the time; the CSV keeps every row recorded before it,
and ``error.result`` holds the partial :class:`RunResult`. A results file that
cannot be written during the run (a full disk) raises
:class:`cosim.recorder.ResultsWriteError` the same way, its rows in memory in
``error.result``.

An ``interrupt`` flag (``cosim.interrupt.StopFlag``, set by a signal handler)
is read before each communication step: once set, the loop ends and the run
finishes as after a stop condition, with ``stop_reason`` "interrupted" and
``interrupted`` naming the signal.
"""
from __future__ import annotations

import functools
import math
import time as _time
from dataclasses import dataclass, field
from pathlib import Path

from .algorithms import algorithm_for
from .bonds import BondMeter
from .energy import EnergyProbe
from .events import ScenarioManager
from .observers import Progress, Results, StopConditions
from .recorder import ResultsWriteError
from .spec import Location, Scenario
from .step_control import FixedSteps, StepControl
from .instance import SimulationError, TerminationRequested
from .system import System
from .text import g, table

__all__ = ["run", "RunResult", "SimulationError"]


def _scenario_error(message, location):
    from .errors import ScenarioError

    return ScenarioError(message, location)


@dataclass
class RunResult:
    result: object                       # fmpy-style structured numpy array: 'time', 'instance.variable', ...
    stop_reason: str                     # "stop time reached" | "stop condition" | "interrupted" | "terminated" | "error"
    stop_events: list                    # [(condition text, time)]
    bonds: list                          # [BondResult]: energies up/down, residual, max |dP|
    wall_time: float                     # s
    steps: int                           # accepted communication steps
    rejected_steps: int = 0              # rolled back by the step-size control
    stop_time: float = math.nan          # the time the run ended
    csv_path: Path | None = None
    warnings: list = field(default_factory=list)
    error: Exception | None = None       # the failure: SimulationError, or recorder.ResultsWriteError
    order: list = field(default_factory=list)  # step groups, in stepping order
    loop_time: float = math.nan          # s of wall time in the stepping loop (no set-up, no shutdown)
    energy: object = None                # cosim.energy.EnergyAccount (None: no component keeps energy books)
    cycle: object = None                 # cosim.cycle_results.CycleSpec of the scenario's cycle: key, or None
    interrupted: str | None = None       # the signal that stopped the run ("SIGINT", ...), or None
    start_time: float = 0.0              # the scenario's start and stop times
    end_time: float = math.nan
    stop_conditions: list = field(default_factory=list)  # the scenario's stop condition texts
    terminated: str | None = None        # an FMU's request to end the simulation (stop_reason "terminated")
    stop_crossings: dict = field(default_factory=dict)  # condition text -> time it crossed its threshold

    @functools.cached_property
    def cycle_results(self):
        """Fuel, CO2, phases, FTP weighting and SAE J2951 ratings (cosim.cycle_results.CycleResults) of a
        scenario with a ``cycle:`` key, computed from ``result`` on first access; None without one."""
        if self.cycle is None or self.result is None or not len(self.result):
            return None
        from .cycle_results import cycle_results

        return cycle_results(self.result, self.cycle)

    def as_dict(self) -> dict:
        """The run's numbers as JSON-ready data (``ptcosim run`` writes them to ``<stem>.summary.json``, which
        ``ptcosim report`` reads): how it stopped, the power bonds, the energy account, the cycle results."""
        import dataclasses

        from .cycle_results import json_safe

        out = {"stop_reason": self.stop_reason, "stop_time_s": self.stop_time, "start_time_s": self.start_time,
               "end_time_s": self.end_time, "interrupted": self.interrupted, "terminated": self.terminated,
               "stop_conditions": [{"condition": text, "time_s": dict(self.stop_events).get(text),
                                    "crossed_s": self.stop_crossings.get(text)} for text in self.stop_conditions],
               "steps": self.steps, "rejected_steps": self.rejected_steps, "wall_time_s": self.wall_time,
               "bonds": [{"name": b.name, "energy_upstream_J": b.energy_upstream,
                          "energy_downstream_J": b.energy_downstream, "residual_J": b.residual,
                          "max_power_difference_W": b.max_power_difference} for b in self.bonds]}
        if self.energy is not None:
            e = self.energy
            out["energy"] = {**dataclasses.asdict(e), "work_in_J": e.work_in, "stored_change_J": e.stored_change,
                             "losses_J": e.losses, "losses_by_category_J": e.by_category(),
                             "closure_J": e.closure, "relative_closure": e.relative_closure}
        if self.cycle_results is not None:
            out.update(self.cycle_results.as_dict())
        return json_safe(out)

    def summary(self, csv_path: Path | None = None) -> str:
        """What ``ptcosim run`` prints: how the run stopped, the stop conditions, the power bonds, the
        energy account, the wall time and the results file."""
        reason = f"{self.stop_reason} by {self.interrupted}" if self.interrupted else self.stop_reason
        t_end = self.stop_time
        if not math.isfinite(t_end) and self.result is not None and len(self.result):
            t_end = float(self.result["time"][-1])
        counts = f", {self.steps} steps" + (f", {self.rejected_steps} rejected" if self.rejected_steps else "")
        out = [f"stopped: {reason} (t = {g(t_end)} s of {g(self.end_time)} s{counts})"]
        if self.terminated:
            out.append(f"  {self.terminated}")
        if self.stop_conditions:
            fired = dict(self.stop_events)
            out.append(table([(text, f"{g(fired[text])} s" if text in fired else "did not fire",
                               f"{g(self.stop_crossings[text])} s" if text in self.stop_crossings else "")
                              for text in self.stop_conditions],
                             header=("stop condition", "time", "crossed (interpolated)")))
        if self.bonds:
            rows = []
            for b in self.bonds:
                scale = max(abs(b.energy_upstream), abs(b.energy_downstream))
                rel = f"{abs(b.residual) / scale:.2e}" if scale > 0 else "-"
                rows.append((b.name, g(b.energy_upstream), g(b.energy_downstream), g(b.residual, 3), rel))
            out.append(table(rows, header=("power bond", "E_up [J]", "E_down [J]", "residual [J]", "|res|/|E|")))
        if self.energy is not None:
            out.append(self.energy.table())
        if self.wall_time:
            sim = t_end - self.start_time if math.isfinite(t_end) else math.nan
            out.append(f"wall time: {g(self.wall_time, 4)} s"
                       + (f" ({g(sim / self.wall_time, 3)}x real time)" if sim and self.wall_time else ""))
        if csv_path:
            out.append(f"results: {csv_path}")
        return "\n".join(out)


def _recorded(scenario, system) -> list:
    if scenario.output.variables:
        return [tuple(v) for v in scenario.output.variables]
    out = []
    for inst in system:
        ports = [v.name for v in inst.md.modelVariables
                 if v.causality in ("input", "output") and v.type == "Real"
                 and (v.name.endswith(".tau") or v.name.endswith(".w"))]
        out += [(inst.name, n) for n in (ports or inst.real_outputs)]
    return out


def _mean_power_sides(scenario, system) -> set:
    """With ``shadow_inertias``: the bond sides whose compliance publishes its step-mean port power
    ``<port>.P`` (``components.shadow``: a shadowed or a ``mean_power`` port), which the bond meter reads."""
    if not scenario.algorithm.shadow_inertias:
        return set()
    sides = set()
    for bond in scenario.bonds:
        for name, port in (bond.upstream, bond.downstream):
            variables = system[name].variables
            if f"{port}.P" in variables and variables[f"{port}.tau"].causality == "output":
                sides.add((name, port))
    return sides


class _Run:
    """The parts of one run, wired: the system, the modifiers, the algorithm, its steps, the observers."""

    def __init__(self, scenario: Scenario, where):
        alg = scenario.algorithm
        self.t0, self.t_stop = float(scenario.start_time), float(scenario.stop_time)
        self.t, self.n = self.t0, 0
        self.system = System(scenario)
        self.results = self.steps = self.algorithm = self.progress = None
        self.observers = []
        try:
            self.manager = ScenarioManager(self.system, scenario)
            self.algorithm = algorithm_for(self.system, scenario, self.manager)
            self.bonds = BondMeter(self.system, scenario.bonds, _mean_power_sides(scenario, self.system))
            self.energy = EnergyProbe(self.system, scenario)  # reads its variables at the first and last point only
            self.stops = StopConditions(self.system, scenario.stop_conditions)
            self.results = Results(self.system, _recorded(scenario, self.system), scenario.output.interval,
                                   self.t_stop, float(alg.step), self.stops)
        except (KeyError, TypeError, ValueError) as exc:
            self.system.close()
            raise _scenario_error(str(exc).strip("'\""), where) from None
        except BaseException:
            self.system.close()
            raise

    def start(self, scenario, where, csv_path, progress: bool):
        alg = scenario.algorithm
        self.system.start(self.t0, self.t_stop)
        self.algorithm.resolve()
        self.manager.start()
        if alg.adaptive:
            try:
                self.steps = StepControl(self.algorithm, self.system, alg.adaptive, float(alg.step), self.t_stop)
            except ValueError as exc:
                raise _scenario_error(str(exc), where) from None
        else:
            self.steps = FixedSteps(self.algorithm, self.t0, self.t_stop, float(alg.step))
        self.results.open(csv_path, self.algorithm.couplings)
        # stop conditions before the results: the results take a row where a condition fired
        self.observers = [self.bonds, self.energy, self.stops, self.results]
        if progress:
            self.progress = Progress(self.t0, self.t_stop)
            self.observers.append(self.progress)
        self.manager.apply_events(self.t0)
        self.algorithm.initialize(self.t0, float(alg.step))
        for observer in self.observers:
            observer.started(self.t0, self.algorithm.couplings)

    def loop(self, interrupt):
        """Step until the stop time, a stop condition or an interruption (``t``: the time reached,
        ``n``: the steps taken, also when a step fails)."""
        steps, manager, stops = self.steps, self.manager, self.stops
        observers = [o for o in self.observers if o.watches_steps()]
        just_stepped = self.algorithm.just_stepped
        while steps.running(self.t):
            if interrupt is not None and interrupt.signal is not None:
                break
            manager.apply_events(self.t)
            self.t, dt = steps.advance(self.t, min(manager.next_time(), self.results.next_sample()))
            manager.commit(just_stepped)
            self.n += 1
            for observer in observers:
                observer.step_complete(self.t, dt)
            if stops.fired:
                break

    def order(self) -> list:
        return [[c.name for c in group] for group in self.algorithm.groups] if self.algorithm is not None else []

    def close(self):
        if self.progress is not None:
            self.progress.finished(self.t)
        if self.results is not None:
            self.results.close()
        if self.steps is not None:
            self.system.free_states(self.steps.states)
        self.system.close()


def run(scenario: Scenario, csv_path: Path | None = None, progress: bool = False, interrupt=None) -> RunResult:
    """Run ``scenario``; write the results to ``csv_path`` as the run goes (None: no file).

    ``interrupt``: an object whose ``signal`` attribute, read before each communication step, turns
    from None to a name when the run is to stop (``cosim.interrupt.StopFlag``); None: run to the end.
    """
    wall0 = _time.perf_counter()
    where = Location(str(scenario.path)) if scenario.path is not None else None
    if not scenario.algorithm.step > 0:
        raise _scenario_error(f"algorithm: step must be positive, not {scenario.algorithm.step!r}", where)
    t0 = float(scenario.start_time)
    parts = _Run(scenario, where)
    loop_time, terminated = math.nan, None

    def result(stop_reason, stop_events, error=None, interrupted=None, terminated=None):
        steps = parts.steps
        return RunResult(parts.results.result() if parts.results is not None else None, stop_reason, stop_events,
                         list(parts.bonds.results), _time.perf_counter() - wall0, parts.n,
                         steps.rejected if steps is not None else 0, parts.t, csv_path, list(parts.system.warnings),
                         error, parts.order(), loop_time,
                         parts.energy.account(parts.bonds.results) if error is None else None,
                         scenario.cycle if error is None else None,
                         interrupted, t0, float(scenario.stop_time), [c.text for c in scenario.stop_conditions],
                         terminated, dict(parts.stops.crossed))

    try:
        try:
            parts.start(scenario, where, csv_path, progress)
            loop0 = _time.perf_counter()
            try:
                parts.loop(interrupt)
                stop_reason = "stop condition" if parts.stops.fired else "stop time reached"
                interrupted = interrupt.signal if interrupt is not None and not parts.stops.fired \
                    and parts.steps.running(parts.t) else None
                if interrupted:
                    stop_reason = "interrupted"
            except TerminationRequested as exc:  # the FMU asks to end: a normal end at the last point reached
                stop_reason, interrupted = "terminated", None
                terminated = (f"{exc.component} asked to end the simulation at t = {exc.time:.9g} s "
                              f"(fmi2DoStep: Discard with fmi2Terminated): {exc.message}")
            loop_time = _time.perf_counter() - loop0
            for observer in parts.observers:
                if observer is not parts.progress:
                    observer.finished(parts.t)
            parts.results.close()        # the last rows written: a full disk fails here, not after the run
        except (SimulationError, ResultsWriteError) as exc:
            try:
                parts.results.close()
            except ResultsWriteError:   # the FMU's failure is the one to report; the file keeps what it has
                pass
            exc.result = result("error", [], exc)
            raise
    finally:
        parts.close()
    return result(stop_reason, parts.stops.fired, interrupted=interrupted, terminated=terminated)
