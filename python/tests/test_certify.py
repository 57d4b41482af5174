"""`certify`: the certificate and its invariant set equal to the CLI's certificate.json, the
starts' V held to `Design.eval`, the files written, and a scenario without a box refused."""

from __future__ import annotations

import json

import numpy as np
import pytest

import backstep

from conftest import REPO

BOX = "\n[certify]\nx = [[-0.15, 0.35], [-0.3, 0.3]]\nu = [-0.2, 0.2]\n"


def _scenario_text() -> str:
    spec = (REPO / "specs" / "paper.toml").as_posix()
    return (
        f'spec = "{spec}"\ngains = [2.0, 2.0, 2.0]\nx0 = [[0.1, 0.0], [0.2, 0.1]]\n'
        'names = ["A", "B"]\nu0 = 0.02\n\n[actuator]\nu_min = -0.5\nu_max = 0.75\n'
        'p1 = 100.0\np2 = 0.1\n\n[reference]\nkind = "constant"\nvalue = 0.1\n\n'
        '[run]\nt_end = 5.0\nsemantics = "continuous"\n' + BOX
    )


def test_certify_is_the_clis_certificate(cli, tmp_path):
    path = tmp_path / "box.toml"
    path.write_text(_scenario_text())
    out = tmp_path / "cli"
    cli("certify", str(path), "--out", str(out), "--quiet")
    want = json.loads((out / "certificate.json").read_text())
    scenario = backstep.Scenario.from_file(path)
    got = backstep.certify(scenario, tmp_path / "py")
    assert got == want
    assert json.loads((tmp_path / "py" / "certificate.json").read_text()) == want
    for name in ("boxes.svg", "invariant.svg"):
        assert (tmp_path / "py" / name).read_text().startswith("<svg")
    invariant = got["invariant"]
    assert got["status"] == "certified" and invariant["status"] == "certified"
    assert 0 < invariant["level"] <= invariant["boundary_min_seen"]
    assert [r["name"] for r in invariant["runs"]] == ["A", "B"]
    assert [r["inside"] for r in invariant["runs"]] == [True, False]
    assert got["undecided"] is None
    # Where the command's bound is attained: a box of the region at each end, whose
    # enclosure's end is the bound's.
    attained = got["uc_bound_attained"]
    assert [attained["lower"]["bound"], attained["upper"]["bound"]] == got["uc_bound"]
    for end in ("lower", "upper"):
        box = attained[end]["box"]
        for (lo, hi), (whole_lo, whole_hi) in zip(box["x"], got["box"]["x"]):
            assert whole_lo <= lo <= hi <= whole_hi


def test_undecided_boxes_are_said_as_the_clis_certificate_says_them(cli, tmp_path):
    # tan(x1) near pi/2: no float point refutes the law, and the work limit leaves boxes
    # undecided around x1 = pi/2; the certificate says where, as the CLI's does.
    spec = tmp_path / "tan.toml"
    spec.write_text(
        'name = "Tan"\nstates = ["x1", "x2"]\ninput = "u"\n\n[dynamics]\n'
        'x1 = "x2"\nx2 = "x1.tan() + u"\n'
    )
    text = (
        f'spec = "{spec.as_posix()}"\ngains = [2.0, 2.0, 2.0]\nx0 = [[1.2, 0.0]]\nu0 = 0.0\n\n'
        "[actuator]\nu_min = -0.5\nu_max = 0.75\np1 = 100.0\np2 = 0.1\n\n"
        '[reference]\nkind = "constant"\nvalue = 1.2\n\n[run]\nt_end = 1.0\n'
        'semantics = "continuous"\n\n[certify]\nx = [[1.0, 1.6], [-0.3, 0.3]]\n'
        "u = [-0.2, 0.2]\nmax_boxes = 3000\n"
    )
    path = tmp_path / "tan_box.toml"
    path.write_text(text)
    out = tmp_path / "cli"
    cli("certify", str(path), "--out", str(out), "--quiet")
    want = json.loads((out / "certificate.json").read_text())
    got = backstep.certify(backstep.Scenario.from_file(path))
    assert got == want
    assert got["status"] == "undecided"
    lo, hi = got["undecided"]["hull"]["x"][0]
    assert lo <= np.pi / 2 <= hi
    assert got["undecided"]["volume"] == got["undecided_volume"]
    assert got["undecided"]["uc_abs_max_seen"] > 1e3


