"""One generic pythonfmu slave that turns any declared component into an FMI 2.0 CS FMU.

A component's slave is two lines (written by ``build_fmus.py``)::

    class Inertia(ComponentSlave):
        component = components.benches.Inertia

Everything but the FMI 2.0 exchange calls and the model description is ``ComponentLogic``, which
``fmu_adapter.slave3.ComponentSlave3`` (FMI 3.0, pythonfmu3) shares.

The slave registers the declared variables, integrates the states over each
communication step with fixed sub-steps (inputs held over the step; sub-step at
most ``integrator_step``) of RK4 or, for a component that supplies its stiff
Jacobian, the linearly implicit ROS2 (parameter ``integrator``, default the
component's ``INTEGRATOR``; ``fmu_adapter.integrators``), and never lets an exception
reach pythonfmu's C++ layer (which would turn it into ``fmi2Fatal``): bad
input, bad parameters, a non-finite result or a blown-up state give
``fmi2Discard`` with a log message naming the instance, the component, the
variable, the value and the time, and the instance stays usable (the
step is undone).

At the FMI boundary: a step of size <= 0 (FMI 2.0 requires > 0) or needing more than
``MAX_SUBSTEPS`` sub-steps gives ``fmi2Discard``; a call that FMI forbids (a wrong value
reference or type, a call out of the FMI 2.0 life cycle, a state of another component or a
blob that is not one, ``fmu_adapter.fmu_state``) is logged at ``fmi2Error`` status and puts the
instance in its error state, where every step gives ``fmi2Discard`` until a valid
``fmi2SetFMUstate`` or ``fmi2Reset`` (pythonfmu 0.7.0 lets such a call return no other status
than fmi2OK without turning it into fmi2Fatal: ``_refuse``). FMU states are plain data, never
pickled.
"""
from __future__ import annotations

import ctypes
import functools
import hashlib
import math
import sys
from pathlib import Path
from typing import NamedTuple

from pythonfmu import Boolean, Fmi2Causality, Fmi2Slave, Fmi2Variability, Integer, Real, String
from pythonfmu.default_experiment import DefaultExperiment
from pythonfmu.enums import Fmi2Initial, Fmi2Status

from powertrain_cosim import components
from powertrain_cosim.components import quantities as q
from powertrain_cosim.components.declare import Component, ParameterError

from . import description, fmu_state
from .integrators import NAMES as INTEGRATOR_NAMES
from .integrators import RK4, ROS2, rk4, ros2

_MIN_SUBSTEP = 1e-9     # smallest integrator_step [s]

#: pythonfmu 0.7.0's C++ ``findClass()`` calls ``Py_DECREF`` on the borrowed dict of the
#: slave module once per ``fmi2Instantiate`` (and re-executes the module each time); without
#: a compensating reference the second instance in a process crashes (docs/third_party_tools.md). The
#: compensation is a bare ``Py_IncRef`` per execution of the slave class statement: a
#: reference that nothing holds, so that the dict's count stays at least its holders (after five
#: instances exactly its holders: tests/test_native_exit.py). Extra references held in a list instead
#: leave 3 counts for 8 references: the list's own entries are among the references the
#: decrefs remove.
_incref = ctypes.pythonapi.Py_IncRef
_incref.argtypes = [ctypes.py_object]
_incref.restype = None

def _bundle_digest() -> str:
    """Digest of the ``components`` and ``fmu_adapter`` packages as imported (the copy that runs)."""
    digest = hashlib.sha256()
    for package in (components, sys.modules[__package__]):
        root = Path(package.__file__).parent
        for path in sorted(root.rglob("*")):
            if path.is_file() and "__pycache__" not in path.parts and path.suffix != ".pyc":
                digest.update(path.relative_to(root.parent).as_posix().encode())
                digest.update(path.read_bytes())
    return digest.hexdigest()[:12]


