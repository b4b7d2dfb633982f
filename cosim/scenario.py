"""Scenario files (YAML) -> a checked :class:`cosim.spec.Scenario`.

``load_scenario(path)`` reads the file (and the files it ``extends:``),
finds every FMU (a registry name is built on demand into ``fmus/``, a path
is relative to the file that names it), reads each model description, and
checks everything it can before a single FMU is instantiated: keys, names,
causality, types, quantities and units of every connection, which inputs
are driven twice and which not at all. Every value is converted to the unit
the FMU declares. The first problem raises one
:class:`~cosim.errors.ScenarioError` with the file and line it was written
at. ``docs/scenarios.md`` documents the format key by key;
``cosim/schema/scenario.schema.json`` is its JSON Schema.

Rule for the direction of a power bond (port-to-port connection): the
``tau`` variable of a port of this project says in its description
whether ``tau*w`` is power *leaving* ("out", upstream) or *entering*
("in", downstream) the component; when one side says so, that decides
(two "out" or two "in" ports cannot be connected: the sign convention
would be broken). When neither side says (a third-party FMU), the port
written first (the key, or the left of ``a -> b``) is upstream.
"""
from __future__ import annotations

import fnmatch
import math
import os
import re
import sys
import zipfile
from pathlib import Path

from . import signals as sig
from . import cycle_key, fmu_file, units
from .algorithms import ALGORITHMS
from .document import ConnectionEntry, Map, Seq, check_keys, kind_of, located, need_map, need_seq
from .errors import ScenarioError, did_you_mean, one_line, reason
from .located_yaml import display_path, read_located_yaml
from .overrides import apply_to_document, unknown_instance
from .overrides import parse as parse_overrides
from .scenario_format import (ADAPTIVE_KEYS, ALGORITHM_KEYS, COMPONENT_KEYS, EVENT_ACTIONS, EVENT_KEYS,
                              EXTRAPOLATION_ORDERS, LOOPS, NAME_PATTERN, OPERATORS, OUTPUT_KEYS, SIGNAL_COMMON_KEYS,
                              REFINE_KEYS, STOP_KEYS, TOP_KEYS)
from .step_control import adaptive_settings
from .spec import (AlgorithmSpec, ComponentSpec, Connection, Event, Location, OutputSpec, PowerBond, RefineSpec,
                   Scenario, Signal, StopCondition)


_NAME_RE = re.compile(NAME_PATTERN)
_FLOW_RE = re.compile(r"tau\*w\s*=\s*power\s+(leaving|entering)", re.IGNORECASE)
#: Limits that keep a hostile file from exhausting the loader (docs/scenarios.md, "Limits").
MAX_EXTENDS = 32          # files in one extends: chain
MAX_STEPS = 10 ** 8       # base steps of one run (stop - start) / step
MAX_ROWS = 10 ** 8        # output points of one run (stop - start) / interval
TIME_RESOLUTION = 2.0 ** -40  # the shortest step, relative to the largest time of the run


# =========================================================================== files
def input_file(value: str, loc: Location, what: str) -> Path:
    """The regular file ``value`` names, relative to the file ``loc`` is in (``what``: "FMU file", ...).

    A path that cannot be a file (too long, a NUL, a loop of links) or names no
    regular file (a directory, ``/dev/zero``) is refused at ``loc``.
    """
    try:
        path = (Path(loc.file).resolve().parent / value).resolve()
        found = path.is_file()
    except (OSError, ValueError) as exc:  # ENAMETOOLONG, ELOOP; ValueError: an embedded NUL
        raise ScenarioError(f"{what}: not a usable path ({reason(exc)}): "
                            f"{units.short(value)}", loc) from None
    if not found:
        raise ScenarioError(f"{what} not found: {units.clip(value)} (looked for {units.clip(display_path(path))})", loc)
    return path


def read_yaml(path: Path, what: str = "scenario file") -> Map:
    """The top-level mapping of a scenario (or study) file, every node with its location."""
    doc = read_located_yaml(path, what)
    if doc is None:
        raise ScenarioError(f"empty {what} (expected keys such as components:, connections:, stop:)",
                            Location(display_path(path), 1))
    if not isinstance(doc, Map):  # the type only: extends: may name any file, whose text is not quoted
        kind = "a list" if isinstance(doc, Seq) else "text" if isinstance(doc, str) else type(doc).__name__
        raise ScenarioError("a scenario must be a mapping of keys (description:, components:, ...), "
                            f"not {kind}", getattr(doc, "loc", Location(display_path(path), 1)))
    return doc


# =========================================================================== extends: and merging
def _normalize_connections(doc: Map) -> None:
    """``connections:`` as a mapping, or a list of one-entry mappings / ``"a -> b"`` / ``[a, b]``."""
    if "connections" not in doc:
        return
    raw, loc = doc["connections"], doc.vloc("connections")
    out = Seq(loc)
    if raw is None:
        pass
    elif isinstance(raw, Map):
        for a in raw:
            out.append(ConnectionEntry(a, raw[a], raw.kloc(a)))
            out.locs.append(raw.kloc(a))
    elif isinstance(raw, Seq):
        for i, item in enumerate(raw):
            iloc = raw.iloc(i)
            if isinstance(item, Map) and len(item) == 1:
                (a, b), = item.items()
                conn = ConnectionEntry(a, b, iloc)
            elif isinstance(item, str) and "->" in item:
                a, _, b = item.partition("->")
                conn = ConnectionEntry(a.strip(), b.strip(), iloc)
            elif isinstance(item, Seq) and len(item) == 2:
                conn = ConnectionEntry(item[0], item[1], iloc)
            else:
                raise ScenarioError("a connection is 'a.port: b.port', 'a.x -> b.y' or [a.x, b.y], "
                                    f"not {kind_of(item)}", iloc)
            out.append(conn)
            out.locs.append(iloc)
    else:
        raise ScenarioError(f"connections: must be a mapping or a list, not {kind_of(raw)}", loc)
    doc["connections"] = out


def _deep_merge(base, child):
    return _merge_entries(base, child, _deep_merge)


def _shallow_merge(base, child):
    if not (isinstance(base, Map) and isinstance(child, Map)):
        return child
    out = Map(child.loc)
    for m in (base, child):
        for k in m:
            out.put(k, m[k], m.kloc(k), m.vloc(k))
    return out


def _concat(base, child):
    if not (isinstance(base, Seq) and isinstance(child, Seq)):
        return child
    items, locs = list(base), list(base.locs)
    seen = {(c.a, c.b) for c in base if isinstance(c, ConnectionEntry)}
    for item, loc in zip(child, child.locs):
        if isinstance(item, ConnectionEntry) and (item.a, item.b) in seen:
            continue  # the child restates a connection of its base
        items.append(item)
        locs.append(loc)
    return Seq(child.loc, items, locs)


def _merge(base: Map, child: Map) -> Map:
    """``child`` on top of the scenario it extends (``docs/scenarios.md``, "extends")."""
    rules = {"components": lambda b, c: _merge_entries(b, c, _deep_merge),
             "replace": lambda b, c: _merge_entries(b, c, lambda x, y: y),
             "signals": lambda b, c: _merge_entries(b, c, lambda x, y: y),
             "connections": _concat, "events": _concat,
             "stop": _deep_merge, "algorithm": _deep_merge, "output": _deep_merge, "cycle": _deep_merge}
    out = Map(child.loc)
    for k in base:
        if k != "extends":
            out.put(k, base[k], base.kloc(k), base.vloc(k))
    for k in child:
        if k == "extends":
            continue
        value = child[k]
        if k in out and k in rules:
            value = rules[k](out[k], value)
        out.put(k, value, child.kloc(k), child.vloc(k))
    return out


def _merge_entries(base, child, combine):
    if not (isinstance(base, Map) and isinstance(child, Map)):
        return child
    out = Map(child.loc)
    for k in base:
        out.put(k, base[k], base.kloc(k), base.vloc(k))
    for k in child:
        value = combine(base[k], child[k]) if k in base else child[k]
        out.put(k, value, child.kloc(k), child.vloc(k))
    return out


