#!/usr/bin/env python3
"""Reference fixtures for backstep, built independently in CasADi.

For every spec in specs/, this script builds the backstepping recursion of
shared/notes/math.md in CasADi SX, in both modes (tracking, and the barrier-Lyapunov
constrained design), with CasADi's own differentiation (jacobian for g_i, jtimes for every
total time derivative), evaluates it at seeded random points (feasible ones for the
constrained mode), and writes tests/casadi/<spec>.json. It shares no code with the Rust design: it reads the spec's TOML
and evaluates its right-hand sides with a small SX wrapper.

It also writes tests/casadi/c/laws.c: CasADi's generated C (with its common subexpression
elimination) of u_c for both laws of the benchmarked specs, which the bench crate compiles
and times next to the generated Rust.

    python3 tests/casadi/generate.py              # regenerate every fixture and the C
    python3 tests/casadi/generate.py chain8       # one fixture (the C is left alone)
    python3 tests/casadi/generate.py --recount    # and count CasADi's operations afresh

Output is deterministic: fixed seeds, sorted keys, shortest round-trip floats.

CasADi's operation counts (its common subexpression elimination over u_c, minutes for the
largest chains) are keyed on their inputs: each fixture records `counts_key`, a hash of the
spec file, this script and CasADi's version, and a regeneration whose key matches the
fixture's keeps its counts; every signal's values are computed afresh every time.
"""

import concurrent.futures
import hashlib
import json
import math
import os
import pathlib
import random
import sys
import tomllib

import casadi as ca

