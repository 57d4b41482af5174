"""Designs: every signal of both laws at every CasADi fixture point of every spec, the
properties, the generated code and counts against the CLI, and the spec errors."""

from __future__ import annotations

import json

import numpy as np
import pytest

import backstep

from conftest import REPO

FIXTURES = sorted((REPO / "tests" / "casadi").glob("*.json"))
TOLERANCE = 1e-10
PAPER_DYNAMICS = {
    "x1": "a * x1.powi(2) + x2",
    "x2": "0.1 * x1 * x2 - 0.2 * x1 + (1.0 + x1.powi(2)) * u",
}


def close(got, want, what):
    got, want = np.asarray(got, dtype=float), np.asarray(want, dtype=float)
    scale = np.maximum(np.abs(got), np.abs(want))
    assert np.all(np.isfinite(got)), what
    assert np.all(np.abs(got - want) <= TOLERANCE * scale), f"{what}: {got} against {want}"


def test_there_is_a_fixture_for_every_spec():
    specs = {p.stem for p in (REPO / "specs").glob("*.toml")}
    assert specs and specs == {p.stem for p in FIXTURES}


@pytest.mark.parametrize("fixture", FIXTURES, ids=lambda p: p.stem)
@pytest.mark.parametrize("law", ["tracking", "constrained"])
def test_every_fixture_point_in_one_batch(fixture, law):
    data = json.loads(fixture.read_text())
    design = backstep.Design.from_file(REPO / data["spec"])
    entries = data["points"] if law == "tracking" else data["constrained_points"]
    points = [e["point"] for e in entries]
    stack = lambda key: np.array([p[key] for p in points])  # noqa: E731
    extra = {}
    if law == "constrained":
        extra = dict(lo=stack("lo"), hi=stack("hi"), delta=stack("delta"))
    if design.unknowns:
        # The known laws' points through the adaptive law at Gamma = 0, which is the known
        # law at params = theta_hat (the nominal values by default).
        extra["adaptation"] = np.zeros((len(points), len(design.unknowns)))
    values = design.eval(
        stack("x"), stack("u"), stack("yd"), stack("k"),
        p1=stack("p1"), p2=stack("p2"), u_min=stack("umin"), u_max=stack("umax"),
        mode=law, **extra,
    )
    for name, key in [("phi", "phi"), ("eta", "eta"), ("eta_dot", "eta_dot"), ("rho", "rho"),
                      ("u_c", "uc"), ("v", "v"), ("v_dot", "v_dot")]:
        want = np.array([e[law][key] for e in entries])
        close(values[name], want, f"{fixture.stem} {law} {name}")


ADAPTIVE = [f for f in FIXTURES if json.loads(f.read_text()).get("adaptive_points")]


def test_there_are_adaptive_fixtures():
    assert {f.stem for f in ADAPTIVE} >= {"paper_adaptive", "sixth_order_adaptive"}


@pytest.mark.parametrize("fixture", ADAPTIVE, ids=lambda p: p.stem)
@pytest.mark.parametrize("law", ["tracking", "constrained"])
def test_every_adaptive_fixture_point_in_one_batch(fixture, law):
    """The adaptive laws with theta_hat and Gamma per point: every signal and theta_hat' to
    CasADi's derivation."""
    data = json.loads(fixture.read_text())
    design = backstep.Design.from_file(REPO / data["spec"])
    key = "adaptive_points" if law == "tracking" else "adaptive_constrained_points"
    entries = data[key]
    points = [e["point"] for e in entries]
    nominal = [design.params[name] for name in design.unknowns]
    stack = lambda k: np.array([p[k] for p in points])  # noqa: E731
    theta_hat = np.array([p.get("theta_hat", nominal) for p in points])
    extra = dict(lo=stack("lo"), hi=stack("hi"), delta=stack("delta")) if law == "constrained" else {}
    values = design.eval(
        stack("x"), stack("u"), stack("yd"), stack("k"),
        p1=stack("p1"), p2=stack("p2"), u_min=stack("umin"), u_max=stack("umax"),
        mode=law, theta_hat=theta_hat, adaptation=stack("adaptation"), **extra,
    )
    assert values["theta_hat_dot"].shape == (len(points), len(design.unknowns))
    for name, k in [("phi", "phi"), ("eta", "eta"), ("u_c", "uc"), ("v", "v"),
                    ("v_dot", "v_dot"), ("theta_hat_dot", "theta_hat_dot")]:
        want = np.array([e[law][k] for e in entries])
        close(values[name], want, f"{fixture.stem} adaptive {law} {name}")


