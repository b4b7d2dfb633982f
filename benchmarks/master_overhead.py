"""The master's cost per FMU exchange against a bare FMU2Slave loop, in one run.

    python benchmarks/master_overhead.py [--steps 4000] [--repeat 5]

Both drive the same four FMUs (benchmarks/two_inertia.py: TorqueSource,
Inertia, Spring, Inertia; six connections), fixed step 1 ms, Jacobi,
extrapolation 0:

* **bare**: fmpy ``FMU2Slave`` instances, value references resolved once,
  preallocated ctypes arrays, per step: copy the six coupled values, then
  ``fmi2SetReal`` / ``fmi2DoStep`` / ``fmi2GetReal`` per FMU (fmpy's
  low-level methods, status checked by fmpy), nothing recorded;
* **master**: ``cosim.master.run`` with everything it does on every step
  (status and NaN checks of every output, exchange history, three power
  bonds, stop-condition evaluation) and rows recorded every 10 ms into
  memory; only its stepping loop is timed (``RunResult.loop_time``).

Runs alternate (bare, master, bare, ...) and the fastest of each is kept,
which filters out other load on a shared machine. One "exchange" is one
FMU's set + doStep + get. The last line is the ratio master / bare (goal:
at most 1.10).

``--instructions`` counts instead of timing: each loop runs under valgrind's
callgrind twice, for ``--steps`` and three times as many steps, and the
difference of the two instruction counts over the steps between is the
loop's instructions per step, set-up excluded (hash seed fixed). The count is the same whatever
else the machine does (a ratio of work, not of seconds: cache misses and
branch mispredictions are not in it); needs ``valgrind`` on the PATH.
"""
from __future__ import annotations

import argparse
import ctypes
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
import two_inertia  # noqa: E402

from powertrain_cosim.cosim.master import run  # noqa: E402

#: spring damping (N.m.s/rad): explicit order-0 Jacobi feeds energy into the undamped oscillator
#: (growth ~14 1/s at h = 1 ms); d = 3 damps it at 40 1/s so long runs stay bounded
DAMPING = 3.0


def bare_loop(paths: dict, steps: int, h: float) -> float:
    """Seconds per step of the hand-written loop."""
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave

    sc = two_inertia.scenario(paths, step=h, stop=steps * h, damping=DAMPING)
    fmus, md_cache, dirs = {}, {}, []
    for name, spec in sc.components.items():
        key = str(spec.fmu)
        if key not in md_cache:
            md_cache[key] = (read_model_description(key), extract(key))
            dirs.append(md_cache[key][1])
        md, unzipdir = md_cache[key]
        f = FMU2Slave(guid=md.guid, unzipDirectory=unzipdir, modelIdentifier=md.coSimulation.modelIdentifier,
                      instanceName=name)
        f.instantiate()
        vrs = {v.name: v.valueReference for v in md.modelVariables}
        for var, value in spec.start_values.items():
            f.setReal([vrs[var]], [value])
        f.setupExperiment(startTime=0.0)
        f.enterInitializationMode()
        f.exitInitializationMode()
        fmus[name] = (f, vrs)
    # per instance: connected inputs and outputs as ctypes arrays
    ins = {n: [] for n in fmus}
    outs = {n: [] for n in fmus}
    for c in sc.connections:
        ins[c.target[0]].append(c.target[1])
        if c.source[1] not in outs[c.source[0]]:
            outs[c.source[0]].append(c.source[1])
    plan = []
    for n, (f, vrs) in fmus.items():
        in_vr = (ctypes.c_uint * len(ins[n]))(*[vrs[v] for v in ins[n]])
        out_vr = (ctypes.c_uint * len(outs[n]))(*[vrs[v] for v in outs[n]])
        plan.append([f, in_vr, (ctypes.c_double * len(ins[n]))(), len(ins[n]),
                     out_vr, (ctypes.c_double * len(outs[n]))(), len(outs[n])])
    index = {n: i for i, n in enumerate(fmus)}
    copies = []
    for c in sc.connections:
        dst = plan[index[c.target[0]]]
        src = plan[index[c.source[0]]]
        copies.append((dst[2], ins[c.target[0]].index(c.target[1]), src[5], outs[c.source[0]].index(c.source[1])))
    for f, in_vr, in_val, n_in, out_vr, out_val, n_out in plan:
        f.fmi2GetReal(f.component, out_vr, n_out, out_val)
    t0 = time.perf_counter()
    t = 0.0
    for k in range(steps):
        for dst, i, src, j in copies:
            dst[i] = src[j]
        for f, in_vr, in_val, n_in, out_vr, out_val, n_out in plan:
            f.fmi2SetReal(f.component, in_vr, n_in, in_val)
            f.fmi2DoStep(f.component, t, h, 1)
            f.fmi2GetReal(f.component, out_vr, n_out, out_val)
        t = (k + 1) * h
    elapsed = time.perf_counter() - t0
    for f, *_ in plan:
        f.terminate()
        f.freeInstance()
    import shutil
    for d in dirs:
        shutil.rmtree(d, ignore_errors=True)
    return elapsed / steps