ROOT = pathlib.Path(__file__).resolve().parents[2]
SPECS = ROOT / "specs"
OUT = pathlib.Path(__file__).resolve().parent
POINTS_PER_SPEC = 12
# The specs whose u_c CasADi's generated C holds for the side-by-side benchmark.
BENCH_SPECS = ("paper", "sixth_order", "chain8")
C_OUT = OUT / "c" / "laws.c"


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
    """The symbolic design of one spec in both modes. Returns (inputs, tracking, constrained)
    with the inputs in the order [x, u, yd, lo, hi, k, p1, p2, umin, umax, delta]."""
    states = spec["states"]
    n = len(states)
    jet = n + 2
    x = ca.SX.sym("x", n)
    u = ca.SX.sym("u")
    yd = ca.SX.sym("yd", jet)
    lo = ca.SX.sym("lo", jet)
    hi = ca.SX.sym("hi", jet)
    k = ca.SX.sym("k", n + 1)
    p1, p2, umin, umax, delta = (ca.SX.sym(s) for s in ("p1", "p2", "umin", "umax", "delta"))
    gamma = float(spec.get("gamma", 2.0))
    r = int(spec.get("r", 1))

    rhs, theta = right_hand_sides(spec, x, u)
    # The laws that know their plant take the unknowns at their nominal values.
    nominal = ca.vertcat(*(float(spec["params"][name]) for name in spec.get("unknown", [])))
    rhs = [ca.substitute(r, theta, nominal) for r in rhs]
    nxt = [x[i + 1] for i in range(n - 1)] + [u]
    g = [ca.jacobian(rhs[i], nxt[i]) for i in range(n)]
    f = [ca.substitute(rhs[i], nxt[i], 0) for i in range(n)]

    # Every eta_i is a function of x and the jets; its total derivative is the directional
    # derivative along (x', y_d^(1..), y_lo^(1..), y_hi^(1..)), taken by CasADi's forward mode.
    z = ca.vertcat(x, yd, lo, hi)
    zdot = ca.vertcat(*rhs, yd[1:], 0, lo[1:], 0, hi[1:], 0)

    def ddt(e):
        return ca.jtimes(e, z, zdot)

    h = ca.if_else(u > 0, 1 - (u / umax) ** gamma, 1 - (u / umin) ** gamma)

    def recursion(first_gain, first_cross):
        """The recursion with the first step's gain on phi_1 and its cross term c_1."""
        phi, eta, eta_dot, cross = [], [], [], []
        for i in range(n):
            if i == 0:
                phi_i = x[0] - yd[0]
                eta_i = (yd[1] - f[0] - first_gain * phi_i) / g[0]
                c_i = first_cross(phi_i)
            else:
                phi_i = x[i] - eta[i - 1]
                eta_i = (eta_dot[i - 1] - f[i] - cross[i - 1] - k[i] * phi_i) / g[i]
                c_i = g[i] * phi_i
            phi.append(phi_i)
            eta.append(eta_i)
            eta_dot.append(ddt(eta_i))
            cross.append(c_i)
        rho = u - eta[-1]
        uc = (p1 * p2 * u + eta_dot[-1] - cross[-1] - k[n] * rho) / (p1 * h)
        return phi, eta, eta_dot, rho, uc

    # Tracking (Problem 1): c_1 = g_1 phi_1.
    phi, eta, eta_dot, rho, uc = recursion(k[0], lambda p: g[0] * p)
    v = 0.5 * (sum(p ** 2 for p in phi) + rho ** 2)
    v_dot = -sum(k[i] * phi[i] ** 2 for i in range(n)) - k[n] * rho ** 2
    tracking = outputs_of(phi, eta, eta_dot, rho, uc, v, v_dot)

    # Constrained (Problem 2): the barrier Lyapunov function of the math note.
    alpha, beta = yd[0] - lo[0], hi[0] - yd[0]
    alpha_rate, beta_rate = yd[1] - lo[1], hi[1] - yd[1]
    kbar = ca.sqrt((alpha_rate / alpha) ** 2 + (beta_rate / beta) ** 2 + delta)
    phi1 = x[0] - yd[0]
    big_f = ca.if_else(phi1 > 0, 1 / (beta ** (2 * r) - phi1 ** (2 * r)), 1 / (alpha ** (2 * r) - phi1 ** (2 * r)))
    phi, eta, eta_dot, rho, uc = recursion(k[0] + kbar, lambda p: big_f * g[0] * p ** (2 * r - 1))
    zeta = ca.if_else(phi1 > 0, phi1 / beta, phi1 / alpha)
    w = 1 / (2 * r) * ca.log(1 / (1 - zeta ** (2 * r))) + 0.5 * (sum(p ** 2 for p in phi[1:]) + rho ** 2)
    sigma = ca.if_else(phi1 > 0, beta_rate / beta, alpha_rate / alpha)
    w_dot = (-big_f * phi1 ** (2 * r) * (k[0] + kbar + sigma)
             - sum(k[i] * phi[i] ** 2 for i in range(1, n)) - k[n] * rho ** 2)
    constrained = outputs_of(phi, eta, eta_dot, rho, uc, w, w_dot)

    inputs = [x, u, yd, lo, hi, k, p1, p2, umin, umax, delta]
    return inputs, tracking, constrained


def right_hand_sides(spec, x, u):
    """The spec's x_i' in SX, with its unknowns (if any) as the symbols theta."""
    unknown = spec.get("unknown", [])
    theta = ca.SX.sym("theta", len(unknown))
    env = {"Num": Num}
    for i, s in enumerate(spec["states"]):
        env[s] = Sym(x[i])
    env[spec["input"]] = Sym(u)
    for name, value in spec.get("params", {}).items():
        env[name] = Sym(theta[unknown.index(name)]) if name in unknown else float(value)
    rhs = []
    for s in spec["states"]:
        value = eval(rust_to_python(spec["dynamics"][s]), {"__builtins__": {}}, env)
        rhs.append(Sym.of(value) if isinstance(value, Sym) else ca.SX(float(value)))
    return rhs, theta


