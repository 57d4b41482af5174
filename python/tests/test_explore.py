"""Sweeps and tuning: the rows identical to the CLI's results.jsonl for any `jobs` and
through merged shards, the files written with `out`, tuning, Ctrl-C, and the Dask recipe."""

from __future__ import annotations

import json
import os
import signal
import threading
import time

import pytest

import backstep
import backstep.distributed

from conftest import REPO


def small_sweep(tmp_path, count=8, t_end=2.0, name="sweep"):
    """The paper's sweep, cut to `count` candidates of `t_end` seconds, in a file whose spec
    path is absolute, so the CLI and the package read the same thing from anywhere."""
    text = (REPO / "scenarios/paper_tracking_explore.toml").read_text()
    for old, new in [
        ('spec = "../specs/paper.toml"', f'spec = "{(REPO / "specs/paper.toml").as_posix()}"'),
        ("count = 1000", f"count = {count}"),
        ("t_end = 20.0", f"t_end = {t_end}"),
    ]:
        assert old in text, old
        text = text.replace(old, new)
    path = tmp_path / f"{name}.toml"
    path.write_text(text)
    return path


def jsonl(path):
    return [json.loads(line) for line in path.read_text().splitlines()]


@pytest.fixture(scope="module")
def sweep(tmp_path_factory, cli):
    tmp = tmp_path_factory.mktemp("sweep")
    path = small_sweep(tmp)
    cli("explore", str(path), "--out", str(tmp / "cli"), "--quiet")
    return path, jsonl(tmp / "cli" / "results.jsonl")


def test_explore_rows_are_the_clis_for_any_jobs(sweep):
    path, want = sweep
    scenario = backstep.Scenario.from_file(path)
    assert len(want) == 8
    for jobs in (None, 1, 2):
        assert backstep.explore(scenario, jobs=jobs) == want, jobs


def test_shards_merged_are_the_unsharded_rows(sweep):
    path, want = sweep
    scenario = backstep.Scenario.from_file(path)
    parts = [backstep.explore(scenario, shard=(k, 3)) for k in range(3)]
    assert [len(p) for p in parts] == [3, 3, 2]
    assert all(row["index"] % 3 == k for k, part in enumerate(parts) for row in part)
    assert backstep.merge(parts, scenario=scenario) == want
    with pytest.raises(backstep.Error, match="hold 6 of 8 candidates"):
        backstep.merge(parts[:2], scenario=scenario)
    assert len(backstep.merge(parts[:2], scenario=scenario, allow_partial=True)) == 6
    changed = [dict(parts[0][0], objective=-1.0)]
    with pytest.raises(backstep.Error, match="candidate 0 differs"):
        backstep.merge([parts[0], changed])


def test_out_writes_what_the_cli_writes_and_dirs_merge(sweep, tmp_path, cli):
    path, want = sweep
    scenario = backstep.Scenario.from_file(path)
    dirs = []
    for k in range(2):
        out = tmp_path / f"shard{k}"
        rows = backstep.explore(scenario, shard=(k, 2), out=out)
        assert jsonl(out / "results.jsonl") == rows
        assert (out / "best.toml").exists() or not any(r["feasible"] for r in rows)
        dirs.append(out)
    merged = backstep.merge(dirs, out=tmp_path / "merged")
    assert merged == want == jsonl(tmp_path / "merged" / "results.jsonl")
    # The CLI merges the package's shards alike.
    cli("explore", "merge", *map(str, dirs), "--out", str(tmp_path / "cli-merged"))
    assert jsonl(tmp_path / "cli-merged" / "results.jsonl") == want
    with pytest.raises(backstep.Error, match="shard 1/2 is missing"):
        backstep.merge(dirs[:1])
    with pytest.raises(backstep.Error, match="already holds a sweep"):
        backstep.explore(scenario, shard=(0, 2), out=dirs[0])


def test_tune_rows_are_the_clis(tmp_path, cli):
    path = small_sweep(tmp_path, t_end=1.0)
    cli("tune", str(path), "--budget", "6", "--out", str(tmp_path / "cli"), "--quiet")
    want = jsonl(tmp_path / "cli" / "results.jsonl")
    scenario = backstep.Scenario.from_file(path)
    assert backstep.tune(scenario, 6) == want
    assert backstep.tune(scenario, 6, out=tmp_path / "py") == want
    assert jsonl(tmp_path / "py" / "results.jsonl") == want
    with pytest.raises(backstep.Error, match="budget = 0"):
        backstep.tune(scenario, 0)


