"""``ptcosim``: run, check and list co-simulation scenarios, build FMUs.

    ptcosim run scenario.yaml [-o out.csv] [--plot [file.png] [VAR ...]]
    ptcosim check scenario.yaml
    ptcosim list [Name | path.fmu ...] [--brief]
    ptcosim build [Name ...] [--check] [--force]
    ptcosim export-ssp scenario.yaml [-o out.ssp] [--strict]
    ptcosim host-env
    ptcosim vehicle-from-epa [epa.csv] --match "MAKE MODEL" [--etw LB] [--out DIR]

Exit status: 0 success, 1 the run failed (an FMU error: the CSV keeps what
was computed), 2 a bad scenario or bad arguments (one ``file:line: message``
on stderr, no traceback), 70 an internal error (a bug of ptcosim: one line
``internal error: ...`` on stderr; ``PTCOSIM_TRACEBACK=1`` shows the traceback),
128 + the signal's number when ``run`` was stopped by Ctrl-C, SIGTERM or SIGHUP (130, 143, 129: one line
``interrupted at t = ... s (SIGINT); results so far: <csv>`` on stderr, the CSV keeps every row).
"""
from __future__ import annotations

import argparse
import json
import math
import os
import sys
from pathlib import Path

from .errors import ScenarioError, reason
from .output_file import OutputFileError, OutputPathError, make_folder, save_figure, write_output
from .text import g as _g, table as _table

EXIT_OK, EXIT_RUN_FAILED, EXIT_BAD_INPUT, EXIT_INTERNAL = 0, 1, 2, 70  # 70: EX_SOFTWARE of sysexits.h


def _err(text: str) -> None:
    print(f"error: {text}", file=sys.stderr, flush=True)


def _log(text: str) -> None:
    print(text, file=sys.stderr, flush=True)


# =========================================================================== check
def _units_of(scenario) -> dict:
    """(instance, variable) -> unit, from the model descriptions (read once per process and file)."""
    from .fmu_file import read_model_description
    from .scenario import Model

    out = {}
    for name, spec in scenario.components.items():
        md = read_model_description(Path(spec.fmu))
        for v in md.modelVariables:
            out[(name, v.name)] = Model.unit_of(v) or ""
    return out


def _with_unit(value, unit) -> str:
    return f"{_g(value)} {unit}".strip() if unit and unit != "1" else _g(value)


