"""Shared fixtures: the repository's scenario files and the `cosserat` CLI binary the Python
results are compared with (built by `cargo build --release -p cosserat-cli` if missing)."""

from __future__ import annotations

import json
import os
import pathlib
import subprocess

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[3]
SCENARIOS = ROOT / "scenarios"


@pytest.fixture(scope="session")
def cli() -> pathlib.Path:
    """Path of the release CLI binary (``COSSERAT_CLI`` overrides it)."""
    path = pathlib.Path(os.environ.get("COSSERAT_CLI", ROOT / "target" / "release" / "cosserat"))
    if not path.exists():
        subprocess.run(
            ["cargo", "build", "--release", "--quiet", "-p", "cosserat-cli"], cwd=ROOT, check=True
        )
    return path


def run_json(cli: pathlib.Path, *args: str) -> dict:
    """Runs the CLI and parses its JSON output (serde_json prints round-trip floats, so the
    numbers compare to the last bit)."""
    out = subprocess.run([str(cli), *args], check=True, capture_output=True, text=True).stdout
    return json.loads(out)


def run_lines(cli: pathlib.Path, *args: str) -> list[dict]:
    """Runs a batch command; its JSON lines (the exit code is ignored: failed lines are data)."""
    out = subprocess.run([str(cli), *args], capture_output=True, text=True).stdout
    return [json.loads(line) for line in out.splitlines() if line.strip()]
