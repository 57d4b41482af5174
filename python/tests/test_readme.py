"""The README's "From Python" example, executed as a user would run it, from a directory
holding the repository's specs and scenarios."""

from __future__ import annotations

import os
import re
import subprocess
import sys

from conftest import REPO


def test_the_readme_example_runs(tmp_path):
    readme = (REPO / "README.md").read_text()
    section = readme.split("## From Python", 1)[1].split("\n## ", 1)[0]
    blocks = re.findall(r"```python\n(.*?)```", section, re.S)
    assert len(blocks) == 1, "the section has one example"
    (tmp_path / "specs").symlink_to(REPO / "specs")
    (tmp_path / "scenarios").symlink_to(REPO / "scenarios")
    script = tmp_path / "example.py"
    script.write_text(blocks[0])
    env = dict(os.environ, MPLBACKEND="Agg")
    done = subprocess.run([sys.executable, str(script)], cwd=tmp_path, env=env,
                          capture_output=True, text=True, check=False)
    assert done.returncode == 0, done.stderr
    assert "largest |u_c| on the grid:" in done.stdout
    assert (tmp_path / "paper_runs.png").stat().st_size > 10_000