def describe(scenario) -> str:
    """The human summary ``ptcosim check`` prints."""
    s = scenario
    unit = _units_of(s)
    out = [f"scenario {s.path.name}" + (f": {s.description}" if s.description else "")]
    rows = []
    for name, c in s.components.items():
        fmu = Path(c.fmu)
        try:
            fmu = fmu.relative_to(Path.cwd())
        except ValueError:
            pass
        extra = f"steps every {c.step_multiple} base steps" if c.step_multiple > 1 else ""
        values = ", ".join(f"{k}={_with_unit(v, unit.get((name, k)))}" for k, v in c.start_values.items())
        rows.append((name, c.component or "(FMU file)", fmu, extra, values))
    out += [f"components ({len(s.components)}):", _table(rows)]
    out.append(f"connections ({len(s.connections)} scalar, {len(s.bonds)} power bonds):")
    rows = [(f"{'.'.join(b.upstream)} -> {'.'.join(b.downstream)}", "power bond (upstream -> downstream)", "")
            for b in s.bonds]
    for c in s.connections:
        conv = "" if (c.factor, c.offset) == (1.0, 0.0) else f"x {_g(c.factor)}" + (
            f" + {_g(c.offset)}" if c.offset else "")
        rows.append((f"  {'.'.join(c.source)} -> {'.'.join(c.target)}",
                     f"[{unit.get(c.source) or '-'}] -> [{unit.get(c.target) or '-'}]", conv))
    out.append(_table(rows) if rows else "  none")
    out.append(f"signals ({len(s.signals)}):")
    out.append(_table([('.'.join(x.target), f"[{unit.get(x.target) or '-'}]", x.description) for x in s.signals])
               if s.signals else "  none")
    out.append(f"events ({len(s.events)}):")
    rows = []
    for e in s.events:
        val = "" if e.value is None else _with_unit(e.value, unit.get(e.target))
        rows.append((f"{_g(e.time)} s", e.action, ".".join(e.target), val))
    out.append(_table(rows) if rows else "  none")
    stop = f"stop: at {_g(s.stop_time)} s" + (f" (from {_g(s.start_time)} s)" if s.start_time else "")
    if s.stop_conditions:
        stop += ", or when " + " or ".join(
            f"{c.text} [{'.'.join(c.variable)} {c.op} {_with_unit(c.threshold, unit.get(c.variable))}]"
            for c in s.stop_conditions)
    out.append(stop)
    a = s.algorithm
    alg = f"algorithm: {a.method}, step {_g(a.step)} s, extrapolation order {a.extrapolation}"
    if a.adaptive:
        alg += (f", adaptive (tolerance {_g(a.adaptive['tolerance'])}, step in "
                f"[{_g(a.adaptive['min_step'])}, {_g(a.adaptive['max_step'])}] s)")
    if a.refine is not None:
        alg += (f", multi-rate steps of at most {a.refine.step_multiple} base steps while {a.refine.text}"
                + (f" and {_g(a.refine.hold)} s after" if a.refine.hold else ""))
    out.append(alg)
    interval = f"every {_g(s.output.interval)} s" if s.output.interval else "every step"
    out.append(f"output: {len(s.output.variables)} variables {interval}; {len(s.output.plot)} plot panels")
    out.append(f"unconnected inputs ({len(s.unconnected_inputs)}, held at their start values):")
    out.append(_table([(".".join(k), f"[{unit.get(k) or '-'}]") for k in s.unconnected_inputs])
               if s.unconnected_inputs else "  none")
    if s.cycle is not None:
        out.append(s.cycle.describe())
    if s.warnings:
        out.append(f"warnings ({len(s.warnings)}):")
        out += [f"  {w}" for w in s.warnings]
    return "\n".join(out)


def cmd_check(args) -> int:
    from . import load_scenario  # YAML, or SSP (.ssp/.ssd) by suffix

    scenario = load_scenario(args.scenario, build=not args.no_build, log=_log, overrides=args.set)
    print(describe(scenario))
    print("OK: the scenario is consistent")
    return EXIT_OK


# =========================================================================== run
def plot(scenario, result, panels, png: Path) -> Path:
    """One subplot per panel (a list of 'instance.variable' names), time on the x axis."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    models = _models_of(scenario)
    names = result.dtype.names
    panels = [[n for n in p if n in names] for p in panels]
    panels = [p for p in panels if p]
    if not panels:
        raise ScenarioError("nothing to plot: none of the plot variables is in the result")
    fig, axes = plt.subplots(len(panels), 1, sharex=True, figsize=(8, 2.2 + 1.8 * len(panels)), squeeze=False)
    for ax, panel in zip(axes[:, 0], panels):
        for n in panel:
            inst, _, var = n.partition(".")
            a, b, u = _display_scale(models[inst], var)
            ax.plot(result["time"], a * result[n] + b, label=f"{n} [{u}]" if u else n)
        ax.grid(True, alpha=0.4)
        ax.legend(loc="best", fontsize="small")
    axes[-1, 0].set_xlabel("time [s]")
    axes[0, 0].set_title(scenario.path.name)
    fig.tight_layout()
    return save_figure(fig, png, 100)


def _display_scale(model, var) -> tuple:
    """``(a, b, unit)``: plot ``a * value + b`` in the variable's display unit (rpm for rad/s), else as is."""
    from . import units

    v = model.vars.get(var)
    if v is None:
        return 1.0, 0.0, ""
    unit = model.unit_of(v) or ""
    shown = v.displayUnit or (v.declaredType.displayUnit if v.declaredType is not None else None)
    if unit and shown and shown != unit:
        try:
            a, b = model.units.conversion(unit, shown)
            return a, b, shown
        except units.UnitError:
            pass
    return 1.0, 0.0, unit


