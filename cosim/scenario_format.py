"""The scenario format, defined once: every key of a scenario document with its JSON Schema and meaning.

The loader (:mod:`cosim.scenario`) takes its key tables from here (``TOP_KEYS``, ``ALGORITHM_KEYS``,
...), and :func:`scenario_schema` generates the JSON Schema (draft 2020-12) from the same definitions,
with the signal kinds of :data:`cosim.signals.KINDS` (each kind's keys are declared on its class) and
the algorithms of :data:`cosim.algorithms.ALGORITHMS` as they are registered when it is called. The
schema shipped in ``cosim/schema/scenario.schema.json`` is that output for the built-in kinds and
algorithms (``ptcosim schema -o FILE`` writes it; a test checks that the shipped file is current);
docs/scenarios.md explains every key with examples.
"""
from __future__ import annotations

import json
import math

from . import signals as sig
from .algorithms import ALGORITHMS
from .cycle_results import WEIGHTINGS, CycleSpec, Fuel
from .step_control import adaptive_settings

SCHEMA_DIALECT = "https://json-schema.org/draft/2020-12/schema"
SCHEMA_ID = "https://github.com/powertrain-cosim/powertrain-cosim/cosim/schema/scenario.schema.json"

#: An instance name (a component of the scenario).
NAME_PATTERN = r"^[A-Za-z_][A-Za-z0-9_]*$"
#: The comparison operators of a stop condition, longest first (a condition reads the longest match).
OPERATORS = (">=", "<=", "==", ">", "<")
#: Gauss-Seidel: how an algebraic loop across FMUs steps.
LOOPS = ("jacobi", "sweep")
#: What an event does to its inputs and parameters.
EVENT_ACTIONS = ("set", "override", "bias", "reset")
#: The orders of input extrapolation.
EXTRAPOLATION_ORDERS = (0, 1, 2)


def ref(name: str, **extra) -> dict:
    """``{"$ref": "#/$defs/<name>"}`` with ``extra`` keys (a description)."""
    return {"$ref": f"#/$defs/{name}", **extra}


def section(properties: dict, required=(), **extra) -> dict:
    """A mapping with exactly ``properties`` (no other key), ``required`` among them."""
    out = {"type": "object", "properties": properties, "additionalProperties": False}
    if required:
        out["required"] = list(required)
    out.update(extra)
    return out


def _one_or_many(item: dict) -> dict:
    return {"oneOf": [item, {"type": "array", "items": item}]}


def _variable_map(values: dict, **extra) -> dict:
    return {"type": "object", "propertyNames": ref("variable"), "additionalProperties": values, **extra}


_NUMBER = {"type": "number"}

#: The shared definitions (``$defs``) the sections refer to.
DEFINITIONS = {
    "name": {"type": "string", "pattern": NAME_PATTERN},
    "number_unit": {"type": "string",
                    "pattern": r"^\s*[-+]?(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?\s*([A-Za-z%]\S*|1/\S+)?\s*$"},
    "quantity": {"description": "A number, or a number and a unit: '750 rpm', '100 km/h', '0.2 kg.m2'.",
                 "oneOf": [_NUMBER, ref("number_unit")]},
    "time": {"description": "A time: seconds, or with a unit ('10 ms', '2 min').",
             "oneOf": [_NUMBER, ref("number_unit")]},
    "lead": {"description": "Time shift of a signal (any kind): the input at time t gets the signal's value at "
                            "t + lead. Seconds, or with a time unit ('0.4 s', '400 ms'); negative = a delay. "
                            "Past a table's or CSV's ends its end values hold.",
             "$ref": "#/$defs/time"},
    "value": {"description": "A parameter or start value: a quantity, a boolean, an integer or a string.",
              "type": ["number", "string", "boolean"]},
    "variable": {"type": "string", "pattern": r"^[A-Za-z_][A-Za-z0-9_]*\.\S+$",
                 "description": "instance.variable or instance.port"},
    "condition": {"type": "string", "pattern": r"^\s*\S+?\s*(" + "|".join(OPERATORS) + r")\s*\S.*$",
                  "description": "'instance.variable <op> value [unit]', op one of " + " ".join(OPERATORS)},
}

