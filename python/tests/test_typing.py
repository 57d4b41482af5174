"""The package's types: mypy --strict accepts the package and a typed use of it, and finds
a wrong call, so editors and type checkers see the real signatures."""

from __future__ import annotations

import subprocess
import sys

GOOD = '''
import numpy as np
import backstep

design: backstep.Design = backstep.Design.from_file("specs/paper.toml")
values: dict[str, np.ndarray] = design.eval(np.zeros(2), 0.0, np.zeros(4), np.ones(3),
                                            p1=100.0, p2=0.1, u_min=-0.5, u_max=0.75)
scenario = backstep.Scenario.from_file("scenarios/paper_tracking.toml").with_values({"k1": 3.0})
rows: list[dict[str, object]] = backstep.explore(scenario, jobs=2)
simulation: backstep.Simulation = backstep.simulate(scenario)
order: int = design.order
try:
    backstep.Design.from_toml("")
except backstep.SpecError as error:
    message: str = str(error)
'''

BAD = '''
import backstep
backstep.Design.from_file("specs/paper.toml").eval(1.0)
backstep.simulate("scenarios/paper_tracking.toml")
'''


def mypy(tmp_path, name, text):
    path = tmp_path / name
    path.write_text(text)
    return subprocess.run([sys.executable, "-m", "mypy", "--strict", "--no-incremental", str(path)],
                          cwd=tmp_path, capture_output=True, text=True, check=False)


def test_the_package_and_a_typed_use_check_strict(tmp_path):
    package = subprocess.run([sys.executable, "-m", "mypy", "--strict", "--no-incremental", "-p", "backstep"],
                             cwd=tmp_path, capture_output=True, text=True, check=False)
    assert package.returncode == 0, package.stdout
    good = mypy(tmp_path, "good.py", GOOD)
    assert good.returncode == 0, good.stdout


def test_a_wrong_call_is_found(tmp_path):
    bad = mypy(tmp_path, "bad.py", BAD)
    assert bad.returncode != 0
    assert 'Missing positional arguments "u", "yd", "k"' in bad.stdout, bad.stdout
    assert 'incompatible type "str"; expected "Scenario"' in bad.stdout, bad.stdout
