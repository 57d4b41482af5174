"""Scenarios and closed loop: `simulate` on each file in scenarios/ equal to the CLI's
summary.json and CSVs, knobs, semantics, and the scenario errors."""

from __future__ import annotations

import csv
import json

import numpy as np
import pytest

import backstep

from conftest import REPO

SCENARIOS = sorted((REPO / "scenarios").glob("*.toml"))


@pytest.mark.parametrize("path", SCENARIOS, ids=lambda p: p.stem)
def test_simulate_is_the_clis_summary_and_csvs(path, cli, tmp_path):
    out = tmp_path / path.stem
    cli("simulate", str(path.relative_to(REPO)), "--out", str(out), "--quiet")
    want = json.loads((out / "summary.json").read_text())
    scenario = backstep.Scenario.from_file(path)
    simulation = backstep.simulate(scenario)
    assert simulation.summary == want
    assert [run.name for run in simulation.runs] == [run["name"] for run in want["runs"]]
    for run in simulation.runs:
        assert run.summary == next(r for r in want["runs"] if r["name"] == run.name)
        assert run.events == run.summary["events"]
        with open(out / f"{run.name}.csv", newline="") as f:
            rows = list(csv.reader(f))
        header, body = rows[0], np.array(rows[1:], dtype=float)
        for j, column in enumerate(header):
            assert np.array_equal(run.trace[column], body[:, j], equal_nan=True), (run.name, column)
        states = simulation.states
        assert run.arrays["x"].shape == (len(body), len(states))
        for i, state in enumerate(states):
            assert np.array_equal(run.arrays["x"][:, i], run.trace[state])
        if scenario.is_block:
            # A block plant's: the CSV's columns alone in the trace (the ship has states
            # named x and u), the (T, m) arrays beside them.
            assert sorted(run.trace) == sorted(header)
            prefixes = {"y_d": ("yd.", scenario.outputs), "u": ("u.", scenario.inputs), "u_c": ("uc.", scenario.inputs)}
            for key, (prefix, names) in prefixes.items():
                assert run.arrays[key].shape == (len(body), len(names))
                for j, name in enumerate(names):
                    assert np.array_equal(run.arrays[key][:, j], run.trace[f"{prefix}{name}"])
            assert [o["name"] for o in run.summary["outputs"]] == scenario.outputs
            assert [i["name"] for i in run.summary["inputs"]] == scenario.inputs
            continue
        assert run.trace["x"] is run.arrays["x"]
        for key, column in {"y_d": "yd", "u": "u", "u_c": "uc"}.items():
            assert np.array_equal(run.arrays[key][:, 0], run.trace[column])
        assert np.array_equal(run.trace["y"], run.trace["x"][:, 0])
        assert run.trace["u_c"] is run.trace["uc"] and run.trace["y_d"] is run.trace["yd"]
        if simulation.law == "constrained":
            assert "y_lo" in run.trace and "y_hi" in run.trace
        else:
            assert "y_lo" not in run.trace
        for estimate in run.summary.get("estimates", []):
            column = run.trace[f"theta_hat_{estimate['name']}"]
            assert column[0] == estimate["initial"] and column[-1] == estimate["final"]


def test_an_adaptive_scenario_returns_its_estimates():
    simulation = backstep.simulate(backstep.Scenario.from_file(REPO / "scenarios/paper_adaptive.toml"))
    for run in simulation.runs:
        names = [e["name"] for e in run.summary["estimates"]]
        assert names == ["a", "b", "c"]
        assert [e["true"] for e in run.summary["estimates"]] == [0.3, -0.2, 1.0]
        # The estimates move off their nominal start towards the plant's values.
        c = run.trace["theta_hat_c"]
        assert c[0] == 0.2 and abs(c[-1] - 1.0) < abs(c[0] - 1.0)


def test_semantics_is_overridden_as_the_flag_does(cli, tmp_path):
    path = REPO / "scenarios/paper_tracking.toml"
    cli("simulate", "scenarios/paper_tracking.toml", "--semantics", "continuous", "--out", str(tmp_path), "--quiet")
    want = json.loads((tmp_path / "summary.json").read_text())
    got = backstep.simulate(backstep.Scenario.from_file(path), semantics="continuous")
    assert got.summary == want and got.semantics == "continuous"
    with pytest.raises(backstep.Error, match="semantics `hourly`"):
        backstep.simulate(backstep.Scenario.from_file(path), semantics="hourly")


