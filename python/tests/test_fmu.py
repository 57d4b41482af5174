"""The FMUs through FMPy: `backstep.export_fmu` writes FMI 2.0 and 3.0 co-simulation FMUs that
`fmpy validate` passes; a closed loop of the controller FMU and the plant FMU is the CLI's
sampled run at every sample, and the `fmi` crate's loop of the same FMUs bit for bit; a source
FMU compiled by FMPy runs as the binary does; instances are independent, reset and restore their
state; and every refusal is an error with its message, the instance left usable."""

from __future__ import annotations

import csv
import json
import os
import shutil
import subprocess
from pathlib import Path
from typing import Dict, List, Tuple

import numpy as np
import pytest
from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Slave
from fmpy.fmi3 import FMU3Slave
from fmpy.validation import validate_fmu

import backstep

# The paper's tracking and barrier scenarios and an adaptive one: the loops the issue names.
LOOPS = ["paper_tracking", "paper_varying_bounds", "paper_adaptive"]
VERSIONS = [2, 3]


def _scenario_file(repo: Path, tmp: Path, name: str, edit=lambda text: text) -> Path:
    """The repository's scenario `name`, its trace keeping every sample, in `tmp`."""
    text = (repo / "scenarios" / f"{name}.toml").read_text()
    text = text.replace('spec = "../specs/', f'spec = "{repo.as_posix()}/specs/')
    text = edit(text.replace("[run]\n", "[run]\nrecord_every = 1\n"))
    path = tmp / f"{name}.toml"
    path.write_text(text)
    return path


@pytest.fixture(scope="module")
def exported(repo, tmp_path_factory):
    """Every loop scenario's controller and plant FMUs, both versions, and its scenario file."""
    tmp = tmp_path_factory.mktemp("fmus")
    made: Dict[Tuple[str, int], Tuple[Path, Path, Path]] = {}
    for name in LOOPS:
        path = _scenario_file(repo, tmp, name)
        scenario = backstep.Scenario.from_file(path)
        for fmi in VERSIONS:
            controller, plant = tmp / f"{name}_c{fmi}.fmu", tmp / f"{name}_p{fmi}.fmu"
            backstep.export_fmu(scenario, controller, fmi=fmi)
            backstep.export_fmu(scenario, plant, fmi=fmi, plant=True)
            made[(name, fmi)] = (path, controller, plant)
    return made


class Slave:
    """One FMPy instance of either version, initialized at t = 0 and in step mode."""

    def __init__(self, path: Path, name: str, *, guid: str | None = None, start: Dict[str, float] | None = None):
        self.description = read_model_description(str(path))
        self.version = 2 if self.description.fmiVersion == "2.0" else 3
        self.vr = {v.name: v.valueReference for v in self.description.modelVariables}
        self.causality = {v.name: v.causality for v in self.description.modelVariables}
        self.step_size = float(self.description.defaultExperiment.stepSize)
        directory = extract(str(path))
        token = self.description.guid if self.version == 2 else self.description.instantiationToken
        kind = FMU2Slave if self.version == 2 else FMU3Slave
        self.fmu = kind(
            guid=token if guid is None else guid,
            unzipDirectory=directory,
            modelIdentifier=self.description.coSimulation.modelIdentifier,
            instanceName=name,
        )
        self.fmu.instantiate()
        self.initialize(start or {})

    def initialize(self, start: Dict[str, float]) -> None:
        if self.version == 2:
            self.fmu.setupExperiment(startTime=0.0)
            self.fmu.enterInitializationMode()
        else:
            self.fmu.enterInitializationMode(startTime=0.0)
        if start:
            self.set(start)
        self.fmu.exitInitializationMode()

    def set(self, values: Dict[str, float]) -> None:
        refs, numbers = [self.vr[n] for n in values], list(values.values())
        if self.version == 2:
            self.fmu.setReal(refs, numbers)
        else:
            self.fmu.setFloat64(refs, numbers)

    def get(self, names: List[str]) -> List[float]:
        refs = [self.vr[n] for n in names]
        return list(self.fmu.getReal(refs) if self.version == 2 else self.fmu.getFloat64(refs))

    def step(self, t: float, h: float) -> None:
        self.fmu.doStep(currentCommunicationPoint=t, communicationStepSize=h)

    def reset(self) -> None:
        self.fmu.reset()
        if self.version == 2:
            self.fmu.setupExperiment(startTime=0.0)
            self.fmu.enterInitializationMode()
        else:
            self.fmu.enterInitializationMode(startTime=0.0)
        self.fmu.exitInitializationMode()

    def free(self) -> None:
        self.fmu.terminate()
        self.fmu.freeInstance()


