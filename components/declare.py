"""Declaring a component once: parameters, states, inputs, outputs and ports.

A component is a plain Python class (no FMI, no files) in the spirit of
``scipy.integrate``:

* ``f(t, x, u) -> list[float]``: the state derivatives,
* ``g(t, x, u) -> dict[str, float]``: the outputs,

where ``x`` is a list of floats in the order of ``STATES`` and ``u`` a dict
of input values by variable name (port variables included, e.g.
``u["crankshaft.tau"]``). Parameters are attributes of the instance, checked
against their declared range when it is built.

Ports group variables like a Modelica flange. A rotational port ``p`` is the
pair ``p.tau`` [N.m] and ``p.w`` [rad/s]. Sign convention (one for the whole
project, so that a master connects output to input without a sign flip):
``tau * w`` is the power that flows through the connection from its
``"out"`` side (upstream, towards the wheels: an engine crankshaft, a
converter turbine) into its ``"in"`` side (a converter pump, a gearbox input).
For an ``out`` port ``tau`` is the load torque on the component; for an
``in`` port it is the driving torque on it.

Causality (docs/models/README.md, conventions): an inertia outputs ``w`` and takes ``tau``; a
compliance or an algebraic coupling takes ``w`` and outputs ``tau``.
"""
from __future__ import annotations

import copy
import math
from dataclasses import dataclass
from typing import ClassVar

from . import quantities as q

INF = math.inf


class ParameterError(ValueError):
    """A parameter value outside its declared range or otherwise unusable."""

    def __init__(self, component: str, name: str, value, reason: str):
        self.component, self.name, self.value, self.reason = component, name, value, reason
        super().__init__(f"{component}: parameter '{name}' = {value!r}: {reason}")


@dataclass(frozen=True)
class Parameter:
    """A parameter: a Real with a quantity, or an Integer, Boolean or String (``quantity=None``).

    ``tunable`` parameters may change during a run (an event sets them);
    the others are fixed after initialisation.
    """

    name: str
    default: float | int | bool | str
    description: str
    quantity: q.Quantity | None = q.DIMENSIONLESS
    min: float = -INF
    max: float = INF
    tunable: bool = False

    @property
    def kind(self) -> str:
        return _kind_of(self.default)


@dataclass(frozen=True)
class Input:
    """A continuous input. ``min``/``max`` bound what the component accepts."""

    name: str
    quantity: q.Quantity
    description: str
    start: float = 0.0
    min: float = -INF
    max: float = INF


@dataclass(frozen=True)
class Output:
    """A continuous output; ``depends_on`` names the inputs with direct feedthrough."""

    name: str
    quantity: q.Quantity
    description: str
    depends_on: tuple = ()
    kind: str = "real"


@dataclass(frozen=True)
class State:
    """A continuous state. ``limit`` is the magnitude beyond which it has blown up."""

    name: str
    quantity: q.Quantity
    description: str
    start: float = 0.0
    limit: float = 1e12


def state_indices(states, *names) -> tuple:
    """The positions of the states ``names`` in ``states`` (a component's ``STATES``): state vectors are
    indexed by these, never by hand-typed numbers."""
    order = [s.name for s in states]
    return tuple(order.index(n) for n in names)