def test_with_values_sets_the_knobs_by_name_and_revalidates():
    scenario = backstep.Scenario.from_file(REPO / "scenarios/paper_tracking.toml")
    assert scenario.knobs["k1"] == 2.0 and scenario.knobs["params.a"] == 0.1
    tuned = scenario.with_values({"k1": 3.0, "p1": 50.0, "params.a": 0.12, "ts": 2e-3})
    assert tuned.knobs["k1"] == 3.0 and tuned.knobs["p1"] == 50.0
    assert tuned.knobs["params.a"] == 0.12 and tuned.knobs["ts"] == 2e-3
    assert scenario.knobs["k1"] == 2.0, "the original is unchanged"
    with pytest.raises(backstep.ScenarioError, match="`k9` is not a knob.*k1, k2, k3, p1"):
        scenario.with_values({"k9": 1.0})
    with pytest.raises(backstep.ScenarioError, match="gains"):
        scenario.with_values({"k2": -1.0})
    with pytest.raises(backstep.ScenarioError, match="run.ts"):
        scenario.with_values({"ts": 0.0})


def test_with_values_changes_the_runs_as_the_file_would(cli, tmp_path):
    text = (REPO / "scenarios/paper_tracking.toml").read_text()
    assert "gains = [2.0, 2.0, 2.0]" in text
    edited = REPO / "scenarios" / f".edited-{tmp_path.name}.toml"
    edited.write_text(text.replace("gains = [2.0, 2.0, 2.0]", "gains = [3.0, 2.0, 2.0]"))
    try:
        cli("simulate", str(edited.relative_to(REPO)), "--out", str(tmp_path), "--quiet")
    finally:
        edited.unlink()
    want = json.loads((tmp_path / "summary.json").read_text())
    got = backstep.simulate(backstep.Scenario.from_file(REPO / "scenarios/paper_tracking.toml").with_values({"k1": 3.0}))
    assert got.summary["runs"] == want["runs"]


def test_from_toml_anchors_the_spec_at_its_path():
    text = (REPO / "scenarios/paper_tracking.toml").read_text()
    scenario = backstep.Scenario.from_toml(text, REPO / "scenarios" / "inline.toml")
    assert scenario.name == "inline" and scenario.order == 2 and scenario.law == "tracking"
    assert scenario.design().name == "Paper"


def test_scenario_errors_name_the_file_key_and_line(tmp_path):
    text = (REPO / "scenarios/paper_tracking.toml").read_text().replace("t_end = 20.0", "t_end = -1.0")
    assert "t_end = -1.0" in text
    with pytest.raises(backstep.ScenarioError) as caught:
        backstep.Scenario.from_toml(text, REPO / "scenarios" / "broken.toml")
    message = str(caught.value)
    assert "broken.toml" in message and "t_end" in message and "line" in message, message
    with pytest.raises(backstep.ScenarioError, match="cannot read"):
        backstep.Scenario.from_file(tmp_path / "missing.toml")


def test_to_pandas_is_one_long_frame():
    import pandas as pd
    simulation = backstep.simulate(backstep.Scenario.from_file(REPO / "scenarios/third_order_set_point.toml"))
    frame = simulation.to_pandas()
    assert isinstance(frame, pd.DataFrame)
    assert list(frame["run"].unique()) == [run.name for run in simulation.runs]
    assert len(frame) == sum(len(run.trace["t"]) for run in simulation.runs)
    first = simulation.runs[0]
    assert np.array_equal(frame[frame["run"] == first.name]["uc"].to_numpy(), first.trace["uc"])


def test_a_scenario_pickles_as_its_text_and_path():
    import pickle

    scenario = backstep.Scenario.from_file(REPO / "scenarios/paper_tracking.toml")
    again = pickle.loads(pickle.dumps(scenario))
    assert again.text == scenario.text and again.path == scenario.path and again.knobs == scenario.knobs


def test_a_block_scenario_is_refused_by_the_workflows_not_built_for_it():
    scenario = backstep.Scenario.from_file(REPO / "scenarios/arm_tracking.toml")
    assert scenario.is_block
    assert scenario.inputs == ["tau1", "tau2"] and scenario.outputs == ["q1", "q2"]
    for call in (lambda: backstep.certify(scenario), lambda: backstep.export_fmu(scenario, "arm.fmu")):
        with pytest.raises(backstep.ScenarioError, match="backstep.simulate, explore and tune take it"):
            call()
