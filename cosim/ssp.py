"""SSP 1.0 (System Structure and Parameterization) export and import.

    from powertrain_cosim.cosim import ssp
    report = ssp.export_ssp("scenarios/wot_launch.yaml", "results/wot_launch.ssp")
    report.dropped                     # what SSP cannot carry (each also a SSPExportWarning)
    scenario = ssp.load_ssp("results/wot_launch.ssp")   # -> cosim.spec.Scenario, runs with cosim.master.run

Command line: ``ptcosim export-ssp scenario.yaml -o out.ssp`` and
``ptcosim run system.ssp`` (``cosim.load_scenario`` dispatches on the suffix).
``docs/third_party_tools.md`` (SSP sections) shows the commands for ecos,
libcosim and fmpy.

**Archive** (SSP 1.0, section 8): a zip with ``SystemStructure.ssd`` at the
root and ``resources/`` holding the FMUs and one parameter set file
``resources/<instance>.ssv`` per component, bound at the component
(``ssd:ParameterBindings/ssd:ParameterBinding source="resources/<instance>.ssv"``,
names relative to the component). Every ``.ssv`` holds one
``ssv:ParameterSet`` named after the scenario (its file stem), so ecos
collects them into one named parameter set (``--parameterSet <name>``),
libcosim applies each component's first set, and our import applies them all.

**What the export writes.** One ``ssd:Component`` per instance
(``type="application/x-fmu-sharedlibrary"``, ``source="resources/<X>.fmu"``)
with a ``ssd:Connector`` for every variable that is connected, given a
value or recorded: ``kind`` = the FMI 2.0 causality (input, output,
parameter; the SSD schema requires the two to match), type ``ssc:Real``
(with ``unit``), ``ssc:Integer``, ``ssc:Boolean`` or ``ssc:String``. One
``ssd:Connection`` per scalar connection of the master (a port connection
is its two scalar connections, ``tau`` one way and ``w`` the other). Where
the master converts (``target = factor*source + offset``, units that differ)
the connection carries ``ssc:LinearTransformation`` with that factor and
offset and ``suppressUnitConversion="true"``: by the SSP text (attribute
``suppressUnitConversion`` in SystemStructureDescription.xsd) a tool that
converts units would otherwise apply the unit conversion *and then* the
transformation; with the flag the transformation replaces it, so tools that
convert units and tools that do not (ecos, libcosim) compute the same.
``ssd:Units`` defines every unit used, copied from the FMU's own
``<UnitDefinitions>`` (SSP's ``ssc:BaseUnit`` has FMI 2.0's meaning:
``value_in_base = factor*value + offset``). ``ssd:DefaultExperiment``
carries ``startTime``/``stopTime`` and, since SSP 1.0 has no step size,
the OSP annotation libcosim reads (``com.opensimulationplatform``,
``osp:FixedStepAlgorithm baseStepSize``). A multi-rate component's
``step_multiple`` becomes an ``osp:StepSizeHint`` (libcosim honours it).

**What SSP cannot carry** (each item is listed in ``ExportReport.dropped``
and warned with :class:`SSPExportWarning`; ``strict=True`` refuses instead):

* signals: a ``constant`` signal becomes the start value of its input in
  the ``.ssv`` (set before initialisation, never changed: what a constant
  does); any other signal is exported as its value at the start time, held
  (a warning names it);
* events (``set``/``override``/``bias``/``reset``): dropped;
* stop conditions: dropped, the run goes to the stop time;
* the algorithm: SSP 1.0 has none. SSP tools (ecos, libcosim, fmpy's
  ``simulate_ssp``) step fixed-step Jacobi with zero-order hold; a
  Gauss-Seidel order, input extrapolation or adaptive stepping is dropped
  (the step size goes into the OSP annotation);
* ``output:`` (what is recorded, the plots): not carried, except that the
  recorded outputs get connectors so tools that record connectors show them.

Start values of states (``initial="exact"`` locals, e.g. an inertia's speed)
go into the ``.ssv`` too; SSP has no connector for them (libcosim ignores
parameters that are neither inputs nor parameters, with a warning; ecos
and fmpy set them by name).

**Import** (:func:`load_ssp`): the SSD is validated against the SSP 1.0
schemas fmpy ships, then turned into the same document the YAML loader
builds from a scenario file, so every check of ``docs/scenarios.md`` applies
(causality, types, quantities, ranges, inputs driven twice) and errors name
``<file>.ssp!/SystemStructure.ssd:<line>``. Components come from their
``source`` (relative to the SSD); each connection's factor and offset are
the unit conversion between its connectors' units (unless
``suppressUnitConversion``) followed by its ``ssc:LinearTransformation``;
parameter bindings (component-level with or without ``prefix``, system-level
with ``<component>.<variable>`` names, from ``.ssv`` files or inline
``ssd:ParameterValues``) become start values, converted from the value's
unit (the ``.ssv``'s ``ssv:Units``, the SSD's ``ssd:Units`` or the
built-in table) to the FMU's; bindings are applied in document order (a
later one overrides). The default experiment gives start and stop time,
the OSP annotation (if any) the step; the algorithm is the master's default
(Jacobi, zero-order hold), what SSP tools do. A pair of identity
connections ``a.p.tau``/``a.p.w`` <-> ``b.q.tau``/``b.q.w`` becomes a port
connection (a power bond in the run summary). Not supported (refused with
a message): nested systems, system-level connectors, parameter mappings
(``.ssm``), signal dictionaries, non-FMU components.
"""
from __future__ import annotations

import atexit
import math
import shutil
import tempfile
import warnings
import zipfile
from dataclasses import dataclass, field
from pathlib import Path

from . import units
from .bounded_read import FileReadError, read_bounded_bytes
from .document import ConnectionEntry, Map, Seq
from .errors import ScenarioError, did_you_mean
from .output_file import output_file
from .spec import Location, Scenario
from .zip_archive import check_members

SSD_NS = "http://ssp-standard.org/SSP1/SystemStructureDescription"
SSC_NS = "http://ssp-standard.org/SSP1/SystemStructureCommon"
SSV_NS = "http://ssp-standard.org/SSP1/SystemStructureParameterValues"
OSP_NS = "http://opensimulationplatform.com/SSP/OSPAnnotations"
OSP_ANNOTATION = "com.opensimulationplatform"
PTCOSIM_ANNOTATION = "org.ptcosim.export"
PTC_NS = "urn:ptcosim:ssp-export"  # the list of what the export dropped (an ssc:Annotation on the root)
NS = {"ssd": SSD_NS, "ssc": SSC_NS, "ssv": SSV_NS, "osp": OSP_NS}
FMU_TYPE = "application/x-fmu-sharedlibrary"
SSD_NAME = "SystemStructure.ssd"