RESULTS = Path("results")


def results_base(scenario) -> Path:
    """``results/<stem>``, the CSV and plot of ``scenario`` without ``-o`` (``.csv``, ``.png`` appended).

    A results name belongs to the first scenario that ran under it (``results/.<stem>.source`` holds
    its path relative to the folder of ``results/``, so moving the whole tree keeps the names); a
    scenario of the same file name in another folder gets ``results/<stem>-<8 hex digits of a hash of
    that path>``, so two scenarios never write one file.
    """
    import hashlib

    source = os.path.relpath(Path(scenario).resolve(), RESULTS.resolve().parent)
    stem = Path(source).stem
    mark = RESULTS / f".{stem}.source"
    make_folder(RESULTS)
    try:
        fd = os.open(mark, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666)  # the first claim wins
    except FileExistsError:
        try:
            claimed = mark.read_text(encoding="utf-8", errors="surrogateescape").strip()
        except OSError as exc:  # a folder of that name, no permission
            raise OutputPathError(f"cannot read {mark}: {reason(exc)}") from None
        if claimed == source:
            return RESULTS / stem
        digest = hashlib.sha256(source.encode("utf-8", "surrogateescape")).hexdigest()[:8]
        return RESULTS / f"{stem}-{digest}"
    except OSError as exc:
        raise OutputFileError(f"cannot write {mark}: {reason(exc)}") from None
    with os.fdopen(fd, "w", encoding="utf-8", errors="surrogateescape") as fh:
        fh.write(source + "\n")
    return RESULTS / stem


def cmd_study(args) -> int:
    from .study import DaskPool, load_study, run_study

    study = load_study(args.study)
    if args.workers is not None and args.workers < 1:
        raise ScenarioError(f"--workers: at least 1, not {args.workers}")
    pool = DaskPool(args.dask, args.scheduler_file) if args.dask or args.scheduler_file else None
    out = Path(args.output) if args.output else RESULTS / study.name
    progress = args.progress if args.progress is not None else sys.stderr.isatty()
    try:
        result = run_study(study, out, workers=args.workers, pool=pool, progress=progress, log=_log)
    finally:
        if pool is not None:
            pool.close()
    print(f"study {study.name}: {len(result.rows)} cases ({result.computed} run now, "
          f"{len(result.rows) - result.computed} done before), {result.failed} failed; table: {result.table}")
    for row in result.rows:
        if row["status"] != "ok":
            print(f"  case {row['case']} failed: {row['message']}")
    return EXIT_OK if not result.failed else EXIT_RUN_FAILED


def cmd_report(args) -> int:
    from .report import run_report, study_report

    target = Path(args.result)
    if target.is_dir():
        target = target / "results.csv"
    if not target.is_file():
        raise ScenarioError(f"{args.result}: no such results file (a run's CSV or a study's folder)")
    is_study = (target.parent / "study.json").is_file() and target.name == "results.csv"
    if target.name == "results.csv" and not is_study and (target.parent / "cases").is_dir():
        raise ScenarioError(f"{target}: a study table without its study.json (run the study again: the done "
                            "cases are not recomputed)")
    out = Path(args.output) if args.output else target.with_suffix(".html")
    page = study_report(target, out) if is_study else run_report(target, out)
    print(f"report: {page}")
    return EXIT_OK


def cmd_compare(args) -> int:
    from .compare import compare, summary

    result = compare(Path(args.a), Path(args.b))
    print(summary(result, limit=args.top))
    if args.plot:
        from .compare import plot

        print(f"plot: {plot(result, Path(args.plot))}")
    return EXIT_OK