def _wiring(controller: Slave, plant: Slave) -> Tuple[List[str], str, bool]:
    """The plant's outputs the controller reads, in value-reference order; what the plant reads;
    whether the controller's own u is the plant's input (the filter semantics)."""
    measured = sorted(
        (n for n, c in plant.causality.items() if c == "output" and controller.causality.get(n) == "input"),
        key=lambda n: plant.vr[n],
    )
    inputs = [n for n, c in plant.causality.items() if c == "input"]
    return measured, inputs[0], inputs[0] != "u_c"


def fmpy_loop(controller_path: Path, plant_path: Path, steps: int) -> np.ndarray:
    """The closed loop through FMPy: rows [t, x..., u, u_c] at each sample."""
    c, p = Slave(controller_path, "controller"), Slave(plant_path, "plant")
    measured, held, filtered = _wiring(c, p)
    rows = []
    for k in range(steps):
        t = k * c.step_size
        values = p.get(measured)
        c.set(dict(zip(measured, values)))
        u_c = c.get(["u_c"])[0]
        applied = c.get([held])[0] if filtered else u_c
        p.set({held: applied})
        rows.append([t, *values, *([applied] if filtered else []), u_c])
        c.step(t, c.step_size)
        p.step(t, c.step_size)
    c.free()
    p.free()
    return np.array(rows)


def _simulated(cli, scenario: Path, tmp: Path) -> np.ndarray:
    """The CLI's sampled run of the scenario's first initial state: t, x..., u, u_c."""
    out = tmp / f"sim_{scenario.stem}"
    cli("simulate", str(scenario), "--out", str(out), "--quiet")
    summary = json.loads((out / "summary.json").read_text())
    first = summary["runs"][0]["name"]
    with open(out / f"{first}.csv") as f:
        rows = list(csv.DictReader(f))
    states = [k for k in rows[0] if k.startswith("x")]
    return np.array([[float(r[k]) for k in ["t", *states, "u", "uc"]] for r in rows])


def _close(got: np.ndarray, want: np.ndarray) -> np.ndarray:
    """Agreement to 1e-9, relative above 1: u_c is divided by h(u), small near the actuator's
    bound, which scales both runs' rounding alike."""
    return np.abs(got - want) <= 1e-9 * np.maximum(1.0, np.abs(want))


@pytest.mark.parametrize("fmi", VERSIONS)
@pytest.mark.parametrize("name", LOOPS)
def test_fmpy_validates_the_controller_and_the_plant(exported, name, fmi):
    _, controller, plant = exported[(name, fmi)]
    for fmu in (controller, plant):
        assert validate_fmu(str(fmu)) == [], fmu.name