__all__ = ["export_ssp", "load_ssp", "ExportReport", "SSPExportWarning", "schema_dir", "validate",
           "SSD_NAME"]


class SSPExportWarning(UserWarning):
    """Something of the scenario that SSP 1.0 cannot carry was dropped or approximated."""


@dataclass
class ExportReport:
    """What :func:`export_ssp` wrote and what it could not carry."""

    path: Path                                   # the .ssp written
    parameter_set: str                           # the name of the ssv:ParameterSet in every .ssv
    dropped: list = field(default_factory=list)  # one line per item not carried (or approximated)
    start_values: dict = field(default_factory=dict)  # instance -> {variable: value (declared unit)}
    step: float = 1e-3                           # the communication step written as OSP annotation
    notes: list = field(default_factory=list)    # carried, but some tool will not do what the master does


# =========================================================================== schemas
def schema_dir() -> Path:
    """The SSP 1.0 XML schemas that fmpy ships (``fmpy/ssp/schema``)."""
    import fmpy.ssp

    return Path(fmpy.ssp.__file__).resolve().parent / "schema"


_SCHEMAS = {}


def validate(root_or_bytes, kind: str = "ssd") -> list:
    """Schema errors (``"line N: message"``) of an SSD (``kind="ssd"``) or SSV (``"ssv"``) document."""
    from lxml import etree

    name = {"ssd": "SystemStructureDescription.xsd", "ssv": "SystemStructureParameterValues.xsd"}[kind]
    if name not in _SCHEMAS:
        _SCHEMAS[name] = etree.XMLSchema(etree.parse(str(schema_dir() / name)))
    schema = _SCHEMAS[name]
    root = etree.fromstring(root_or_bytes) if isinstance(root_or_bytes, (bytes, str)) else root_or_bytes
    if schema.validate(root):
        return []
    return [f"line {e.line}: {e.message}" for e in schema.error_log]


# =========================================================================== units
def _ssp_unit_attributes(unit_name: str, model) -> dict:
    """``ssc:BaseUnit`` attributes of ``unit_name`` (the FMU's definition, else the built-in table).

    SSP's BaseUnit means what FMI 2.0's does: ``value_in_base = factor * value + offset``.
    """
    u = _fmu_unit(model, unit_name)
    factor, offset = units.fmi_base_factor_offset(u)
    out = {k: str(e) for k, e in zip(units.BASE, u.dims or ()) if e}
    if factor != 1.0:
        out["factor"] = repr(factor)
    if offset:
        out["offset"] = repr(offset)
    return out


def _number(raw, what: str, where: Location | None, kind=float):
    """``raw`` (an attribute's text) as a finite ``kind`` (float or int); else a located error about ``what``."""
    try:
        value = kind(raw)
    except (TypeError, ValueError, OverflowError):
        raise ScenarioError(f"{what}: {units.short(str(raw))!r} is not {'an integer' if kind is int else 'a number'}",
                            where) from None
    if kind is float and not math.isfinite(value):
        raise ScenarioError(f"{what}: {raw!r} is not a finite number", where)
    return value


def _unit_from_ssc(el, where: Location | None = None) -> units.Unit:
    """A cosim.units.Unit from an ``ssc:Unit`` element (at ``where``)."""
    b = el.find("ssc:BaseUnit", NS)
    name = el.get("name")
    if b is None:
        return units.Unit(name, None, 1.0, 0.0)
    return units.from_fmi_base(name, tuple(_number(b.get(k, "0"), f"unit {name} {k}", where, int) for k in units.BASE),
                               _number(b.get("factor", "1"), f"unit {name} factor", where),
                               _number(b.get("offset", "0"), f"unit {name} offset", where))


def _fmu_unit(model, name: str) -> units.Unit:
    """The FMU's unit ``name`` (its UnitDefinitions, then the built-in table)."""
    return model.units.units.get(name) or units.builtin_unit(name)


def _lookup(name: str, *tables) -> units.Unit:
    """The unit ``name`` from the first of ``tables`` that defines it, else the built-in table."""
    for table in tables:
        if table and name in table:
            return table[name]
    return units.builtin_unit(name)


# =========================================================================== export
def _q(tag: str, ns: str = SSD_NS) -> str:
    """``tag`` qualified with the namespace ``ns`` (lxml's ``{ns}tag``)."""
    return f"{{{ns}}}{tag}"


def _xml(root) -> bytes:
    """The element ``root`` as an indented UTF-8 XML document."""
    from lxml import etree

    return etree.tostring(root, xml_declaration=True, encoding="UTF-8", pretty_print=True)


def _fmt(x: float) -> str:
    """A float as XML attribute text that reads back to the same float."""
    return repr(float(x))


#: the SSP type element of each FMI 2.0 variable type (a connector's ssc: type, a parameter value's ssv: one)
_SSP_TYPES = {"Real": "Real", "Integer": "Integer", "Enumeration": "Integer", "Boolean": "Boolean",
              "String": "String"}


def _type_element(parent, v, unit, ns=SSC_NS):
    """The type element (``ssc:Real`` with ``unit``, ``ssc:Integer``, ...) of a connector of variable ``v``."""
    from lxml.etree import SubElement

    tag = _SSP_TYPES.get(v.type)
    if tag is None:
        raise ScenarioError(f"variable {v.name} of type {v.type} has no SSP connector type")
    el = SubElement(parent, _q(tag, ns))
    if tag == "Real" and unit:
        el.set("unit", unit)
    return el


def _annotation(parent, kind: str):
    """A new ``ssd:Annotations`` under ``parent`` holding one ``ssc:Annotation`` of type ``kind`` (returned)."""
    from lxml.etree import SubElement

    return SubElement(SubElement(parent, _q("Annotations")), _q("Annotation", SSC_NS), type=kind)


def _add_units(parent, ns: str, unit_models: dict) -> None:
    """A ``Units`` element (namespace ``ns``: the SSD's or an SSV's) defining each unit of ``unit_models``
    (unit name -> the model whose FMU defines it), sorted by name."""
    from lxml.etree import SubElement

    unit_el = SubElement(parent, _q("Units", ns))
    for unit in sorted(unit_models):
        u = SubElement(unit_el, _q("Unit", SSC_NS), name=unit)
        SubElement(u, _q("BaseUnit", SSC_NS), _ssp_unit_attributes(unit, unit_models[unit]))