def cmd_run(args) -> int:
    from . import load_scenario  # YAML, or SSP (.ssp/.ssd) by suffix
    from . import run as run_loaded

    scenario = load_scenario(args.scenario, build=not args.no_build, log=_log, overrides=args.set)
    for w in scenario.warnings:
        _log(f"warning: {w}")
    def default(suffix):
        base = results_base(args.scenario)
        if args.set:  # another set of overrides is another run: results/<stem>-set-<hash of the overrides>
            import hashlib

            digest = hashlib.sha256("\n".join(args.set).encode("utf-8", "surrogateescape")).hexdigest()[:8]
            base = base.with_name(f"{base.name}-set-{digest}")
        return base.with_name(base.name + suffix)

    csv_path = None if args.no_csv else Path(args.output) if args.output else default(".csv")
    png, plot_vars = None, []
    if args.plot is not None:
        for item in args.plot:
            if item.lower().endswith(".png"):
                png = Path(item)
            else:
                plot_vars.append(item)
        png = png or default(".png")
        if plot_vars:  # check the names before running
            panels = _plot_panels(scenario, plot_vars)
        elif not scenario.output.plot:
            raise ScenarioError("--plot: the scenario has no output: plot: panels; name the variables: "
                                "--plot VAR ...")
        else:
            panels = scenario.output.plot
        for panel in panels:  # record what is plotted
            for name in panel:
                key = tuple(name.split(".", 1))
                if key not in scenario.output.variables:
                    scenario.output.variables.append(key)
    progress = args.progress if args.progress is not None else sys.stderr.isatty()
    try:
        result = run_loaded(scenario, csv_path, progress=progress, interrupt=True)
    except Exception as exc:
        from .recorder import ResultsFileError, ResultsWriteError
        from .instance import SimulationError

        if isinstance(exc, ResultsFileError) and not isinstance(exc, ResultsWriteError):
            _err(str(exc))
            return EXIT_BAD_INPUT
        if not isinstance(exc, (SimulationError, ResultsWriteError)):
            raise
        partial = getattr(exc, "result", None)
        if partial is not None and not args.quiet:
            print(partial.summary(), flush=True)
        _err(str(exc))
        if csv_path is not None and isinstance(exc, SimulationError):
            _log(f"partial results up to t = {_g(exc.time)} s: {csv_path}")
        return EXIT_RUN_FAILED
    if not args.quiet:
        print(result.summary(csv_path), flush=True)
    if result.interrupted:  # no cycle summary of a part of the cycle, no plot: the user asked to stop
        from .interrupt import exit_status

        _log(f"interrupted at t = {_g(result.stop_time)} s ({result.interrupted}); "
             + (f"results so far: {csv_path}" if csv_path is not None else "no results file (--no-csv)"))
        return exit_status(result.interrupted)
    # every number of the run as JSON beside its CSV (``ptcosim report`` reads it)
    summary_path = (csv_path or default(".csv")).with_suffix(".summary.json")
    write_output(summary_path, json.dumps({"scenario": str(args.scenario), "overrides": list(args.set),
                                           **result.as_dict()}, indent=2) + "\n")
    if result.cycle_results is not None:  # the scenario's cycle: key: its table
        if not args.quiet:
            print(f"{result.cycle_results.table()}\ncycle summary: {summary_path}")
    if png is not None:
        print(f"plot: {plot(scenario, result.result, panels, png)}")
    return EXIT_OK


def _plot_panels(scenario, names) -> list:
    """One panel per name given to --plot (a port: its tau and w), checked against the FMUs."""
    from .errors import did_you_mean

    models = _models_of(scenario)
    panels = []
    for name in names:
        inst, _, var = name.partition(".")
        if inst not in models:
            raise ScenarioError(f"--plot {name}: unknown instance '{inst}'{did_you_mean(inst, models)}")
        m = models[inst]
        if var in m.vars:
            panels.append([name])
        elif var in m.ports:
            panels.append([f"{inst}.{var}.tau", f"{inst}.{var}.w"])
        else:
            raise ScenarioError(f"--plot {name}: {m.label} has no variable '{var}'"
                                f"{did_you_mean(var, list(m.vars) + list(m.ports))}")
    return panels


