"""The example of docs/howto-python.md runs (matplotlib, non-interactive backend) and writes its plot."""
import os
import subprocess
import sys

import pytest

EXAMPLE = os.path.join(os.path.dirname(__file__), "..", "examples", "compare_methods.py")


def test_example_runs(scenario_file, tmp_path):
    pytest.importorskip("matplotlib")
    out = tmp_path / "compare.png"
    r = subprocess.run([sys.executable, EXAMPLE, str(scenario_file), str(out)], capture_output=True, text=True,
                       timeout=240, env={**os.environ, "MPLBACKEND": "Agg"})
    assert r.returncode == 0, r.stderr
    assert "retro_sensitivity" in r.stdout and "warm_start_mpc" in r.stdout
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and out.stat().st_size > 5000