def load_document(path, _stack=()) -> Map:
    """The merged document of ``path`` and everything it extends (checked keys, normalized connections)."""
    path = Path(path).resolve()
    return prepare(read_yaml(path), path, _stack)


def prepare(doc: Map, path: Path, _stack=()) -> Map:
    """``doc`` (written in the file ``path``) checked at the top, its connections and ``stop:`` in their
    one form, merged over what it ``extends:`` (a path relative to ``path``)."""
    check_keys(doc, TOP_KEYS, "the scenario")
    _normalize_connections(doc)
    if "stop" in doc and not isinstance(doc["stop"], Map):  # stop: 10 s  ==  stop: {time: 10 s}
        sloc = doc.vloc("stop")
        stop = Map(sloc)
        stop.put("time", doc["stop"], sloc, sloc)
        doc["stop"] = stop
    if "extends" not in doc:
        return doc
    ext, loc = doc["extends"], doc.vloc("extends")
    if not isinstance(ext, str) or not ext.strip():
        raise ScenarioError(f"extends: must be the path of another scenario file, not {kind_of(ext)}", loc)
    base_path = input_file(ext, loc, "extends: file")
    chain = _stack + (path,)
    if base_path in chain:
        cycle = " -> ".join(display_path(p) for p in chain[chain.index(base_path):] + (base_path,))
        raise ScenarioError(f"extends: cycle {cycle}", loc)
    if len(chain) >= MAX_EXTENDS:
        raise ScenarioError(f"extends: a chain of more than {MAX_EXTENDS} files", loc)
    return _merge(load_document(base_path, chain), doc)


# =========================================================================== FMUs and their variables
def _unit_suffix(unit: str | None) -> str:
    """`` <unit>`` after a number in a message; nothing for a dimensionless ("1") or missing unit."""
    return f" {unit}" if unit and unit != "1" else ""


def _import_project():
    from powertrain_cosim import build_fmus
    from powertrain_cosim.components import registry
    return build_fmus, registry


def open_model(path: Path, label: str, name: str, loc: Location | None = None) -> "Model":
    """``Model(path, label)``, or a ScenarioError at ``loc`` naming ``name`` if the file is no readable FMU."""
    try:
        return Model(path, label)
    except Exception as exc:  # noqa: BLE001 - also what Model makes of an odd description
        raise ScenarioError(f"cannot read the model description of {name}: {reason(exc)}", loc) from None


class Model:
    """What the loader needs of one FMU: variables by name, units, ports."""

    def __init__(self, path: Path, label: str):
        self.path, self.label = path, label
        self.md = fmu_file.read_model_description(path)
        self.vars = {v.name: v for v in self.md.modelVariables}
        self.units = units.UnitTable(self.md.unitDefinitions)
        self.ports = {}
        for name in self.vars:
            if name.endswith(".tau") and name[:-4] + ".w" in self.vars:
                self.ports[name[:-4]] = self.flow(name[:-4])

    def flow(self, port: str) -> str | None:
        m = _FLOW_RE.search(self.vars[f"{port}.tau"].description or "")
        return None if not m else ("out" if m.group(1).lower() == "leaving" else "in")

    @staticmethod
    def unit_of(v) -> str | None:
        unit = v.unit or (v.declaredType.unit if v.declaredType is not None else None)
        return unit or None

    @staticmethod
    def quantity_of(v) -> str | None:
        return v.quantity or (v.declaredType.quantity if v.declaredType is not None else None) or None

    def port_variables(self) -> list:
        return [n for p in self.ports for n in (f"{p}.tau", f"{p}.w")]


def _describe_var(v, model: Model) -> str:
    bits = [v.causality]
    if v.causality == "parameter":
        bits = [f"{v.variability} parameter"]
    q, u = model.quantity_of(v), model.unit_of(v)
    if q:
        bits.append(q)
    if u:
        bits.append(u)
    return ", ".join(bits)


def _an(word: str) -> str:
    return ("an " if word[:1] in "aeiou" else "a ") + word


# =========================================================================== the builder
class _SignalReader:
    """What a signal kind's ``from_scenario`` reads a ``signals:`` entry with (``cosim.signals``): its
    numbers converted to the driven input's unit (bare numbers in the entry's ``unit:``), times, files;
    every refusal names the file and line."""

    def __init__(self, builder: "_Builder", name: str, model: Model, variable, entry, loc: Location):
        self.b, self.name, self.model, self.entry, self.loc = builder, name, model, entry, loc
        self.bloc = loc
        self.unit = model.unit_of(variable)
        self.default_unit = entry.get("unit") if isinstance(entry, Map) else None

    def check_unit(self):
        if isinstance(self.entry, Map) and "unit" in self.entry:
            uloc = self.entry.vloc("unit")
            if not isinstance(self.default_unit, str):
                raise ScenarioError(f"unit: expected a unit name such as 'km/h', not {kind_of(self.default_unit)}", uloc)
            self.b.quantity(f"1 {self.default_unit}", uloc, self.unit, self.model.units, what=f"signal {self.name}")

    def error(self, message: str, loc: Location | None = None):
        raise ScenarioError(message, loc or self.bloc)

    @staticmethod
    def kind_of(value) -> str:
        return kind_of(value)

    def value(self, x, loc: Location | None = None, difference: bool = False) -> float:
        """A value of the driven input, in its unit (a bare number in the entry's ``unit:``)."""
        return self.b.quantity(x, loc or self.bloc, self.unit, self.model.units, what=f"signal {self.name}",
                               default_unit=self.default_unit, difference=difference)

    def time(self, x, what: str, loc: Location | None = None) -> float:
        return self.b.time(x, loc or self.bloc, what)

    def sequence(self, body, what: str):
        """``(item, its location)`` of a list."""
        items = need_seq(body, self.bloc, what)
        return [(item, items.iloc(i)) for i, item in enumerate(items)]

    def arguments(self, body, kind: str, spec: dict) -> list:
        """The mapping ``body`` of a kind's arguments (``spec``: name -> (type, default or REQUIRED)), each
        converted by its type, in the order of ``spec``."""
        args = need_map(body, self.bloc, f"{kind}:")
        required = tuple(n for n, (_, d) in spec.items() if d is sig.REQUIRED)
        optional = tuple(n for n in spec if n not in required)
        check_keys(args, required + optional, f"{kind}:")
        for r in required:
            if r not in args:
                raise ScenarioError(f"{kind}: needs {r}: (keys: {', '.join(required + optional)})", self.bloc)
        out = []
        for n, (arg_type, default) in spec.items():
            x, loc = (args[n], args.vloc(n)) if n in args else (default, self.bloc)
            if arg_type in ("value", "difference"):
                out.append(self.value(x, loc, difference=arg_type == "difference"))
            elif arg_type == "time":
                out.append(self.time(x, f"{kind}: {n}", loc))
            else:
                out.append(self.b.quantity(x, loc, "Hz" if arg_type == "frequency" else "rad", what=f"{kind}: {n}"))
        return out

    def interpolation(self) -> str:
        interpolation = self.entry.get("interpolation", "linear")
        if interpolation not in sig.Table.INTERPOLATIONS:
            raise ScenarioError(f"interpolation must be linear or previous, not {interpolation!r}"
                                f"{did_you_mean(interpolation, sig.Table.INTERPOLATIONS)}",
                                self.entry.vloc("interpolation"))
        return interpolation

    def csv(self, body, time_column, value_column) -> tuple:
        """``(times, values, time scale to s, (a, b))`` of a CSV file's two columns; ``a x + b`` converts a
        value from the entry's ``unit:`` to the input's."""
        if not isinstance(body, str):
            raise ScenarioError(f"csv: expected the path of a CSV file, not {kind_of(body)}", self.bloc)
        path = input_file(body, self.bloc, "CSV file")
        times, raw = sig.read_csv_columns(Path(display_path(path)), time_column, value_column)
        entry = self.entry
        tscale = self.b.quantity(f"1 {entry['time_unit']}", entry.vloc("time_unit"), "s", what="time_unit") \
            if "time_unit" in entry else 1.0
        a, b = 1.0, 0.0
        if self.default_unit and self.default_unit != self.unit and self.unit:
            try:
                a, b = self.model.units.conversion(self.default_unit, self.unit)
            except units.UnitError as exc:
                raise ScenarioError(f"signal {self.name}: {exc}", entry.vloc("unit")) from None
        return times, raw, tscale, (a, b)