def _models_of(scenario) -> dict:
    from .scenario import Model

    return {name: Model(Path(c.fmu), f"'{name}'") for name, c in scenario.components.items()}


# =========================================================================== list
def _unit_text(quantity) -> str:
    return "" if quantity is None or quantity.unit == "1" else quantity.unit


def _display(value, quantity) -> str:
    """``209.44 rad/s (2000 rpm)``: the value and, where the quantity has one, its display unit."""
    text = _with_unit(value, _unit_text(quantity))
    if quantity is not None and quantity.display and isinstance(value, (int, float)):
        du = next((d for d in quantity.display_units if d.name == quantity.display), None)
        if du is not None:
            text += f" ({_g(du.factor * value + du.offset, 5)} {du.name})"
    return text


def _range(lo, hi) -> str:
    if (lo is None or lo == -math.inf) and (hi is None or hi == math.inf):
        return ""
    return f"[{_g(lo) if lo is not None else '-inf'}, {_g(hi) if hi is not None else 'inf'}]"


def describe_class(name: str, cls, brief: bool = False) -> str:
    doc = (cls.__doc__ or "").strip().split("\n")[0]
    ports = ", ".join(f"{p.name} ({p.flow}, outputs {p.outputs})" for p in cls.PORTS) or "no ports"
    if brief:
        return f"{name:20s} {ports}\n{'':20s} {doc}"
    out = [f"{name}: {doc}", "  ports:"]
    out.append(_table([(p.name, p.flow, f"outputs {p.outputs}", p.description) for p in cls.PORTS], indent="    ")
               if cls.PORTS else "    none")
    out.append("  parameters:")
    out.append(_table([(p.name, _display(p.default, p.quantity) if p.kind == "real" else repr(p.default),
                        _range(p.min, p.max), "tunable" if p.tunable else "fixed", p.description)
                       for p in cls.PARAMETERS], indent="    ") if cls.PARAMETERS else "    none")
    out.append("  inputs:")
    out.append(_table([(i.name, _unit_text(i.quantity), f"start {_display(i.start, i.quantity)}",
                        _range(i.min, i.max), i.description) for i in cls.INPUTS], indent="    ")
               if cls.INPUTS else "    none")
    out.append("  outputs:")
    out.append(_table([(o.name, _unit_text(o.quantity), o.description) for o in cls.OUTPUTS], indent="    ")
               if cls.OUTPUTS else "    none")
    if cls.STATES:
        out.append("  states: " + ", ".join(f"{s.name} [{_unit_text(s.quantity) or '-'}]" for s in cls.STATES))
    return "\n".join(out)


def describe_fmu(path: Path, brief: bool = False) -> str:
    from .scenario import open_model

    m = open_model(path, path.name, path.name)
    md = m.md
    ports = ", ".join(f"{p} ({f or 'flow ?'})" for p, f in m.ports.items()) or "no ports"
    if brief:
        return f"{path.name:20s} {ports}\n{'':20s} {md.description or ''}"
    port_vars = set(m.port_variables())
    out = [f"{path} ({md.modelName}, FMI {md.fmiVersion}, generated by {md.generationTool or '?'})"]
    if md.description:
        out.append(f"  {md.description}")
    out.append("  ports:")
    out.append(_table([(p, f or "?", "outputs " + ("tau" if m.vars[f"{p}.tau"].causality == "output" else "w"))
                       for p, f in m.ports.items()], indent="    ") if m.ports else "    none")

    def rows(causality):
        return [(v.name, v.type, m.unit_of(v) or "", f"start {v.start}" if v.start is not None else "",
                 _range(v.min, v.max), v.variability if causality == "parameter" else "", v.description or "")
                for v in md.modelVariables if v.causality == causality and v.name not in port_vars]

    for title, causality in (("parameters", "parameter"), ("inputs", "input"), ("outputs", "output")):
        r = rows(causality)
        out += [f"  {title}:", _table(r, indent="    ") if r else "    none"]
    return "\n".join(out)