#: One component: a registry name or .fmu path, or a mapping of these keys.
COMPONENT = section({
    "fmu": {"type": "string", "description": "Registry name or .fmu path relative to this file."},
    "parameters": {"type": "object", "additionalProperties": ref("value"),
                   "description": "Parameter -> value (with a unit, converted to the declared unit)."},
    "start": {"type": "object", "additionalProperties": ref("value"),
              "description": "Start values of inputs and states."},
    "step_multiple": {"type": "integer", "minimum": 1, "description": "Multi-rate: step every n base steps."},
})

_ONE_CONNECTION = {"type": "object", "minProperties": 1, "maxProperties": 1, "propertyNames": ref("variable"),
                   "additionalProperties": ref("variable")}
CONNECTIONS = {
    "description": "Port to port (a.port: b.port) or variable to variable; a mapping, or a list of one-entry "
                   "mappings, 'a -> b' strings or [a, b] pairs.",
    "oneOf": [
        {"type": "object", "propertyNames": ref("variable"), "additionalProperties": ref("variable")},
        {"type": "array", "items": {"oneOf": [
            _ONE_CONNECTION,
            {"type": "string", "pattern": r"^\s*\S+\s*->\s*\S+\s*$"},
            {"type": "array", "items": ref("variable"), "minItems": 2, "maxItems": 2}]}},
        {"type": "null"}],
}

#: One timed event: ``at`` and at least one action.
EVENT = section({"at": ref("time"),
                 "set": _variable_map(ref("value")),
                 "override": _variable_map(ref("value")),
                 "bias": _variable_map(ref("value")),
                 "reset": _one_or_many(ref("variable"))},
                required=("at",), anyOf=[{"required": [action]} for action in EVENT_ACTIONS])

STOP = section({"time": ref("time"), "when": _one_or_many(ref("condition"))})

#: the step-size control's settings (their defaults: :func:`cosim.step_control.adaptive_settings`)
ADAPTIVE = section({key: ref("time" if key.endswith("_step") else "quantity") for key in adaptive_settings(1.0)})


#: multi-rate refinement while a condition holds (``cosim.algorithms``: ``_choose_multiples``)
REFINE = section({"when": ref("condition", description="A condition on an output, e.g. "
                                                       "'gearbox.shift_in_progress > 0.5'."),
                  "step_multiple": {"type": "integer", "minimum": 1,
                                    "description": "The multi-rate instances' largest step multiple while it "
                                                   "holds (default 1)."},
                  "hold": ref("time", description="How long after it last held (default 0 s).")},
                 required=("when",))


def algorithm_section(methods) -> dict:
    """``algorithm:``, its ``method`` one of ``methods`` (the registered algorithms)."""
    return section({
        "method": {"enum": list(methods), "description": "Coupling scheme (default jacobi)."},
        "step": ref("time", description="Base communication step (default 1 ms)."),
        "extrapolation": {"enum": list(EXTRAPOLATION_ORDERS),
                          "description": "Order of input extrapolation (default 0: hold)."},
        "adaptive": {"oneOf": [{"type": "boolean"}, ADAPTIVE],
                     "description": "Step-size control with rollback: " + ", ".join(ADAPTIVE["properties"]) + "."},
        "loops": {"enum": list(LOOPS), "description": "Gauss-Seidel: how an algebraic loop across FMUs steps: "
                                                      "jacobi (default, together) or sweep (one after another)."},
        "jacobi_groups": {"type": "array", "items": {"type": "array", "items": {"type": "string"}, "minItems": 2},
                          "description": "With loops: sweep: groups of components that step together (Jacobi) "
                                         "inside the sweep."},
        "shadow_inertias": {"type": "boolean",
                            "description": "Gauss-Seidel: shadow-inertia coupling on every port connection that "
                                           "offers it (the compliances integrate the inertias' shadows and step "
                                           "first)."},
        "refine": {**REFINE, "description": "Multi-rate: shorter steps of the multi-rate components while a "
                                            "condition holds (when, step_multiple, hold)."},
    }, description="How the master steps the FMUs.")


