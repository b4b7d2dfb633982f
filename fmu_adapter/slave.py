"""One generic pythonfmu slave that turns any declared component into an FMI 2.0 CS FMU.

A component's slave is two lines (written by ``build_fmus.py``)::

    class Inertia(ComponentSlave):
        component = components.benches.Inertia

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
"""
from __future__ import annotations

import copy
import ctypes
import hashlib
import math
import pickle
import sys
from pathlib import Path

from pythonfmu import Boolean, Fmi2Causality, Fmi2Slave, Fmi2Variability, Integer, Real, String
from pythonfmu.default_experiment import DefaultExperiment
from pythonfmu.enums import Fmi2Initial, Fmi2Status

import components
from components import quantities as q
from components.declare import Component, ParameterError

from . import description
from .integrators import NAMES as INTEGRATOR_NAMES
from .integrators import RK4, ROS2, rk4, ros2

_VARIABLE_TYPES = {"real": Real, "integer": Integer, "boolean": Boolean, "string": String}

#: pythonfmu 0.7.0's C++ ``findClass()`` calls ``Py_DECREF`` on the borrowed dict of the
#: slave module once per ``fmi2Instantiate`` (and re-executes the module each time); without
#: a compensating reference the second instance in a process crashes (FMI_NOTES.md). The
#: compensation is a bare ``Py_IncRef`` per execution of the slave class statement: a
#: reference that nothing holds, so that the dict's count stays at least its holders (measured:
#: 3 counts for 2 references after five instances). Extra references held in a list, as before,
#: left 3 counts for 8 references: the list's own entries were among the references the
#: decrefs removed.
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