def test_the_adaptive_batch_is_the_clis_eval(cli):
    """An adaptive spec through `backstep eval` and through the batch: the same adaptive law,
    theta_hat defaulting to the nominal values in both."""
    data = json.loads((REPO / "tests/casadi/paper_adaptive.json").read_text())
    points = [dict(e["point"]) for e in data["adaptive_points"]]
    for p in points:
        p.pop("theta_hat", None)
    want = json.loads(cli("eval", "specs/paper_adaptive.toml", stdin=json.dumps(points)))
    design = backstep.Design.from_file(REPO / "specs/paper_adaptive.toml")
    stack = lambda key: np.array([p[key] for p in points])  # noqa: E731
    got = design.eval(stack("x"), stack("u"), stack("yd"), stack("k"), p1=stack("p1"),
                      p2=stack("p2"), u_min=stack("umin"), u_max=stack("umax"),
                      adaptation=stack("adaptation"))
    close(got["u_c"], [w["uc"] for w in want], "u_c")
    close(got["theta_hat_dot"], [w["theta_hat_dot"] for w in want], "theta_hat_dot")


def test_the_adaptive_arguments_are_checked():
    design = backstep.Design.from_file(REPO / "specs/paper_adaptive.toml")
    assert design.unknowns == ["a", "b", "c"]
    args = ([0.1, 0.0], 0.0, [0.2, 0.3, 0.0, -0.3], [2.0, 2.0, 2.0])
    actuator = dict(p1=100.0, p2=0.1, u_min=-0.5, u_max=0.75)
    with pytest.raises(backstep.Error, match="needs adaptation, Gamma's diagonal"):
        design.eval(*args, **actuator)
    with pytest.raises(backstep.Error, match=r"`adaptation` has shape \(2,\)"):
        design.eval(*args, **actuator, adaptation=[1.0, 1.0])
    with pytest.raises(backstep.DomainError, match="gamma_2 = -1"):
        design.eval(*args, **actuator, adaptation=[1.0, -1.0, 1.0])
    with pytest.raises(backstep.DomainError, match="theta_hat_3 is NaN"):
        design.eval(*args, **actuator, adaptation=[1.0, 1.0, 1.0], theta_hat=[0.1, 0.1, np.nan])
    one = design.eval(*args, **actuator, adaptation=[1.0, 2.0, 3.0])
    assert one["theta_hat_dot"].shape == (3,) and one["u_c"].shape == ()
    held = design.eval(*args, **actuator, adaptation=[0.0, 0.0, 0.0])
    assert np.all(held["theta_hat_dot"] == 0.0)
    known = backstep.Design.from_file(REPO / "specs/paper.toml")
    assert known.unknowns == []
    with pytest.raises(backstep.Error, match="lists no unknown parameters"):
        known.eval(*args, **actuator, adaptation=[1.0])


def test_compile_builds_the_adaptive_laws_up_front_and_changes_no_value():
    args = ([[0.1, 0.0], [-0.2, 0.05]], [0.0, 0.1], [0.2, 0.3, 0.0, -0.3], [2.0, 2.0, 2.0])
    actuator = dict(p1=100.0, p2=0.1, u_min=-0.5, u_max=0.75, adaptation=[1.0, 2.0, 3.0])
    path = REPO / "specs/paper_adaptive.toml"
    lazy = backstep.Design.from_file(path)
    compiled = backstep.Design.from_file(path)
    assert compiled.compile() is compiled
    assert compiled.native, "every law native once compiled"
    want = lazy.eval(*args, **actuator)
    got = compiled.eval(*args, **actuator)
    for name, values in want.items():
        assert np.array_equal(got[name], values), name
    # A known plant's laws were built with the design: compile has nothing left to do.
    known = backstep.Design.from_file(REPO / "specs/paper.toml")
    assert known.native and known.compile() is known and known.native