#: Identifies the physics that runs: FMUs in one process share ``sys.modules`` and run
#: whichever copy of the packages was imported first. The model description holds the
#: value of the copy the FMU was built from; the master compares it with what an
#: instance reports at run time.
PHYSICS_VERSION = f"{components.__version__}+{_bundle_digest()}"


class FmiFlavour(NamedTuple):
    """The exporter's variable classes and enums for one FMI version (members named alike in FMI 2.0 and 3.0)."""
    version: str
    real: type
    integer: type
    boolean: type
    string: type
    causality: type
    variability: type
    initial: type
    status: type
    default_experiment: type

    def variable_type(self, kind: str) -> type:
        """The variable class of a declared kind ("real", "integer", "boolean", "string")."""
        return {"real": self.real, "integer": self.integer, "boolean": self.boolean, "string": self.string}[kind]


FMI2 = FmiFlavour("2.0", Real, Integer, Boolean, String, Fmi2Causality, Fmi2Variability, Fmi2Initial,
                  Fmi2Status, DefaultExperiment)


class ComponentLogic:
    """What a component's slave does whatever its FMI version: the variables, the life cycle, the steps,
    the refusals and the FMU state. ``ComponentSlave`` (FMI 2.0, pythonfmu) and
    ``fmu_adapter.slave3.ComponentSlave3`` (FMI 3.0, pythonfmu3) mix it with their exporter's slave base
    class and set ``_fmi`` (the variable classes and enums of their FMI version, ``FmiFlavour``)."""

    #: The FMI version's variable classes, enums and default experiment (``FmiFlavour``), set by a subclass.
    _fmi = None
    #: Named in the model description's ``description`` (what runs the Python slave in the host).
    _exporter = "pythonfmu"
    component = None
    author = "powertrain-cosim"
    license = "MIT"
    #: Most integrator sub-steps one ``fmi2DoStep`` may take, so that no call runs for minutes: a step that
    #: needs more (too long for ``integrator_step`` or the component's stiffness limit) gives
    #: ``fmi2Discard`` and is undone, before its first sub-step when its length alone asks for too many.
    MAX_SUBSTEPS = 100_000

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        cls = self.component
        self.modelName = type(self).__name__
        self.description = _describe(cls, self._exporter)
        exp = cls.DEFAULT_EXPERIMENT
        self.default_experiment = self._fmi.default_experiment(exp["start_time"], exp["stop_time"], exp["step_size"])
        self._params = {p.name: p.default for p in cls.PARAMETERS}
        self._params["integrator_step"] = float(cls.MAX_SUBSTEP)
        self._params["integrator"] = int(cls.INTEGRATOR)
        self._inputs = cls.default_inputs()
        self._input_decl = [(i.name, i.min, i.max) for i in cls.all_inputs()]
        self._states_set = {}
        self._x = [s.start for s in cls.STATES]
        self._time = 0.0
        self._model = None
        self._outputs = None
        self._model_error = None
        self._integrator_error = None
        #: FMI 2.0 life cycle: "instantiated", "initialization", "stepping", "terminated"
        self._phase = "instantiated"
        #: The first refused call (``_refuse``): the instance is in its error state, no step is taken
        self._refused = None
        self._declarations = {}
        self._dependencies = {o.name: o.depends_on for o in cls.all_outputs()}
        # Only components with discrete modes need them saved to undo a failed step.
        self._has_modes = cls.discrete_update is not Component.discrete_update
        self._state_limits = [(s.name, s.limit) for s in cls.STATES]
        self._register()
        # value reference -> name, for the fast paths of get_real (Real outputs) and set_real (inputs)
        fmi = self._fmi
        self._real_output_vr = {vr: v.name for vr, v in self.vars.items()
                                if v.causality == fmi.causality.output and isinstance(v, fmi.real)}
        self._input_vr = {vr: v.name for vr, v in self.vars.items() if v.causality == fmi.causality.input}

    # ----------------------------------------------------------------- variables
    def _register(self):
        cls, fmi = self.component, self._fmi
        Real, Integer, String = fmi.real, fmi.integer, fmi.string
        Causality, Variability, Initial = fmi.causality, fmi.variability, fmi.initial
        for p in cls.PARAMETERS:
            self._add(fmi.variable_type(p.kind), p.name, p.description, Causality.parameter,
                      Variability.tunable if p.tunable else Variability.fixed,
                      self._param_getter(p.name), self._param_setter(p.name))
            if p.kind == "real":
                self._declarations[p.name] = (p.quantity, p.min, p.max)
        self._add(Real, "integrator_step", "Largest integrator sub-step inside a communication step",
                  Causality.parameter, Variability.fixed,
                  self._param_getter("integrator_step"), self._adapter_param_setter("integrator_step"))
        self._declarations["integrator_step"] = (q.TIME, _MIN_SUBSTEP, math.inf)
        methods = ", ".join(f"{k} {name}" for k, name in INTEGRATOR_NAMES.items())
        self._add(Integer, "integrator", f"Integrator of the states: {methods}",
                  Causality.parameter, Variability.fixed,
                  self._param_getter("integrator"), self._adapter_param_setter("integrator"))
        for i in cls.all_inputs():
            self._add(Real, i.name, i.description, Causality.input, Variability.continuous,
                      self._input_getter(i.name), self._input_setter(i.name))
            self._declarations[i.name] = (i.quantity, i.min, i.max)
        for o in cls.all_outputs():
            variability = Variability.discrete if o.kind != "real" else Variability.continuous
            self._add(fmi.variable_type(o.kind), o.name, o.description, Causality.output, variability,
                      self._output_getter(o.name), None)
            self._declarations[o.name] = (o.quantity if o.kind == "real" else None, -math.inf, math.inf)
        for k, s in enumerate(cls.STATES):
            self._add(Real, s.name, f"State: {s.description}", Causality.local, Variability.continuous,
                      self._state_getter(k), self._state_setter(k), initial=Initial.exact)
            self._declarations[s.name] = (s.quantity, -math.inf, math.inf)
        self._add(String, "physics_version", "Version of the bundled physics package",
                  Causality.local, Variability.constant, lambda: PHYSICS_VERSION, None,
                  initial=Initial.exact)

    def _add(self, vtype, name, doc, causality, variability, getter, setter, initial=None):
        self.register_variable(vtype(name, causality=causality, variability=variability, description=doc,
                                     initial=initial, getter=getter, setter=setter))

    def _param_getter(self, name):
        return lambda: self._params[name]

    def _param_setter(self, name):
        declared = next(p for p in self.component.PARAMETERS if p.name == name)

        def set_param(value):
            self._params[name] = value
            if self._model is not None:
                self._retune(name, value)
            else:           # its range now; what a range cannot express when the model is built
                try:
                    self.component.check_parameter(declared, value)
                except ParameterError as exc:
                    self._fail(str(exc))
            self._outputs = None
        return set_param

    def _adapter_param_setter(self, name):
        """``integrator`` and ``integrator_step``: the adapter's own parameters (no model rebuild)."""
        def set_param(value):
            self._params[name] = value
            self._integrator_error = self._integrator_problem()
            if self._integrator_error:
                self._fail(self._integrator_error)
        return set_param

    def _integrator_problem(self):
        method, cls, h_max = self._params["integrator"], self.component, self._params["integrator_step"]
        if not (isinstance(h_max, (int, float)) and math.isfinite(h_max) and h_max >= _MIN_SUBSTEP):
            return f"parameter 'integrator_step' = {h_max!r}: must be a finite time >= {_MIN_SUBSTEP:g} s"
        if method == RK4 or (method == ROS2 and cls.f_with_jacobian is not None):
            return None
        offers = "0 (RK4) and 1 (ROS2)" if cls.f_with_jacobian is not None else \
            "only 0 (RK4): it supplies no stiff Jacobian (f_with_jacobian)"
        return f"parameter 'integrator' = {method!r}: {cls.__name__} offers {offers}"

    def _input_getter(self, name):
        return lambda: self._inputs[name]

    def _input_setter(self, name):
        def set_input(value):
            self._inputs[name] = value
            self._outputs = None
        return set_input

    def _output_getter(self, name):
        def get_output():
            outputs = self._current_outputs()
            return outputs.get(name, math.nan) if outputs is not None else math.nan
        return get_output

    def _state_getter(self, k):
        return lambda: self._x[k]

    def _state_setter(self, k):
        def set_state(value):
            self._x[k] = value
            self._states_set[k] = value
            self._outputs = None
        return set_state

    # ----------------------------------------------------------------- exchange (the master's hot path)
    def _get_floats(self, call, vrs, get):
        """The exporter's float ``get`` (``get``) with the outputs computed once per call (not once per
        variable) when only float outputs are asked for."""
        names = self._real_output_vr
        try:
            wanted = [names[vr] for vr in vrs]
        except KeyError:                                  # not only float outputs: the exporter's own path
            return self._checked_get(call, vrs, self._fmi.real, math.nan, get)
        outputs = self._current_outputs()
        if outputs is None:
            return [math.nan] * len(vrs)
        return [float(outputs.get(name, math.nan)) for name in wanted]

    def _set_floats(self, call, vrs, values, set_):
        """The exporter's float ``set`` (``set_``), inputs written straight into the input dict."""
        names = self._input_vr
        try:
            targets = [names[vr] for vr in vrs]
        except KeyError:                                  # not only inputs: the exporter's own path
            return self._checked_set(call, vrs, values, self._fmi.real, set_)
        if self._phase == "terminated":
            return self._refuse(f"{call} after {self._c('Terminate')}")
        inputs = self._inputs
        for name, value in zip(targets, values):
            inputs[name] = value
        self._outputs = None

    def _checked_get(self, call, vrs, vtype, fill, get):
        """pythonfmu's ``get``, after checking every value reference; a refused call gives ``fill`` values."""
        problem = self._variables_problem(call, vrs, vtype, setting=False)
        if problem is None:
            try:
                return get(vrs)
            except Exception as exc:
                problem = f"{call}: {type(exc).__name__}: {exc}"
        self._refuse(problem)
        return [fill] * len(vrs)

    def _checked_set(self, call, vrs, values, vtype, set_):
        """pythonfmu's ``set``, after checking every value reference (a refused call sets none of them)."""
        problem = self._variables_problem(call, vrs, vtype, setting=True)
        if problem is None:
            try:
                return set_(vrs, values)
            except Exception as exc:
                problem = f"{call}: {type(exc).__name__}: {exc}"
        self._refuse(problem)

    def _variables_problem(self, call, vrs, vtype, setting):
        if setting and self._phase == "terminated":
            return f"{call} after {self._c('Terminate')}"
        for vr in vrs:
            var = self.vars.get(vr)
            if var is None:
                return f"{call}: no variable has value reference {vr}"
            if not isinstance(var, vtype):
                return f"{call}: '{var.name}' (value reference {vr}) is of type {type(var).__name__}, not {vtype.__name__}"
            if setting and var.setter is None:
                return f"{call}: '{var.name}' ({var.causality.name}, {var.variability.name}) cannot be set"
        return None

    # ----------------------------------------------------------------- life cycle
    def enter_initialization_mode(self):
        if self._phase != "instantiated":
            return self._refuse(f"{self._c('EnterInitializationMode')} in the {self._phase} state")
        self._phase = "initialization"

    def exit_initialization_mode(self):
        if self._phase != "initialization":
            return self._refuse(f"{self._c('ExitInitializationMode')} in the {self._phase} state "
                                f"({self._c('EnterInitializationMode')} first)")
        self._phase = "stepping"
        self._build_model()

    def terminate(self):
        if self._phase == "terminated":
            return self._refuse(f"{self._c('Terminate')} called twice")
        self._phase = "terminated"

    def setup_experiment(self, start_time, stop_time=None, tolerance=None):
        self._time = float(start_time)

    def do_step(self, current_time, step_size):
        try:
            return self._step(float(current_time), float(step_size))
        except Exception as exc:  # physics code must never take the instance down (fmi2Fatal)
            self._fail(f"{type(exc).__name__}: {exc} in step at t={current_time:g} s")
            return False

    def _step(self, t, h):
        refusal = self._step_refusal(t, h)
        if refusal:
            self._fail(refusal)
            return False
        if self._model is None and not self._build_model():
            return False
        if self._model_error or self._integrator_error:
            self._fail(self._model_error or self._integrator_error)
            return False
        bad = self._bad_input()
        if bad:
            self._fail(bad + f" at t={t:g} s")
            return False
        model, u = self._model, self._inputs
        saved = (list(self._x), model.snapshot_modes() if self._has_modes else None)
        x = model.begin_step(t, h, self._x, u)
        try:
            x = integrate_step(model, t, h, x, u, self._params["integrator_step"], self._params["integrator"],
                               self.MAX_SUBSTEPS)
            problem = self._bad_state(x)
        except SubstepLimit as exc:
            problem = str(exc)
        if problem is None:
            self._x, self._time, self._outputs = x, t + h, None
            problem = self._bad_output()
            if problem is None:
                return True
        self._x, self._time, self._outputs = saved[0], t, None
        if saved[1] is not None:
            model.__dict__.update(saved[1])
        self._fail(problem + f" in the step from t={t:g} s to {t + h:g} s (step undone)")
        return False

    def _step_refusal(self, t, h):
        """Why ``fmi2DoStep(t, h)`` cannot be taken at all, or None."""
        if self._phase != "stepping":
            when = (f"before {self._c('ExitInitializationMode')}" if self._phase != "terminated"
                    else f"after {self._c('Terminate')}")
            return f"{self._c('DoStep')} {when}"
        if self._refused:
            return (f"{self._c('DoStep')} refused: the instance is in its error state since \"{self._refused}\" "
                    f"({self._c('SetFMUstate')} of a valid state or {self._c('Reset')} leaves it)")
        if not (math.isfinite(h) and h > 0.0):
            return (f"{self._c('DoStep')}: communicationStepSize = {h!r}; FMI {self._fmi.version} requires a finite "
                    "step size > 0")
        if not math.isfinite(t):
            return f"{self._c('DoStep')}: currentCommunicationPoint = {t!r} is not a finite time"
        return None

    def _build_model(self) -> bool:
        cls = self.component
        params = {p.name: self._params[p.name] for p in cls.PARAMETERS}
        try:
            self._model = cls(**params)
        except (ParameterError, ValueError, TypeError) as exc:
            self._model_error = str(exc)
            self._fail(self._model_error)
            return False
        self._model_error = None
        x = self._model.initial_state()
        for k, value in self._states_set.items():
            x[k] = value
        self._x = [float(v) for v in x]
        self._outputs = None
        return True

    def _retune(self, name, value):
        try:
            setattr(self._model, name, self._model.check_parameter(
                next(p for p in self.component.PARAMETERS if p.name == name), value))
            self._model.setup()
            self._model_error = None
        except (ParameterError, ValueError, StopIteration) as exc:
            self._model_error = str(exc)
            self._fail(self._model_error)

    def _current_outputs(self):
        if self._outputs is None:
            if self._model is None and not self._build_model():
                return None
            try:
                self._outputs = self._model.g(self._time, self._x, self._inputs)
            except Exception as exc:
                self._fail(f"{type(exc).__name__}: {exc} computing outputs at t={self._time:g} s")
                return None
        return self._outputs

    # ----------------------------------------------------------------- checks
    def _bad_input(self):
        u = self._inputs
        for name, lo, hi in self._input_decl:
            value = u[name]
            if not math.isfinite(value):
                return f"input '{name}' = {value!r} is not a finite number"
            if not lo <= value <= hi:
                return f"input '{name}' = {value:g} is outside its declared range [{lo:g}, {hi:g}]"
        return None

    def _bad_state(self, x):
        for (name, limit), value in zip(self._state_limits, x):
            if not -limit <= value <= limit:      # also False for NaN
                if not math.isfinite(value):
                    return f"state '{name}' became {value!r}"
                return f"state '{name}' = {value:g} blew up (|x| > {limit:g})"
        return None

    def _bad_output(self):
        outputs = self._current_outputs()
        if outputs is None:
            return "outputs could not be computed"
        try:
            total = sum(outputs.values())   # NaN or inf anywhere makes it non-finite (so may an overflow: the
        except TypeError:                   # loop below then finds no culprit)
            total = math.nan
        if math.isfinite(total):
            return None
        for name, value in outputs.items():
            if isinstance(value, float) and not math.isfinite(value):
                return f"output '{name}' became {value!r}"
        return None

    def _c(self, name: str) -> str:
        """The FMI function ``name`` (FMI 2.0 spelling, e.g. ``"SetFMUstate"``) as this FMI version names it."""
        if self._fmi.version.startswith("2"):
            return f"fmi2{name}"
        return f"fmi{self._fmi.version[0]}{name.replace('FMUstate', 'FMUState')}"

    def _fail(self, message: str):
        self.log(f"{self.instance_name} ({self.modelName}): {message}", self._fmi.status.error)

    def _refuse(self, message: str):
        """A call that FMI forbids or that cannot be honoured: logged at fmi2Error, and the instance enters
        its error state (no step until a valid fmi2SetFMUstate or fmi2Reset). pythonfmu 0.7.0 lets a
        Python method choose no status but fmi2OK (fmi2Discard for a step) or, by raising, fmi2Fatal
        with the instance freed while its C++ wrapper still points to it: so nothing is raised."""
        self._fail(message)
        if self._refused is None:
            self._refused = message

    # ----------------------------------------------------------------- FMU state
    def _get_fmu_state(self):
        """The state as plain data (``fmu_adapter.fmu_state``): fresh copies, the model's plain attributes."""
        model, copy, no = self._model, fmu_state.plain_copy, fmu_state.NOT_PLAIN
        attributes = None if model is None else {
            k: c for k, c in ((k, copy(v)) for k, v in model.__dict__.items()) if c is not no}
        adapter = {"x": list(self._x), "time": self._time, "inputs": dict(self._inputs),
                   "params": dict(self._params), "model_error": self._model_error,
                   "states_set": dict(self._states_set)}
        return fmu_state.make(self.component, adapter, attributes)

    def _set_fmu_state(self, state):
        """Restore a state of this component, or refuse it (the instance is left unchanged)."""
        try:
            if isinstance(state, fmu_state.StateRefused):        # a blob that did not deserialise
                raise state
            fmu_state.check_identity(state, self.component)     # the layout: ours, or checked by from_bytes
            self._restore(state)
        except Exception as exc:
            reason = str(exc) if isinstance(exc, fmu_state.StateRefused) else f"{type(exc).__name__}: {exc}"
            self._refuse(f"{self._c('SetFMUstate')}: state refused: {reason}")

    def _restore(self, state):
        cls, adapter, attributes = self.component, state["adapter"], state["model"]
        params = dict(adapter["params"])
        model = None
        if attributes is not None:
            model = self._model
            if model is None or params != self._params:
                model = cls(**{p.name: params[p.name] for p in cls.PARAMETERS})
            current = model.__dict__               # attributes: ours, or checked by from_bytes (check_model)
            made_since = [k for k, v in current.items()
                          if k not in attributes and fmu_state.plain_copy(v) is not fmu_state.NOT_PLAIN]
            for name in made_since:
                del current[name]
            current.update(attributes)
            for name, value in attributes.items():  # the state keeps its own containers
                if isinstance(value, (list, tuple, dict)):
                    current[name] = fmu_state.plain_copy(value)
        self._x = [float(v) for v in adapter["x"]]
        self._time = float(adapter["time"])
        self._inputs = {k: float(v) for k, v in adapter["inputs"].items()}
        self._params, self._model = params, model
        self._model_error, self._refused = adapter["model_error"], None
        self._states_set = {k: float(v) for k, v in adapter["states_set"].items()}
        self._integrator_error = self._integrator_problem()
        self._outputs = None

    @staticmethod
    def _fmu_state_to_bytes(state) -> bytes:
        if isinstance(state, fmu_state.StateRefused):        # serialising a refused blob gives an empty one
            return b""
        return fmu_state.to_bytes(state)

    @classmethod
    def _fmu_state_from_bytes(cls, data: bytes):
        """The state in ``data``, or the StateRefused saying why not (``_set_fmu_state`` logs it): the C++
        layer calls this on the class, where there is no instance to log to."""
        try:
            return fmu_state.from_bytes(data, cls.component)
        except fmu_state.StateRefused as exc:
            return exc
        except Exception as exc:
            return fmu_state.StateRefused(f"{type(exc).__name__}: {exc}")