@dataclass(frozen=True)
class RotationalPort:
    """A rotational flange ``<name>.tau`` / ``<name>.w``.

    ``flow``: ``"out"`` when ``tau*w > 0`` means power leaving the component,
    ``"in"`` when it means power entering it. ``outputs``: ``"w"`` for an
    inertia (takes the torque), ``"tau"`` for a compliance or algebraic
    coupling (takes the speed). ``depends_on``: inputs that the port's output
    depends on directly (feedthrough).
    """

    name: str
    flow: str
    outputs: str
    description: str = ""
    depends_on: tuple = ()
    #: Shadow-inertia coupling (``components.shadow``): an inertia port (outputs ``w``) publishes
    #: ``<name>.J`` and ``<name>.a``; a compliance port (outputs ``tau``) takes them and publishes the
    #: step means ``<name>.tau`` and ``<name>.P``.
    shadow: bool = False
    #: Inputs that the inertia side's ``<name>.a`` depends on directly (the torques at its other ports).
    shadow_depends_on: tuple = ()
    #: A compliance port without a shadow that still publishes its step-mean power ``<name>.P`` (the
    #: differential's half shafts: the power bonds of a shadow-coupled drive line read it).
    mean_power: bool = False
    w_min: float = -INF
    w_max: float = INF
    tau_min: float = -INF
    tau_max: float = INF

    def __post_init__(self):
        if self.flow not in ("in", "out"):
            raise ValueError(f"port {self.name}: flow must be 'in' or 'out', not {self.flow!r}")
        if self.outputs not in ("w", "tau"):
            raise ValueError(f"port {self.name}: outputs must be 'w' or 'tau', not {self.outputs!r}")

    @property
    def tau(self) -> str:
        return f"{self.name}.tau"

    @property
    def w(self) -> str:
        return f"{self.name}.w"

    def expand(self):
        """The port's input and output variables."""
        sense = "leaving" if self.flow == "out" else "entering"
        what = f" ({self.description})" if self.description else ""
        tau_doc = f"Torque at port {self.name}{what}; tau*w = power {sense} the component"
        w_doc = f"Angular velocity at port {self.name}{what}"
        if self.outputs == "w":
            return (Input(self.tau, q.TORQUE, tau_doc, 0.0, self.tau_min, self.tau_max),
                    Output(self.w, q.ANGULAR_VELOCITY, w_doc, self.depends_on))
        return (Input(self.w, q.ANGULAR_VELOCITY, w_doc, 0.0, self.w_min, self.w_max),
                Output(self.tau, q.TORQUE, tau_doc, self.depends_on))

    def shadow_variables(self):
        """(inputs, outputs) of the shadow-inertia coupling (``components.shadow``); empty without ``shadow``
        (or ``mean_power``)."""
        n = self.name
        power = Output(f"{n}.P", q.POWER, "Power through the port, tau*w: the mean over the last step (along "
                       "the shadow speed with a shadow, at the held speed without); before the first step the "
                       "instantaneous value", self.depends_on)
        if self.mean_power and self.outputs == "tau" and not self.shadow:
            return (), (power,)
        if not self.shadow:
            return (), ()
        if self.outputs == "w":
            return (), (
                Output(f"{n}.J", q.INERTIA, f"Inertia that {n}.w belongs to, seen at the port (shadow-inertia "
                       "coupling: d(w)/dt = a + tau/J for an 'in' port, a - tau/J for an 'out' port)"),
                Output(f"{n}.a", q.ANGULAR_ACCELERATION, f"Free acceleration of {n}.w: its rate with zero "
                       "torque at the port (shadow-inertia coupling)", self.shadow_depends_on))
        return (
            (Input(f"{n}.J", q.INERTIA, f"Inertia of the body whose speed {n}.w is (from its {n}.J; 0: no "
                   "shadow, the speed is held over the step)", 0.0, 0.0, INF),
             Input(f"{n}.a", q.ANGULAR_ACCELERATION, f"Free acceleration of that body (from its {n}.a)", 0.0)),
            (power,))


def _kind_of(value) -> str:
    if isinstance(value, bool):
        return "boolean"
    if isinstance(value, int):
        return "integer"
    if isinstance(value, str):
        return "string"
    return "real"


