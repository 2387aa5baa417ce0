"""`cmake --install` puts the package under <prefix>/lib/python3.X/dist-packages, importable from there."""
import os
import shutil
import subprocess
import sys

import pytest


def test_installed_package_imports_and_runs(tmp_path):
    build = os.environ.get("RETRO_BUILD_DIR")
    cmake = shutil.which("cmake")
    if not build or not cmake:
        pytest.skip("RETRO_BUILD_DIR (set by ctest) or cmake missing")
    prefix = tmp_path / "prefix"
    subprocess.run([cmake, "--install", build, "--prefix", str(prefix)], check=True, capture_output=True, timeout=120)
    site = prefix / "lib" / f"python{sys.version_info.major}.{sys.version_info.minor}" / "dist-packages"
    assert (site / "retro" / "__init__.py").exists()
    code = ("import retro, numpy; m = retro.model(numpy.zeros(7)); "
            "assert retro.__file__.startswith(%r); print(m['mass_matrix'].shape)" % str(site))
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60,
                       env={**os.environ, "PYTHONPATH": str(site)})
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip() == "(7, 7)"


def test_trace_frame_with_pandas():
    pd = pytest.importorskip("pandas")
    import retro
    _, trace = retro.run_catch(method="oracle")
    df = trace.frame()
    assert isinstance(df, pd.DataFrame) and list(df.columns) == list(retro.TRACE_COLUMNS)
    assert (df["q1"].to_numpy() == trace["q1"]).all()