def build_adaptive(spec):
    """The adaptive laws of shared/notes/adaptive.md (tuning functions), both modes, written
    from the note's formulas: f_i and psi_i split from x_i', D eta along the theta-free
    motion, w_i, tau_i and the two tuning terms per step, the actuator as step n+1. Inputs
    [x, u, yd, lo, hi, k, p1, p2, umin, umax, delta, theta_hat, adaptation]."""
    states = spec["states"]
    n = len(states)
    jet = n + 2
    x = ca.SX.sym("x", n)
    u = ca.SX.sym("u")
    yd, lo, hi = ca.SX.sym("yd", jet), ca.SX.sym("lo", jet), ca.SX.sym("hi", jet)
    k = ca.SX.sym("k", n + 1)
    p1, p2, umin, umax, delta = (ca.SX.sym(s) for s in ("p1", "p2", "umin", "umax", "delta"))
    gamma = float(spec.get("gamma", 2.0))
    r = int(spec.get("r", 1))
    rhs, theta = right_hand_sides(spec, x, u)
    p = theta.shape[0]
    theta_hat = ca.SX.sym("theta_hat", p)
    adaptation = ca.SX.sym("adaptation", p)
    big_gamma = ca.diag(adaptation)
    nxt = [x[i + 1] for i in range(n - 1)] + [u]
    g = [ca.jacobian(rhs[i], nxt[i]) for i in range(n)]
    drift = [ca.substitute(rhs[i], nxt[i], 0) for i in range(n)]
    # x_i' = f_i + psi_i^T theta + g_i x_{i+1}: psi_i = d x_i'/d theta (a row), f_i at theta = 0.
    psi = [ca.jacobian(drift[i], theta) for i in range(n)]
    f0 = [ca.substitute(drift[i], theta, ca.DM.zeros(p)) for i in range(n)]
    zvars = ca.vertcat(x, yd, lo, hi)
    known_motion = ca.vertcat(*(f0[i] + g[i] * nxt[i] for i in range(n)),
                              yd[1:], 0, lo[1:], 0, hi[1:], 0)

    estimated_motion = ca.vertcat(
        *(f0[i] + ca.mtimes(psi[i], theta_hat) + g[i] * nxt[i] for i in range(n)),
        yd[1:], 0, lo[1:], 0, hi[1:], 0)

    def d(e):
        """D e: along the theta-free motion and the jets, theta_hat held."""
        return ca.jtimes(e, zvars, known_motion)

    h = ca.if_else(u > 0, 1 - (u / umax) ** gamma, 1 - (u / umin) ** gamma)
    # The actuator as step n+1: f = -p1 p2 u, g = p1 h(u), psi = 0.
    f_all = f0 + [-p1 * p2 * u]
    g_all = g + [p1 * h]
    psi_all = psi + [ca.SX.zeros(1, p)]
    states_all = [x[i] for i in range(n)] + [u]

    def recursion(first_gain, first_slope):
        """z_i, eta_i, tau_i; first_slope(z_1) is dV_1/dz_1 (c_1 = g_1 times it)."""
        z, eta, w, tau, cross = [], [], [], [], []
        for i in range(n + 1):
            if i == 0:
                z_i = x[0] - yd[0]
                w_i = psi_all[0]
                tau_i = w_i * first_slope(z_i)
                eta_i = (yd[1] - f_all[0] - ca.mtimes(w_i, theta_hat) - first_gain * z_i) / g_all[0]
                c_i = g_all[0] * first_slope(z_i)
            else:
                z_i = states_all[i] - eta[i - 1]
                slopes = ca.jacobian(eta[i - 1], x)
                w_i = psi_all[i] - sum((slopes[j] * psi_all[j] for j in range(i)), ca.SX.zeros(1, p))
                tau_i = tau[i - 1] + w_i * z_i
                by_theta = lambda j: ca.jacobian(eta[j], theta_hat)
                numerator = (-k[i] * z_i - cross[i - 1] - f_all[i] - ca.mtimes(w_i, theta_hat)
                             + d(eta[i - 1])
                             + ca.mtimes(ca.mtimes(by_theta(i - 1), big_gamma), tau_i.T)
                             + sum((z[j] * ca.mtimes(ca.mtimes(by_theta(j - 1), big_gamma), w_i.T)
                                    for j in range(1, i)), ca.SX(0)))
                eta_i = numerator / g_all[i]
                c_i = g_all[i] * z_i if i < n else None
            z.append(z_i)
            eta.append(eta_i)
            w.append(w_i)
            tau.append(tau_i)
            cross.append(c_i)
        # The signal eta_dot: eta' along the plant at theta = theta_hat, theta_hat held (the
        # known law's eta_dot at params = theta_hat), not the recursion's D eta.
        eta_dots = [ca.jtimes(e, zvars, estimated_motion) for e in eta[:n]]
        return z, eta, eta_dots, ca.mtimes(big_gamma, tau[n].T)

    z, eta, eta_dot, theta_hat_dot = recursion(k[0], lambda z1: z1)
    v = 0.5 * sum(zi ** 2 for zi in z)
    v_dot = -sum(k[i] * z[i] ** 2 for i in range(n + 1))
    tracking = outputs_of(z[:n], eta[:n], eta_dot, z[n], eta[n], v, v_dot)
    tracking["theta_hat_dot"] = theta_hat_dot

    alpha, beta = yd[0] - lo[0], hi[0] - yd[0]
    alpha_rate, beta_rate = yd[1] - lo[1], hi[1] - yd[1]
    kbar = ca.sqrt((alpha_rate / alpha) ** 2 + (beta_rate / beta) ** 2 + delta)
    phi1 = x[0] - yd[0]
    big_f = ca.if_else(phi1 > 0, 1 / (beta ** (2 * r) - phi1 ** (2 * r)), 1 / (alpha ** (2 * r) - phi1 ** (2 * r)))
    z, eta, eta_dot, theta_hat_dot = recursion(k[0] + kbar, lambda z1: big_f * z1 ** (2 * r - 1))
    zeta = ca.if_else(phi1 > 0, phi1 / beta, phi1 / alpha)
    w = 1 / (2 * r) * ca.log(1 / (1 - zeta ** (2 * r))) + 0.5 * sum(zi ** 2 for zi in z[1:])
    sigma = ca.if_else(phi1 > 0, beta_rate / beta, alpha_rate / alpha)
    w_dot = (-big_f * phi1 ** (2 * r) * (k[0] + kbar + sigma)
             - sum(k[i] * z[i] ** 2 for i in range(1, n + 1)))
    constrained = outputs_of(z[:n], eta[:n], eta_dot, z[n], eta[n], w, w_dot)
    constrained["theta_hat_dot"] = theta_hat_dot
    inputs = [x, u, yd, lo, hi, k, p1, p2, umin, umax, delta, theta_hat, adaptation]
    return inputs, tracking, constrained