_FMI2_CO_SIMULATION = {
    "fmi2GetTypesPlatform", "fmi2GetVersion", "fmi2SetDebugLogging", "fmi2Instantiate",
    "fmi2FreeInstance", "fmi2SetupExperiment", "fmi2EnterInitializationMode",
    "fmi2ExitInitializationMode", "fmi2Terminate", "fmi2Reset", "fmi2GetReal", "fmi2GetInteger",
    "fmi2GetBoolean", "fmi2GetString", "fmi2SetReal", "fmi2SetInteger", "fmi2SetBoolean",
    "fmi2SetString", "fmi2GetFMUstate", "fmi2SetFMUstate", "fmi2FreeFMUstate",
    "fmi2SerializedFMUstateSize", "fmi2SerializeFMUstate", "fmi2DeSerializeFMUstate",
    "fmi2GetDirectionalDerivative", "fmi2SetRealInputDerivatives",
    "fmi2GetRealOutputDerivatives", "fmi2DoStep", "fmi2CancelStep", "fmi2GetStatus",
    "fmi2GetRealStatus", "fmi2GetIntegerStatus", "fmi2GetBooleanStatus", "fmi2GetStringStatus",
}

# FMI 3.0's API, every function of fmi3Functions.h (the standard asks for all of them).
_FMI3 = {
    "fmi3GetVersion", "fmi3SetDebugLogging", "fmi3InstantiateModelExchange",
    "fmi3InstantiateCoSimulation", "fmi3InstantiateScheduledExecution", "fmi3FreeInstance",
    "fmi3EnterInitializationMode", "fmi3ExitInitializationMode", "fmi3EnterEventMode",
    "fmi3Terminate", "fmi3Reset",
    *(f"fmi3{d}{t}" for d in ("Get", "Set") for t in (
        "Float32", "Float64", "Int8", "UInt8", "Int16", "UInt16", "Int32", "UInt32", "Int64",
        "UInt64", "Boolean", "String", "Binary", "Clock")),
    "fmi3GetNumberOfVariableDependencies", "fmi3GetVariableDependencies", "fmi3GetFMUState",
    "fmi3SetFMUState", "fmi3FreeFMUState", "fmi3SerializedFMUStateSize", "fmi3SerializeFMUState",
    "fmi3DeserializeFMUState", "fmi3GetDirectionalDerivative", "fmi3GetAdjointDerivative",
    "fmi3EnterConfigurationMode", "fmi3ExitConfigurationMode", "fmi3GetIntervalDecimal",
    "fmi3GetIntervalFraction", "fmi3GetShiftDecimal", "fmi3GetShiftFraction",
    "fmi3SetIntervalDecimal", "fmi3SetIntervalFraction", "fmi3SetShiftDecimal",
    "fmi3SetShiftFraction", "fmi3EvaluateDiscreteStates", "fmi3UpdateDiscreteStates",
    "fmi3EnterContinuousTimeMode", "fmi3CompletedIntegratorStep", "fmi3SetTime",
    "fmi3SetContinuousStates", "fmi3GetContinuousStateDerivatives", "fmi3GetEventIndicators",
    "fmi3GetContinuousStates", "fmi3GetNominalsOfContinuousStates",
    "fmi3GetNumberOfEventIndicators", "fmi3GetNumberOfContinuousStates", "fmi3EnterStepMode",
    "fmi3GetOutputDerivatives", "fmi3DoStep", "fmi3ActivateModelPartition",
}


@pytest.mark.parametrize("fmi", VERSIONS)
def test_the_binary_exports_the_standards_functions_and_nothing_else(exported, fmi):
    _, controller, plant = exported[("paper_tracking", fmi)]
    for fmu in (controller, plant):
        directory = Path(extract(str(fmu)))
        [library] = list((directory / "binaries").glob("*/*.so"))
        listed = subprocess.run(
            ["nm", "-D", "--defined-only", str(library)], capture_output=True, text=True, check=True
        ).stdout
        symbols = {line.split()[-1] for line in listed.splitlines() if line.strip()}
        assert symbols == (_FMI2_CO_SIMULATION if fmi == 2 else _FMI3), fmu.name


