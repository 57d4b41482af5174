#!/usr/bin/env python3
"""Reference fixtures for backstep's block laws (several inputs), built independently in CasADi.

For every spec in specs/block/, this script builds the laws of shared/notes/mimo.md in CasADi
SX, in both modes (tracking, and the barrier law with per-output bounds), written from the
note's formulas: F_i and G_i by CasADi's jacobian of each level's rows (a level in
mass-matrix form solved through M with CasADi's own symbolic solve), every E_i by a solve
with G_i, every cross term with G_i transposed, every total derivative by jtimes along the
plant and every output's jets. It evaluates them at seeded random points of the laws' domain
and writes tests/casadi/block/<spec>.json in the `eval` contract of a block plant. It shares
no code with the Rust design, and only the spec reader's wrapper with generate.py.

It also writes tests/casadi/c/block_laws.c: CasADi's generated C of u_c for both laws of the
benchmarked block specs, which the bench crate compiles and times next to the generated Rust.

    python3 tests/casadi/block.py

Output is deterministic: fixed seeds, sorted keys, shortest round-trip floats.
"""

import json
import pathlib
import random
import tomllib

import casadi as ca

from generate import Num, Sym, rust_to_python

ROOT = pathlib.Path(__file__).resolve().parents[2]
SPECS = ROOT / "specs" / "block"
OUT = pathlib.Path(__file__).resolve().parent / "block"
POINTS_PER_SPEC = 12


def levels_of(spec):
    return spec["states"]