def cmd_list(args) -> int:
    from .scenario import _import_project

    _, registry = _import_project()
    names = args.names or list(registry.REGISTRY)
    blocks = []
    for name in names:
        if name.endswith(".fmu") or "/" in name:
            path = Path(name)
            if not path.is_file():
                raise ScenarioError(f"FMU file not found: {name}")
            blocks.append(describe_fmu(path, args.brief))
            continue
        if name not in registry.REGISTRY:
            from .errors import did_you_mean

            raise ScenarioError(f"unknown component '{name}'{did_you_mean(name, registry.REGISTRY)} "
                                f"(registry: {', '.join(registry.REGISTRY)})")
        try:
            cls = registry.load(name)
        except Exception as exc:  # a component being written: list the others
            blocks.append(f"{name}: cannot be loaded ({type(exc).__name__}: {exc})")
            continue
        blocks.append(describe_class(name, cls, args.brief))
    print(("\n" if args.brief else "\n\n").join(blocks))
    return EXIT_OK


# =========================================================================== build
def cmd_build(args) -> int:
    from .scenario import _import_project

    build_fmus, _ = _import_project()
    argv = list(args.names) + (["--check"] if args.check else []) + (["--force"] if args.force else [])
    argv += ["--fmi", args.fmi] + (["--export-layer", args.export_layer] if args.export_layer else [])
    return build_fmus.main(argv)


# =========================================================================== export-ssp, host-env
def cmd_export_ssp(args) -> int:
    import warnings

    from .ssp import SSPExportWarning, export_ssp

    out = Path(args.output or Path("results") / f"{Path(args.scenario).stem}.ssp")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", SSPExportWarning)  # printed below, once each
        report = export_ssp(args.scenario, out, strict=args.strict, build=not args.no_build, log=_log)
    for text in report.dropped:
        _log(f"warning: not in SSP: {text}")
    for text in report.notes:
        _log(f"warning: {text}")
    print(f"wrote {report.path} (parameter set '{report.parameter_set}', step {_g(report.step)} s"
          f"{'; ' + str(len(report.dropped)) + ' items not carried, see warnings' if report.dropped else ''})")
    return EXIT_OK


def cmd_host_env(args) -> int:
    from . import hosts

    return hosts.main([])


def cmd_schema(args) -> int:
    from .scenario_format import scenario_schema, schema_text
    from .study_format import study_schema

    text = schema_text(study_schema() if args.study else scenario_schema())
    if args.output is None:
        sys.stdout.write(text)
        return EXIT_OK
    write_output(args.output, text)
    print(f"schema: {args.output}")
    return EXIT_OK