class ComponentSlave(ComponentLogic, Fmi2Slave):
    """pythonfmu slave (FMI 2.0) for the physics class in the ``component`` class attribute."""

    _fmi = FMI2

    def __init_subclass__(cls, **kwargs):
        super().__init_subclass__(**kwargs)
        # The slave module being executed is in sys.modules: keep its namespace alive.
        module = sys.modules.get(cls.__module__)
        if module is not None:
            _incref(module.__dict__)

    # ----------------------------------------------------------------- exchange (pythonfmu's FMI 2.0 calls)
    def get_real(self, vrs):
        """pythonfmu's ``get_real`` with the outputs computed once per call (not once per variable)."""
        return self._get_floats("fmi2GetReal", vrs, super().get_real)

    def set_real(self, vrs, values):
        """pythonfmu's ``set_real``, inputs written straight into the input dict."""
        return self._set_floats("fmi2SetReal", vrs, values, super().set_real)

    def get_integer(self, vrs):
        return self._checked_get("fmi2GetInteger", vrs, Integer, 0, super().get_integer)

    def get_boolean(self, vrs):
        return self._checked_get("fmi2GetBoolean", vrs, Boolean, False, super().get_boolean)

    def get_string(self, vrs):
        return self._checked_get("fmi2GetString", vrs, String, "", super().get_string)

    def set_integer(self, vrs, values):
        self._checked_set("fmi2SetInteger", vrs, values, Integer, super().set_integer)

    def set_boolean(self, vrs, values):
        self._checked_set("fmi2SetBoolean", vrs, values, Boolean, super().set_boolean)

    def set_string(self, vrs, values):
        self._checked_set("fmi2SetString", vrs, values, String, super().set_string)

    # ----------------------------------------------------------------- description
    def to_xml(self, model_options=dict()):
        options = dict(model_options)
        options.update(needsExecutionTool=False, canGetAndSetFMUstate=True, canSerializeFMUstate=True,
                       canHandleVariableCommunicationStepSize=True)
        root = super().to_xml(options)
        return description.complete(root, self._declarations, self._dependencies)