def outputs_of(phi, eta, eta_dot, rho, uc, v, v_dot):
    return {
        "phi": ca.vertcat(*phi),
        "eta": ca.vertcat(*eta),
        "eta_dot": ca.vertcat(*eta_dot),
        "rho": rho,
        "uc": uc,
        "v": v,
        "v_dot": v_dot,
    }


def operation_count(inputs, expr):
    """Arithmetic operations and function calls CasADi needs for `expr` after its common
    subexpression elimination: every instruction but inputs, outputs and constants."""
    fn = ca.Function("count", inputs, [expr], {"cse": True})
    skip = {ca.OP_INPUT, ca.OP_OUTPUT, ca.OP_CONST, ca.OP_PARAMETER}
    return sum(1 for i in range(fn.n_instructions()) if fn.instruction_id(i) not in skip)


def random_point(rng, n, index):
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


def feasible_point(rng, n, index):
    """A point of the barrier design's domain: y_lo < y_d < y_hi and y_lo < y < y_hi, with
    phi_1 above the reference, below it, and (for index 0) exactly on it."""
    point = random_point(rng, n, index)
    yd0 = point["yd"][0]
    alpha, beta = rng.uniform(0.3, 1.5), rng.uniform(0.3, 1.5)
    point["lo"] = [yd0 - alpha] + [rng.uniform(-0.5, 0.5) for _ in range(n + 1)]
    point["hi"] = [yd0 + beta] + [rng.uniform(-0.5, 0.5) for _ in range(n + 1)]
    point["delta"] = rng.uniform(0.1, 2.0)
    if index == 0:
        phi1 = 0.0
    elif index % 2 == 1:
        phi1 = rng.uniform(0.05, 0.9) * beta
    else:
        phi1 = -rng.uniform(0.05, 0.9) * alpha
    point["x"][0] = yd0 + phi1
    return point