# =========================================================================== main
def _add_overrides(command):
    command.add_argument("--set", action="append", default=[], metavar="TARGET=VALUE",
                         help="override a parameter (car.m=1800kg) or an entry (stop=20s, algorithm.step=2ms); "
                              "repeatable (docs/scenarios.md, Overrides)")


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="ptcosim", description="Co-simulation of FMI 2.0 CS FMUs from scenario files.",
                                epilog="Scenario format: docs/scenarios.md. Exit status: 0 ok, 1 run failed, "
                                       "2 bad scenario or arguments.")
    from importlib.metadata import PackageNotFoundError, version

    try:
        installed = version("powertrain-cosim")
    except PackageNotFoundError:  # run from a checkout that is not installed
        installed = "(not installed)"
    p.add_argument("--version", action="version", version=f"ptcosim {installed}")
    sub = p.add_subparsers(dest="command", metavar="{run,check,study,report,compare,list,build,export-ssp,host-env,schema,vehicle-from-epa}")
    sub.required = True

    r = sub.add_parser("run", help="run a scenario: CSV, summary, optional plot",
                       description="Run a scenario. Results go to results/<scenario>.csv (written as the run goes), "
                                   "a summary table (stop times, power-bond energy residuals) to stdout.")
    r.add_argument("scenario", help="scenario file (.yaml), or an SSP system (.ssp, .ssd)")
    r.add_argument("-o", "--output", metavar="CSV", help="CSV file (default: results/<scenario>.csv)")
    r.add_argument("--no-csv", action="store_true", help="write no CSV file")
    r.add_argument("--plot", nargs="*", metavar="ITEM",
                   help="write a PNG: of the scenario's output plot panels, or of the variables named "
                        "(one panel each); an ITEM ending in .png names the file (default results/<scenario>.png)")
    r.add_argument("--progress", dest="progress", action="store_true", default=None,
                   help="show a progress bar (default: when stderr is a terminal)")
    r.add_argument("--no-progress", dest="progress", action="store_false", help="no progress bar")
    r.add_argument("--no-build", action="store_true", help="do not build missing or stale registry FMUs")
    r.add_argument("-q", "--quiet", action="store_true", help="no summary")
    _add_overrides(r)
    r.set_defaults(func=cmd_run)

    c = sub.add_parser("check", help="load and check a scenario without running it",
                       description="Load and check a scenario: print its components, connections, power bonds, "
                                   "signals, events and unconnected inputs. Exit 2 with file:line: message if bad.")
    c.add_argument("scenario", help="scenario file (.yaml), or an SSP system (.ssp, .ssd)")
    c.add_argument("--no-build", action="store_true", help="do not build missing or stale registry FMUs")
    _add_overrides(c)
    c.set_defaults(func=cmd_check)

    st = sub.add_parser("study", help="run a parameter study: a base scenario, factors, a table of results",
                        description="Run every case of a study file (docs/studies.md) not yet done, on local "
                                    "worker processes or a Dask cluster; write <out>/results.csv.")
    st.add_argument("study", help="study file (.yaml)")
    st.add_argument("-o", "--output", metavar="DIR", help="study folder (default: results/<study>/)")
    st.add_argument("--workers", type=int, default=None, metavar="N", help="local worker processes (default: the core count)")
    st.add_argument("--dask", metavar="ADDRESS", help="a Dask scheduler (tcp://host:8786) to run the cases on")
    st.add_argument("--scheduler-file", metavar="FILE", help="a Dask scheduler file to run the cases on")
    st.add_argument("--progress", dest="progress", action="store_true", default=None, help="progress bar on stderr")
    st.add_argument("--no-progress", dest="progress", action="store_false", help="no progress bar")
    st.set_defaults(func=cmd_study)

    rp = sub.add_parser("report", help="a self-contained HTML page of a run (its CSV) or a study (its folder)")
    rp.add_argument("result", help="a run's CSV (results/<scenario>.csv) or a study's folder or results.csv")
    rp.add_argument("-o", "--output", metavar="HTML", help="page to write (default: beside the result, .html)")
    rp.set_defaults(func=cmd_report)

    cp = sub.add_parser("compare", help="compare two runs' CSV files: the largest differences, an overlay plot")
    cp.add_argument("a", help="first CSV")
    cp.add_argument("b", help="second CSV")
    cp.add_argument("--top", type=int, default=10, metavar="N", help="variables listed (default 10)")
    cp.add_argument("--plot", metavar="PNG", help="overlay of the variables that differ most")
    cp.set_defaults(func=cmd_compare)

    ls = sub.add_parser("list", help="list components: ports, parameters (units, defaults, ranges), inputs, outputs",
                        description="List registered components from their physics declarations, or FMU files "
                                    "from their model descriptions.")
    ls.add_argument("names", nargs="*", metavar="NAME", help="registry names or .fmu paths (default: all registered)")
    ls.add_argument("--brief", action="store_true", help="one entry per component: ports and summary")
    ls.set_defaults(func=cmd_list)

    b = sub.add_parser("build", help="build FMUs (build_fmus.py)",
                       description="Build registered components into fmus/<Name>.fmu (only what changed), "
                                   "validated with fmpy.validation.")
    b.add_argument("names", nargs="*", metavar="NAME", help="components to build (default: all registered)")
    b.add_argument("--check", action="store_true", help="report stale or missing FMUs, build nothing")
    b.add_argument("--force", action="store_true", help="rebuild even when up to date")
    b.add_argument("--fmi", choices=("2", "3"), default="2", help="FMI version (3: fmus/fmi3/, pythonfmu3)")
    b.add_argument("--export-layer", choices=("pythonfmu", "c"), default=None,
                   help="FMI 2.0 native layer: the project's C layer (default; pythonfmu's, with a warning, "
                        "where it cannot be compiled) or pythonfmu's")
    b.set_defaults(func=cmd_build)

    e = sub.add_parser("export-ssp", help="write a scenario as an SSP 1.0 archive (.ssp)",
                       description="Export a scenario as SSP 1.0: SystemStructure.ssd, the FMUs and one .ssv "
                                   "parameter set per component. What SSP cannot carry (signals other than "
                                   "constants, events, stop conditions, the algorithm) is reported on stderr.")
    e.add_argument("scenario", help="scenario file (.yaml)")
    e.add_argument("-o", "--output", metavar="SSP", help="archive to write (default: results/<scenario>.ssp)")
    e.add_argument("--strict", action="store_true", help="refuse (exit 2) if anything would be dropped")
    e.add_argument("--no-build", action="store_true", help="do not build missing or stale registry FMUs")
    e.set_defaults(func=cmd_export_ssp)

    h = sub.add_parser("host-env", help="print the environment a native (C/C++) FMI host needs",
                       description="Print export lines (LD_PRELOAD, PYTHONHOME, PYTHONPATH) for a native host "
                                   "such as ecos' CLI: eval \"$(ptcosim host-env)\" (cosim.hosts).")
    h.set_defaults(func=cmd_host_env)

    sc = sub.add_parser("schema", help="print (or write) the JSON Schema of scenario files",
                        description="The JSON Schema (draft 2020-12) of scenario files, generated from the format's "
                                    "one definition (cosim.scenario_format) with the registered signal kinds and "
                                    "algorithms; cosim/schema/scenario.schema.json is its output.")
    sc.add_argument("--study", action="store_true", help="the schema of study files instead (cosim.study_format)")
    sc.add_argument("-o", "--output", metavar="FILE", help="write it to FILE (default: stdout)")
    sc.set_defaults(func=cmd_schema)

    from .vehicle_from_epa import add_subparser as add_vehicle_from_epa

    add_vehicle_from_epa(sub)
    return p


def main(argv=None) -> int:
    for stream in (sys.stdout, sys.stderr):  # print what the terminal cannot encode as escapes, never fail on it
        if getattr(stream, "errors", None) == "strict" and hasattr(stream, "reconfigure"):
            stream.reconfigure(errors="backslashreplace")
    args = parser().parse_args(argv)
    try:
        return args.func(args)
    except ScenarioError as exc:
        _err(str(exc))
        return EXIT_BAD_INPUT
    except OutputFileError as exc:   # a device or a folder named as the output (2), a full disk (1)
        _err(str(exc))
        return EXIT_BAD_INPUT if isinstance(exc, OutputPathError) else EXIT_RUN_FAILED
    except KeyboardInterrupt:
        _err("interrupted")
        return 130
    except Exception as exc:  # noqa: BLE001 - a bug: one line instead of a traceback, unless asked for
        if os.environ.get("PTCOSIM_TRACEBACK"):
            raise
        from .errors import one_line

        _err(one_line(f"internal error: {type(exc).__name__}: {exc} (a bug of ptcosim; PTCOSIM_TRACEBACK=1 "
                      "shows where)"))
        return EXIT_INTERNAL


if __name__ == "__main__":
    sys.exit(main())
