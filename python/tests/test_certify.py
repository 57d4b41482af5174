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