class _Builder:
    def __init__(self, doc: Map, path: Path, build: bool, log, overrides=()):
        self.overrides = list(overrides)  # cosim.overrides.Override on components, after components:
        self.doc, self.path, self.build, self.log = doc, path, build, log
        self.display = display_path(path)
        self.s = Scenario(path=path)
        self.models = {}
        self.driven = {}  # (inst, var) -> (what, Location)
        self.multiple_loc = {}  # instance -> where its step_multiple was written

    # ----------------------------------------------------------------- helpers
    def warn(self, text: str, loc: Location | None = None) -> None:
        self.s.warnings.append(f"{loc}: {text}" if loc else text)

    def quantity(self, value, loc, unit, table=None, what="value", default_unit=None, difference=False) -> float:
        try:
            number = units.to_unit(value, unit, table, default_unit=default_unit, difference=difference)
        except units.UnitError as exc:
            raise ScenarioError(f"{what}: {exc}", loc) from None
        if not math.isfinite(number):
            raise ScenarioError(f"{what}: not a finite number: {value!r}", loc)
        return number

    def time(self, value, loc, what, positive=False) -> float:
        t = self.quantity(value, loc, "s", what=what)
        if positive and not t > 0:
            raise ScenarioError(f"{what} must be positive, not {value!r}", loc)
        return t

    def model(self, inst: str, loc: Location) -> Model:
        if not isinstance(inst, str) or inst not in self.models:
            raise ScenarioError(f"unknown instance '{inst}'{did_you_mean(inst, self.models)} "
                                f"(instances: {', '.join(self.models) or 'none'})", loc)
        return self.models[inst]

    def ref(self, text, loc, ports=False, what="variable"):
        """``"inst.var"`` -> ``(inst, var, ModelVariable)``; with ``ports``, ``(inst, port, None)`` for a port."""
        if not isinstance(text, str) or "." not in text:
            raise ScenarioError(f"expected 'instance.{what}', not {kind_of(text)}", loc)
        inst, _, name = text.strip().partition(".")
        model = self.model(inst, loc)
        if name in model.vars:
            return inst, name, model.vars[name]
        if ports and name in model.ports:
            return inst, name, None
        choices = list(model.vars) + (list(model.ports) if ports else [])
        kind = "variable or port" if ports else "variable"
        raise ScenarioError(f"{model.label} has no {kind} '{name}'{did_you_mean(name, choices)}", loc)

    def typed_value(self, value, v, model: Model, loc, what, difference=False, check_range=True):
        if v.type in ("Real",):
            x = self.quantity(value, loc, model.unit_of(v), model.units, what=what, difference=difference)
            if check_range and not difference:
                lo, hi = fmu_file.declared_range(v)
                if not lo <= x <= hi:
                    u = _unit_suffix(model.unit_of(v))
                    raise ScenarioError(f"{what} = {_g(x)}{u} is outside its declared range "
                                        f"[{_g(lo)}, {_g(hi)}]{u}", loc)
            return x
        if v.type in ("Integer", "Enumeration"):
            try:
                number, unit = units.parse_quantity(value)
            except units.UnitError as exc:
                raise ScenarioError(f"{what}: {exc}", loc) from None
            if unit or not float(number).is_integer():
                raise ScenarioError(f"{what}: expected an integer, not {kind_of(value)}", loc)
            lo, hi = -2.0 ** 31, 2.0 ** 31 - 1  # fmi2Integer is a 32-bit int
            if check_range and not difference:
                lo = max(lo, float(v.min)) if v.min is not None else lo
                hi = min(hi, float(v.max)) if v.max is not None else hi
            if not lo <= number <= hi:
                raise ScenarioError(f"{what} = {_g(number)} is outside its range [{_g(lo)}, {_g(hi)}]", loc)
            return int(number)
        if v.type == "Boolean":
            if isinstance(value, bool) or value in (0, 1):
                return bool(value)
            raise ScenarioError(f"{what}: expected true or false, not {kind_of(value)}", loc)
        if v.type == "String":
            if isinstance(value, (Map, Seq)) or value is None:
                raise ScenarioError(f"{what}: expected a string, not {kind_of(value)}", loc)
            return str(value)
        raise ScenarioError(f"{what}: variables of type {v.type} cannot be set", loc)

    # ----------------------------------------------------------------- components
    def resolve_fmu(self, value, loc) -> tuple:
        """``(path, label, registry name or None)`` of a registry name (built on demand) or an FMU path (relative to its file)."""
        if not isinstance(value, str) or not value.strip():
            raise ScenarioError(f"fmu: expected a registry name or a path to a .fmu file, not {kind_of(value)}", loc)
        value = value.strip()
        if value.endswith(".fmu") or "/" in value or os.sep in value:
            path = input_file(value, loc, "FMU file")
            return path, path.name, None
        build_fmus, registry = _import_project()
        if value not in registry.REGISTRY:
            raise ScenarioError(f"unknown component '{value}'{did_you_mean(value, registry.REGISTRY)} "
                                f"(registry: {', '.join(sorted(registry.REGISTRY))}; "
                                "or give the path of a .fmu file)", loc)
        fmu = build_fmus.FMU_DIR / f"{value}.fmu"
        if self.build:
            try:
                build_fmus.ensure_built([value], log=self.log)
            except Exception as exc:  # BuildError and whatever the physics raised
                raise ScenarioError(f"building component {value} failed: {exc}", loc) from None
        elif not fmu.is_file():
            raise ScenarioError(f"component {value} is not built ({display_path(fmu)} missing; "
                                f"run: ptcosim build {value})", loc)
        return fmu, value, value

    def component(self, name, entry, loc: Location, what: str) -> tuple:
        """``(ComponentSpec, Model)`` of one ``components:`` (or ``replace:``) entry."""
        if not isinstance(name, str) or not _NAME_RE.match(name):
            raise ScenarioError(f"instance name {name!r} must be a plain name (letters, digits, _; no dots)", loc)
        if isinstance(entry, str):
            fmu_value, fmu_loc, entry = entry, loc, Map(loc)
        else:
            entry = need_map(entry, loc, f"{what} '{name}'")
            check_keys(entry, COMPONENT_KEYS, f"{what} '{name}'")
            if "fmu" not in entry:
                raise ScenarioError(f"{what} '{name}' needs fmu: (a registry name or a .fmu path)", loc)
            fmu_value, fmu_loc = entry["fmu"], entry.vloc("fmu")
        path, label, registry_name = self.resolve_fmu(fmu_value, fmu_loc)
        model = open_model(path, f"'{name}' ({label})", label, fmu_loc)
        if model.md.coSimulation is None:
            raise ScenarioError(f"{label} is not a co-simulation FMU (no <CoSimulation> element)", fmu_loc)
        from fmpy import platform, platform_tuple, sharedLibraryExtension

        from .fmi3 import is_fmi3

        folder = platform_tuple if is_fmi3(model.md) else platform  # FMI 3.0: binaries/x86_64-linux/
        binary = f"binaries/{folder}/{model.md.coSimulation.modelIdentifier}{sharedLibraryExtension}"
        try:
            with zipfile.ZipFile(path) as archive:
                present = binary in archive.namelist()
        except (OSError, zipfile.BadZipFile):  # read_model_description read the same file a moment ago
            present = False
        if not present:
            raise ScenarioError(f"{label} has no binary for this platform ({binary} is not in the FMU)", fmu_loc)
        spec = ComponentSpec(name=name, fmu=path, location=loc, component=registry_name)
        for key in ("parameters", "start"):
            if key not in entry or entry[key] is None:
                continue
            values = need_map(entry[key], entry.vloc(key), f"{name}.{key}")
            for var, value in values.items():
                self.start_value(spec, model, var, value, values.kloc(var), values.vloc(var),
                                 "parameter" if key == "parameters" else "variable")
        if "step_multiple" in entry:
            self.step_multiple(spec, entry["step_multiple"], entry.vloc("step_multiple"))
        return spec, model

    def step_multiple(self, spec, n, loc: Location):
        """The component's ``step_multiple`` (from its entry or an override): a whole number >= 1."""
        if isinstance(n, bool) or not isinstance(n, int) or n < 1:
            raise ScenarioError(f"{spec.name}.step_multiple must be a whole number >= 1, not {kind_of(n)}", loc)
        spec.step_multiple = n
        self.multiple_loc[spec.name] = loc

    def start_value(self, spec, model: Model, var, value, kloc, vloc, what: str):
        """``spec.start_values[var]`` from a ``parameters:`` (``what`` "parameter") or ``start:`` entry, or an
        override ("parameter or variable"), checked against the FMU."""
        name = spec.name
        v = model.vars.get(var) if isinstance(var, str) else None
        if v is None:
            raise ScenarioError(f"{model.label} has no {what} '{var}'{did_you_mean(var, model.vars)}", kloc)
        if what == "parameter" and v.causality != "parameter":
            raise ScenarioError(f"{name}.{var} is {_an(v.causality)}, not a parameter "
                                f"(drive inputs with signals: or connections:, set start values "
                                f"with start:)", kloc)
        if v.variability == "constant" or v.causality in ("calculatedParameter", "independent") or (
                v.causality in ("output", "local") and v.initial not in ("exact", "approx")):
            raise ScenarioError(f"{name}.{var} ({_describe_var(v, model)}) has no start value "
                                "that can be set", kloc)
        spec.start_values[var] = self.typed_value(value, v, model, vloc, f"{name}.{var}")

    def component_overrides(self):
        """The overrides of component variables, over what the file gave (``cosim.overrides``)."""
        for o in self.overrides:
            if o.instance not in self.s.components:
                raise unknown_instance(o, self.s.components)
            spec, model = self.s.components[o.instance], self.models[o.instance]
            if o.variable == "step_multiple" and o.variable not in model.vars:
                self.step_multiple(spec, o.value, o.loc)
            else:
                self.start_value(spec, model, o.variable, o.value, o.loc, o.loc, "parameter or variable")

    def components(self):
        if "components" not in self.doc or not self.doc["components"]:
            raise ScenarioError("the scenario has no components:", self.doc.loc)
        comps = need_map(self.doc["components"], self.doc.vloc("components"), "components:")
        for name, entry in comps.items():
            spec, model = self.component(name, entry, comps.kloc(name), "component")
            self.s.components[name] = spec
            self.models[name] = model

    # ----------------------------------------------------------------- replace
    def replacements(self):
        if not self.doc.get("replace"):
            return
        reps = need_map(self.doc["replace"], self.doc.vloc("replace"), "replace:")
        for name, entry in reps.items():
            loc = reps.kloc(name)
            if name not in self.models:
                raise ScenarioError(f"replace: no component '{name}' to replace{did_you_mean(name, self.models)}",
                                    loc)
            spec, new = self.component(name, entry, loc, "replacement")
            old = self.models[name]
            new.label = f"'{name}' ({new.label.split('(', 1)[1][:-1]}, replacing {old.label.split('(', 1)[1][:-1]})"
            self.check_replacement(name, old, new, loc)
            self.s.components[name] = spec
            self.models[name] = new

    def check_replacement(self, name, old: Model, new: Model, loc):
        """Every variable the wiring uses on ``old`` exists on ``new``, same causality, compatible unit."""
        for conn in self.doc.get("connections") or ():
            for end in (conn.a, conn.b):
                if not isinstance(end, str) or end.partition(".")[0] != name:
                    continue
                var = end.partition(".")[2]
                used = [f"{var}.tau", f"{var}.w"] if var in old.ports and var not in old.vars else [var]
                for n in used:
                    if n not in old.vars:
                        continue  # the connection check reports it
                    vo, vn = old.vars[n], new.vars.get(n)
                    where = f"connected at {conn.loc}"
                    if vn is None:
                        raise ScenarioError(f"replace {name}: {name}.{n} ({where}) is not a variable of "
                                            f"{new.label}{did_you_mean(n, new.vars)}", loc)
                    if vn.causality != vo.causality:
                        raise ScenarioError(f"replace {name}: {name}.{n} ({where}) is {_an(vo.causality)} "
                                            f"of {old.label} but {_an(vn.causality)} of {new.label}", loc)
                    uo, un = old.unit_of(vo), new.unit_of(vn)
                    if uo and un and uo != un:
                        try:
                            units.conversion(old.units.lookup(uo), new.units.lookup(un))
                        except units.UnitError as exc:
                            raise ScenarioError(f"replace {name}: {name}.{n} ({where}): {exc}", loc) from None

    # ----------------------------------------------------------------- connections
    def drive(self, key, what, loc):
        if key in self.driven:
            first, first_loc = self.driven[key]
            raise ScenarioError(f"input {'.'.join(key)} is driven twice: {what} here and {first} at "
                                f"{first_loc} (an input takes one connection or one signal)", loc)
        self.driven[key] = (what, loc)

    def scalar(self, a, b, loc, context=""):
        """Check one scalar connection between ``a`` and ``b`` (``(inst, var, v)``); return a Connection."""
        ma, mb = self.models[a[0]], self.models[b[0]]
        na, nb = f"{a[0]}.{a[1]}", f"{b[0]}.{b[1]}"
        ca, cb = a[2].causality, b[2].causality
        if ca == "output" and cb == "input":
            src, dst, msrc, mdst = a, b, ma, mb
        elif cb == "output" and ca == "input":
            src, dst, msrc, mdst = b, a, mb, ma
        elif ca == cb == "output":
            raise ScenarioError(f"{context}{na} and {nb} are both outputs: a connection goes from an output "
                                "to an input", loc)
        elif ca == cb == "input":
            raise ScenarioError(f"{context}{na} and {nb} are both inputs: a connection goes from an output "
                                "to an input", loc)
        else:
            odd, c = (na, ca) if ca not in ("input", "output") else (nb, cb)
            raise ScenarioError(f"{context}{odd} is {_an(c)}, not an input or output: only outputs and inputs "
                                "can be connected (change parameters with parameters: or events:)", loc)
        vs, vd = src[2], dst[2]
        ns, nd = f"{src[0]}.{src[1]}", f"{dst[0]}.{dst[1]}"
        if vs.type != vd.type:
            raise ScenarioError(f"{context}{ns} ({vs.type}) cannot drive {nd} ({vd.type}): different types", loc)
        qs, qd = msrc.quantity_of(vs), mdst.quantity_of(vd)
        us, ud = msrc.unit_of(vs), mdst.unit_of(vd)
        if qs and qd and qs != qd:
            raise ScenarioError(f"{context}{ns} ({qs}, {us or 'no unit'}) cannot be connected to {nd} "
                                f"({qd}, {ud or 'no unit'}): different quantities", loc)
        factor, offset = 1.0, 0.0
        if us and ud and us != ud:
            try:
                factor, offset = units.conversion(msrc.units.lookup(us), mdst.units.lookup(ud))
            except units.UnitError as exc:
                raise ScenarioError(f"{context}cannot connect {ns} [{us}] to {nd} [{ud}]: {exc}", loc) from None
        elif bool(us) != bool(ud) and (us or ud) not in ("1",):
            self.warn(f"{ns} [{us or 'no unit'}] -> {nd} [{ud or 'no unit'}]: one side declares no unit, "
                      "connected unconverted", loc)
        self.drive((dst[0], dst[1]), f"connected from {ns}", loc)
        return Connection(source=(src[0], src[1]), target=(dst[0], dst[1]), factor=factor, offset=offset,
                          location=loc)

    def connections(self):
        for conn in self.doc.get("connections") or ():
            loc = conn.loc
            a = self.ref(conn.a, loc, ports=True)
            b = self.ref(conn.b, loc, ports=True)
            pa, pb = a[2] is None, b[2] is None
            if pa != pb:
                port, var = (a, b) if pa else (b, a)
                raise ScenarioError(f"{port[0]}.{port[1]} is a port ({port[1]}.tau, {port[1]}.w) but "
                                    f"{var[0]}.{var[1]} is a variable: connect port to port or variable "
                                    "to variable", loc)
            if not pa:
                self.s.connections.append(self.scalar(a, b, loc))
                continue
            ma, mb = self.models[a[0]], self.models[b[0]]
            context = f"port {a[0]}.{a[1]} -> {b[0]}.{b[1]}: "
            for q in ("tau", "w"):
                va, vb = f"{a[1]}.{q}", f"{b[1]}.{q}"
                self.s.connections.append(self.scalar((a[0], va, ma.vars[va]), (b[0], vb, mb.vars[vb]), loc,
                                                      context))
            fa, fb = ma.ports[a[1]], mb.ports[b[1]]
            if fa and fb and fa == fb:
                raise ScenarioError(f"{context}both ports are '{fa}' ports (tau*w = power "
                                    f"{'leaving' if fa == 'out' else 'entering'} each component): connect an "
                                    "'out' port to an 'in' port", loc)
            self.shadow_pair(a, b, ma, mb, loc)
            upstream_first = fa == "out" or fb == "in" or (fa is None and fb is None)
            up, down = ((a[0], a[1]), (b[0], b[1])) if upstream_first else ((b[0], b[1]), (a[0], a[1]))
            self.s.bonds.append(PowerBond(upstream=up, downstream=down, location=loc))

    def shadow_pair(self, a, b, ma, mb, loc):
        """``<port>.J`` and ``<port>.a`` from the inertia side of a port connection to the compliance side,
        when both offer them (``components.shadow``): kept apart, for ``algorithm: shadow_inertias``."""
        for src, dst, msrc, mdst in ((a, b, ma, mb), (b, a, mb, ma)):
            names = [f"{src[1]}.{q}" for q in ("J", "a")], [f"{dst[1]}.{q}" for q in ("J", "a")]
            if all(msrc.vars.get(n) is not None and msrc.vars[n].causality == "output" for n in names[0]) and \
                    all(mdst.vars.get(n) is not None and mdst.vars[n].causality == "input" for n in names[1]):
                self.s.shadow_connections += [Connection(source=(src[0], out), target=(dst[0], inp), location=loc)
                                              for out, inp in zip(*names)]

    # ----------------------------------------------------------------- signals
    def signals(self):
        if not self.doc.get("signals"):
            return
        sigs = need_map(self.doc["signals"], self.doc.vloc("signals"), "signals:")
        for target, spec in sigs.items():
            loc = sigs.kloc(target)
            inst, var, v = self.ref(target, loc)
            model = self.models[inst]
            if v.causality != "input":
                hint = (" (change a tunable parameter with events:, set it with parameters:)"
                        if v.causality == "parameter" else "")
                raise ScenarioError(f"signals drive inputs, but {inst}.{var} is {_an(v.causality)}{hint}", loc)
            if v.type != "Real":
                raise ScenarioError(f"signals drive Real inputs, but {inst}.{var} is {v.type}", loc)
            function = self.signal(spec, sigs.vloc(target), f"{inst}.{var}", model, v)
            if isinstance(spec, Map) and "lead" in spec:  # any kind: the input at t gets the value at t + lead
                function = sig.with_lead(function, self.time(spec["lead"], spec.vloc("lead"),
                                                             f"signal {inst}.{var}: lead"))
            self.drive((inst, var), "driven by a signal", loc)
            self.s.signals.append(Signal(target=(inst, var), function=function, description=str(function),
                                         location=loc))

    def signal(self, spec, loc, name, model: Model, v):
        """The signal of one ``signals:`` entry: a bare value (a constant) or ``{kind: ...}`` of a kind in
        ``cosim.signals.KINDS``, read by that kind's ``from_scenario``."""
        read = _SignalReader(self, name, model, v, spec, loc)
        if not isinstance(spec, Map):  # a bare value: a constant
            return sig.Constant(read.value(spec, loc))
        kinds = [k for k in spec if isinstance(k, str) and k in sig.KINDS]
        if len(kinds) != 1:
            for key in spec:
                if key not in sig.KINDS and key not in SIGNAL_COMMON_KEYS and all(
                        key not in cls.KEYS for cls in sig.KINDS.values()):
                    raise ScenarioError(f"unknown signal kind '{key}'{did_you_mean(key, sig.KINDS)} "
                                        f"(kinds: {', '.join(sig.KINDS)})", spec.kloc(key))
            raise ScenarioError(f"signal {name}: give exactly one of {', '.join(sig.KINDS)}"
                                + (f" (found {', '.join(kinds)})" if kinds else ""), loc)
        cls = sig.KINDS[kinds[0]]
        check_keys(spec, (cls.kind,) + SIGNAL_COMMON_KEYS + tuple(cls.KEYS), f"a {cls.kind} signal")
        read.check_unit()
        body, bloc = spec[cls.kind], spec.vloc(cls.kind)
        read.bloc = bloc
        try:
            return cls.from_scenario(body, spec, read)
        except sig.SignalError as exc:
            raise ScenarioError(f"signal {name}: {exc}", bloc) from None

    # ----------------------------------------------------------------- events
    def events(self):
        if not self.doc.get("events"):
            return
        evs = need_seq(self.doc["events"], self.doc.vloc("events"), "events:")
        active = set()
        found = []
        for i, ev in enumerate(evs):
            eloc = evs.iloc(i)
            ev = need_map(ev, eloc, "an event")
            check_keys(ev, EVENT_KEYS, "an event")
            if "at" not in ev:
                raise ScenarioError("an event needs at: (its time, e.g. at: 5 s)", eloc)
            t = self.time(ev["at"], ev.vloc("at"), "at")
            actions = [a for a in EVENT_ACTIONS if a in ev]
            if not actions:
                raise ScenarioError(f"an event needs an action: {', '.join(EVENT_ACTIONS)}", eloc)
            for action in actions:
                body, bloc = ev[action], ev.vloc(action)
                if action == "reset":
                    if isinstance(body, str):
                        body = Seq(bloc, [body], [bloc])
                    items = need_seq(body, bloc, "reset:")
                    pairs = [(x, items.iloc(k), None) for k, x in enumerate(items)]
                else:
                    items = need_map(body, bloc, f"{action}:")
                    pairs = [(x, items.kloc(x), (items[x], items.vloc(x))) for x in items]
                for target, tloc, val in pairs:
                    inst, var, v = self.ref(target, tloc)
                    model = self.models[inst]
                    if v.causality == "parameter":
                        if v.variability != "tunable":
                            raise ScenarioError(f"{inst}.{var} is a {v.variability} parameter: only inputs and "
                                                "tunable parameters change during a run (set it in "
                                                "parameters:)", tloc)
                    elif v.causality != "input":
                        raise ScenarioError(f"events change inputs and tunable parameters, but {inst}.{var} is "
                                            f"{_an(v.causality)}", tloc)
                    value = None
                    if val is not None:
                        value = self.typed_value(val[0], v, model, val[1], f"{inst}.{var}",
                                                 difference=action == "bias", check_range=action != "bias")
                    found.append((t, i, Event(time=t, action=action, target=(inst, var), value=value,
                                              location=tloc)))
        found.sort(key=lambda e: (e[0], e[1]))
        for t, _, e in found:
            if e.action in ("override", "bias"):
                active.add(e.target)
            elif e.action == "reset":
                if e.target not in active:
                    self.warn(f"reset of {'.'.join(e.target)} at {_g(t)} s: nothing overrides or biases it "
                              "before", e.location)
                active.discard(e.target)
            self.s.events.append(e)

    # ----------------------------------------------------------------- stop, algorithm, output
    def stop(self):
        if "start_time" in self.doc:
            self.s.start_time = self.time(self.doc["start_time"], self.doc.vloc("start_time"), "start_time")
        if "stop" not in self.doc:
            raise ScenarioError("the scenario needs stop: (at least its time, e.g. stop: {time: 10 s})",
                                self.doc.loc)
        stop, sloc = self.doc["stop"], self.doc.vloc("stop")
        check_keys(stop, STOP_KEYS, "stop:")
        if "time" not in stop:
            raise ScenarioError("stop: needs time: (the latest stop time, e.g. time: 20 s)", sloc)
        self.s.stop_time = self.time(stop["time"], stop.vloc("time"), "stop: time")
        if not self.s.stop_time > self.s.start_time:
            raise ScenarioError(f"stop time {_g(self.s.stop_time)} s must be after the start time "
                                f"{_g(self.s.start_time)} s", stop.vloc("time"))
        when = stop.get("when") or ()
        wloc = stop.vloc("when")
        if isinstance(when, str):
            when = Seq(wloc, [when], [wloc])
        when = need_seq(when, wloc, "stop: when") if when else ()
        for k, text in enumerate(when):
            cloc = when.iloc(k)
            variable, op, threshold = self.condition(text, cloc, "stop condition")
            self.s.stop_conditions.append(StopCondition(text=text.strip(), variable=variable, op=op,
                                                        threshold=threshold, location=cloc))
        for e in self.s.events:
            if not self.s.start_time <= e.time <= self.s.stop_time:
                self.warn(f"event at {_g(e.time)} s is outside the run [{_g(self.s.start_time)}, "
                          f"{_g(self.s.stop_time)}] s and never happens", e.location)

    def condition(self, text, cloc, what: str) -> tuple:
        """``((instance, variable), op, threshold)`` of a condition ``'instance.variable <op> value [unit]'``
        (a stop condition, the refinement's), the threshold in the variable's declared unit."""
        m = _split_condition(text) if isinstance(text, str) else None
        if not m:
            raise ScenarioError(f"{what} must read 'instance.variable <op> value [unit]' with <op> one "
                                f"of {' '.join(OPERATORS)}, not {kind_of(text)}", cloc)
        inst, var, v = self.ref(m[0], cloc)
        model = self.models[inst]
        if v.type == "String":
            raise ScenarioError(f"{what} on a String variable {inst}.{var}", cloc)
        if v.type == "Real":
            threshold = self.quantity(m[2], cloc, model.unit_of(v), model.units, what=f"{what} {kind_of(text)}")
        else:
            raw = m[2].lower()
            booleans = {"true": 1.0, "false": 0.0}
            threshold = booleans[raw] if raw in booleans else self.quantity(raw, cloc, None,
                                                                            what=f"{what} {kind_of(text)}")
        return (inst, var), m[1], threshold

    def refine(self, a, alg):
        """``refine:`` (docs/scenarios.md, "algorithm"): shorter multi-rate steps while a condition holds."""
        if a.get("refine") in (None, False):
            return
        loc = a.vloc("refine")
        r = need_map(a["refine"], loc, "refine:")
        check_keys(r, REFINE_KEYS, "refine:")
        if "when" not in r:
            raise ScenarioError("refine: needs when: (a condition, e.g. when: gearbox.shift_in_progress > 0.5)", loc)
        if not any(c.step_multiple > 1 for c in self.s.components.values()):
            raise ScenarioError("refine: no component has step_multiple > 1 (refine shortens multi-rate steps)", loc)
        text = r["when"]
        variable, op, threshold = self.condition(text, r.vloc("when"), "refine: when")
        multiple = r.get("step_multiple", 1)
        if isinstance(multiple, bool) or not isinstance(multiple, int) or multiple < 1:
            raise ScenarioError(f"refine: step_multiple must be a whole number >= 1, not {kind_of(multiple)}",
                                r.vloc("step_multiple"))
        hold = self.time(r["hold"], r.vloc("hold"), "refine: hold") if "hold" in r else 0.0
        if not hold >= 0.0:
            raise ScenarioError(f"refine: hold must not be negative, not {_g(hold)} s", r.vloc("hold"))
        alg.refine = RefineSpec(text.strip(), variable, op, threshold, multiple, hold, loc)

    def algorithm(self):
        alg = AlgorithmSpec()
        self.s.algorithm = alg
        if not self.doc.get("algorithm"):
            return
        a = need_map(self.doc["algorithm"], self.doc.vloc("algorithm"), "algorithm:")
        check_keys(a, ALGORITHM_KEYS, "algorithm:")
        if "method" in a:
            method = a["method"]
            if not isinstance(method, str) or method not in ALGORITHMS:
                raise ScenarioError(f"unknown method {method!r}{did_you_mean(method, ALGORITHMS)} "
                                    f"(methods: {', '.join(ALGORITHMS)})", a.vloc("method"))
            alg.method = method
        if "step" in a:
            alg.step = self.time(a["step"], a.vloc("step"), "algorithm: step", positive=True)
        if "extrapolation" in a:
            x = a["extrapolation"]
            if isinstance(x, bool) or x not in EXTRAPOLATION_ORDERS:
                *lower, highest = EXTRAPOLATION_ORDERS
                raise ScenarioError(f"extrapolation is the order {', '.join(map(str, lower))} or {highest}, "
                                    f"not {x!r}", a.vloc("extrapolation"))
            alg.extrapolation = int(x)
        if "adaptive" in a and a["adaptive"] not in (None, False):
            ad = a["adaptive"]
            if ad is True:
                ad = Map(a.vloc("adaptive"))
            ad = need_map(ad, a.vloc("adaptive"), "adaptive:")
            check_keys(ad, ADAPTIVE_KEYS, "adaptive:")
            out = adaptive_settings(alg.step)
            for key in ("tolerance", "safety"):
                if key in ad:
                    out[key] = self.quantity(ad[key], ad.vloc(key), None, what=f"adaptive: {key}")
                    if not (out[key] > 0 if key == "tolerance" else 0 < out[key] < 1):
                        raise ScenarioError(f"adaptive: {key} must be "
                                            + ("positive" if key == "tolerance" else "between 0 and 1"), ad.vloc(key))
            for key in ("min_step", "max_step"):
                if key in ad:
                    out[key] = self.time(ad[key], ad.vloc(key), f"adaptive: {key}", positive=True)
            if not out["min_step"] <= alg.step <= out["max_step"]:
                raise ScenarioError(f"adaptive: need min_step <= step <= max_step "
                                    f"({_g(out['min_step'])} s, {_g(alg.step)} s, {_g(out['max_step'])} s)",
                                    a.vloc("adaptive"))
            alg.adaptive = out
        self.loops(a, alg)
        if "shadow_inertias" in a:
            value, loc = a["shadow_inertias"], a.vloc("shadow_inertias")
            if not isinstance(value, bool):
                raise ScenarioError(f"shadow_inertias: true or false, not {value!r}", loc)
            if value:
                if alg.method != "gauss-seidel":
                    raise ScenarioError("shadow_inertias: only with method: gauss-seidel (the compliances step "
                                        "before the inertias)", loc)
                if not self.s.shadow_connections:
                    raise ScenarioError("shadow_inertias: no port connection offers it (an inertia port with "
                                        "<port>.J and <port>.a outputs to a compliance port with those inputs)",
                                        loc)
                for c in self.s.shadow_connections:
                    (a_name, _), (b_name, _) = c.source, c.target
                    ma, mb = self.s.components[a_name].step_multiple, self.s.components[b_name].step_multiple
                    if ma != mb:
                        raise ScenarioError(f"shadow_inertias: {a_name} (step_multiple {ma}) and {b_name} "
                                            f"(step_multiple {mb}) are coupled with shadows: they must step "
                                            "together", loc)
            alg.shadow_inertias = value
        self.refine(a, alg)
        span = self.s.stop_time - self.s.start_time
        if alg.step > span:
            raise ScenarioError(f"algorithm: step {_g(alg.step)} s is longer than the run ({_g(span)} s)",
                                a.vloc("step"))

    def loops(self, a, alg):
        """``loops:`` and ``jacobi_groups:`` (docs/scenarios.md, "algorithm")."""
        if "loops" in a:
            loops = a["loops"]
            if loops not in LOOPS:
                raise ScenarioError(f"unknown loops {loops!r}{did_you_mean(str(loops), LOOPS)} (one of: {', '.join(LOOPS)})",
                                    a.vloc("loops"))
            if alg.method != "gauss-seidel":
                raise ScenarioError("loops: only with method: gauss-seidel (Jacobi steps everything together)",
                                    a.vloc("loops"))
            alg.loops = loops
        if "jacobi_groups" not in a or a["jacobi_groups"] in (None, []):
            return
        loc = a.vloc("jacobi_groups")
        if alg.loops != "sweep":
            raise ScenarioError("jacobi_groups: only with loops: sweep", loc)
        groups = a["jacobi_groups"]
        if not isinstance(groups, list) or not all(isinstance(g, list) for g in groups):
            raise ScenarioError("jacobi_groups: a list of lists of component names, e.g. [[engine, converter]]", loc)
        seen = set()
        names = list(self.s.components)
        for group in groups:
            if len(group) < 2:
                raise ScenarioError(f"jacobi_groups: a group needs two or more components, not {units.short(group)}",
                                    loc)
            for name in group:
                if not isinstance(name, str) or name not in self.s.components:
                    raise ScenarioError(f"jacobi_groups: no component {kind_of(name)}{did_you_mean(str(name), names)}",
                                        loc)
                if name in seen:
                    raise ScenarioError(f"jacobi_groups: {name!r} is in two groups", loc)
                seen.add(name)
        alg.jacobi_groups = [list(g) for g in groups]

    def output(self):
        out = OutputSpec()
        self.s.output = out
        o = self.doc.get("output")
        o = need_map(o, self.doc.vloc("output"), "output:") if o else Map(self.doc.loc)
        check_keys(o, OUTPUT_KEYS, "output:")
        self.output_loc = o.vloc("interval")
        if "interval" in o:
            out.interval = self.time(o["interval"], o.vloc("interval"), "output: interval", positive=True)
            span = self.s.stop_time - self.s.start_time
            if out.interval > span:
                raise ScenarioError(f"output: interval {_g(out.interval)} s is longer than the run ({_g(span)} s)",
                                    o.vloc("interval"))
            ratio = out.interval / self.s.algorithm.step
            if math.isfinite(ratio) and (ratio < 1 - 1e-9 or abs(ratio - round(ratio)) > 1e-6):
                self.warn(f"output interval {_g(out.interval)} s is not a multiple of the step "
                          f"{_g(self.s.algorithm.step)} s", o.vloc("interval"))
        recorded = []

        def add(key):
            if key not in recorded:
                recorded.append(key)

        if "variables" in o and o["variables"]:
            items = o["variables"]
            if isinstance(items, str):
                items = Seq(o.vloc("variables"), [items], [o.vloc("variables")])
            items = need_seq(items, o.vloc("variables"), "output: variables")
            for k, pattern in enumerate(items):
                for key in self.expand(pattern, items.iloc(k)):
                    add(key)
        else:
            for name, model in self.models.items():
                outputs = [v for v in model.md.modelVariables if v.causality == "output"]
                texts = [v.name for v in outputs if v.type == "String"]
                if texts and not model.port_variables():
                    self.warn(f"{name}: String output{'s' if len(texts) > 1 else ''} {', '.join(texts)} not "
                              "recorded (the results hold numbers, as fmpy's CSV does)", self.doc.loc)
                for n in model.port_variables() or [v.name for v in outputs if v.type != "String"]:
                    add((name, n))
        if "plot" in o and o["plot"]:
            panels = need_seq(o["plot"], o.vloc("plot"), "output: plot")
            for k, panel in enumerate(panels):
                ploc = panels.iloc(k)
                if isinstance(panel, str):
                    panel = Seq(ploc, [panel], [ploc])
                panel = need_seq(panel, ploc, "a plot panel")
                names = []
                for j, item in enumerate(panel):
                    for key in self.expand(item, panel.iloc(j)):
                        add(key)
                        names.append(".".join(key))
                out.plot.append(names)
        for c in self.s.stop_conditions:
            add(c.variable)
        out.variables = recorded

    def expand(self, pattern, loc) -> list:
        """A variable, a port (both its variables) or a wildcard (``engine.*``) -> [(inst, var)]."""
        if not isinstance(pattern, str):
            raise ScenarioError(f"expected 'instance.variable' (wildcards * ? allowed), not {kind_of(pattern)}", loc)
        pattern = pattern.strip()
        if any(ch in pattern for ch in "*?["):
            hits = [(inst, v.name) for inst, m in self.models.items() for v in m.md.modelVariables
                    if v.type != "String" and fnmatch.fnmatchcase(f"{inst}.{v.name}", pattern)]
            if not hits:
                everything = [f"{i}.{n}" for i, m in self.models.items() for n in m.vars]
                raise ScenarioError(f"'{pattern}' matches no variable{did_you_mean(pattern, everything)}", loc)
            return hits
        inst, name, v = self.ref(pattern, loc, ports=True)
        if v is None:
            return [(inst, f"{name}.tau"), (inst, f"{name}.w")]
        if v.type == "String":
            raise ScenarioError(f"{pattern} is a String variable: the results hold numbers (fmpy's CSV "
                                "convention), so String variables are not recorded", loc)
        return [(inst, name)]

    def cycle(self):
        """``cycle:`` (drive-cycle results; after ``output:``, whose recording it extends): cosim.cycle_key."""
        self.s.cycle = cycle_key.parse(self, self.doc)

    def unconnected(self):
        shadowed = {c.target for c in self.s.shadow_connections} if self.s.algorithm.shadow_inertias else set()
        for inst, model in self.models.items():
            for v in model.md.modelVariables:
                if v.causality == "input" and (inst, v.name) not in self.driven and (inst, v.name) not in shadowed:
                    self.s.unconnected_inputs.append((inst, v.name))

    def run(self) -> Scenario:
        d = self.doc.get("description", "")
        if d is not None and not isinstance(d, str):
            raise ScenarioError("description: must be text", self.doc.vloc("description"))
        self.s.description = one_line(" ".join((d or "").split()), limit=100_000)  # no terminal escapes
        self.components()
        self.replacements()
        self.component_overrides()
        self.connections()
        self.signals()
        self.events()
        self.stop()
        self.algorithm()
        self.output()
        self.cycle()
        self.limits()
        self.signal_ranges()
        self.unconnected()
        return self.s

    def signal_ranges(self):
        """A signal that leaves its input's declared range within the run (the FMU would refuse the step
        that gets there, the run stopping after minutes of a drive cycle), refused here with the values:
        the signal's extremes between the input's ``override``/``bias``/``reset`` events, with the
        override and the bias in force in each of those spans."""
        s = self.s
        for signal in s.signals:
            inst, var = signal.target
            v = self.models[inst].vars[var]
            low, high = fmu_file.declared_range(v)
            for a, b, override, bias, where in self._modified_spans(signal):
                span = (override, override) if override is not None else signal.function.extremes(a, b)
                if span is None or low <= span[0] + bias and span[1] + bias <= high:
                    continue
                u = _unit_suffix(self.models[inst].unit_of(v))
                what = f"signal {inst}.{var} ({signal.description})" + (
                    f" with the event at {_g(a)} s" if where is not None else "")
                raise ScenarioError(f"{what} takes values from {_g(span[0] + bias)} to {_g(span[1] + bias)}{u} in "
                                    f"[{_g(a)}, {_g(b)}] s, outside the input's declared range "
                                    f"[{_g(low)}, {_g(high)}]{u}", where or signal.location)

    def _modified_spans(self, signal):
        """``(start, end, override, bias, event location)`` spans of the run between the events that
        override, bias or reset ``signal``'s input (``cosim.events``: override and bias held until a reset)."""
        s = self.s
        t, override, bias, where = s.start_time, None, 0.0, None
        for ev in sorted((e for e in s.events if tuple(e.target) == tuple(signal.target)
                          and e.action in ("override", "bias", "reset")), key=lambda e: e.time):
            if ev.time > s.stop_time:
                break
            if ev.time > t:
                yield t, ev.time, override, bias, where
                t = ev.time
            if ev.action == "override":
                override = float(ev.value)
            elif ev.action == "bias":
                bias = float(ev.value)
            else:
                override, bias = None, 0.0
            where = ev.location if ev.action != "reset" else None
        yield t, s.stop_time, override, bias, where

    def limits(self):
        """What the master would refuse or never finish, refused here so ``check`` says it (MAX_STEPS, ...)."""
        s, alg = self.s, self.s.algorithm
        a = self.doc["algorithm"] if isinstance(self.doc.get("algorithm"), Map) else Map(self.doc.loc)
        stop_loc = self.doc["stop"].vloc("time")
        step_loc = a.vloc("step") if "step" in a else stop_loc
        span = s.stop_time - s.start_time
        if not math.isfinite(span):
            raise ScenarioError(f"the run from {_g(s.start_time)} s to {_g(s.stop_time)} s is too long for a "
                                "floating-point time", stop_loc)
        t_max = max(abs(s.start_time), abs(s.stop_time))
        steps = [("algorithm: step", alg.step, step_loc)]
        if alg.adaptive:
            ad = a["adaptive"] if isinstance(a.get("adaptive"), Map) else Map(a.vloc("adaptive"))
            steps.append(("adaptive: min_step", alg.adaptive["min_step"],
                          ad.vloc("min_step") if "min_step" in ad else a.vloc("adaptive")))
        if s.output.interval is not None:
            steps.append(("output: interval", s.output.interval, self.output_loc))
        for what, h, loc in steps:
            if h < TIME_RESOLUTION * t_max:
                raise ScenarioError(f"{what} {_g(h)} s is below the time resolution of this run "
                                    f"({_g(TIME_RESOLUTION * t_max)} s at t = {_g(t_max)} s)", loc)
        for what, h, loc, most in (("steps", alg.step, step_loc, MAX_STEPS),
                                   ("output points", s.output.interval, self.output_loc, MAX_ROWS)):
            if h is not None and span / h > most:
                raise ScenarioError(f"{_g(span)} s in steps of {_g(h)} s make {_g(span / h)} {what}, more than "
                                    f"the {most:.0e} a run may take", loc)
        for name, c in s.components.items():
            if c.step_multiple > 1 and c.step_multiple > span / alg.step:  # int > float: exact, no overflow
                raise ScenarioError(f"{name}.step_multiple {kind_of(c.step_multiple)} times the step {_g(alg.step)} s "
                                    f"is longer than the run ({_g(span)} s): {name} would never step",
                                    self.multiple_loc.get(name, c.location))
        for x in s.signals:  # e.g. a sine whose phase 2 pi f t overflows by the stop time
            for t in (s.start_time, s.stop_time):
                try:
                    finite = math.isfinite(x.function(t))
                except (ValueError, OverflowError):  # math.sin(inf)
                    finite = False
                if not finite:
                    raise ScenarioError(f"signal {'.'.join(x.target)} has no finite value at t = {_g(t)} s",
                                        x.location)
        if alg.adaptive:  # what cosim.algorithms.StepControl refuses at the start of a run
            multi = [n for n, c in s.components.items() if c.step_multiple > 1]
            if multi:
                raise ScenarioError(f"adaptive: step-size control and multi-rate cannot be combined "
                                    f"({multi[0]} has step_multiple {s.components[multi[0]].step_multiple})",
                                    a.vloc("adaptive"))
            cannot = [n for n, m in self.models.items() if not m.md.coSimulation.canGetAndSetFMUstate]
            if cannot:
                raise ScenarioError(f"adaptive: rejected steps are rolled back with fmi2GetFMUstate/"
                                    f"fmi2SetFMUstate, which {self.models[cannot[0]].label} cannot do "
                                    "(canGetAndSetFMUstate is not true); use a fixed step", a.vloc("adaptive"))