def build(spec):
    """Both laws of a block spec. Inputs, in order: x (n m), u (m), yd, lo, hi (m jets of
    n + 2, output by output), k ((n + 1) m, level by level), p1, p2, umin, umax, delta (m)."""
    levels = levels_of(spec)
    n, m = len(levels), len(levels[0])
    names = [s for level in levels for s in level]
    jet = n + 2
    x = ca.SX.sym("x", n * m)
    u = ca.SX.sym("u", m)
    yd, lo, hi = (ca.SX.sym(s, m * jet) for s in ("yd", "lo", "hi"))
    k = ca.SX.sym("k", (n + 1) * m)
    p1, p2, umin, umax = (ca.SX.sym(s, m) for s in ("p1", "p2", "umin", "umax"))
    delta = ca.SX.sym("delta", m)
    gamma = float(spec.get("gamma", 2.0))
    r = int(spec.get("r", 1))

    env = {"Num": Num}
    for i, s in enumerate(names):
        env[s] = Sym(x[i])
    for j, s in enumerate(spec["input"]):
        env[s] = Sym(u[j])
    for name, value in spec.get("params", {}).items():
        env[name] = float(value)

    def sx(text):
        value = eval(rust_to_python(text), {"__builtins__": {}}, env)
        return Sym.of(value) if isinstance(value, Sym) else ca.SX(float(value))

    level_x = [x[l * m:(l + 1) * m] for l in range(n)]
    nxt = level_x[1:] + [u]
    mass = spec.get("mass")
    F, G = [], []
    for l in range(n):
        rows = ca.vertcat(*(sx(spec["dynamics"][s]) for s in levels[l]))
        B = ca.jacobian(rows, nxt[l])
        D = ca.substitute(rows, nxt[l], ca.DM.zeros(m))
        if mass is not None and int(mass["level"]) == l + 1:
            M = ca.vertcat(*(ca.horzcat(*(sx(e) for e in row)) for row in mass["matrix"]))
            F.append(ca.solve(M, D))
            G.append(ca.solve(M, B))
        else:
            F.append(D)
            G.append(B)
    xdot = ca.vertcat(*(F[l] + ca.mtimes(G[l], nxt[l]) for l in range(n)))

    def shifted(j):
        return ca.vertcat(j[1:], 0)

    def jets_rate(jets):
        return ca.vertcat(*(shifted(jets[j * jet:(j + 1) * jet]) for j in range(m)))

    zvars = ca.vertcat(x, yd, lo, hi)
    zdot = ca.vertcat(xdot, jets_rate(yd), jets_rate(lo), jets_rate(hi))

    def ddt(e):
        return ca.jtimes(e, zvars, zdot)

    def ref(j, order):
        return yd[j * jet + order]

    def lower(j, order):
        return lo[j * jet + order]

    def upper(j, order):
        return hi[j * jet + order]

    def gains(level):
        return k[level * m:(level + 1) * m]

    Y0 = ca.vertcat(*(ref(j, 0) for j in range(m)))
    Y1 = ca.vertcat(*(ref(j, 1) for j in range(m)))
    h = ca.vertcat(*(ca.if_else(u[j] > 0, 1 - (u[j] / umax[j]) ** gamma, 1 - (u[j] / umin[j]) ** gamma)
                     for j in range(m)))

    def recursion(first_gain, first_slope):
        """Z_i, E_i, E_i'; first_gain the diagonal gain on Z_1, first_slope(Z_1) dV_1/dZ_1."""
        Z, E, Edot = [], [], []
        cross = None
        for l in range(n):
            if l == 0:
                z = level_x[0] - Y0
                rhs = Y1 - F[0] - first_gain * z
                slope = first_slope(z)
            else:
                z = level_x[l] - E[l - 1]
                rhs = Edot[l - 1] - F[l] - cross - gains(l) * z
                slope = z
            e = ca.solve(G[l], rhs)
            cross = ca.mtimes(G[l].T, slope)
            Z.append(z)
            E.append(e)
            Edot.append(ddt(e))
        rho = u - E[-1]
        uc = (p1 * p2 * u + Edot[-1] - cross - gains(n) * rho) / (p1 * h)
        return Z, E, Edot, rho, uc

    def rest(Z, rho):
        return 0.5 * (sum(ca.sumsqr(z) for z in Z[1:]) + ca.sumsqr(rho))

    def rest_rate(Z, rho):
        return -sum(ca.dot(gains(l), Z[l] ** 2) for l in range(1, n)) - ca.dot(gains(n), rho ** 2)

    Z, E, Edot, rho, uc = recursion(gains(0), lambda z: z)
    v = 0.5 * ca.sumsqr(Z[0]) + rest(Z, rho)
    v_dot = -ca.dot(gains(0), Z[0] ** 2) + rest_rate(Z, rho)
    tracking = outputs_of(Z, E, Edot, rho, uc, v, v_dot)

    # The barrier law: each output its own bounds, W_1 = sum_j W_1j; an output the spec lists
    # as `unbounded` has W_1j = z_1j^2 / 2 and kbar_j = 0 (its bounds enter nothing).
    bounded = [names[j] not in spec.get("unbounded", []) for j in range(m)]
    alpha = ca.vertcat(*(ref(j, 0) - lower(j, 0) for j in range(m)))
    beta = ca.vertcat(*(upper(j, 0) - ref(j, 0) for j in range(m)))
    alpha_rate = ca.vertcat(*(ref(j, 1) - lower(j, 1) for j in range(m)))
    beta_rate = ca.vertcat(*(upper(j, 1) - ref(j, 1) for j in range(m)))
    kbar = ca.vertcat(*(ca.sqrt((alpha_rate[j] / alpha[j]) ** 2 + (beta_rate[j] / beta[j]) ** 2
                                + delta[j]) if bounded[j] else ca.SX(0.0) for j in range(m)))
    z1 = level_x[0] - Y0
    big_f = ca.vertcat(*(ca.if_else(z1[j] > 0, 1 / (beta[j] ** (2 * r) - z1[j] ** (2 * r)),
                                    1 / (alpha[j] ** (2 * r) - z1[j] ** (2 * r))) for j in range(m)))
    slope = lambda z: ca.vertcat(*(big_f[j] * z[j] ** (2 * r - 1) if bounded[j] else z[j]
                                   for j in range(m)))
    Z, E, Edot, rho, uc = recursion(gains(0) + kbar, slope)
    zeta = ca.vertcat(*(ca.if_else(z1[j] > 0, z1[j] / beta[j], z1[j] / alpha[j]) for j in range(m)))
    sigma = ca.vertcat(*(ca.if_else(z1[j] > 0, beta_rate[j] / beta[j], alpha_rate[j] / alpha[j])
                         for j in range(m)))
    w1 = [1 / (2 * r) * ca.log(1 / (1 - zeta[j] ** (2 * r))) if bounded[j] else 0.5 * z1[j] ** 2
          for j in range(m)]
    w1_rate = [-big_f[j] * z1[j] ** (2 * r) * (gains(0)[j] + kbar[j] + sigma[j]) if bounded[j]
               else -gains(0)[j] * z1[j] ** 2 for j in range(m)]
    w = sum(w1) + rest(Z, rho)
    w_dot = sum(w1_rate) + rest_rate(Z, rho)
    constrained = outputs_of(Z, E, Edot, rho, uc, w, w_dot)
    inputs = [x, u, yd, lo, hi, k, p1, p2, umin, umax, delta]
    return inputs, tracking, constrained, (n, m, bounded)


def outputs_of(Z, E, Edot, rho, uc, v, v_dot):
    return {
        "phi": ca.vertcat(*Z),
        "eta": ca.vertcat(*E),
        "eta_dot": ca.vertcat(*Edot),
        "rho": rho,
        "uc": uc,
        "v": v,
        "v_dot": v_dot,
    }


