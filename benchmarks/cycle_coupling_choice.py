"""A drive cycle (the WLTC by default) under other communication steps, against its monolithic reference.

    python benchmarks/cycle_coupling_choice.py [--cycle wltc|udds] [--stop 1800] [--repeat 1]
    python benchmarks/cycle_coupling_choice.py --scenario scenarios/vehicles/<car>_udds.yaml --stop 300

The reference (``cosim.monolithic``, Radau, rtol 1e-8: about 15 minutes for the full WLTC) is solved
once; each candidate is the shipped scenario (``scenarios/<cycle>.yaml``, or ``--scenario``: any scenario
with the cycles' layout, such as a car's from ``scenarios/vehicles/``) with its base step and its
drive line's ``step_multiple`` and ``integrator_step`` changed (a scenario file extending the shipped
one, written to a temporary folder), run through the FMUs and
compared on the reference's output times (``cosim.monolithic.compare``): the fuel at the end and the
largest speed error with its time and the RMS speed error (relative to the peak speed). Wall times as in
``launch_coupling_choice.py``: the candidates alternate with ``--repeat``; the ratio is the shipped
coupling's minimum over the candidate's. The goal (docs/performance.md): fuel within 0.1 % and speed
within 0.5 % of the peak, as fast as possible.
"""
from __future__ import annotations

import argparse
import math
import sys
import tempfile
from pathlib import Path

import numpy as np
import yaml

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from coupling_choice import load_average, print_table, run_candidates  # noqa: E402  (this folder)
from powertrain_cosim.cosim.monolithic import compare, key_outputs, reference_for  # noqa: E402

DRIVE_LINE = ("engine", "converter", "gearbox", "diff", "car")
FUEL = "engine.fuel_mass_used"
SPEED = "car.speed"
#: the refinement of scenarios/wltc_fast.yaml: the drive line at the base step near a shift line
NEAR_SHIFT = {"when": "gearbox.shift_margin < 0.4 m/s", "step_multiple": 1}
#: name, base step [ms], the drive line's step multiple, its refinement (``algorithm: refine``) or None
CANDIDATES = [
    ("base 10 ms, drive line 20 ms (shipped)", 10, 2, None),
    ("base 20 ms, drive line 20 ms", 20, 1, None),
    ("base 10 ms, drive line 40 ms", 10, 4, None),
    ("base 20 ms, drive line 40 ms", 20, 2, None),
    ("base 20 ms, drive line 40 ms, 20 ms near a shift line (wltc_fast.yaml)", 20, 2, NEAR_SHIFT),
]


def variant(shipped: Path, path: Path, base_ms: int, multiple: int, refine=None) -> Path:
    """A scenario file extending ``shipped`` with the candidate's base step, drive-line step and refinement."""
    line_step = f"{base_ms * multiple} ms"
    components = {n: {"step_multiple": multiple, "parameters": {"integrator_step": line_step}} for n in DRIVE_LINE}
    algorithm = {"step": f"{base_ms} ms", **({"refine": refine} if refine else {})}
    doc = {"extends": str(shipped), "components": components, "algorithm": algorithm}
    path.write_text(yaml.safe_dump(doc, sort_keys=False))
    return path


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cycle", default="wltc", choices=("wltc", "udds"))
    ap.add_argument("--scenario", type=Path, default=None,
                    help="a scenario file with the cycles' drive line (engine, converter, gearbox, diff, car) "
                         "instead of scenarios/<cycle>.yaml")
    ap.add_argument("--stop", type=float, default=None, help="simulated span [s] (default: the whole cycle)")
    ap.add_argument("--repeat", type=int, default=1)
    args = ap.parse_args()
    from powertrain_cosim.cosim import load_scenario

    shipped = args.scenario.resolve() if args.scenario else ROOT / "scenarios" / f"{args.cycle}.yaml"
    names = list(dict.fromkeys(key_outputs(load_scenario(shipped, log=lambda _: None)) + [FUEL, SPEED]))
    print(f"{load_average()}; reference of {shipped.name} ...", flush=True)
    ref = reference_for(shipped, names, stop_time=args.stop)
    fuel_ref = float(ref.result[FUEL][-1])
    t_ref = ref.result["time"]

    def describe(c):
        cs = c.result
        sel = t_ref <= cs["time"][-1] + 1e-9
        err = np.interp(t_ref[sel], cs["time"], cs[SPEED]) - ref.result[SPEED][sel]
        peak = c.scale[SPEED] or math.nan      # a span in which the car stands still: no relative error
        fuel = 100 * (float(cs[FUEL][-1]) - fuel_ref) / fuel_ref
        worst = int(np.argmax(np.abs(err)))
        return (f"fuel {fuel:+7.3f} %  speed max {100 * c.max_error[SPEED] / peak:6.3f} % "
                f"(at {t_ref[sel][worst]:.2f} s), RMS {100 * math.sqrt(float(np.mean(err * err))) / peak:6.3f} % "
                "of the peak")

    with tempfile.TemporaryDirectory() as tmp:
        candidates = []
        for k, (name, base_ms, multiple, refine) in enumerate(CANDIDATES):
            path = variant(shipped, Path(tmp) / f"candidate{k}.yaml", base_ms, multiple, refine)
            candidates.append((name, lambda p=path, h=base_ms * 1e-3: compare(p, h, ref, names, stop_time=args.stop)))
        rows, walls = run_candidates(candidates, describe, args.repeat)
    print(f"reference: fuel {fuel_ref * 1e3:.2f} g over {t_ref[-1]:g} s; {load_average()}")
    print_table(candidates, rows, walls)


if __name__ == "__main__":
    main()