def test_the_starts_v_is_the_evaluators():
    scenario = backstep.Scenario.from_toml(_scenario_text(), REPO / "scenarios" / "box.toml")
    invariant = backstep.certify(scenario)["invariant"]
    design = backstep.Design.from_file(REPO / "specs" / "paper.toml")
    x = np.array([r["x0"] for r in invariant["runs"]])
    values = design.eval(
        x, 0.02, [0.1, 0.0, 0.0, 0.0], [2.0, 2.0, 2.0], p1=100.0, p2=0.1, u_min=-0.5, u_max=0.75
    )
    v0 = np.array([r["v0"] for r in invariant["runs"]])
    np.testing.assert_allclose(v0, values["v"], rtol=1e-12)
    assert [bool(v < invariant["level"]) for v in v0] == [r["inside"] for r in invariant["runs"]]


def test_a_scenario_without_a_box_is_refused():
    scenario = backstep.Scenario.from_toml(
        _scenario_text().replace(BOX, "\n"), REPO / "scenarios" / "box.toml"
    )
    with pytest.raises(backstep.ScenarioError, match=r"\[certify\]"):
        backstep.certify(scenario)


def _adaptive_scenario_text(initial: str) -> str:
    spec = (REPO / "specs" / "paper_adaptive.toml").as_posix()
    return (
        f'spec = "{spec}"\ngains = [2.0, 2.0, 2.0]\nx0 = [[0.1, 0.0], [0.11, -0.01]]\n'
        'names = ["A", "B"]\nu0 = 0.1\n\n[truth]\na = 0.3\nb = -0.2\nc = 1.0\n\n'
        f"[adaptation]\ngains = [5.0, 5.0, 5.0]\ninitial = {initial}\n\n"
        "[actuator]\nu_min = -0.5\nu_max = 0.75\np1 = 100.0\np2 = 0.1\n\n"
        '[reference]\nkind = "constant"\nvalue = 0.1\n\n[run]\nt_end = 5.0\n'
        'semantics = "continuous"\n' + BOX + "theta_hat = [[0.2, 0.4], [-0.3, -0.1], [0.9, 1.1]]\n"
    )


def test_an_adaptive_certificate_is_the_clis_and_its_starts_v_holds_the_estimates(cli, tmp_path):
    path = tmp_path / "adaptive.toml"
    path.write_text(_adaptive_scenario_text("[0.3, -0.2, 1.0]"))
    out = tmp_path / "cli"
    cli("certify", str(path), "--out", str(out), "--quiet")
    want = json.loads((out / "certificate.json").read_text())
    got = backstep.certify(backstep.Scenario.from_file(path))
    assert got == want
    assert got["status"] == "certified"
    assert got["box"]["theta_hat"] == [[0.2, 0.4], [-0.3, -0.1], [0.9, 1.1]]
    # Each start's V: the evaluator's z part at the estimates, and the estimates' part
    # 1/2 sum (theta - theta_hat)^2 / gamma at the truth, here with theta_hat(0) off it.
    initial = np.array([0.32, -0.21, 1.03])
    scenario = backstep.Scenario.from_toml(_adaptive_scenario_text("[0.32, -0.21, 1.03]"), path)
    invariant = backstep.certify(scenario)["invariant"]
    design = backstep.Design.from_file(REPO / "specs" / "paper_adaptive.toml")
    x = np.array([r["x0"] for r in invariant["runs"]])
    values = design.eval(
        x, 0.1, [0.1, 0.0, 0.0, 0.0], [2.0, 2.0, 2.0], p1=100.0, p2=0.1, u_min=-0.5,
        u_max=0.75, theta_hat=initial, adaptation=[5.0, 5.0, 5.0],
    )
    part = 0.5 * np.sum((np.array([0.3, -0.2, 1.0]) - initial) ** 2 / 5.0)
    v0 = np.array([r["v0"] for r in invariant["runs"]])
    np.testing.assert_allclose(v0, values["v"] + part, rtol=1e-12)
    level = invariant["level"]
    assert level > 0
    assert [bool(v < level) for v in v0] == [r["inside"] for r in invariant["runs"]]