@pytest.mark.parametrize("fmi", VERSIONS)
@pytest.mark.parametrize("name", LOOPS)
def test_a_loop_of_two_fmus_is_the_clis_sampled_run_at_every_sample(cli, exported, tmp_path, name, fmi):
    scenario, controller, plant = exported[(name, fmi)]
    simulated = _simulated(cli, scenario, tmp_path)
    # The CLI's last row is the run's end, after the last sample's step.
    looped = fmpy_loop(controller, plant, len(simulated) - 1)
    assert looped.shape == simulated[:-1].shape
    assert np.array_equal(looped[:, 0], simulated[:-1, 0]), "the samples are at k Ts"
    bad = ~_close(looped, simulated[:-1])
    assert not bad.any(), f"first disagreement at row {np.argwhere(bad)[0]}"


def _fmi_crate_loop(repo: Path, controller: Path, plant: Path, steps: int) -> np.ndarray:
    """The `fmi` crate's loop of the same FMUs (fmu/examples/fmi_loop.rs), as exact floats."""
    named = os.environ.get("BACKSTEP_FMI_LOOP")
    if named:
        command = [named]
    elif shutil.which("cargo"):
        command = ["cargo", "run", "--quiet", "-p", "backstep-fmu", "--features", "fmi-crate", "--example", "fmi_loop", "--"]
    else:
        raise RuntimeError(
            "the bit-for-bit check needs the fmi crate's loop: set BACKSTEP_FMI_LOOP to the built "
            "fmu/examples/fmi_loop, or put cargo on the path"
        )
    done = subprocess.run(
        [*command, str(controller), str(plant), str(steps)], cwd=repo, capture_output=True, text=True, check=False
    )
    assert done.returncode == 0, done.stderr
    return np.array(json.loads(done.stdout))


@pytest.mark.parametrize("fmi", VERSIONS)
@pytest.mark.parametrize("name", LOOPS)
def test_the_fmi_crates_loop_is_fmpys_bit_for_bit(repo, exported, name, fmi):
    _, controller, plant = exported[(name, fmi)]
    steps = 2000
    ours, theirs = fmpy_loop(controller, plant, steps), _fmi_crate_loop(repo, controller, plant, steps)
    assert ours.shape == theirs.shape
    assert ours.tobytes() == theirs.tobytes(), "the same FMUs, the same bits"


@pytest.mark.parametrize("fmi", VERSIONS)
def test_a_source_fmu_compiled_by_fmpy_runs_as_the_binary(repo, exported, tmp_path, fmi):
    from fmpy.build import build_platform_binary

    assert shutil.which("cmake"), "FMPy builds a source FMU with CMake: install the [test] extra (cmake) and put its bin on PATH"
    scenario, controller, plant = exported[("paper_adaptive", fmi)]
    sources = {}
    for role, plant_flag in (("controller", False), ("plant", True)):
        path = tmp_path / f"{role}.fmu"
        names = backstep.export_fmu(backstep.Scenario.from_file(scenario), path, fmi=fmi, plant=plant_flag, sources_only=True)
        assert not any(n.startswith("binaries/") for n in names)
        directory = Path(extract(str(path)))
        build_platform_binary(directory)
        rebuilt = tmp_path / f"{role}_rebuilt.fmu"
        shutil.make_archive(str(rebuilt.with_suffix("")), "zip", directory)
        rebuilt.with_suffix(".zip").rename(rebuilt)
        sources[role] = rebuilt
    steps = 3000
    compiled = fmpy_loop(sources["controller"], sources["plant"], steps)
    binary = fmpy_loop(controller, plant, steps)
    # FMPy's CMake build (Release) and ours (-O2) of the same C99, without fast-math or FMA
    # contraction, compute the same floats.
    assert compiled.tobytes() == binary.tobytes(), "the same runs, bit for bit"


def test_two_instances_in_one_process_stay_independent(exported):
    _, controller, _ = exported[("paper_adaptive", 2)]
    alone = Slave(controller, "alone")
    first, second = Slave(controller, "first"), Slave(controller, "second")
    for k in range(200):
        t = k * alone.step_size
        x = {"x1": 0.1 * np.sin(t), "x2": 0.05, "u": 0.01}
        other = {"x1": -0.2, "x2": 0.3 * np.cos(t), "u": -0.02}
        alone.set(x)
        first.set(x)
        second.set(other)
        names = ["u_c", "V", "theta_hat_a", "theta_hat_b", "theta_hat_c"]
        assert first.get(names) == alone.get(names), f"at t = {t}"
        assert second.get(names) != first.get(names)
        for slave in (alone, first, second):
            slave.step(t, alone.step_size)
    for slave in (alone, first, second):
        slave.free()


