#!/usr/bin/env python3
"""Reference fixtures for backstep, built independently in CasADi.

For every spec in specs/, this script builds the backstepping recursion of
shared/notes/math.md in CasADi SX, with CasADi's own differentiation (jacobian for g_i,
jtimes for every total time derivative), evaluates it at seeded random points, and writes
tests/casadi/<spec>.json. It shares no code with the Rust design: it reads the spec's TOML
and evaluates its right-hand sides with a small SX wrapper.

    python3 tests/casadi/generate.py          # regenerate every fixture in place

Output is deterministic: fixed seeds, sorted keys, shortest round-trip floats.
"""

import json
import math
import pathlib
import random
import sys
import tomllib

import casadi as ca

ROOT = pathlib.Path(__file__).resolve().parents[2]
SPECS = ROOT / "specs"
OUT = pathlib.Path(__file__).resolve().parent
POINTS_PER_SPEC = 12


class Sym:
    """An SX value with the f64 methods a spec may call, so a spec's Rust expression
    `a * x1.powi(2) + x2` evaluates as Python with the same meaning."""

    def __init__(self, sx):
        self.sx = sx

    @staticmethod
    def of(value):
        return value.sx if isinstance(value, Sym) else value

    def __add__(self, o): return Sym(self.sx + Sym.of(o))
    def __radd__(self, o): return Sym(Sym.of(o) + self.sx)
    def __sub__(self, o): return Sym(self.sx - Sym.of(o))
    def __rsub__(self, o): return Sym(Sym.of(o) - self.sx)
    def __mul__(self, o): return Sym(self.sx * Sym.of(o))
    def __rmul__(self, o): return Sym(Sym.of(o) * self.sx)
    def __truediv__(self, o): return Sym(self.sx / Sym.of(o))
    def __rtruediv__(self, o): return Sym(Sym.of(o) / self.sx)
    def __neg__(self): return Sym(-self.sx)
    def powi(self, k): return Sym(self.sx ** int(k))
    def powf(self, p): return Sym(self.sx ** float(Sym.of(p)))
    def sqrt(self): return Sym(ca.sqrt(self.sx))
    def exp(self): return Sym(ca.exp(self.sx))
    def ln(self): return Sym(ca.log(self.sx))
    def sin(self): return Sym(ca.sin(self.sx))
    def cos(self): return Sym(ca.cos(self.sx))
    def tan(self): return Sym(ca.tan(self.sx))
    def tanh(self): return Sym(ca.tanh(self.sx))


class Num(float):
    """A float literal of the spec, which may also receive a method call (`2.0.sqrt()`)."""

    def powi(self, k): return Num(float(self) ** int(k))
    def powf(self, p): return Num(float(self) ** float(p))
    def sqrt(self): return Num(math.sqrt(self))
    def exp(self): return Num(math.exp(self))
    def ln(self): return Num(math.log(self))
    def sin(self): return Num(math.sin(self))
    def cos(self): return Num(math.cos(self))
    def tan(self): return Num(math.tan(self))
    def tanh(self): return Num(math.tanh(self))


def rust_to_python(expr):
    """Rust expression syntax as the specs use it is Python syntax, except that a method
    call on a bare literal (`2.0.sqrt()`) needs the literal wrapped."""
    import re
    return re.sub(r"(?<![\w.])(\d+\.\d*(?:[eE][-+]?\d+)?|\d+(?:[eE][-+]?\d+)?)(?=\.[a-z])", r"Num(\1)", expr)