def _split_condition(text: str):
    """``"car.speed >= 100 km/h"`` -> ``("car.speed", ">=", "100 km/h")``, or None.

    The variable is the text before the first of ``< > =`` and has no blank; the
    operator is the longest of OPERATORS there; the value is the rest, not empty.
    A scan, not a regular expression: linear in the length of the text.
    """
    text = text.strip()
    i = min((k for k in (text.find(c) for c in "<>=") if k >= 0), default=-1)
    if i <= 0:
        return None
    name = text[:i].strip()
    op = next((o for o in OPERATORS if text.startswith(o, i)), None)
    value = text[i + len(op):].strip() if op else ""
    if not name or any(c.isspace() for c in name) or not value:
        return None
    return name, op, value


def _g(x: float) -> str:
    return f"{x:.6g}"


def _log_stderr(text: str) -> None:
    print(text, file=sys.stderr, flush=True)


def build_scenario(document, path=None, build: bool = True, log=_log_stderr, overrides=None) -> Scenario:
    """The checked :class:`Scenario` of a scenario document: what the YAML loader, the SSP importer and a
    script that writes its scenario as a dict all go through.

    ``document``: a :class:`cosim.document.Map` (from :func:`load_document` or the SSP importer) or plain
    Python data (a dict with the keys of a scenario file, values as a file writes them: ``"1800 kg"``);
    ``path``: the file it stands for (relative FMU, CSV and ``extends:`` paths start from its folder;
    default: a ``<dict>`` in the current directory). ``overrides``: ``{"car.m": "1800 kg", ...}`` or
    ``["car.m=1800 kg", ...]`` over the document (``cosim.overrides``). ``build``: build registry
    components that are missing or stale (``log`` reports each build). Raises
    :class:`~cosim.errors.ScenarioError` (``"file:line: message"``).
    """
    where = Path(path).resolve() if path is not None else Path.cwd() / "<dict>"
    if not isinstance(document, Map):
        if not isinstance(document, dict):
            raise ScenarioError(f"a scenario is a mapping of its keys, not {kind_of(document)}", Location(str(where)))
        document = prepare(located(document, Location(str(where))), where)
    changes = parse_overrides(overrides) if overrides else []
    apply_to_document(document, changes)
    return _Builder(document, where, build, log, [o for o in changes if not o.on_document]).run()


def load_scenario(path, build: bool = True, log=_log_stderr, overrides=None) -> Scenario:
    """Load, merge (``extends:``), resolve and check a scenario file (:func:`build_scenario` of its document).

    ``build``: build registry components that are missing or stale (``log``
    reports each build); with ``build=False`` a missing FMU is an error.
    ``overrides``: changes over the file (``cosim.overrides``).
    Raises :class:`~cosim.errors.ScenarioError` (``"file:line: message"``).
    """
    path = Path(path)
    return build_scenario(load_document(path), path, build, log, overrides)

