"""A loaded, checked scenario: what the loader produces and the master runs.

Parsing knows nothing of FMI stepping and the master knows nothing of YAML:
this module is the one structure between them. Every value is in the unit
the FMU declares (the loader converts), times are in seconds, and every
item keeps the file and line it came from, for error messages.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable


@dataclass(frozen=True)
class Location:
    """Where an item was written: ``file:line``."""

    file: str
    line: int | None = None

    def __str__(self) -> str:
        return f"{self.file}:{self.line}" if self.line else self.file


@dataclass
class ComponentSpec:
    """One FMU instance."""

    name: str
    fmu: Path
    start_values: dict = field(default_factory=dict)  # variable -> value (declared unit)
    step_multiple: int = 1  # multi-rate: steps once every ``step_multiple`` base steps
    location: Location | None = None
    component: str | None = None  # registry name when it is one of ours (the monolithic reference needs it)


@dataclass
class Connection:
    """``target = factor * source + offset``: an output of one instance to an input of another."""

    source: tuple  # (instance, variable): an output
    target: tuple  # (instance, variable): an input
    factor: float = 1.0
    offset: float = 0.0
    location: Location | None = None


@dataclass
class PowerBond:
    """A rotational port-to-port connection: power ``tau*w`` seen on each side.

    ``upstream`` is the port whose flow is "out", ``downstream`` the "in" port;
    each is (instance, port) and the variables are ``<port>.tau``, ``<port>.w``.
    """

    upstream: tuple
    downstream: tuple
    location: Location | None = None

    @property
    def name(self) -> str:
        return f"{'.'.join(self.upstream)} -> {'.'.join(self.downstream)}"


@dataclass
class Signal:
    """An input driven by a function of time (declared unit)."""

    target: tuple
    function: Callable[[float], float]
    description: str = ""
    location: Location | None = None


@dataclass
class Event:
    """A timed change of an input or tunable parameter.

    ``set``: write ``value`` once (a connection or signal may overwrite it
    later); ``override``: hold ``value`` instead of the connection or signal
    until a ``reset``; ``bias``: add ``value`` to whatever drives the input
    until a ``reset``; ``reset``: remove override and bias.
    """

    time: float
    action: str
    target: tuple
    value: float | None = None
    location: Location | None = None


@dataclass
class StopCondition:
    """``instance.variable <op> threshold``; the run stops the first time it holds."""

    text: str
    variable: tuple
    op: str  # one of > >= < <= ==
    threshold: float
    location: Location | None = None


@dataclass
class RefineSpec:
    """Multi-rate refinement: while ``instance.variable <op> threshold`` holds at a communication point where
    every multi-rate instance has ended its step (and ``hold`` seconds after), they step with at most
    ``step_multiple`` base steps."""

    text: str
    variable: tuple
    op: str
    threshold: float
    step_multiple: int = 1
    hold: float = 0.0
    location: Location | None = None


@dataclass
class AlgorithmSpec:
    method: str = "jacobi"  # "jacobi" | "gauss-seidel"
    step: float = 1e-3
    extrapolation: int = 0  # order of input extrapolation: 0, 1 or 2
    adaptive: dict | None = None  # {"tolerance": .., "min_step": .., "max_step": ..}
    loops: str = "jacobi"  # Gauss-Seidel: an algebraic loop across FMUs steps "jacobi" or as a "sweep"
    jacobi_groups: list = field(default_factory=list)  # with "sweep": [[name, ...]] stepped together
    shadow_inertias: bool = False  # shadow-inertia coupling on the ports that offer it (components.shadow)
    refine: RefineSpec | None = None  # multi-rate refinement while a condition holds (cosim.algorithms)


@dataclass
class OutputSpec:
    interval: float | None = None  # None: every base step
    variables: list = field(default_factory=list)  # [(instance, variable)], empty: all port variables
    plot: list = field(default_factory=list)  # [[ "instance.variable", ...], ...] one panel each


@dataclass
class Scenario:
    path: Path
    description: str = ""
    components: dict = field(default_factory=dict)  # name -> ComponentSpec
    connections: list = field(default_factory=list)
    bonds: list = field(default_factory=list)
    #: ``<port>.J``, ``<port>.a`` from an inertia to a compliance, for every port connection whose two
    #: sides offer them; used only with ``algorithm.shadow_inertias`` (the monolithic reference ignores them)
    shadow_connections: list = field(default_factory=list)
    signals: list = field(default_factory=list)
    events: list = field(default_factory=list)
    start_time: float = 0.0
    stop_time: float = 1.0
    stop_conditions: list = field(default_factory=list)
    algorithm: AlgorithmSpec = field(default_factory=AlgorithmSpec)
    output: OutputSpec = field(default_factory=OutputSpec)
    unconnected_inputs: list = field(default_factory=list)  # [(instance, variable)]
    warnings: list = field(default_factory=list)  # ["file:line: text"] things that load but look wrong
    cycle: object = None  # cosim.cycle_results.CycleSpec of the cycle: key (drive-cycle results), or None