def build(spec):
    """The symbolic design of one spec. Returns (inputs, outputs) as SX."""
    states = spec["states"]
    n = len(states)
    jet = n + 2
    x = ca.SX.sym("x", n)
    u = ca.SX.sym("u")
    yd = ca.SX.sym("yd", jet)
    k = ca.SX.sym("k", n + 1)
    p1, p2, umin, umax = (ca.SX.sym(s) for s in ("p1", "p2", "umin", "umax"))
    gamma = float(spec.get("gamma", 2.0))

    env = {"Num": Num}
    for i, s in enumerate(states):
        env[s] = Sym(x[i])
    env[spec["input"]] = Sym(u)
    for name, value in spec.get("params", {}).items():
        env[name] = float(value)

    rhs = []
    for s in states:
        value = eval(rust_to_python(spec["dynamics"][s]), {"__builtins__": {}}, env)
        rhs.append(Sym.of(value) if isinstance(value, Sym) else ca.SX(float(value)))
    nxt = [x[i + 1] for i in range(n - 1)] + [u]
    g = [ca.jacobian(rhs[i], nxt[i]) for i in range(n)]
    f = [ca.substitute(rhs[i], nxt[i], 0) for i in range(n)]

    # Every eta_i is a function of x and the reference jet; its total derivative is the
    # directional derivative along (x', y_d^(1..)), taken by CasADi's forward mode.
    z = ca.vertcat(x, yd)
    zdot = ca.vertcat(*rhs, yd[1:], 0)

    def ddt(e):
        return ca.jtimes(e, z, zdot)

    phi, eta, eta_dot = [], [], []
    for i in range(n):
        if i == 0:
            phi_i = x[0] - yd[0]
            eta_i = (yd[1] - f[0] - k[0] * phi_i) / g[0]
        else:
            phi_i = x[i] - eta[i - 1]
            eta_i = (eta_dot[i - 1] - f[i] - g[i - 1] * phi[i - 1] - k[i] * phi_i) / g[i]
        phi.append(phi_i)
        eta.append(eta_i)
        eta_dot.append(ddt(eta_i))

    rho = u - eta[-1]
    h = ca.if_else(u > 0, 1 - (u / umax) ** gamma, 1 - (u / umin) ** gamma)
    uc = (p1 * p2 * u + eta_dot[-1] - g[-1] * phi[-1] - k[n] * rho) / (p1 * h)
    v = 0.5 * (sum(p ** 2 for p in phi) + rho ** 2)
    v_dot = -sum(k[i] * phi[i] ** 2 for i in range(n)) - k[n] * rho ** 2

    inputs = [x, u, yd, k, p1, p2, umin, umax]
    outputs = {
        "phi": ca.vertcat(*phi),
        "eta": ca.vertcat(*eta),
        "eta_dot": ca.vertcat(*eta_dot),
        "rho": rho,
        "uc": uc,
        "v": v,
        "v_dot": v_dot,
    }
    return inputs, outputs


def operation_count(inputs, expr):
    """Arithmetic operations and function calls CasADi needs for `expr` after its common
    subexpression elimination: every instruction but inputs, outputs and constants."""
    fn = ca.Function("count", inputs, [expr], {"cse": True})
    skip = {ca.OP_INPUT, ca.OP_OUTPUT, ca.OP_CONST, ca.OP_PARAMETER}
    return sum(1 for i in range(fn.n_instructions()) if fn.instruction_id(i) not in skip)


def random_point(rng, n, spec_name, index):
    """A point inside the design's domain: |u| strictly inside its bounds, both signs of u."""
    umin = -rng.uniform(0.3, 1.5)
    umax = rng.uniform(0.3, 1.5)
    side = umax if index % 2 == 0 else umin
    return {
        "x": [rng.uniform(-0.8, 0.8) for _ in range(n)],
        "u": side * rng.uniform(0.0, 0.9),
        "yd": [rng.uniform(-1.0, 1.0) for _ in range(n + 2)],
        "k": [rng.uniform(0.5, 3.0) for _ in range(n + 1)],
        "p1": rng.uniform(1.0, 100.0),
        "p2": rng.uniform(0.05, 1.0),
        "umin": umin,
        "umax": umax,
    }


def generate(path):
    spec = tomllib.loads(path.read_text())
    n = len(spec["states"])
    inputs, outputs = build(spec)
    names = list(outputs)
    fn = ca.Function("design", inputs, [outputs[name] for name in names])
    rng = random.Random(f"backstep:{path.stem}")
    points = []
    for index in range(POINTS_PER_SPEC):
        point = random_point(rng, n, path.stem, index)
        args = [point[key] for key in ("x", "u", "yd", "k", "p1", "p2", "umin", "umax")]
        values = fn(*args)
        tracking = {}
        for name, value in zip(names, values):
            flat = [float(v) for v in ca.DM(value).full().ravel()]
            tracking[name] = flat if name in ("phi", "eta", "eta_dot") else flat[0]
        points.append({"point": point, "tracking": tracking})
    fixture = {
        "spec": f"specs/{path.name}",
        "generator": f"casadi {ca.__version__}",
        "casadi_uc_operations": operation_count(inputs, outputs["uc"]),
        "points": points,
    }
    out = OUT / f"{path.stem}.json"
    out.write_text(json.dumps(fixture, indent=1, sort_keys=True) + "\n")
    return out


def main():
    specs = sorted(SPECS.glob("*.toml"))
    if not specs:
        sys.exit("no specs found in specs/")
    for path in specs:
        out = generate(path)
        print(f"wrote {out.relative_to(ROOT)}")


if __name__ == "__main__":
    main()
