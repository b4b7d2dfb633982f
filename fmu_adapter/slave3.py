"""The FMI 3.0 twin of ``fmu_adapter.slave``: the same component logic on pythonfmu3's slave base.

A component's FMI 3.0 slave is two lines (written by ``build_fmus.py --fmi 3``)::

    class Inertia(ComponentSlave3, Fmi3Slave):
        component = components.benches.Inertia

(pythonfmu3's C++ layer finds the slave class by a line naming ``Fmi3Slave`` among its bases.)

Everything that is not FMI-version specific -- the declared variables, the life cycle, the sub-stepped
integration, the refusals of bad input, bad parameters and non-finite results, the plain-data FMU
state -- is ``slave.ComponentLogic``, shared with the FMI 2.0 slave. What differs:

* the variable classes and enums (pythonfmu3's ``Float64``, ``Int32``, ``Fmi3Causality``...: ``FMI3``),
  and the independent variable ``time`` that FMI 3.0 requires;
* the exchange calls (``get_float64``/``set_float64`` with the same fast paths as ``get_real``);
* ``fmi3DoStep``'s status: pythonfmu3 lets ``do_step`` choose it (an ``Fmi3StepResult``): a step refused
  while the instance is in its error state (after a forbidden call) answers ``fmi3Error``, any other
  refused or failed step ``fmi3Discard`` (bad input, non-finite result, undone step), as in FMI 2.0;
* the model description (``description.complete3``).

Guards for what pythonfmu3 0.3.4 gets wrong (measured: docs/design/0011-fmi3-build.md): an exception
leaving a method the C++ layer calls frees the instance one count too early (the same defect as
pythonfmu 0.7.0), so the same entry-point compensation is applied; nothing here raises by design. The
library's exit destructor is dropped at build time (``native_library``), as for pythonfmu's.
"""
from __future__ import annotations

from pythonfmu3 import Boolean, Fmi3Causality, Fmi3Slave, Fmi3Status, Fmi3Variability, Float64, Int32, String
from pythonfmu3.default_experiment import DefaultExperiment
from pythonfmu3.enums import Fmi3Initial
from pythonfmu3.fmi3slave import Fmi3StepResult

from . import description
from .slave import ComponentLogic, FmiFlavour, _fatal_compensated

FMI3 = FmiFlavour("3.0", Float64, Int32, Boolean, String, Fmi3Causality, Fmi3Variability, Fmi3Initial,
                  Fmi3Status, DefaultExperiment)


class ComponentSlave3(ComponentLogic, Fmi3Slave):
    """pythonfmu3 slave (FMI 3.0 Co-Simulation) for the physics class in the ``component`` class attribute."""

    _fmi = FMI3
    _exporter = "pythonfmu3"

    def _register(self):
        super()._register()
        self._add(Float64, "time", "Simulation time", Fmi3Causality.independent, Fmi3Variability.continuous,
                  lambda: self._time, None)

    # ----------------------------------------------------------------- exchange
    def get_float64(self, vrs):
        return self._get_floats("fmi3GetFloat64", vrs, super().get_float64)

    def set_float64(self, vrs, values):
        return self._set_floats("fmi3SetFloat64", vrs, values, super().set_float64)

    def get_int32(self, vrs):
        return self._checked_get("fmi3GetInt32", vrs, Int32, 0, super().get_int32)

    def set_int32(self, vrs, values):
        self._checked_set("fmi3SetInt32", vrs, values, Int32, super().set_int32)

    def get_boolean(self, vrs):
        return self._checked_get("fmi3GetBoolean", vrs, Boolean, False, super().get_boolean)

    def set_boolean(self, vrs, values):
        self._checked_set("fmi3SetBoolean", vrs, values, Boolean, super().set_boolean)

    def get_string(self, vrs):
        return self._checked_get("fmi3GetString", vrs, String, "", super().get_string)

    def set_string(self, vrs, values):
        self._checked_set("fmi3SetString", vrs, values, String, super().set_string)

    def _wrong_type(self, call, vrs):
        """The FMI 3.0 integer types this FMU has none of (Int8..UInt64): every call is refused."""
        self._refuse(f"{call}: value references {list(vrs)} are not of that type")

    def get_int64(self, vrs):
        self._wrong_type("fmi3GetInt64", vrs)
        return [0] * len(vrs)

    def set_int64(self, vrs, values):
        self._wrong_type("fmi3SetInt64", vrs)

    # ----------------------------------------------------------------- life cycle
    def do_step(self, current_time, step_size):
        if super().do_step(current_time, step_size):
            return Fmi3StepResult()
        return Fmi3StepResult(status=Fmi3Status.error if self._refused else Fmi3Status.discard)

    # ----------------------------------------------------------------- description
    def to_xml(self, model_options=dict()):
        options = dict(model_options)
        options.update(needsExecutionTool=False, canGetAndSetFMUState=True, canSerializeFMUState=True,
                       canHandleVariableCommunicationStepSize=True)
        root = super().to_xml(options)
        cosim = root.find("CoSimulation")
        for name, value in options.items():                # pythonfmu3 0.3.4 writes the last common flag's
            cosim.set(name, str(value).lower())            # value into every Co-Simulation-only flag
        return description.complete3(root, self._declarations, self._dependencies)


#: The methods pythonfmu3's C++ layer calls on an instance (the same release-twice defect as pythonfmu 0.7.0).
ENTRY_POINTS3 = ("setup_experiment", "enter_initialization_mode", "exit_initialization_mode", "do_step",
                 "terminate", "get_float64", "set_float64", "get_int32", "set_int32", "get_boolean",
                 "set_boolean", "get_string", "set_string", "get_int64", "set_int64",
                 "_get_fmu_state", "_set_fmu_state")

for _name in ENTRY_POINTS3:
    setattr(ComponentSlave3, _name, _fatal_compensated(getattr(ComponentSlave3, _name)))