@pytest.mark.parametrize("fmi", VERSIONS)
def test_reset_returns_an_instance_to_its_start(exported, fmi):
    _, controller, plant = exported[("paper_adaptive", fmi)]
    c, p = Slave(controller, "controller"), Slave(plant, "plant")

    def run() -> List[List[float]]:
        rows = []
        for k in range(300):
            t = k * c.step_size
            measured = p.get(["x1", "x2", "u"])
            c.set(dict(zip(["x1", "x2", "u"], measured)))
            u_c = c.get(["u_c"])[0]
            p.set({"u_c": u_c})
            rows.append([*measured, u_c, *c.get(["theta_hat_a", "theta_hat_b", "theta_hat_c"])])
            c.step(t, c.step_size)
            p.step(t, c.step_size)
        return rows

    before = run()
    c.reset()
    p.reset()
    assert run() == before


@pytest.mark.parametrize("fmi", VERSIONS)
def test_a_saved_state_restores_the_controller_and_the_plant(exported, fmi):
    _, controller, plant = exported[("paper_adaptive", fmi)]
    c, p = Slave(controller, "controller"), Slave(plant, "plant")
    get_state = (lambda s: s.fmu.getFMUstate()) if fmi == 2 else (lambda s: s.fmu.getFMUState())
    set_state = (lambda s, st: s.fmu.setFMUstate(st)) if fmi == 2 else (lambda s, st: s.fmu.setFMUState(st))

    def run(k0: int, count: int) -> List[List[float]]:
        rows = []
        for k in range(k0, k0 + count):
            t = k * c.step_size
            measured = p.get(["x1", "x2", "u"])
            c.set(dict(zip(["x1", "x2", "u"], measured)))
            u_c = c.get(["u_c"])[0]
            p.set({"u_c": u_c})
            rows.append([*measured, u_c, *c.get(["theta_hat_a"])])
            c.step(t, c.step_size)
            p.step(t, c.step_size)
        return rows

    run(0, 100)
    saved = (get_state(c), get_state(p))
    after = run(100, 100)
    set_state(c, saved[0])
    set_state(p, saved[1])
    assert run(100, 100) == after


# ---- Every refusal: an error with its message through the logger, the instance usable ----


def _refused(capfd, call, *phrases: str) -> None:
    with pytest.raises(FMICallException):
        call()
    logged = capfd.readouterr().out
    for phrase in phrases:
        assert phrase in logged, logged


@pytest.mark.parametrize("fmi", VERSIONS)
def test_a_step_that_is_not_the_sample_period_is_refused_and_the_next_step_taken(exported, capfd, fmi):
    _, controller, _ = exported[("paper_tracking", fmi)]
    c = Slave(controller, "controller")
    _refused(capfd, lambda: c.step(0.0, 2 * c.step_size), "not the controller's sample period")
    c.step(0.0, c.step_size)
    _refused(capfd, lambda: c.step(5 * c.step_size, c.step_size), "not the controller's next sample")
    c.step(c.step_size, c.step_size)


@pytest.mark.parametrize("fmi", VERSIONS)
@pytest.mark.parametrize(
    "name, value, phrase",
    [("u_min", 0.1, "must be a finite number < 0"), ("p1", 0.0, "must be a finite number > 0"),
     ("k2", -1.0, "must be a finite number > 0"), ("xi", float("nan"), "must be a finite number > 0")],
)
def test_a_parameter_outside_the_laws_domain_is_refused_and_kept(exported, capfd, fmi, name, value, phrase):
    _, controller, _ = exported[("paper_tracking", fmi)]
    c = Slave(controller, "controller")
    before = c.get([name])
    _refused(capfd, lambda: c.set({name: value}), f"{name} = ", phrase)
    assert c.get([name]) == before
    assert np.isfinite(c.get(["u_c"])[0]), "the instance computes on"