@dataclass
class _Export:
    """What one export writes, collected from the scenario before any XML is made."""

    scenario: Scenario
    set_name: str                                  # the SSD's name, the ssv:ParameterSet name of every .ssv
    models: dict                                   # instance -> its FMU (cosim.scenario.Model)
    values: dict                                   # instance -> {variable: start value}: its .ssv
    dropped: list                                  # what SSP cannot carry, one line each
    needed: dict                                   # instance -> the variables that may get a connector
    fmu_names: dict                                # instance -> its FMU's name under resources/
    fmu_files: dict                                # FMU file (resolved) -> its name under resources/


def export_ssp(scenario, out, *, strict: bool = False, build: bool = True, log=None) -> ExportReport:
    """Write ``scenario`` (a YAML path or a loaded :class:`~cosim.spec.Scenario`) as the SSP 1.0 archive ``out``.

    Returns an :class:`ExportReport`; everything SSP cannot carry is in
    ``report.dropped`` and warned with :class:`SSPExportWarning` (``strict``:
    raise :class:`~cosim.errors.ScenarioError` instead).
    """
    from .scenario import Model

    if not isinstance(scenario, Scenario):
        from . import load_scenario

        scenario = load_scenario(scenario, build=build, log=log)
    s = scenario
    out = Path(out)
    set_name = Path(s.path).stem if s.path is not None else "scenario"
    models = {name: Model(Path(c.fmu), f"'{name}'") for name, c in s.components.items()}
    values, dropped = _start_values(s)
    dropped += _not_carried(s)
    if strict and dropped:
        raise ScenarioError("export-ssp --strict: the scenario uses what SSP 1.0 cannot carry:\n  "
                            + "\n  ".join(dropped), Location(str(s.path)) if s.path else None)
    for text in dropped:
        warnings.warn(text, SSPExportWarning, stacklevel=2)
    notes = _tool_notes(s, models, values)
    for text in notes:
        warnings.warn(text, SSPExportWarning, stacklevel=2)

    fmu_names, fmu_files = _resource_names(s.components)
    plan = _Export(s, set_name, models, values, dropped, _connector_candidates(s, models, values), fmu_names,
                   fmu_files)
    ssd = _xml(_system_structure(plan))
    ssvs = {name: _xml(_parameter_set(set_name, models[name], vals)) for name, vals in values.items() if vals}
    _write_archive(out, ssd, fmu_files, ssvs)
    return ExportReport(path=out, parameter_set=set_name, dropped=dropped,
                        start_values={k: dict(v) for k, v in values.items() if v}, step=float(s.algorithm.step),
                        notes=notes)


# --------------------------------------------------------------------------- export: what goes in
def _start_values(s) -> tuple:
    """``(values, dropped)``: each instance's start values for its ``.ssv`` (the scenario's, then each
    signal's: a constant's value, any other signal's value at the start time), and a line for each
    signal that is not a constant (SSP has no signals; it is held at that value)."""
    from .signals import Constant

    values = {name: dict(c.start_values) for name, c in s.components.items()}
    dropped = []
    for sig in s.signals:
        inst, var = sig.target
        if isinstance(sig.function, Constant):
            values[inst][var] = sig.function.value
        else:
            v0 = float(sig.function(s.start_time))
            values[inst][var] = v0
            dropped.append(f"signal {inst}.{var} ({sig.description}): SSP has no signals; exported as its value "
                           f"at t = {s.start_time:g} s ({v0:.6g}), held")
    return values, dropped


def _not_carried(s) -> list:
    """One line for each part of the scenario other than signals that SSP 1.0 cannot carry (or carries only
    as an annotation): events, stop conditions, the algorithm, ``output:``, multi-rate steps."""
    a = s.algorithm
    dropped = []
    for e in s.events:
        dropped.append(f"event at {e.time:g} s: {e.action} {'.'.join(e.target)}"
                       + (f" = {e.value:.6g}" if e.value is not None else "") + ": SSP has no events")
    for c in s.stop_conditions:
        dropped.append(f"stop condition '{c.text}': SSP has none; the run goes to the stop time {s.stop_time:g} s")
    if a.method != "jacobi":
        dropped.append(f"algorithm {a.method}: SSP has no algorithm; SSP tools step Jacobi (all instances from "
                       "the values at t) with zero-order hold")
    if a.extrapolation:
        dropped.append(f"input extrapolation of order {a.extrapolation}: SSP tools hold inputs (zero-order hold)")
    if a.adaptive:
        dropped.append("adaptive step-size control: SSP tools step with a fixed step; the base step "
                       f"{a.step:g} s goes into the OSP annotation")
    if a.refine is not None:
        dropped.append(f"refine when '{a.refine.text}': SSP has no algorithm; the multi-rate steps stay their own")
    if s.output.plot or (s.output.interval and s.output.interval != a.step):
        dropped.append("output: (recording interval, plot panels): not part of SSP; recorded outputs become "
                       "connectors")
    for name, c in s.components.items():
        if c.step_multiple > 1:
            dropped.append(f"{name}.step_multiple = {c.step_multiple}: kept only as an OSP StepSizeHint annotation "
                           f"({c.step_multiple * a.step:g} s; libcosim honours it, ecos and fmpy do not)")
    return dropped


def _tool_notes(s, models: dict, values: dict) -> list:
    """What the archive carries but some SSP tool will not do as the master does: start values of states
    (libcosim ignores them) and FMUs that bundle different copies of the physics package."""
    notes = []
    states = [f"{n}.{var}" for n, vals in values.items() for var in vals
              if models[n].vars[var].causality not in ("input", "parameter")]
    if states:
        notes.append(f"start values of states ({', '.join(states)}) are in the .ssv files; libcosim applies "
                     "only inputs and parameters from a parameter set and ignores them (with a warning)")
    skew = _bundle_skew({name: Path(c.fmu) for name, c in s.components.items()})
    if skew:
        notes.append(skew)
    return notes


def _connector_candidates(s, models: dict, values: dict) -> dict:
    """instance -> the variables that may need a connector: those given a value, connected or recorded
    (recorded outputs only)."""
    needed = {name: set(values[name]) for name in s.components}
    for conn in s.connections:
        needed[conn.source[0]].add(conn.source[1])
        needed[conn.target[0]].add(conn.target[1])
    for inst, var in s.output.variables:
        if models[inst].vars.get(var) is not None and models[inst].vars[var].causality == "output":
            needed[inst].add(var)
    return needed


def _resource_names(components: dict) -> tuple:
    """``(fmu_names, fmu_files)``: one file under ``resources/`` per distinct FMU, named as the FMU file
    (``<stem>_2.fmu``, ... where two different files have one name); ``fmu_names``: instance -> that
    name, ``fmu_files``: resolved FMU path -> that name."""
    fmu_names, fmu_files = {}, {}
    for name, c in components.items():
        p = Path(c.fmu).resolve()
        if p not in fmu_files:
            base, k = p.name, 1
            while base in fmu_names.values():
                k += 1
                base = f"{p.stem}_{k}{p.suffix}"
            fmu_files[p] = base
        fmu_names[name] = fmu_files[p]
    return fmu_names, fmu_files