_LIST_OF_NAMES = {"oneOf": [{"type": "string"}, {"type": "array", "items": {"type": "string"}}]}
OUTPUT = section({
    "interval": ref("time", description="Recording interval (default every base step)."),
    "variables": dict(_LIST_OF_NAMES, description="instance.variable, instance.port or wildcards (engine.*); "
                                                  "default: all port variables."),
    "plot": {"type": "array", "description": "Plot panels: each a variable or a list of variables.",
             "items": _LIST_OF_NAMES},
}, description="What to record.")

PHASE = section({"name": {"type": "string"}, "start": ref("time"), "end": ref("time")},
                required=("name", "start", "end"))

#: The cycle's recorded variables: key -> (SI unit, what it is, its description); the defaults are
#: :class:`cosim.cycle_results.CycleSpec`'s.
CYCLE_VARIABLES = {"speed": ("m/s", "a speed", "The driven speed"),
                   "target_speed": ("m/s", "a speed", "The speed the driver is asked to follow"),
                   "distance": ("m", "a distance", "The distance travelled"),
                   "fuel_mass": ("kg", "a mass", "The fuel mass used since the start")}
#: The J2951 road-load coefficients: key -> SI unit.
ROAD_LOAD = {"A": "N", "B": "N.s/m", "C": "N.s2/m2"}
#: The test fuel: key -> (unit, lower bound (exclusive), upper bound (inclusive)); defaults are
#: :class:`cosim.cycle_results.Fuel`'s.
FUEL = {"carbon_mass_fraction": (None, 0.0, 1.0), "specific_gravity": (None, 0.0, 2.0),
        "net_heating_value": ("J/kg", 0.0, math.inf)}


def cycle_section() -> dict:
    """``cycle:`` (null, or the variables, phases, weighting, J2951 inputs and fuel of the cycle results)."""
    defaults, fuel = CycleSpec(), Fuel()
    properties = {key: ref("variable", description=f"{what} (default {'.'.join(getattr(defaults, key))}).")
                  for key, (_, _, what) in CYCLE_VARIABLES.items()}
    properties.update({
        "phases": {"oneOf": [{"type": "null"}, {"type": "array", "items": PHASE}],
                   "description": "Phases (bags) of the cycle, each {name, start, end}; a child's list replaces "
                                  "the base's."},
        "weighting": {"enum": list(WEIGHTINGS), "description": "ftp: the FTP composite of three phases (bags 1, 2, "
                                                               "3), 0.43 bags 1+2 and 0.57 bags 3+2."},
        "test_mass": ref("quantity", description="J2951 equivalent test weight (default: the target-speed "
                                                 "instance's mass parameter)."),
        "road_load": section({k: ref("quantity") for k in ROAD_LOAD}, required=tuple(ROAD_LOAD),
                             description="J2951 road load F = A + B v + C v^2 (default: the target-speed "
                                         "instance's road_load_A/B/C)."),
        "fuel": section({k: ref("quantity") for k in FUEL},
                        description=f"The test fuel (defaults: {fuel.carbon_mass_fraction:g}, "
                                    f"{fuel.specific_gravity:g}, {fuel.net_heating_value / 1e6:g} MJ/kg)."),
    })
    return {"description": "Drive-cycle results after the run: fuel, CO2, phases (bags), FTP weighting, SAE J2951 "
                           "ratings (docs/scenarios.md, 'cycle'). null drops a base's.",
            "oneOf": [{"type": "null"}, section(properties)]}


#: The keys every signal entry may have beside its kind's.
SIGNAL_COMMON = {
    "unit": {"type": "string", "description": "Unit of the bare numbers in this signal (e.g. km/h); values are "
                                              "converted to the input's declared unit."},
    "lead": ref("lead"),
}
#: A signal argument's type (:data:`cosim.signals.ARG_TYPES`) -> its definition.
ARG_DEFINITIONS = {"value": "quantity", "difference": "quantity", "time": "time", "frequency": "quantity",
                   "angle": "quantity"}


