"""Shared fixtures: the `retro` command of the same build (RETRO_CLI, set by ctest) and a scenario file."""
import json
import os
import subprocess

import pytest

SCENARIO = """format: retro-scenario/1
name: "two throws"
seed: 7
duration_s: 1.6
throws:
  - release_time_s: 0.1
    position_m: [3.0, 0.1, 1.3]
    velocity_mps: [-2.75, -0.11, 3.6]
  - release_time_s: 0.1
    position_m: [2.9345445144345934, 0.577345784063129, 1.4020588288570555]
    velocity_mps: [-2.6055612211317807, -0.5035878390841552, 4.11305046397789]
"""


@pytest.fixture(scope="session")
def cli():
    path = os.environ.get("RETRO_CLI")
    if not path or not os.path.exists(path):
        pytest.skip("RETRO_CLI (the retro command of this build) is not set; ctest sets it")
    return path


@pytest.fixture(scope="session")
def scenario_file(tmp_path_factory):
    p = tmp_path_factory.mktemp("scenario") / "two_throws.yaml"
    p.write_text(SCENARIO)
    return p


def run_cli(cli, *args, check=True):
    r = subprocess.run([cli, *map(str, args)], capture_output=True, text=True, timeout=240)
    if check and r.returncode != 0:
        raise AssertionError(f"retro {' '.join(map(str, args))}: exit {r.returncode}\n{r.stderr}")
    return r


def cli_json_lines(stdout):
    return [json.loads(line) for line in stdout.splitlines() if line.startswith("{")]