# --------------------------------------------------------------------------- export: SystemStructure.ssd
def _system_structure(plan: _Export):
    """The ``ssd:SystemStructureDescription`` root: the system (components, connections), the units used,
    the default experiment (with the OSP step annotation) and the list of what was dropped."""
    from lxml.etree import Element, SubElement

    s = plan.scenario
    # every namespace on the root: libcosim (boost property_tree) reads an xmlns attribute on osp:Algorithm as
    # one more child and fails with "Unknown algorithm: <xmlattr>"
    root = Element(_q("SystemStructureDescription"),
                   nsmap={"ssd": SSD_NS, "ssc": SSC_NS, "osp": OSP_NS, "ptc": PTC_NS})
    root.set("version", "1.0")
    root.set("name", plan.set_name)
    root.set("generationTool", "ptcosim (cosim.ssp)")
    if s.description:
        root.set("description", s.description)
    system = SubElement(root, _q("System"), name=plan.set_name)
    if s.description:
        system.set("description", s.description)
    elements = SubElement(system, _q("Elements"))
    used_units = {}  # unit name -> model that defines it
    for name in s.components:
        _add_component(elements, plan, name, used_units)
    if s.connections:
        _add_connections(system, s.connections)
    if used_units:
        _add_units(root, SSD_NS, used_units)
    exp = SubElement(root, _q("DefaultExperiment"), startTime=_fmt(s.start_time), stopTime=_fmt(s.stop_time))
    alg = SubElement(_annotation(exp, OSP_ANNOTATION), _q("Algorithm", OSP_NS))
    SubElement(alg, _q("FixedStepAlgorithm", OSP_NS), baseStepSize=_fmt(s.algorithm.step))
    if plan.dropped:
        dl = SubElement(_annotation(root, PTCOSIM_ANNOTATION), _q("Dropped", PTC_NS))
        for text in plan.dropped:
            SubElement(dl, _q("Item", PTC_NS)).text = text
    return root


def _add_component(elements, plan: _Export, name: str, used_units: dict) -> None:
    """The ``ssd:Component`` of instance ``name``: its connectors, the binding of its ``.ssv`` (if it has
    start values) and its OSP step-size hint (if multi-rate); the units of its connectors go into
    ``used_units`` (unit -> the first model that uses it)."""
    from lxml.etree import SubElement

    spec, m = plan.scenario.components[name], plan.models[name]
    comp = SubElement(elements, _q("Component"), name=name, type=FMU_TYPE,
                      source=f"resources/{plan.fmu_names[name]}")
    variables = _connector_variables(plan, name)
    if variables:
        connectors = SubElement(comp, _q("Connectors"))
        for v in variables:
            unit = m.unit_of(v) if v.type == "Real" else None
            el = SubElement(connectors, _q("Connector"), name=v.name, kind=v.causality)
            if v.description:
                el.set("description", v.description)
            _type_element(el, v, unit)
            if unit:
                used_units.setdefault(unit, m)
    if plan.values[name]:
        pb = SubElement(comp, _q("ParameterBindings"))
        SubElement(pb, _q("ParameterBinding"), source=f"resources/{name}.ssv")
    if spec.step_multiple > 1:
        SubElement(_annotation(comp, OSP_ANNOTATION), _q("StepSizeHint", OSP_NS),
                   value=_fmt(spec.step_multiple * plan.scenario.algorithm.step))


def _connector_variables(plan: _Export, name: str) -> list:
    """The variables of instance ``name`` that get a connector, inputs first, then outputs, then parameters
    (each in the FMU's order): its needed outputs and parameters, and its needed inputs that are connected."""
    # an input gets a connector only when connected: SSP needs connectors only for connections, and
    # fmpy's simulate_ssp writes every input connector each step (0.0 when unconnected), which would
    # overwrite the start value the .ssv gives it
    connected = {c.target[1] for c in plan.scenario.connections if c.target[0] == name}
    needed = plan.needed[name]
    chosen = [v for v in plan.models[name].md.modelVariables if v.name in needed
              and (v.causality in ("output", "parameter") or (v.causality == "input" and v.name in connected))]
    order = {"input": 0, "output": 1, "parameter": 2}
    return sorted(chosen, key=lambda v: order[v.causality])


def _add_connections(system, connections) -> None:
    """``ssd:Connections``: one ``ssd:Connection`` per scalar connection; a factor or offset becomes an
    ``ssc:LinearTransformation`` that replaces any unit conversion (``suppressUnitConversion``)."""
    from lxml.etree import SubElement

    parent = SubElement(system, _q("Connections"))
    for conn in connections:
        el = SubElement(parent, _q("Connection"), startElement=conn.source[0],
                        startConnector=conn.source[1], endElement=conn.target[0], endConnector=conn.target[1])
        if (float(conn.factor), float(conn.offset)) != (1.0, 0.0):
            el.set("suppressUnitConversion", "true")
            SubElement(el, _q("LinearTransformation", SSC_NS), factor=_fmt(conn.factor),
                       offset=_fmt(conn.offset))


# --------------------------------------------------------------------------- export: .ssv files, the zip
def _parameter_set(set_name: str, m, values: dict):
    """The ``ssv:ParameterSet`` named ``set_name`` of one component: a parameter per start value (in the
    FMU's declared unit) and the ``ssv:Units`` of the units they use."""
    from lxml.etree import Element, SubElement

    ps = Element(_q("ParameterSet", SSV_NS), nsmap={"ssv": SSV_NS, "ssc": SSC_NS})
    ps.set("version", "1.0")
    ps.set("name", set_name)
    params = SubElement(ps, _q("Parameters", SSV_NS))
    ssv_units = {}
    for var, value in values.items():
        unit = _add_parameter(params, m, m.vars[var], value)
        if unit:
            ssv_units[unit] = m
    if ssv_units:
        _add_units(ps, SSV_NS, ssv_units)
    return ps


def _add_parameter(params, m, v, value) -> str | None:
    """An ``ssv:Parameter`` holding ``value`` of variable ``v`` as ``ssv:Real`` (with the FMU's unit),
    ``ssv:Integer`` (also enumerations), ``ssv:Boolean`` or ``ssv:String``; returns the unit written."""
    from lxml.etree import SubElement

    p = SubElement(params, _q("Parameter", SSV_NS), name=v.name)
    tag = _SSP_TYPES.get(v.type, "String")
    if tag == "Real":
        unit = m.unit_of(v)
        el = SubElement(p, _q("Real", SSV_NS), value=_fmt(value))
        if unit:
            el.set("unit", unit)
        return unit
    if tag == "Integer":
        text = str(int(value))
    elif tag == "Boolean":
        text = "true" if value else "false"
    else:
        text = str(value)
    SubElement(p, _q(tag, SSV_NS), value=text)
    return None