class Component:
    """Base class of every physics component.

    Subclasses declare ``PARAMETERS``, ``STATES``, ``INPUTS``, ``OUTPUTS`` and
    ``PORTS`` as tuples, and implement ``f`` and ``g``. ``setup`` computes
    derived constants and checks parameters that a range cannot express;
    ``discrete_update`` changes discrete modes (a gear, a clutch state) at the
    start of each integration sub-step.
    """

    PARAMETERS: ClassVar[tuple] = ()
    STATES: ClassVar[tuple] = ()
    INPUTS: ClassVar[tuple] = ()
    OUTPUTS: ClassVar[tuple] = ()
    PORTS: ClassVar[tuple] = ()
    #: Suggested communication step and stop time for a standalone run.
    DEFAULT_EXPERIMENT: ClassVar[dict] = {"start_time": 0.0, "stop_time": 1.0, "step_size": 1e-3}
    #: The integrator the FMU uses by default (``fmu_adapter.integrators``: 0 RK4, 1 ROS2, which needs
    #: ``f_with_jacobian``).
    INTEGRATOR: ClassVar[int] = 0
    #: The longest integrator sub-step [s] (the FMU's ``integrator_step`` default).
    MAX_SUBSTEP: ClassVar[float] = 1e-3
    #: ``substep_limit(t, x, u) -> float``: the longest RK4 sub-step at this state (the stiffest mode),
    #: re-evaluated after each ``discrete_update``; None: ``MAX_SUBSTEP`` alone bounds it.
    substep_limit = None
    #: ``f_with_jacobian(t, x, u, jacobian=True) -> (f, StiffJacobian)``: the derivatives and the stiff
    #: part of their Jacobian, for ROS2; None: the component offers RK4 only.
    f_with_jacobian = None

    def __init__(self, **values):
        known = {p.name: p for p in self.PARAMETERS}
        unknown = sorted(set(values) - set(known))
        if unknown:
            raise ParameterError(type(self).__name__, unknown[0], values[unknown[0]],
                                 f"unknown parameter; known: {', '.join(sorted(known))}")
        for p in self.PARAMETERS:
            setattr(self, p.name, self.check_parameter(p, values.get(p.name, p.default)))
        self.setup()

    # ----------------------------------------------------------------- declaration
    @classmethod
    def all_inputs(cls) -> tuple:
        """Declared inputs, port inputs first."""
        return (tuple(port.expand()[0] for port in cls.PORTS)
                + tuple(v for port in cls.PORTS for v in port.shadow_variables()[0]) + tuple(cls.INPUTS))

    @classmethod
    def all_outputs(cls) -> tuple:
        """Declared outputs, port outputs first."""
        return (tuple(port.expand()[1] for port in cls.PORTS)
                + tuple(v for port in cls.PORTS for v in port.shadow_variables()[1]) + tuple(cls.OUTPUTS))

    @classmethod
    def default_inputs(cls) -> dict:
        return {i.name: i.start for i in cls.all_inputs()}

    @classmethod
    def check_parameter(cls, p: Parameter, value):
        """Coerce ``value`` to the parameter's kind and check its range (no instance needed: the FMU
        adapter checks a value when it is set, before the model is built)."""
        name = cls.__name__
        kind = p.kind
        try:
            if kind == "real":
                value = float(value)
            elif kind == "integer":
                if isinstance(value, float) and not value.is_integer():
                    raise ValueError("not an integer")
                value = int(value)
            elif kind == "boolean":
                value = bool(value)
            else:
                value = str(value)
        except (TypeError, ValueError):
            raise ParameterError(name, p.name, value, f"expected a {kind}") from None
        if kind in ("real", "integer"):
            if math.isnan(value) or math.isinf(value):
                raise ParameterError(name, p.name, value, "not a finite number")
            if not p.min <= value <= p.max:
                unit = f" {p.quantity.unit}" if p.quantity and p.quantity.unit != "1" else ""
                raise ParameterError(name, p.name, value, f"outside its range [{p.min}, {p.max}]{unit}")
        return value

    # ----------------------------------------------------------------- behaviour
    def setup(self) -> None:
        """Derive constants from the parameters; raise ParameterError on bad combinations."""

    def initial_state(self) -> list:
        """Initial state vector (declared starts unless overridden)."""
        return [s.start for s in self.STATES]

    def f(self, t: float, x: list, u: dict) -> list:
        """State derivatives dx/dt."""
        return []

    def g(self, t: float, x: list, u: dict) -> dict:
        """Output values by name."""
        raise NotImplementedError

    #: Names of the attributes ``discrete_update`` changes (None: all of them may change). Discrete modes
    #: only: the monolithic reference (``cosim.monolithic``) takes every change of one for a discrete event,
    #: located by bisection, so a value that varies continuously (one sampled from the state) would make it
    #: restart its solver at every step; compute such a value in ``g`` instead.
    MODES: ClassVar[tuple | None] = None

    def snapshot_modes(self) -> dict:
        """The mode attributes, enough to undo ``discrete_update`` with ``__dict__.update``.

        Modes are rebound, not mutated in place, so only containers need copies of their own.
        """
        d = self.__dict__
        keys = d.keys() if self.MODES is None else self.MODES
        return {k: copy.deepcopy(d[k]) if isinstance(d[k], (list, dict, set)) else d[k] for k in keys}

    def begin_step(self, t: float, h: float, x: list, u: dict) -> list:
        """Called once at the start of each communication step of length ``h`` (before any
        ``discrete_update``); may reset states (``components.shadow``). Returns x."""
        return x

    def discrete_update(self, t: float, x: list, u: dict) -> list:
        """Update discrete modes at the start of a sub-step; may reset states. Returns x.

        Modes are instance attributes holding plain values (numbers, strings,
        tuples, or lists/dicts of them): rebind them, do not mutate other
        objects in place, so that the adapter can undo a failed step cheaply.
        """
        return x
