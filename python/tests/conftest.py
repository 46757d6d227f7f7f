"""Shared fixtures of the Python tests: the repository, the corpus and the sdfbake CLI binary
whose output the package must reproduce bit for bit."""

import os
import pathlib
import subprocess

import pytest

REPO = pathlib.Path(__file__).resolve().parents[2]
DATA = REPO / "data"
CORPUS = REPO.parent / "shared" / "meshes"


def corpus(name):
    """A corpus mesh (../shared/meshes next to the checkout), or a loud skip when absent."""
    p = CORPUS / name
    if not p.is_file():
        pytest.skip(f"SKIP: corpus mesh {p} not found (../shared/meshes next to the checkout)")
    return p


@pytest.fixture(scope="session")
def cli():
    """Path of the sdfbake binary: $SDFBAKE_BIN, else the newest of target/{release,debug}.
    scripts/test builds it (cargo test builds target/debug/sdfbake)."""
    env = os.environ.get("SDFBAKE_BIN")
    if env:
        return pathlib.Path(env)
    found = [REPO / "target" / d / "sdfbake" for d in ("release", "debug")]
    found = [p for p in found if p.is_file()]
    if not found:
        pytest.fail("no sdfbake binary: run `cargo build` (or scripts/test) first, or set SDFBAKE_BIN")
    return max(found, key=lambda p: p.stat().st_mtime)


def run_cli(cli, *args, check=True):
    r = subprocess.run([str(cli), *map(str, args)], capture_output=True, text=True)
    if check and r.returncode != 0:
        raise AssertionError(f"sdfbake {' '.join(map(str, args))} failed ({r.returncode}): {r.stderr}")
    return r