def _write_archive(out: Path, ssd: bytes, fmu_files: dict, ssvs: dict) -> None:
    """The zip ``out``: ``SystemStructure.ssd``, the FMUs and the ``.ssv`` files under ``resources/``,
    written to ``<out>.part`` and renamed, so that ``out`` is never a half-written archive."""
    with output_file(out, "wb") as fh, zipfile.ZipFile(fh, "w", zipfile.ZIP_DEFLATED) as z:
        z.writestr(SSD_NAME, ssd)
        for p, base in fmu_files.items():
            z.write(p, f"resources/{base}")
        for name, data in ssvs.items():
            z.writestr(f"resources/{name}.ssv", data)


def _bundle_skew(fmus: dict) -> str | None:
    """A warning when our FMUs bundle different copies of the physics package (``resources/powertrain_cosim/``):
    pythonfmu FMUs share the host's interpreter, so a host that runs them in one process runs the copy
    it imported first for all of them (docs/third_party_tools.md)."""
    import hashlib

    digests = {}
    for name, fmu in fmus.items():
        try:
            with zipfile.ZipFile(fmu) as z:
                files = sorted(n for n in z.namelist()
                               if n.startswith("resources/powertrain_cosim/")
                               and n.endswith(".py"))
                if not files:
                    continue
                h = hashlib.sha256()
                for n in files:
                    h.update(n.encode())
                    h.update(z.read(n))
                digests.setdefault(h.hexdigest()[:12], []).append(name)
        except (OSError, zipfile.BadZipFile):
            continue
    if len(digests) <= 1:
        return None
    groups = "; ".join(", ".join(v) for v in digests.values())
    return (f"the FMUs bundle {len(digests)} different copies of the physics package (groups: {groups}): a "
            "host runs them in one interpreter and uses the copy it imports first for all of them; rebuild "
            "them from one source tree (build_fmus.py --force NAME ...)")


# =========================================================================== import
_EXTRACTED = []


def _cleanup():
    """Remove the folders archives were extracted to (at exit: the FMUs in them may run until then)."""
    for d in _EXTRACTED:
        shutil.rmtree(d, ignore_errors=True)


atexit.register(_cleanup)


def _open(path: Path) -> tuple:
    """``(ssd file, display prefix)`` for a ``.ssp`` archive (extracted), a directory, or an ``.ssd`` file."""
    if path.is_dir():
        return path / SSD_NAME, str(path / SSD_NAME)
    if path.suffix.lower() == ".ssd":
        return path, str(path)
    if not zipfile.is_zipfile(path):
        raise ScenarioError(f"{path} is not an SSP archive (a zip file with {SSD_NAME})")
    d = Path(tempfile.mkdtemp(prefix="ptcosim-ssp-"))
    _EXTRACTED.append(d)
    try:
        with zipfile.ZipFile(path) as z:
            check_members(z)
            z.extractall(d)
    except FileReadError as exc:
        raise ScenarioError(f"{path}: {exc.reason}") from None
    except (OSError, zipfile.BadZipFile, zipfile.LargeZipFile, NotImplementedError, EOFError) as exc:
        raise ScenarioError(f"{path}: a damaged archive ({exc})") from None
    ssd = d / SSD_NAME
    if not ssd.is_file():
        raise ScenarioError(f"{path}: no {SSD_NAME} at the root of the archive")
    return ssd, f"{path}!/{SSD_NAME}"


def _parse(file: Path, kind: str, display: str):
    """The root element of the SSD or SSV ``file``, checked against the SSP 1.0 schema ``kind``. No entity
    is resolved and nothing is fetched (a hostile file cannot read other files); a file that is larger than
    ``cosim.bounded_read.MAX_FILE_BYTES``, not well-formed or not in its declared encoding is one located error."""
    from lxml import etree

    try:
        data = read_bounded_bytes(file)
    except FileReadError as exc:
        raise ScenarioError(f"cannot read {display}: {exc.reason}") from None
    parser = etree.XMLParser(resolve_entities=False, no_network=True, load_dtd=False)
    try:
        root = etree.fromstring(data, parser)
    except etree.XMLSyntaxError as exc:
        raise ScenarioError(f"not well-formed XML: {exc.msg}", Location(display, exc.lineno or None)) from None
    errors = validate(root, kind)
    if errors:
        line = errors[0].split(":", 1)[0].replace("line ", "")
        raise ScenarioError(f"not a valid SSP 1.0 {kind.upper()} ({len(errors)} schema error"
                            f"{'s' if len(errors) > 1 else ''}): {errors[0].split(': ', 1)[1]}",
                            Location(display, int(line) if line.isdigit() else None))
    return root


def _transform(src_unit, dst_unit, connection, where: Location, tables) -> tuple:
    """``(factor, offset)`` of one SSD connection: unit conversion (unless suppressed), then the transformation."""
    a, b = 1.0, 0.0
    suppress = connection.get("suppressUnitConversion", "false").strip() in ("true", "1")
    if not suppress and src_unit and dst_unit and src_unit != dst_unit:
        try:
            a, b = units.conversion(_lookup(src_unit, *tables), _lookup(dst_unit, *tables))
        except units.UnitError as exc:
            raise ScenarioError(f"connection {connection.get('startElement')}.{connection.get('startConnector')}"
                                f" -> {connection.get('endElement')}.{connection.get('endConnector')}: {exc}",
                                where) from None
    lt = connection.find("ssc:LinearTransformation", NS)
    if lt is not None:
        f = _number(lt.get("factor", "1"), "ssc:LinearTransformation factor", where)
        o = _number(lt.get("offset", "0"), "ssc:LinearTransformation offset", where)
        a, b = f * a, f * b + o
    for other in ("BooleanMappingTransformation", "IntegerMappingTransformation",
                  "EnumerationMappingTransformation"):
        if connection.find(f"ssc:{other}", NS) is not None:
            raise ScenarioError(f"ssc:{other} on a connection is not supported", where)
    return a, b