def random_point(rng, n, m, barrier, bounded):
    """A point of the law's domain: each u_j inside its bounds, both signs; for the barrier
    law each bounded output inside bounds around its reference (an unbounded one's bounds are
    null, drawn all the same)."""
    jet = n + 2
    umin = [-rng.uniform(2.0, 6.0) for _ in range(m)]
    umax = [rng.uniform(2.0, 6.0) for _ in range(m)]
    point = {
        "x": [rng.uniform(-1.0, 1.0) for _ in range(n * m)],
        "u": [rng.choice((umin[j], umax[j])) * rng.uniform(0.0, 0.9) for j in range(m)],
        "yd": [[rng.uniform(-1.0, 1.0) for _ in range(jet)] for _ in range(m)],
        "k": [[rng.uniform(0.5, 3.0) for _ in range(m)] for _ in range(n + 1)],
        "p1": [rng.uniform(1.0, 20.0) for _ in range(m)],
        "p2": [rng.uniform(0.05, 1.0) for _ in range(m)],
        "umin": umin,
        "umax": umax,
    }
    if barrier:
        point["lo"], point["hi"] = [], []
        for j in range(m):
            yd0 = point["yd"][j][0]
            alpha, beta = rng.uniform(0.3, 1.5), rng.uniform(0.3, 1.5)
            point["lo"].append([yd0 - alpha] + [rng.uniform(-0.5, 0.5) for _ in range(jet - 1)])
            point["hi"].append([yd0 + beta] + [rng.uniform(-0.5, 0.5) for _ in range(jet - 1)])
            side = rng.choice((beta, -alpha))
            point["x"][j] = yd0 + side * rng.uniform(0.05, 0.9)
            if not bounded[j]:
                point["lo"][j] = point["hi"][j] = None
        point["delta"] = [rng.uniform(0.1, 2.0) for _ in range(m)]
    return point


def evaluate(fn, names, point, n, m):
    jet = n + 2
    flat = lambda rows: [v for row in rows for v in (row if row is not None else [0.0] * jet)]
    zeros = [[0.0] * jet for _ in range(m)]
    args = [point["x"], point["u"], flat(point["yd"]), flat(point.get("lo", zeros)),
            flat(point.get("hi", zeros)), flat(point["k"]), point["p1"], point["p2"],
            point["umin"], point["umax"], point.get("delta", [1.0] * m)]
    result = {}
    for name, value in zip(names, fn(*args)):
        values = [float(v) for v in ca.DM(value).full().ravel()]
        result[name] = values[0] if name in ("v", "v_dot") else values
    return result


def generate(path, unbounded=(), stem=None):
    """The fixture of the spec at `path`, with the outputs `unbounded` left without bounds
    (as the spec's `unbounded` key), written as tests/casadi/block/<stem>.json."""
    spec = tomllib.loads(path.read_text())
    if unbounded:
        spec["unbounded"] = list(unbounded)
    inputs, tracking, constrained, (n, m, bounded) = build(spec)
    names = list(tracking)
    fns = {
        "tracking": ca.Function("tracking", inputs, [tracking[s] for s in names]),
        "constrained": ca.Function("constrained", inputs, [constrained[s] for s in names]),
    }
    stem = stem or path.stem
    fixture = {"spec": f"specs/block/{path.name}", "generator": f"casadi {ca.__version__}"}
    if unbounded:
        fixture["unbounded"] = list(unbounded)
    for law, fn in fns.items():
        rng = random.Random(f"backstep:block:{stem}:{law}")
        points = []
        for _ in range(POINTS_PER_SPEC):
            point = random_point(rng, n, m, law == "constrained", bounded)
            points.append({"point": point, law: evaluate(fn, names, point, n, m)})
        fixture[f"{law}_points"] = points
    OUT.mkdir(exist_ok=True)
    out = OUT / f"{stem}.json"
    out.write_text(json.dumps(fixture, indent=1, sort_keys=True) + "\n")
    return out


# The block specs whose u_c CasADi's generated C holds for the side-by-side benchmark.
BENCH_SPECS = ("arm2",)
C_OUT = pathlib.Path(__file__).resolve().parent / "c" / "block_laws.c"


def write_c():
    """CasADi's C (with its common subexpression elimination) of u_c of both laws of every
    block bench spec, one file, functions named <spec>_tracking_uc and <spec>_constrained_uc,
    each with this script's input order and u_c (m values) as its one output."""
    generator = ca.CodeGenerator(C_OUT.name, {"with_header": False, "casadi_real": "double",
                                              "casadi_int": "long long int"})
    for stem in BENCH_SPECS:
        spec = tomllib.loads((SPECS / f"{stem}.toml").read_text())
        inputs, tracking, constrained, _ = build(spec)
        for law, signals in (("tracking", tracking), ("constrained", constrained)):
            generator.add(ca.Function(f"{stem}_{law}_uc", inputs, [signals["uc"]], {"cse": True}))
    C_OUT.parent.mkdir(exist_ok=True)
    C_OUT.write_text(generator.dump())
    return C_OUT


# Shipped specs with some outputs left unbounded (the spec key `unbounded`, added here as the
# tests add it to the spec's text): fixture stem -> (spec stem, the unbounded outputs).
UNBOUNDED_VARIANTS = {
    "arm2_q2_unbounded": ("arm2", ("q2",)),
    "ship3_y_psi_unbounded": ("ship3", ("y", "psi")),
    "coupled2_x1_unbounded": ("coupled2", ("x1",)),
}


def main():
    for path in sorted(SPECS.glob("*.toml")):
        print(f"wrote {generate(path).relative_to(ROOT)}")
    for stem, (spec, unbounded) in UNBOUNDED_VARIANTS.items():
        out = generate(SPECS / f"{spec}.toml", unbounded, stem)
        print(f"wrote {out.relative_to(ROOT)}")
    print(f"wrote {write_c().relative_to(ROOT)}")


if __name__ == "__main__":
    main()