class ComponentSlave(Fmi2Slave):
    """pythonfmu slave for the physics class in the ``component`` class attribute."""

    component = None
    author = "powertrain-cosim"
    license = "MIT"

    def __init_subclass__(cls, **kwargs):
        super().__init_subclass__(**kwargs)
        # The slave module being executed is in sys.modules: keep its namespace alive.
        module = sys.modules.get(cls.__module__)
        if module is not None:
            _incref(module.__dict__)

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        cls = self.component
        self.modelName = type(self).__name__
        self.description = _describe(cls)
        exp = cls.DEFAULT_EXPERIMENT
        self.default_experiment = DefaultExperiment(exp["start_time"], exp["stop_time"], exp["step_size"])
        self._params = {p.name: p.default for p in cls.PARAMETERS}
        self._params["integrator_step"] = float(getattr(cls, "MAX_SUBSTEP", 1e-3))
        self._params["integrator"] = int(getattr(cls, "INTEGRATOR", RK4))
        self._inputs = cls.default_inputs()
        self._input_decl = [(i.name, i.min, i.max) for i in cls.all_inputs()]
        self._states_set = {}
        self._x = [s.start for s in cls.STATES]
        self._time = 0.0
        self._model = None
        self._outputs = None
        self._model_error = None
        self._integrator_error = None
        self._declarations = {}
        self._dependencies = {o.name: o.depends_on for o in cls.all_outputs()}
        # Only components with discrete modes need them saved to undo a failed step.
        self._has_modes = cls.discrete_update is not Component.discrete_update
        self._state_limits = [(s.name, s.limit) for s in cls.STATES]
        self._register()
        # value reference -> name, for the fast paths of get_real (Real outputs) and set_real (inputs)
        self._real_output_vr = {vr: v.name for vr, v in self.vars.items()
                                if v.causality == Fmi2Causality.output and isinstance(v, Real)}
        self._input_vr = {vr: v.name for vr, v in self.vars.items() if v.causality == Fmi2Causality.input}

    # ----------------------------------------------------------------- variables
    def _register(self):
        cls = self.component
        for p in cls.PARAMETERS:
            self._add(_VARIABLE_TYPES[p.kind], p.name, p.description, Fmi2Causality.parameter,
                      Fmi2Variability.tunable if p.tunable else Fmi2Variability.fixed,
                      self._param_getter(p.name), self._param_setter(p.name))
            if p.kind == "real":
                self._declarations[p.name] = (p.quantity, p.min, p.max)
        self._add(Real, "integrator_step", "Largest integrator sub-step inside a communication step",
                  Fmi2Causality.parameter, Fmi2Variability.fixed,
                  self._param_getter("integrator_step"), self._adapter_param_setter("integrator_step"))
        self._declarations["integrator_step"] = (q.TIME, 1e-9, math.inf)
        methods = ", ".join(f"{k} {name}" for k, name in INTEGRATOR_NAMES.items())
        self._add(Integer, "integrator", f"Integrator of the states: {methods}",
                  Fmi2Causality.parameter, Fmi2Variability.fixed,
                  self._param_getter("integrator"), self._adapter_param_setter("integrator"))
        for i in cls.all_inputs():
            self._add(Real, i.name, i.description, Fmi2Causality.input, Fmi2Variability.continuous,
                      self._input_getter(i.name), self._input_setter(i.name))
            self._declarations[i.name] = (i.quantity, i.min, i.max)
        for o in cls.all_outputs():
            variability = Fmi2Variability.discrete if o.kind != "real" else Fmi2Variability.continuous
            self._add(_VARIABLE_TYPES[o.kind], o.name, o.description, Fmi2Causality.output, variability,
                      self._output_getter(o.name), None)
            self._declarations[o.name] = (o.quantity if o.kind == "real" else None, -math.inf, math.inf)
        for k, s in enumerate(cls.STATES):
            self._add(Real, s.name, f"State: {s.description}", Fmi2Causality.local, Fmi2Variability.continuous,
                      self._state_getter(k), self._state_setter(k), initial=Fmi2Initial.exact)
            self._declarations[s.name] = (s.quantity, -math.inf, math.inf)
        self._add(String, "physics_version", "Version of the bundled physics package",
                  Fmi2Causality.local, Fmi2Variability.constant, lambda: PHYSICS_VERSION, None,
                  initial=Fmi2Initial.exact)

    def _add(self, vtype, name, doc, causality, variability, getter, setter, initial=None):
        self.register_variable(vtype(name, causality=causality, variability=variability, description=doc,
                                     initial=initial, getter=getter, setter=setter))

    def _param_getter(self, name):
        return lambda: self._params[name]

    def _param_setter(self, name):
        def set_param(value):
            self._params[name] = value
            if self._model is not None:
                self._retune(name, value)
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
        method, cls = self._params["integrator"], self.component
        if method == RK4 or (method == ROS2 and hasattr(cls, "f_with_jacobian")):
            return None
        offers = "0 (RK4) and 1 (ROS2)" if hasattr(cls, "f_with_jacobian") else \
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
    def get_real(self, vrs):
        """pythonfmu's ``get_real`` with the outputs computed once per call (not once per variable)."""
        names = self._real_output_vr
        try:
            wanted = [names[vr] for vr in vrs]
        except KeyError:                                  # not only Real outputs: pythonfmu's own path
            return super().get_real(vrs)
        outputs = self._current_outputs()
        if outputs is None:
            return [math.nan] * len(vrs)
        return [float(outputs.get(name, math.nan)) for name in wanted]

    def set_real(self, vrs, values):
        """pythonfmu's ``set_real``, inputs written straight into the input dict."""
        names = self._input_vr
        try:
            targets = [names[vr] for vr in vrs]
        except KeyError:                                  # not only inputs: pythonfmu's own path
            return super().set_real(vrs, values)
        inputs = self._inputs
        for name, value in zip(targets, values):
            inputs[name] = value
        self._outputs = None

    # ----------------------------------------------------------------- life cycle
    def exit_initialization_mode(self):
        self._build_model()

    def setup_experiment(self, start_time, stop_time=None, tolerance=None):
        self._time = float(start_time)

    def do_step(self, current_time, step_size):
        try:
            return self._step(float(current_time), float(step_size))
        except Exception as exc:  # physics code must never take the instance down (fmi2Fatal)
            self._fail(f"{type(exc).__name__}: {exc} in step at t={current_time:g} s")
            return False

    def _step(self, t, h):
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
        x = integrate_step(model, t, h, x, u, self._params["integrator_step"], self._params["integrator"])
        problem = self._bad_state(x)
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
            total = math.fsum(outputs.values())   # NaN or inf anywhere makes it non-finite (fsum: no overflow)
        except (TypeError, OverflowError):
            total = math.nan
        if math.isfinite(total):
            return None
        for name, value in outputs.items():
            if isinstance(value, float) and not math.isfinite(value):
                return f"output '{name}' became {value!r}"
        return None

    def _fail(self, message: str):
        self.log(f"{self.instance_name} ({self.modelName}): {message}", Fmi2Status.error)

    # ----------------------------------------------------------------- FMU state
    def _get_fmu_state(self):
        return copy.deepcopy({"x": self._x, "time": self._time, "inputs": self._inputs,
                              "params": self._params, "model": self._model,
                              "model_error": self._model_error, "states_set": self._states_set})

    def _set_fmu_state(self, state):
        state = copy.deepcopy(state)
        self._x, self._time, self._inputs = state["x"], state["time"], state["inputs"]
        self._params, self._model = state["params"], state["model"]
        self._model_error, self._states_set = state["model_error"], state["states_set"]
        self._integrator_error = self._integrator_problem()
        self._outputs = None

    @staticmethod
    def _fmu_state_to_bytes(state) -> bytes:
        return pickle.dumps(state, protocol=pickle.HIGHEST_PROTOCOL)

    @staticmethod
    def _fmu_state_from_bytes(data: bytes):
        return pickle.loads(data)

    # ----------------------------------------------------------------- description
    def to_xml(self, model_options=dict()):
        options = dict(model_options)
        options.update(needsExecutionTool=False, canGetAndSetFMUstate=True, canSerializeFMUstate=True,
                       canHandleVariableCommunicationStepSize=True)
        root = super().to_xml(options)
        return description.complete(root, self._declarations, self._dependencies)


