"""Couplings of one scenario against its monolithic reference, timed in one run (the shared part of
``launch_coupling_choice.py`` and ``cycle_coupling_choice.py``).

A candidate is a name and a function that runs the scenario under that coupling and returns a
``cosim.monolithic.Comparison``; ``describe`` turns a comparison into the accuracy columns. The
candidates alternate ``repeat`` times (the machine's speed drifts: a ratio is only meaningful within
one run); the first candidate is the baseline of the ratio column.
"""
from __future__ import annotations

import os
import statistics


def run_candidates(candidates, describe, repeat: int = 1) -> tuple:
    """(accuracy text per name, wall times per name), printing each run as it ends."""
    walls = {name: [] for name, _ in candidates}
    rows = {}
    for _ in range(repeat):
        for name, run in candidates:
            c = run()
            if c.error:
                rows[name] = f"failed at t = {c.failed_at:g} s: {c.error}"
                print(f"  {name:44s} {rows[name]}", flush=True)
                continue
            walls[name].append(c.wall_time)
            rows[name] = describe(c)
            print(f"  {name:44s} {rows[name]}  wall {c.wall_time:6.2f} s", flush=True)
    return rows, walls


def print_table(candidates, rows, walls, baseline_label: str = "shipped / this"):
    """One line per candidate: its accuracy, wall min and median, and the baseline's min over its min."""
    first = walls[candidates[0][0]]
    base = min(first) if first else None
    for name, _ in candidates:
        w = walls[name]
        timing = ""
        if w:
            timing = f"wall min {min(w):6.2f} s median {statistics.median(w):6.2f} s"
            if base is not None:
                timing += f", {baseline_label} {base / min(w):5.2f}"
        print(f"{name:44s} {rows[name]}  {timing}")


def load_average() -> str:
    return f"load average {os.getloadavg()[0]:.2f}"