ARG_ORDER = ("x", "u", "yd", "lo", "hi", "k", "p1", "p2", "umin", "umax", "delta")
ADAPTIVE_ARG_ORDER = ARG_ORDER + ("theta_hat", "adaptation")
VECTORS = ("phi", "eta", "eta_dot", "theta_hat_dot")


def evaluate(fn, names, point, n, order=ARG_ORDER):
    args = [point.get(key, [0.0] * (n + 2) if key in ("lo", "hi") else 1.0) for key in order]
    result = {}
    for name, value in zip(names, fn(*args)):
        flat = [float(v) for v in ca.DM(value).full().ravel()]
        result[name] = flat if name in VECTORS else flat[0]
    return result


def adaptive_point(rng, spec, point):
    """A point of an adaptive law: theta_hat off the nominal values, Gamma in [0.1, 3] /
    4^(n-2) (the tuning terms are polynomials in Gamma whose degree grows with the order, so
    the higher orders take smaller gains to stay in f64's range), one point in four with
    Gamma = 0 on its first unknown (that estimate held)."""
    nominal = [float(spec["params"][name]) for name in spec["unknown"]]
    scale = 4.0 ** max(len(spec["states"]) - 2, 0)
    point["theta_hat"] = [v * rng.uniform(0.5, 1.5) + rng.uniform(-0.1, 0.1) for v in nominal]
    point["adaptation"] = [rng.uniform(0.1, 3.0) / scale for _ in nominal]
    if rng.random() < 0.25:
        point["adaptation"][0] = 0.0
    return point


def adaptive_fixtures(path, spec, n):
    """The adaptive laws' points, when the spec lists unknowns."""
    if not spec.get("unknown"):
        return {}
    inputs, tracking, constrained = build_adaptive(spec)
    names = list(tracking)
    tracking_fn = ca.Function("adaptive_tracking", inputs, [tracking[name] for name in names])
    constrained_fn = ca.Function("adaptive_constrained", inputs, [constrained[name] for name in names])
    rng = random.Random(f"backstep:{path.stem}:adaptive")
    points, constrained_points = [], []
    for index in range(POINTS_PER_SPEC):
        point = adaptive_point(rng, spec, random_point(rng, n, index))
        tracked = evaluate(tracking_fn, names, point, n, ADAPTIVE_ARG_ORDER)
        points.append({"point": point, "tracking": tracked})
    for index in range(POINTS_PER_SPEC):
        point = adaptive_point(rng, spec, feasible_point(rng, n, index))
        held = evaluate(constrained_fn, names, point, n, ADAPTIVE_ARG_ORDER)
        constrained_points.append({"point": point, "constrained": held})
    return {"adaptive_points": points, "adaptive_constrained_points": constrained_points}


def counts_key(path):
    """The inputs CasADi's operation counts depend on, hashed: the spec, this script, CasADi."""
    digest = hashlib.sha256()
    for part in (path.read_bytes(), pathlib.Path(__file__).read_bytes(), ca.__version__.encode()):
        digest.update(len(part).to_bytes(8, "little"))
        digest.update(part)
    return digest.hexdigest()[:16]