#: The methods pythonfmu 0.7.0's C++ layer calls on an instance. When one of them raises, that layer
#: releases its references to the instance, to its class and to its log queue (and returns fmi2Fatal),
#: then releases them again when the host frees the instance: one count each too few, so the instance and
#: its queue would be freed while still referenced (a crash in the garbage collection at exit, measured
#: with valgrind). An exception leaving one of these methods therefore first adds that one count
#: (called from Python instead, such an instance is never freed: memory, nothing worse).
_ENTRY_POINTS = ("setup_experiment", "enter_initialization_mode", "exit_initialization_mode", "do_step",
                 "terminate", "get_real", "set_real", "get_integer", "set_integer", "get_boolean",
                 "set_boolean", "get_string", "set_string", "_get_fmu_state", "_set_fmu_state")


def _compensate(slave):
    for held in (slave, type(slave), slave.log_queue):
        _incref(held)


def _fatal_compensated(method):
    """``method`` adding the count above when it raises. The exchange methods (one or two arguments) get
    a wrapper of their own arity: a ``*args`` wrapper costs 0.8 us a call, one of fixed arity 0.1 us."""
    arity = method.__code__.co_argcount - 1
    if arity == 1:
        def entry_point(self, a):
            try:
                return method(self, a)
            except BaseException:
                _compensate(self)
                raise
    elif arity == 2:
        def entry_point(self, a, b):
            try:
                return method(self, a, b)
            except BaseException:
                _compensate(self)
                raise
    else:
        def entry_point(self, *args):
            try:
                return method(self, *args)
            except BaseException:
                _compensate(self)
                raise
    return functools.wraps(method)(entry_point)