def signal_body(kind) -> dict:
    """The schema of the value under a signal kind's key: the class's own ``BODY``, or a mapping of its
    ``ARGS`` (each by its type; those without a default required)."""
    if kind.BODY is not None:
        return kind.BODY
    return section({name: ref(ARG_DEFINITIONS[arg_type]) for name, (arg_type, _) in kind.ARGS.items()},
                   required=[name for name, (_, default) in kind.ARGS.items() if default is sig.REQUIRED])


def signal_definition(kinds) -> dict:
    """A ``signals:`` entry: a bare quantity (a constant) or one of ``kinds`` with its keys."""
    return {"oneOf": [ref("quantity")] + [
        section({kind.kind: signal_body(kind), **kind.KEYS, **SIGNAL_COMMON}, required=(kind.kind,))
        for kind in kinds.values()]}


def top_level(methods) -> dict:
    """The scenario's top-level keys."""
    return {
        "description": {"type": "string", "description": "One paragraph saying what the scenario shows."},
        "extends": {"type": "string", "description": "Path (relative to this file) of a scenario this one builds "
                                                     "on; its keys are merged under this file's."},
        "components": {"type": "object", "description": "Instance name -> component (registry name, .fmu path, "
                                                        "or a mapping).",
                       "propertyNames": ref("name"), "additionalProperties": ref("component")},
        "replace": {"type": "object", "description": "Instance name -> the component that replaces it (ports must "
                                                     "match); the wiring is kept, its parameters are not.",
                    "propertyNames": ref("name"), "additionalProperties": ref("component")},
        "connections": ref("connections"),
        "signals": _variable_map(ref("signal"), description="Input -> signal source driving it."),
        "events": {"type": "array", "description": "Timed changes of inputs and tunable parameters.",
                   "items": ref("event")},
        "start_time": ref("time", description="Start of the run (default 0 s)."),
        "stop": {"description": "When the run ends: a time, or {time, when}.", "oneOf": [ref("time"), STOP]},
        "algorithm": algorithm_section(methods),
        "output": OUTPUT,
        "cycle": cycle_section(),
    }


def scenario_schema(kinds=None, methods=None) -> dict:
    """The JSON Schema of a scenario document, for the signal ``kinds`` and algorithm ``methods`` (default:
    those registered now)."""
    kinds = sig.KINDS if kinds is None else kinds
    methods = list(ALGORITHMS) if methods is None else methods
    return {
        "$schema": SCHEMA_DIALECT,
        "$id": SCHEMA_ID,
        "title": "powertrain-cosim scenario",
        "description": "A co-simulation scenario (docs/scenarios.md): FMU components, their connections, signals, "
                       "events, stop conditions, algorithm and outputs. Values may carry a unit ('750 rpm'); bare "
                       "numbers are in the declared unit.",
        "type": "object",
        "additionalProperties": False,
        "properties": top_level(methods),
        "if": {"required": ["extends"]},
        "else": {"required": ["components", "stop"]},
        "$defs": {**DEFINITIONS,
                  "component": {"oneOf": [{"type": "string", "description": "Registry name (built on demand) or "
                                                                            ".fmu path relative to this file."},
                                          COMPONENT]},
                  "connections": CONNECTIONS,
                  "signal": signal_definition(kinds),
                  "event": EVENT},
    }


def schema_text(schema: dict) -> str:
    """The schema as the shipped file holds it (two-space indentation, a final newline)."""
    return json.dumps(schema, indent=2, ensure_ascii=False) + "\n"


TOP_KEYS = tuple(top_level(()))
COMPONENT_KEYS = tuple(COMPONENT["properties"])
EVENT_KEYS = tuple(EVENT["properties"])
STOP_KEYS = tuple(STOP["properties"])
ADAPTIVE_KEYS = tuple(ADAPTIVE["properties"])
REFINE_KEYS = tuple(REFINE["properties"])
ALGORITHM_KEYS = tuple(algorithm_section(())["properties"])
OUTPUT_KEYS = tuple(OUTPUT["properties"])
CYCLE_KEYS = tuple(cycle_section()["oneOf"][1]["properties"])
PHASE_KEYS = tuple(PHASE["properties"])
SIGNAL_COMMON_KEYS = tuple(SIGNAL_COMMON)