def test_the_batch_is_the_clis_eval(cli):
    """The same points through `backstep eval` (the interpreter) and through the batch (the
    tape): the same values to the fixtures' tolerance."""
    data = json.loads((REPO / "tests/casadi/sixth_order.json").read_text())
    points = [e["point"] for e in data["points"]]
    want = json.loads(cli("eval", "specs/sixth_order.toml", stdin=json.dumps(points)))
    design = backstep.Design.from_file(REPO / "specs/sixth_order.toml")
    stack = lambda key: np.array([p[key] for p in points])  # noqa: E731
    got = design.eval(stack("x"), stack("u"), stack("yd"), stack("k"), p1=stack("p1"),
                      p2=stack("p2"), u_min=stack("umin"), u_max=stack("umax"))
    close(got["u_c"], [w["uc"] for w in want], "u_c")
    close(got["eta_dot"], [w["eta_dot"] for w in want], "eta_dot")


def test_properties_are_the_specs():
    design = backstep.Design.from_file(REPO / "specs/paper.toml")
    assert design.order == 2
    assert design.states == ["x1", "x2"]
    assert design.input == "u"
    assert design.params == {"a": 0.1}
    assert design.gamma == 2.0 and design.r == 1
    assert design.name == "Paper"


def test_expand_and_stats_are_the_clis(cli):
    design = backstep.Design.from_file(REPO / "specs/third_order.toml")
    assert design.expand() == cli("expand", "specs/third_order.toml")
    stats = design.stats()
    want = json.loads(cli("stats", "--json", "specs/third_order.toml"))[0]
    for key in ["order", "tracking", "constrained", "tracking_total", "constrained_total", "generated_lines"]:
        assert json.loads(json.dumps(stats[key])) == want[key], key
    assert stats["design_ms"] > 0 and stats["evaluator_ns"] > 0


def test_from_dynamics_is_the_spec_file():
    written = backstep.Design.from_dynamics(
        states=["x1", "x2"], input="u", dynamics=PAPER_DYNAMICS,
        params={"a": 0.1}, gamma=2, r=1, name="Paper",
    )
    from_file = backstep.Design.from_file(REPO / "specs/paper.toml")
    spec = (REPO / "specs/paper.toml").read_text()
    for rhs in PAPER_DYNAMICS.values():
        assert f'"{rhs}"' in spec, "the paper spec's dynamics changed; update this test"
    assert written.expand() == from_file.expand()
    x = np.array([[0.1, -0.2], [0.3, 0.05]])
    args = dict(u=0.1, yd=np.zeros(4), k=np.full(3, 2.0), p1=100.0, p2=0.1, u_min=-0.5, u_max=0.75)
    a, b = written.eval(x, **args), from_file.eval(x, **args)
    for name in a:
        assert np.array_equal(a[name], b[name]), name


def test_a_spec_error_names_the_key_and_line(tmp_path):
    path = tmp_path / "bad.toml"
    path.write_text('name = "Bad"\nstates = ["x1", "x2"]\ninput = "u"\ngamma = -1.0\n\n[dynamics]\nx1 = "x2"\nx2 = "u"\n')
    with pytest.raises(backstep.SpecError) as caught:
        backstep.Design.from_file(path)
    message = str(caught.value)
    assert "bad.toml" in message and "gamma" in message and "line 4" in message, message
    assert isinstance(caught.value, backstep.Error) and isinstance(caught.value, ValueError)


def test_from_dynamics_errors_name_the_state():
    with pytest.raises(backstep.SpecError) as caught:
        backstep.Design.from_dynamics(states=["x1", "x2"], dynamics={"x1": "x2 * x2", "x2": "u"})
    assert "x1" in str(caught.value)
    with pytest.raises(backstep.SpecError):
        backstep.Design.from_dynamics(states=["x1"], dynamics={"x1": "u +"})


def test_a_missing_file_is_an_error():
    with pytest.raises(backstep.Error, match="cannot read the spec"):
        backstep.Design.from_file(REPO / "specs/no_such_spec.toml")
