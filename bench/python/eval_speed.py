"""The cost of `Design.eval` per point, beside the run-time evaluator's own (`backstep stats`).

    python bench/python/eval_speed.py                 # every core
    taskset -c 0 python bench/python/eval_speed.py    # one core

10^6 points of the paper's tracking law, and of the two-link arm's (specs/block/arm2.toml,
two inputs): per-point states and inputs, the gains, the reference and the actuator's
constants shared, as a grid or a Monte Carlo sample has them. Prints, for each, the best of
seven calls, in ns per point, and its ratio to the evaluator's time for one evaluation (the
law's native code at one point, which `backstep stats` measures). Each point's domain check
is in the batch's time (the arm's: every G_i's condition number), not in the evaluator's.
"""

from __future__ import annotations

import os
import time
from pathlib import Path

import numpy as np

import backstep

REPO = Path(__file__).resolve().parents[2]
POINTS = 10**6


def best_of_seven(design: backstep.Design, x: np.ndarray, u: np.ndarray, args: dict) -> float:
    design.eval(x[:1000], u[:1000], **args)  # warm up
    best = float("inf")
    for _ in range(7):
        started = time.perf_counter()
        design.eval(x, u, **args)
        best = min(best, time.perf_counter() - started)
    return best


def report(name: str, design: backstep.Design, best: float) -> None:
    per_point = best / POINTS * 1e9
    tape = min(design.stats()["evaluator_ns"] for _ in range(3))
    print(f"{name}: Design.eval, 10^6 points: {best * 1e3:.1f} ms, {per_point:.1f} ns per point")
    print(f"{name}: the evaluator, one point: {tape:.1f} ns")
    print(f"{name}: ratio: {per_point / tape:.2f}")


def main() -> None:
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    print(f"cores: {cores}")
    rng = np.random.default_rng(0)
    paper = backstep.Design.from_file(REPO / "specs/paper.toml")
    x = rng.uniform(-0.5, 0.5, size=(POINTS, 2))
    u = rng.uniform(-0.4, 0.6, size=POINTS)
    args = dict(yd=[0.2, 0.3, 0.0, -0.3], k=[2.0, 2.0, 2.0], p1=100.0, p2=0.1, u_min=-0.5, u_max=0.75)
    report("paper", paper, best_of_seven(paper, x, u, args))
    arm = backstep.Design.from_file(REPO / "specs/block/arm2.toml")
    x = rng.uniform(-0.5, 0.5, size=(POINTS, 4))
    u = rng.uniform(-3.0, 3.0, size=(POINTS, 2))
    yd = np.array([[0.3, 0.2, 0.0, -0.1], [-0.2, 0.1, 0.1, 0.0]])
    args = dict(yd=yd, k=[2.0, 2.0, 2.0], p1=100.0, p2=0.01, u_min=[-40.0, -15.0], u_max=[40.0, 15.0])
    report("arm2", arm, best_of_seven(arm, x, u, args))


if __name__ == "__main__":
    main()