def load_ssp(path, build: bool = True, log=None, parameter_set: str | None = None) -> Scenario:
    """Read an SSP 1.0 archive (``.ssp``), an unpacked one (a directory) or an ``.ssd`` file into a Scenario.

    ``parameter_set``: apply only the parameter sets of that name (default: every binding, in order).
    ``build`` is accepted for symmetry with :func:`cosim.load_scenario` (SSP components are FMU files).
    """
    path = Path(path)
    if not path.exists():
        raise ScenarioError(f"file not found: {path}")
    ssd_file, display = _open(path)
    if not ssd_file.is_file():
        raise ScenarioError(f"{display}: file not found")
    root = _parse(ssd_file, "ssd", display)
    real_file = str(ssd_file.resolve())

    def loc(el) -> Location:
        return Location(real_file, el.sourceline)

    try:
        return _load(root, path, ssd_file, display, loc, parameter_set, build, log)
    except ScenarioError as exc:
        raise _shown(exc, str(ssd_file.resolve().parent), display.rsplit("/", 1)[0]) from None


def _shown(exc: ScenarioError, real_dir: str, shown_dir: str) -> ScenarioError:
    """The same error, located in ``x.ssp!/SystemStructure.ssd`` (``shown_dir``) rather than the extraction
    directory (``real_dir``)."""
    where = exc.location
    if where is not None and where.file.startswith(real_dir):
        where = Location(shown_dir + where.file[len(real_dir):], where.line)
    return ScenarioError(exc.message.replace(real_dir, shown_dir), where)


def _load(root, path, ssd_file, display, loc, parameter_set, build, log):
    """The Scenario of the SSD ``root``: its scenario document (:class:`_SSDReader`) built by the one builder
    (``cosim.scenario.build_scenario``), then each connection given the factor and offset the SSD states and
    the reader's warnings added."""
    from .scenario import build_scenario

    reader = _SSDReader(root, ssd_file, display, loc, parameter_set)
    scenario = build_scenario(reader.document(), path, build, log)
    # factor and offset as the SSD states them (the loader computed only unit conversions)
    by_target = {(di, dc): (f, o) for si, sc, di, dc, f, o, _ in reader.scalar}
    for conn in scenario.connections:
        f, o = by_target[tuple(conn.target)]
        conn.factor, conn.offset = f, o
    scenario.warnings.extend(reader.warnings)
    return scenario


def _may_join(flow_a, flow_b) -> bool:
    """Whether a port connection may join ports of these flows ("out", "in" or None: not declared)."""
    return not (flow_a and flow_b and flow_a == flow_b)


def _units_of(el, path: str, locate) -> dict:
    """unit name -> cosim.units.Unit of the ``ssc:Unit`` elements at ``path`` below ``el`` (``locate(u)``: where
    unit element ``u`` is)."""
    return {u.get("name"): _unit_from_ssc(u, locate(u)) for u in el.findall(path, NS)}


#: the OSP annotation of an SSD element (a path below it)
_OSP_PATH = f"ssd:Annotations/ssc:Annotation[@type='{OSP_ANNOTATION}']/"