def master_loop(paths: dict, steps: int, h: float) -> float:
    r = run(two_inertia.scenario(paths, step=h, stop=steps * h, interval=10 * h, damping=DAMPING))
    assert r.steps == steps
    return r.loop_time / steps


def _instructions(mode: str, steps: int) -> int:
    """Instructions valgrind's callgrind counts for this script's ``--loop mode --steps steps`` run."""
    import os
    import re
    import subprocess
    import tempfile

    with tempfile.TemporaryDirectory() as tmp:
        out = subprocess.run(["valgrind", "--tool=callgrind", f"--callgrind-out-file={os.path.join(tmp, 'cg.out')}",
                              sys.executable, __file__, "--loop", mode, "--steps", str(steps)],
                             capture_output=True, text=True, check=True,
                             env={**os.environ, "PYTHONHASHSEED": "0"})  # the same dict layouts every run
    return int(re.search(r"Collected : (\d+)", out.stderr).group(1))


def instructions_per_step(steps: int) -> int:
    """bare and master: instructions per step from runs of ``steps`` and ``3 steps`` steps."""
    per_step = {}
    for mode in ("bare", "master"):
        per_step[mode] = (_instructions(mode, 3 * steps) - _instructions(mode, steps)) / (2 * steps)
        print(f"{mode:6s}: {per_step[mode]:12.0f} instructions per step (callgrind, {steps} and {3 * steps} steps)")
    print(f"master / bare = {per_step['master'] / per_step['bare']:.3f} (instructions)")
    return 0


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--steps", type=int, default=4000)
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--instructions", action="store_true", help="count instructions with valgrind instead of timing")
    ap.add_argument("--loop", choices=("bare", "master"), help=argparse.SUPPRESS)  # one loop, for --instructions
    args = ap.parse_args(argv)
    paths = two_inertia.fmu_paths()
    h = 1e-3
    n_fmu = 4
    if args.loop:
        (bare_loop if args.loop == "bare" else master_loop)(paths, args.steps, h)
        return 0
    if args.instructions:
        return instructions_per_step(args.steps)
    bare, master = [], []
    for _ in range(args.repeat):
        bare.append(bare_loop(paths, args.steps, h))
        master.append(master_loop(paths, args.steps, h))
    b, m = min(bare), min(master)
    print(f"{n_fmu} FMUs, {args.steps} steps of {h * 1e3:g} ms, best of {args.repeat} (alternating)")
    print(f"bare FMU2Slave loop : {b * 1e6 / n_fmu:8.2f} us per FMU exchange  ({b * 1e6:8.1f} us per step)")
    print(f"cosim master        : {m * 1e6 / n_fmu:8.2f} us per FMU exchange  ({m * 1e6:8.1f} us per step)")
    print(f"master / bare = {m / b:.3f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