def integrate_step(model, t, h, x, u, h_max, method=None):
    """One communication step of ``model`` with the inputs ``u`` held: ``discrete_update`` then one
    integrator sub-step, repeated (``fmu_adapter.integrators``; ``method`` None: the component's
    ``INTEGRATOR``, as the FMU does by default). Each sub-step is at most ``h_max``;
    with RK4 also at most ``model.substep_limit(t, x, u)`` where the component defines one (its
    stiffest mode; re-evaluated after each ``discrete_update``, so a mode that becomes stiff
    mid-step gets short sub-steps from there on). ROS2 (``method`` 1) needs no such limit: it
    damps the stiff modes that ``model.f_with_jacobian`` supplies; a sub-step over which a
    non-smooth law of the component switches branch is taken with RK4 sub-steps instead. Equal
    sub-steps while the limit does not change."""
    if method is None:
        method = getattr(model, "INTEGRATOR", RK4)
    t_end = t + h
    tk = t
    limit = getattr(model, "substep_limit", None) if method == RK4 else None
    while True:
        x = model.discrete_update(tk, x, u)
        rest = t_end - tk
        step = h_max if limit is None else min(h_max, limit(tk, x, u))
        n = max(1, math.ceil(rest / step - 1e-9))
        dt = rest / n
        if method == RK4:
            x = rk4(model.f, tk, x, u, dt)
        else:
            x_new = ros2(model.f_with_jacobian, tk, x, u, dt)
            x = x_new if x_new is not None else integrate_step(model, tk, dt, x, u, h_max, RK4)
        if n == 1:
            return x
        tk += dt


def _describe(cls) -> str:
    doc = (cls.__doc__ or cls.__name__).strip().split("\n\n")[0]
    summary = " ".join(doc.split())
    return (f"{summary} Runs inside the host's Python 3 interpreter (pythonfmu): "
            f"the host needs a Python with numpy and scipy; everything else is bundled.")