def counts(path, inputs, tracking, constrained, recount):
    """CasADi's operation counts of u_c in both laws: the fixture's own where its key matches
    (and `recount` is not asked), else counted."""
    key = counts_key(path)
    out = OUT / f"{path.stem}.json"
    previous = json.loads(out.read_text()) if out.exists() and not recount else {}
    if previous.get("counts_key") == key:
        tracking_count = previous["casadi_uc_operations"]
        constrained_count = previous["casadi_constrained_uc_operations"]
    else:
        tracking_count = operation_count(inputs, tracking["uc"])
        constrained_count = operation_count(inputs, constrained["uc"])
    return {
        "counts_key": key,
        "casadi_uc_operations": tracking_count,
        "casadi_constrained_uc_operations": constrained_count,
    }


def generate(path, recount=False):
    spec = tomllib.loads(path.read_text())
    n = len(spec["states"])
    inputs, tracking, constrained = build(spec)
    names = list(tracking)
    tracking_fn = ca.Function("tracking", inputs, [tracking[name] for name in names])
    constrained_fn = ca.Function("constrained", inputs, [constrained[name] for name in names])
    rng = random.Random(f"backstep:{path.stem}")
    points = []
    for index in range(POINTS_PER_SPEC):
        point = random_point(rng, n, index)
        points.append({"point": point, "tracking": evaluate(tracking_fn, names, point, n)})
    rng = random.Random(f"backstep:{path.stem}:constrained")
    constrained_points = []
    for index in range(POINTS_PER_SPEC):
        point = feasible_point(rng, n, index)
        constrained_points.append({"point": point, "constrained": evaluate(constrained_fn, names, point, n)})
    fixture = {
        "spec": f"specs/{path.name}",
        "generator": f"casadi {ca.__version__}",
        **counts(path, inputs, tracking, constrained, recount),
        "points": points,
        "constrained_points": constrained_points,
        **adaptive_fixtures(path, spec, n),
    }
    out = OUT / f"{path.stem}.json"
    out.write_text(json.dumps(fixture, indent=1, sort_keys=True) + "\n")
    return out


def write_c():
    """CasADi's C for u_c of both laws of every bench spec, one file, functions named
    <spec>_tracking_uc and <spec>_constrained_uc, each with the fixture's input order."""
    generator = ca.CodeGenerator(C_OUT.name, {"with_header": False, "casadi_real": "double",
                                              "casadi_int": "long long int"})
    for stem in BENCH_SPECS:
        spec = tomllib.loads((SPECS / f"{stem}.toml").read_text())
        inputs, tracking, constrained = build(spec)
        for law, signals in (("tracking", tracking), ("constrained", constrained)):
            generator.add(ca.Function(f"{stem}_{law}_uc", inputs, [signals["uc"]], {"cse": True}))
    C_OUT.parent.mkdir(exist_ok=True)
    C_OUT.write_text(generator.dump())
    return C_OUT


def main():
    recount = "--recount" in sys.argv[1:]
    stems = [arg for arg in sys.argv[1:] if arg != "--recount"]
    specs = [SPECS / f"{stem}.toml" for stem in stems] if stems else sorted(SPECS.glob("*.toml"))
    if not specs:
        sys.exit("no specs found in specs/")
    for path in specs:
        if not path.exists():
            sys.exit(f"no spec {path.relative_to(ROOT)}")
    # One process per core; each file is written by one task, so the output is the same in
    # any order. The largest specs go first (CasADi's counting of chain12 dominates).
    by_size = sorted(specs, key=lambda p: -len(tomllib.loads(p.read_text())["states"]))
    with concurrent.futures.ProcessPoolExecutor(max_workers=os.cpu_count() or 1) as pool:
        fixtures = {path: pool.submit(generate, path, recount) for path in by_size}
        c_file = None if stems else pool.submit(write_c)
        for path in specs:
            print(f"wrote {fixtures[path].result().relative_to(ROOT)}")
        if c_file is not None:
            print(f"wrote {c_file.result().relative_to(ROOT)}")


if __name__ == "__main__":
    main()
