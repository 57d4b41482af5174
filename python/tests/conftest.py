"""Shared fixtures: the repository's files, and the `backstep` CLI the package is held to."""

from __future__ import annotations

import os
import shutil
import subprocess
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]


def _find_cli() -> Path:
    named = os.environ.get("BACKSTEP_CLI")
    if named:
        return Path(named)
    built = [REPO / "target" / profile / "backstep" for profile in ("release", "debug")]
    built = [p for p in built if p.exists()]
    if built:
        return max(built, key=lambda p: p.stat().st_mtime)
    on_path = shutil.which("backstep")
    if on_path:
        return Path(on_path)
    raise RuntimeError(
        "the tests compare the package with the backstep CLI: build it (cargo build -p backstep-cli) "
        "or set BACKSTEP_CLI to its path"
    )


@pytest.fixture(scope="session")
def cli():
    """Runs the CLI with arguments, in the repository, and returns its standard output."""
    path = _find_cli()

    def run(*args: str, stdin: str | None = None) -> str:
        done = subprocess.run(
            [str(path), *args], cwd=REPO, input=stdin, capture_output=True, text=True, check=False
        )
        if done.returncode != 0:
            raise AssertionError(f"backstep {' '.join(args)} failed: {done.stderr}")
        return done.stdout

    return run


@pytest.fixture(scope="session")
def repo() -> Path:
    return REPO
