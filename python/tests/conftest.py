"""Shared fixtures: the repository's scenes and the command line's binary, to compare against."""

import os
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="session")
def studio() -> str:
    path = ROOT / "scenes" / "studio.glb"
    if not path.is_file():
        pytest.skip("scenes/studio.glb is missing: run `make scenes`")
    return str(path)


@pytest.fixture(scope="session")
def cli():
    """Runs the command line (EMBRACE_BIN, else target/debug/embrace as `make test` builds it)."""
    binary = Path(os.environ.get("EMBRACE_BIN", ROOT / "target" / "debug" / "embrace"))
    if not binary.is_file():
        pytest.skip(f"{binary} is missing: build it with `cargo build --features obvhs`")

    def run(*args, check=True):
        p = subprocess.run([str(binary), *map(str, args)], capture_output=True, text=True)
        if check and p.returncode != 0:
            raise AssertionError(f"embrace {' '.join(map(str, args))}: exit {p.returncode}: {p.stderr}")
        return p

    return run