for _name in _ENTRY_POINTS:
    setattr(ComponentSlave, _name, _fatal_compensated(getattr(ComponentSlave, _name)))


class SubstepLimit(ValueError):
    """A communication step that needs more integrator sub-steps than allowed (``integrate_step``)."""


def integrate_step(model, t, h, x, u, h_max, method=None, max_substeps=None):
    """One communication step of ``model`` with the inputs ``u`` held: ``discrete_update`` then one
    integrator sub-step, repeated (``fmu_adapter.integrators``; ``method`` None: the component's
    ``INTEGRATOR``, as the FMU does by default). Each sub-step is at most ``h_max``;
    with RK4 also at most ``model.substep_limit(t, x, u)`` where the component defines one (its
    stiffest mode; re-evaluated after each ``discrete_update``, so a mode that becomes stiff
    mid-step gets short sub-steps from there on). ROS2 (``method`` 1) needs no such limit: it
    damps the stiff modes that ``model.f_with_jacobian`` supplies; a sub-step over which a
    non-smooth law of the component switches branch is taken with RK4 sub-steps instead. Equal
    sub-steps while the limit does not change. ``max_substeps``: raise SubstepLimit, before taking it,
    at the first sub-step that the step would need beyond that many (a ROS2 sub-step taken with RK4
    has a bound of its own)."""
    if method is None:
        method = model.INTEGRATOR
    t_end = t + h
    tk = t
    limit = model.substep_limit if method == RK4 else None
    taken = 0
    while True:
        x = model.discrete_update(tk, x, u)
        rest = t_end - tk
        step = h_max if limit is None else min(h_max, limit(tk, x, u))
        n = max(1, math.ceil(rest / step - 1e-9))
        if max_substeps is not None and taken + n > max_substeps:
            raise SubstepLimit(f"{taken + n:.4g} integrator sub-steps of at most {step:.3g} s are more than the "
                               f"{max_substeps} one fmi2DoStep may take (ComponentSlave.MAX_SUBSTEPS; shorter "
                               "communication steps avoid it)")
        taken += 1
        dt = rest / n
        if method == RK4:
            x = rk4(model.f, tk, x, u, dt)
        else:
            x_new = ros2(model.f_with_jacobian, tk, x, u, dt)
            x = x_new if x_new is not None else integrate_step(model, tk, dt, x, u, h_max, RK4, max_substeps)
        if n == 1:
            return x
        tk += dt


def _describe(cls, exporter: str = "pythonfmu") -> str:
    doc = (cls.__doc__ or cls.__name__).strip().split("\n\n")[0]
    summary = " ".join(doc.split())
    return (f"{summary} Runs inside the host's Python 3 interpreter ({exporter}): "
            f"the host needs a Python with numpy and scipy; everything else is bundled.")
