"""The cost of `Design.eval` per point, beside the run-time evaluator's own (`backstep stats`).

    python bench/python/eval_speed.py                 # every core
    taskset -c 0 python bench/python/eval_speed.py    # one core

10^6 points of the paper's tracking law: per-point states and inputs, the gains, the
reference and the actuator's constants shared, as a grid or a Monte Carlo sample has them.
Prints the best of seven calls, in ns per point, and its ratio to the evaluator's time for one
evaluation (the law's native code at one point, which `backstep stats` measures).
"""

from __future__ import annotations

import os
import time
from pathlib import Path

import numpy as np

import backstep

REPO = Path(__file__).resolve().parents[2]
POINTS = 10**6


def main() -> None:
    design = backstep.Design.from_file(REPO / "specs/paper.toml")
    rng = np.random.default_rng(0)
    x = rng.uniform(-0.5, 0.5, size=(POINTS, 2))
    u = rng.uniform(-0.4, 0.6, size=POINTS)
    args = dict(yd=[0.2, 0.3, 0.0, -0.3], k=[2.0, 2.0, 2.0], p1=100.0, p2=0.1, u_min=-0.5, u_max=0.75)
    design.eval(x[:1000], u[:1000], **args)  # warm up
    best = float("inf")
    for _ in range(7):
        started = time.perf_counter()
        design.eval(x, u, **args)
        best = min(best, time.perf_counter() - started)
    per_point = best / POINTS * 1e9
    tape = min(design.stats()["evaluator_ns"] for _ in range(3))
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    print(f"cores: {cores}")
    print(f"Design.eval, 10^6 points: {best * 1e3:.1f} ms, {per_point:.1f} ns per point")
    print(f"the evaluator, one point: {tape:.1f} ns")
    print(f"ratio: {per_point / tape:.2f}")


if __name__ == "__main__":
    main()