class _SSDReader:
    """One SSD turned into the scenario document the YAML loader makes of a scenario file (every value located
    at its element's line), read in the order of the document: the components (with their connectors), the
    parameter bindings (start values), the connections, the experiment, the output, the description.

    Beside the document: ``scalar``, each SSD connection as ``(src inst, src var, dst inst, dst var, factor,
    offset, element)`` with the factor and offset the SSD states, and ``warnings``.
    """

    def __init__(self, root, ssd_file: Path, display: str, loc, parameter_set: str | None):
        self.root, self.ssd_file, self.display, self.loc = root, ssd_file, display, loc
        self.parameter_set = parameter_set
        self.base = ssd_file.resolve().parent  # where the SSD's relative paths start
        self.system = root.find("ssd:System", NS)
        self.ssd_units = _units_of(root, "ssd:Units/ssc:Unit", loc)
        self.models, self.connectors, self.entries = {}, {}, {}  # instance -> Model, {connector: (unit, el)}, Map
        self.scalar, self.warnings = [], []
        self.doc = None

    def document(self) -> Map:
        """The scenario document (a :class:`~cosim.document.Map`) of the SSD."""
        self._check_supported()
        self.doc = Map(self.loc(self.root))
        self._read_components()
        self._read_parameter_bindings()
        self._read_connections()
        self._read_experiment()
        self._read_output()
        desc = self.root.get("description") or self.system.get("description") or ""
        self.doc.put("description", desc, self.loc(self.root), self.loc(self.root))
        return self.doc

    def _components(self) -> list:
        """The ``ssd:Component`` elements of the system, in document order."""
        return self.system.findall("ssd:Elements/ssd:Component", NS)

    def _check_supported(self) -> None:
        """Refuse what this importer does not read: nested systems, signal dictionaries, system connectors."""
        for bad, what in (("ssd:Elements/ssd:System", "nested systems"),
                          ("ssd:Elements/ssd:SignalDictionaryReference", "signal dictionary references"),
                          ("ssd:SignalDictionaries", "signal dictionaries")):
            el = self.system.find(bad, NS)
            if el is not None:
                raise ScenarioError(f"{what} are not supported by this importer (flatten the system)", self.loc(el))
        el = self.system.find("ssd:Connectors", NS)
        if el is not None:
            raise ScenarioError("system-level connectors are not supported by this importer: connect components "
                                "directly", self.loc(el))

    # ---- components and their connectors
    def _read_components(self) -> None:
        """``components:``: one entry (``fmu:``) per ``ssd:Component``, its FMU loaded, its connectors checked."""
        from .scenario import Model

        loc, system = self.loc, self.system
        comps = Map(loc(system))
        self.doc.put("components", comps, loc(system), loc(system))
        for comp in self._components():
            name = comp.get("name")
            source = self._component_source(comp, name)
            entry = Map(loc(comp))
            entry.put("fmu", source, loc(comp), loc(comp))
            comps.put(name, entry, loc(comp), loc(comp))
            self.entries[name] = entry
            fmu = (self.base / source).resolve()
            if not fmu.is_file():
                raise ScenarioError(f"component {name}: FMU file not found: {source}", loc(comp))
            self.models[name] = Model(fmu, f"'{name}' ({fmu.name})")
            self.connectors[name] = {}
            for c in comp.findall("ssd:Connectors/ssd:Connector", NS):
                self.connectors[name][c.get("name")] = (self._connector_unit(name, c, fmu), c)

    def _component_source(self, comp, name: str) -> str:
        """The FMU file of a component (relative to the SSD); refuses what is not a co-simulation FMU file."""
        ctype = comp.get("type", FMU_TYPE)
        if ctype != FMU_TYPE:
            raise ScenarioError(f"component {name}: type {ctype!r} is not an FMU ({FMU_TYPE})", self.loc(comp))
        if comp.get("implementation", "any") == "ModelExchange":
            raise ScenarioError(f"component {name}: implementation ModelExchange is not supported "
                                "(co-simulation only)", self.loc(comp))
        source = comp.get("source")
        if source.startswith("file:"):
            from urllib.parse import unquote, urlparse

            source = unquote(urlparse(source).path)
        if "://" in source:
            raise ScenarioError(f"component {name}: source {source!r}: only files are supported", self.loc(comp))
        return source

    def _connector_unit(self, name: str, c, fmu: Path) -> str | None:
        """The unit of connector ``c`` of component ``name`` (its own, else the FMU variable's), after checking
        that it names a variable of the FMU with the same causality and unit."""
        model = self.models[name]
        var = model.vars.get(c.get("name"))
        if var is None:
            raise ScenarioError(f"component {name}: connector {c.get('name')!r} is not a variable of "
                                f"{fmu.name}", self.loc(c))
        if var.causality != c.get("kind") and c.get("kind") in ("input", "output", "parameter"):
            raise ScenarioError(f"component {name}: connector {c.get('name')} has kind {c.get('kind')} but "
                                f"the FMU variable's causality is {var.causality}", self.loc(c))
        real = c.find("ssc:Real", NS)
        unit = real.get("unit") if real is not None else None
        fmu_unit = model.unit_of(var)
        if unit and fmu_unit and unit != fmu_unit:
            raise ScenarioError(f"component {name}: connector {c.get('name')} declares unit {unit!r}, the FMU "
                                f"variable {fmu_unit!r}: a connector of an FMU has the FMU's unit", self.loc(c))
        return unit or fmu_unit

    # ---- parameter bindings -> start values
    def _read_parameter_bindings(self) -> None:
        """The system's bindings, then each component's, applied in document order (a later value overrides);
        each component's values go into its entry as ``parameters:`` (parameters) and ``start:`` (the rest)."""
        starts = {name: {} for name in self.models}  # instance -> {variable: (value, location)}
        self._bindings(self.system, None, starts)
        for comp in self._components():
            self._bindings(comp, comp.get("name"), starts)
        for name, vals in starts.items():
            if not vals:
                continue
            entry = self.entries[name]
            params, others = Map(entry.loc), Map(entry.loc)
            for var, (value, ploc) in vals.items():
                target = params if self.models[name].vars[var].causality == "parameter" else others
                target.put(var, value, ploc, ploc)
            if params:
                entry.put("parameters", params, entry.loc, entry.loc)
            if others:
                entry.put("start", others, entry.loc, entry.loc)

    def _bindings(self, owner_el, owner: str | None, starts: dict) -> None:
        """Apply the ``ssd:ParameterBinding`` elements of ``owner_el`` (component ``owner``, or the system
        when None: names are then ``<component>.<variable>``) to ``starts``."""
        for pb in owner_el.findall("ssd:ParameterBindings/ssd:ParameterBinding", NS):
            ps, where = self._binding_set(pb)
            if ps is None:
                continue
            ssv_units = _units_of(ps, "ssv:Units/ssc:Unit", lambda u: Location(where.file, u.sourceline))
            self._apply_set(ps, pb.get("prefix", ""), owner, where, ssv_units, starts)

    def _binding_set(self, pb) -> tuple:
        """``(ssv:ParameterSet or None, location)`` of one binding: from its ``.ssv`` file (``source``,
        relative to the SSD) or inline (``ssd:ParameterValues``); refuses mappings and other types."""
        where = self.loc(pb)
        if pb.find("ssd:ParameterMapping", NS) is not None:
            raise ScenarioError("parameter mappings (ssd:ParameterMapping, .ssm) are not supported", where)
        ptype = pb.get("type", "application/x-ssp-parameter-set")
        if ptype != "application/x-ssp-parameter-set":
            raise ScenarioError(f"parameter binding of type {ptype!r} is not supported", where)
        source = pb.get("source")
        if not source:
            return pb.find("ssd:ParameterValues/ssv:ParameterSet", NS), where
        if pb.get("sourceBase", "SSD") == "component":
            raise ScenarioError("sourceBase=\"component\" (a parameter set inside the FMU) is not "
                                "supported", where)
        file = (self.base / source).resolve()
        if not file.is_file():
            raise ScenarioError(f"parameter set file not found: {source}", where)
        shown_name = self.display.rsplit("/", 1)[0] + "/" + source if "!/" in self.display else str(file)
        return _parse(file, "ssv", shown_name), Location(str(file), None)

    def _apply_set(self, ps, prefix: str, owner, where: Location, ssv_units: dict, starts: dict) -> None:
        """Each ``ssv:Parameter`` of ``ps`` (unless ``parameter_set`` names another set) as a start value."""
        if self.parameter_set is not None and ps.get("name") != self.parameter_set:
            return
        for p in ps.findall("ssv:Parameters/ssv:Parameter", NS):
            full = prefix + p.get("name")
            ploc = Location(where.file, p.sourceline)
            if owner is not None:
                inst, var = owner, full
            else:
                inst, _, var = full.partition(".")
                if inst not in self.models:
                    raise ScenarioError(f"parameter {full!r}: no component {inst!r} (system-level names are "
                                        "<component>.<variable>)", ploc)
            m = self.models[inst]
            v = m.vars.get(var)
            if v is None:
                raise ScenarioError(f"parameter {full!r}: {m.label} has no variable {var!r}"
                                    f"{did_you_mean(var, m.vars)}", ploc)
            starts[inst][var] = (self._parameter_value(p, full, m, v, ssv_units, ploc), ploc)

    def _parameter_value(self, p, full: str, m, v, ssv_units: dict, ploc: Location):
        """The value of ``ssv:Parameter`` ``p`` for variable ``v`` of model ``m``: a Real converted from its
        unit (the .ssv's units, the SSD's, the built-in table) to the FMU's, an int, a bool or a string."""
        value_el = next((child for child in p if isinstance(child.tag, str)), None)  # not a comment
        if value_el is None:
            raise ScenarioError(f"parameter {full!r} has no value element (ssv:Real, ssv:Integer, ...)", ploc)
        kind = value_el.tag.split("}")[-1]
        raw = value_el.get("value")
        if kind == "Real":
            value = _number(raw, f"parameter {full!r}", ploc)
            unit, fmu_unit = value_el.get("unit"), m.unit_of(v)
            if unit and fmu_unit and unit != fmu_unit:
                try:
                    a, b = units.conversion(_lookup(unit, ssv_units, self.ssd_units), _fmu_unit(m, fmu_unit))
                except units.UnitError as exc:
                    raise ScenarioError(f"parameter {full!r}: {exc}", ploc) from None
                value = a * value + b
            return value
        if kind in ("Integer", "Enumeration"):
            return _number(raw, f"parameter {full!r}", ploc, int)
        if kind == "Boolean":
            return raw.strip() in ("true", "1")
        if kind == "String":
            return raw
        raise ScenarioError(f"parameter {full!r}: ssv:{kind} values are not supported", ploc)

    # ---- connections
    def _read_connections(self) -> None:
        """``connections:``: each ``ssd:Connection`` read into ``scalar``; a pair of identity connections
        ``a.p.tau``/``b.q.tau`` and ``b.q.w``/``a.p.w`` between two ports becomes one port connection."""
        loc, system = self.loc, self.system
        for c in system.findall("ssd:Connections/ssd:Connection", NS):
            self.scalar.append(self._scalar_connection(c))
        conns = Seq(loc(system))
        used = set()
        index = {(si, sc, di, dc): k for k, (si, sc, di, dc, f, o, _) in enumerate(self.scalar)}
        for k, (si, sc, di, dc, f, o, el) in enumerate(self.scalar):
            if k in used:
                continue
            j, ports = self._port_partner(k, used, index)
            if j is not None:
                used.update((k, j))
                conns.append(ConnectionEntry(f"{si}.{ports[0]}", f"{di}.{ports[1]}", loc(el)))
            else:
                used.add(k)
                conns.append(ConnectionEntry(f"{si}.{sc}", f"{di}.{dc}", loc(el)))
            conns.locs.append(loc(el))
        self.doc.put("connections", conns, loc(system), loc(system))

    def _scalar_connection(self, c) -> tuple:
        """``(src inst, src var, dst inst, dst var, factor, offset, c)`` of connection ``c``: both ends checked,
        the factor and offset the unit conversion (the FMUs' definitions of their units, then the SSD's)
        followed by the connection's transformation."""
        where = self.loc(c)
        si, sc = self._connection_end(c, "start", where)
        di, dc = self._connection_end(c, "end", where)
        su, du = self.connectors[si][sc][0], self.connectors[di][dc][0]
        tables = (self.ssd_units,)
        if su and du and su != du:
            tables = ({su: _fmu_unit(self.models[si], su), du: _fmu_unit(self.models[di], du)}, self.ssd_units)
        f, o = _transform(su, du, c, where, tables)
        return si, sc, di, dc, f, o, c

    def _connection_end(self, c, side: str, where: Location) -> tuple:
        """``(instance, connector)`` of the ``start`` or ``end`` of connection ``c``, checked to exist."""
        inst, con = c.get(f"{side}Element"), c.get(f"{side}Connector")
        if inst is None:
            raise ScenarioError("a connection to a system-level connector is not supported", where)
        if inst not in self.models:
            raise ScenarioError(f"connection: no component {inst!r}{did_you_mean(inst, self.models)}", where)
        if con not in self.connectors[inst]:
            raise ScenarioError(f"connection: component {inst} has no connector {con!r} (SSP: every connected "
                                "variable has a connector)", where)
        return inst, con

    def _port_partner(self, k: int, used: set, index: dict) -> tuple:
        """``(j, (port, port))`` when scalar connection ``k`` (``a.p.tau -> b.q.tau`` or ``a.p.w -> b.q.w``,
        no transformation) and the unused connection ``j`` back (``b.q.w -> a.p.w`` or ``.tau``, no
        transformation) join two ports ``a.p`` and ``b.q`` that a port connection may join (not two 'out'
        or two 'in' ports: a scenario couples those with scalar connections); else ``(None, None)``."""
        si, sc, di, dc, f, o, _ = self.scalar[k]
        if (f, o) != (1.0, 0.0):
            return None, None
        for q, other in ((".tau", ".w"), (".w", ".tau")):
            if sc.endswith(q) and dc.endswith(q):
                sp, dp = sc[: -len(q)], dc[: -len(q)]
                j = index.get((di, dp + other, si, sp + other))
                if j is not None and j not in used and self.scalar[j][4:6] == (1.0, 0.0) \
                        and sp in self.models[si].ports and dp in self.models[di].ports \
                        and _may_join(self.models[si].ports[sp], self.models[di].ports[dp]):
                    return j, (sp, dp)
                break
        return None, None

    # ---- experiment, output
    def _read_experiment(self) -> None:
        """``start_time:`` and ``stop:`` from ``ssd:DefaultExperiment`` (no stop time: one second, warned),
        ``algorithm: step`` from its OSP annotation, and each component's OSP step-size hint that is a
        whole multiple of that step as its ``step_multiple``."""
        loc, root = self.loc, self.root
        exp = root.find("ssd:DefaultExperiment", NS)
        stop = Map(loc(exp if exp is not None else root))
        start_time, stop_time = 0.0, None
        if exp is not None:
            start_time = _number(exp.get("startTime", "0"), "ssd:DefaultExperiment startTime", loc(exp))
            if exp.get("stopTime") is not None:
                stop_time = _number(exp.get("stopTime"), "ssd:DefaultExperiment stopTime", loc(exp))
        if stop_time is None:
            stop_time = start_time + 1.0
            self.warnings.append(f"{self.display}: no ssd:DefaultExperiment stopTime: stopping at {stop_time:g} s")
        self.doc.put("start_time", start_time, stop.loc, stop.loc)
        stop.put("time", stop_time, stop.loc, stop.loc)
        self.doc.put("stop", stop, stop.loc, stop.loc)
        step = None
        if exp is not None:
            fs = exp.find(_OSP_PATH + "osp:Algorithm/osp:FixedStepAlgorithm", NS)
            if fs is not None and fs.get("baseStepSize"):
                step = _number(fs.get("baseStepSize"), "osp:FixedStepAlgorithm baseStepSize", loc(fs))
        if step is not None:
            alg = Map(loc(exp))
            alg.put("step", step, loc(exp), loc(exp))
            self.doc.put("algorithm", alg, loc(exp), loc(exp))
        for comp in self._components():
            hint = comp.find(_OSP_PATH + "osp:StepSizeHint", NS)
            if hint is not None and step:
                ratio = _number(hint.get("value"), "osp:StepSizeHint value", loc(hint)) / step
                if ratio >= 1.5 and abs(ratio - round(ratio)) < 1e-6:
                    self.entries[comp.get("name")].put("step_multiple", int(round(ratio)), loc(hint), loc(hint))

    def _read_output(self) -> None:
        """``output: variables:``: every output connector (but strings), what SSP tools record."""
        loc, system = self.loc, self.system
        recorded = [f"{inst}.{con}" for inst, cons in self.connectors.items() for con, (_, el) in cons.items()
                    if el.get("kind") == "output" and self.models[inst].vars[con].type != "String"]
        if recorded:
            out = Map(loc(system))
            out.put("variables", Seq(loc(system), recorded, [loc(system)] * len(recorded)), loc(system), loc(system))
            self.doc.put("output", out, loc(system), loc(system))