def test_bad_settings_are_refused(sweep):
    scenario = backstep.Scenario.from_file(sweep[0])
    with pytest.raises(backstep.Error, match="jobs = 0"):
        backstep.explore(scenario, jobs=0)
    with pytest.raises(backstep.Error, match=r"shard = \(3, 3\)"):
        backstep.explore(scenario, shard=(3, 3))
    plain = backstep.Scenario.from_file(REPO / "scenarios/paper_tracking.toml")
    with pytest.raises(backstep.ScenarioError, match="explore"):
        backstep.explore(plain)


@pytest.mark.skipif(os.name != "posix", reason="sends SIGINT to the process")
def test_ctrl_c_stops_a_sweep_between_candidates(tmp_path):
    scenario = backstep.Scenario.from_file(small_sweep(tmp_path, count=400, t_end=20.0))
    out = tmp_path / "interrupted"
    # Python's own handler, whatever the parent left: a process started in the background
    # inherits SIGINT ignored, and then Ctrl-C would never reach the sweep.
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    timer = threading.Timer(1.0, os.kill, (os.getpid(), signal.SIGINT))
    started = time.monotonic()
    timer.start()
    try:
        with pytest.raises(KeyboardInterrupt):
            backstep.explore(scenario, jobs=2, out=out)
    finally:
        timer.cancel()
        signal.signal(signal.SIGINT, previous)
    elapsed = time.monotonic() - started
    assert elapsed < 30, f"the sweep stopped only after {elapsed:.1f} s"
    # What it had finished stays on disk, for resume.
    kept = jsonl(out / "results.jsonl")
    assert 0 < len(kept) < 400


def test_dask_shards_on_a_local_cluster_are_the_unsharded_rows(sweep):
    distributed = pytest.importorskip("dask.distributed")
    path, want = sweep
    scenario = backstep.Scenario.from_file(path)
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster, distributed.Client(cluster) as client:
        rows = backstep.distributed.explore(client, scenario, shards=4)
    assert rows == want


def arm_sweep(tmp_path, count=4):
    """The arm's shipped sweep, cut to `count` candidates of 1.5 s at Ts = 2 ms, its spec
    path absolute."""
    text = (REPO / "scenarios/arm_tracking_explore.toml").read_text()
    for old, new in [
        ('spec = "../specs/block/arm2.toml"', f'spec = "{(REPO / "specs/block/arm2.toml").as_posix()}"'),
        ("count = 64", f"count = {count}"),
        ("t_end = 10.0", "t_end = 1.5"),
        ("ts = 0.001", "ts = 0.002"),
    ]:
        assert old in text, old
        text = text.replace(old, new)
    path = tmp_path / "arm_sweep.toml"
    path.write_text(text)
    return path


def test_a_block_sweep_and_tuning_are_the_clis_here_and_on_dask(tmp_path, cli):
    path = arm_sweep(tmp_path)
    cli("explore", str(path), "--out", str(tmp_path / "cli"), "--quiet")
    cli("tune", str(path), "--budget", "5", "--out", str(tmp_path / "cli-tune"), "--quiet")
    want = jsonl(tmp_path / "cli" / "results.jsonl")
    scenario = backstep.Scenario.from_file(path)
    assert scenario.is_block and len(want) == 4
    assert backstep.explore(scenario, jobs=2) == want
    parts = [backstep.explore(scenario, shard=(k, 2)) for k in range(2)]
    assert backstep.merge(parts, scenario=scenario) == want
    assert backstep.tune(scenario, 5) == jsonl(tmp_path / "cli-tune" / "results.jsonl")
    # A row's knobs, set by name, are the design that row ran.
    knobs = scenario.with_values(want[0]["knobs"]).knobs
    assert all(knobs[name] == value for name, value in want[0]["knobs"].items())
    assert {"k2.q1", "p1.tau2", "xi.tau1", "ts"} <= set(scenario.knobs)
    with pytest.raises(backstep.ScenarioError, match=r"`run\.xi\[0\]`"):
        scenario.with_values({"xi.tau1": -1.0})
    distributed = pytest.importorskip("dask.distributed")
    with distributed.LocalCluster(n_workers=1, threads_per_worker=2, processes=True,
                                  dashboard_address=None) as cluster, distributed.Client(cluster) as client:
        assert backstep.distributed.explore(client, scenario, shards=2) == want