def test_a_state_where_an_input_gain_vanishes_is_refused(tmp_path, capfd):
    spec = tmp_path / "vanishing.toml"
    spec.write_text(
        'name = "Vanishing"\nstates = ["x1", "x2"]\ninput = "u"\n[dynamics]\nx1 = "x2"\nx2 = "(x1 - 1.0) * u"\n'
    )
    scenario = tmp_path / "vanishing_run.toml"
    scenario.write_text(
        f'spec = "{spec.as_posix()}"\ngains = [2.0, 2.0, 2.0]\nx0 = [[0.0, 0.0]]\n'
        "[actuator]\nu_min = -0.5\nu_max = 0.75\np1 = 100.0\np2 = 0.1\n"
        '[reference]\nkind = "constant"\nvalue = 0.2\n'
        '[run]\nt_end = 1.0\nsemantics = "sampled"\nts = 0.001\nxi = 100.0\n'
    )
    for fmi in VERSIONS:
        path = tmp_path / f"vanishing{fmi}.fmu"
        backstep.export_fmu(backstep.Scenario.from_file(scenario), path, fmi=fmi)
        c = Slave(path, "controller")
        c.set({"x1": 1.0, "x2": 0.0, "u": 0.0})
        _refused(capfd, lambda: c.get(["u_c"]), "input gain g_i(x) is 0")
        c.set({"x1": 0.5})
        assert np.isfinite(c.get(["u_c"])[0])


@pytest.mark.parametrize("fmi", VERSIONS)
def test_an_output_outside_the_barriers_bounds_is_refused(exported, capfd, fmi):
    _, controller, _ = exported[("paper_varying_bounds", fmi)]
    c = Slave(controller, "controller")
    y_hi = c.get(["y_hi"])[0]
    c.set({"x1": y_hi + 0.01})
    _refused(capfd, lambda: c.get(["u_c"]), "not strictly inside the bounds")
    _refused(capfd, lambda: c.step(0.0, c.step_size), "not strictly inside the bounds")
    c.set({"x1": 0.0})
    assert np.isfinite(c.get(["u_c"])[0])
    c.step(0.0, c.step_size)


@pytest.mark.parametrize("fmi", VERSIONS)
def test_a_wrong_instantiation_token_is_refused(exported, capfd, fmi):
    _, controller, _ = exported[("paper_tracking", fmi)]
    with pytest.raises(Exception, match="instantiate"):
        Slave(controller, "controller", guid="{00000000-0000-0000-0000-000000000000}")
    logged = capfd.readouterr().out
    assert "not this FMU's" in logged, logged


@pytest.mark.parametrize("fmi", VERSIONS)
def test_the_plant_refuses_a_command_beyond_xi(exported, capfd, fmi):
    _, _, plant = exported[("paper_tracking", fmi)]
    p = Slave(plant, "plant")
    xi = p.get(["xi"])[0]
    p.set({"u_c": 2 * xi})
    _refused(capfd, lambda: p.step(0.0, 0.001), "outside [-xi, xi]")
    p.set({"u_c": 0.5 * xi})
    p.step(0.0, 0.001)


def test_an_export_is_refused_with_the_scenarios_message(repo, tmp_path):
    scenario = backstep.Scenario.from_file(repo / "scenarios" / "paper_tracking.toml")
    with pytest.raises(backstep.Error, match="give 2"):
        backstep.export_fmu(scenario, tmp_path / "law.fmu", fmi=4)
    with pytest.raises(OSError, match="is a directory"):
        backstep.export_fmu(scenario, tmp_path, fmi=2)
    assert list(tmp_path.iterdir()) == []
