"""Shared fixtures: the repository's paths and the command-line binary the tests compare with."""

from __future__ import annotations

import os
import pathlib
import shutil
import subprocess

import pytest

REPO = pathlib.Path(__file__).resolve().parents[3]
EXAMPLES = REPO / "examples"


@pytest.fixture(scope="session")
def cli() -> str:
    """The `larvamech` binary: $LARVAMECH_CLI, else target/{release,debug}/larvamech."""
    path = os.environ.get("LARVAMECH_CLI")
    candidates = [path] if path else [str(REPO / "target" / p / "larvamech") for p in ("release", "debug")]
    for c in candidates:
        if c and os.access(c, os.X_OK):
            return c
    found = shutil.which("larvamech")
    if found:
        return found
    pytest.fail("no larvamech binary: build it with `cargo build -p larvamech-cli` or set LARVAMECH_CLI")


def run_cli(cli: str, *args: str) -> subprocess.CompletedProcess:
    return subprocess.run([cli, *args], capture_output=True, text=True, check=False)
