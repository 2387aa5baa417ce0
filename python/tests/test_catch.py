"""run_catch and read_trace against `retro sim --json --trace` for the same inputs.

The module and the command run the same code (the host-tools library) in two binaries, and must give
the same bits: every summary field and every trace value is compared exactly, but the measured compute
times. A difference means that the two binaries compiled a shared function differently (for example an
out-of-line copy of an inline function built with other flags), which also breaks the pinned hashes'
promise that the same inputs give the same bits."""
import csv

import numpy as np
import pytest

import retro
from conftest import cli_json_lines, run_cli

# measured compute times differ from run to run; everything else is deterministic
WALL_CLOCK = {"tick_us_median", "tick_us_max", "compute_ms_total"}


def assert_summary_matches(py, cli):
    assert set(py) == set(cli)
    for key in cli:
        if key in WALL_CLOCK:
            continue
        assert py[key] == cli[key], (key, py[key], cli[key])


def read_csv_independently(path):
    """The CLI's trace with the csv module (not retro's reader): header, rows as floats."""
    with open(path, newline="") as f:
        lines = [line for line in f if not line.startswith("#")]
    reader = csv.reader(lines)
    header = next(reader)
    return header, np.array([[float(x) for x in row] for row in reader])


@pytest.fixture(scope="module")
def both(cli, scenario_file, tmp_path_factory):
    d = tmp_path_factory.mktemp("catch")
    cli_trace = d / "cli.csv"
    r = run_cli(cli, "sim", "--scenario", scenario_file, "--method", "retro_sensitivity", "--json",
                "--trace", cli_trace, "--trace-throw", 1)
    cli_summaries = cli_json_lines(r.stdout)
    py_summary, py_trace = retro.run_catch(scenario=scenario_file, method="retro_sensitivity", throw=1,
                                           trace_path=d / "py.csv")
    return cli_summaries, cli_trace, py_summary, py_trace, d / "py.csv"


def test_summary_equals_cli(both):
    cli_summaries, _, py, _, _ = both
    assert len(cli_summaries) == 2
    assert_summary_matches(py, cli_summaries[1])
    assert py["scenario"] == "two throws#1"


def test_trace_equals_cli(both):
    _, cli_trace, _, py_trace, _ = both
    header, cli_values = read_csv_independently(cli_trace)
    assert tuple(header) == retro.TRACE_COLUMNS == py_trace.columns
    assert py_trace.values.shape == cli_values.shape
    for i, name in enumerate(header):
        if name == "tick_us":
            continue
        # the CSV holds %.9g (t_s %.6f): the module's values through the same rounding equal the CLI's
        fmt = "%.6f" if name == "t_s" else "%.9g"
        np.testing.assert_array_equal(np.array([float(fmt % v) for v in py_trace.values[:, i]]),
                                      cli_values[:, i], err_msg=name)
    assert py_trace.block("q", 7).shape == (len(py_trace), 7)
    # the intercept covariance: symmetric positive semi-definite whenever there is an intercept
    cov = py_trace.values[:, header.index("icov_xx"):header.index("icov_zz") + 1]
    has = py_trace["has_intercept"] == 1
    assert has.any()
    assert (cov[has][:, [0, 3, 5]] > 0).all()


def test_read_trace_reads_new_and_old_columns(both, tmp_path):
    _, cli_trace, _, _, py_trace_path = both
    t = retro.read_trace(cli_trace)
    assert t.meta["present"] and t.meta["method"] == "retro_sensitivity"
    header, cli_values = read_csv_independently(cli_trace)
    np.testing.assert_array_equal(t["ball_x"], cli_values[:, header.index("ball_x")])
    # a trace written before the covariance columns (ends at cmd7) still reads, covariance zero
    old = tmp_path / "old.csv"
    keep = header.index("cmd7") + 1
    with open(cli_trace) as src, open(old, "w") as dst:
        for line in src:
            dst.write(line if line.startswith("#") else ",".join(line.rstrip("\n").split(",")[:keep]) + "\n")
    o = retro.read_trace(old)
    np.testing.assert_array_equal(o["q3"], t["q3"])
    assert not o["icov_xx"].any()
    # the trace the module wrote (trace_path) is its arrays in the CSV format
    _, py_values = read_csv_independently(py_trace_path)
    p = retro.read_trace(py_trace_path)
    np.testing.assert_array_equal(p.values, py_values)
    assert p.meta["present"] and p.meta["scenario"] == "two throws#1"


def test_default_throw_without_trace(cli):
    r = run_cli(cli, "sim", "--json", "--method", "warm_start_mpc", "--seed", "3")
    cli = cli_json_lines(r.stdout)[0]
    py, trace = retro.run_catch(method="warm_start_mpc", seed=3, trace=False)
    assert trace is None
    assert_summary_matches(py, cli)


def test_errors_carry_the_cli_message(cli, tmp_path, scenario_file):
    bad = tmp_path / "bad.yaml"
    bad.write_text("controller:\n  kl_threshold: -1\n")
    r = run_cli(cli, "sim", "--config", bad, check=False)
    assert r.returncode == 1
    with pytest.raises(ValueError) as e:
        retro.run_catch(config=bad)
    assert r.stderr == f"retro sim: {e.value}\n"
    with pytest.raises(ValueError) as e:
        retro.run_catch(config_text="controller:\n  kl_threshold: -1\n")
    assert "controller.kl_threshold" in str(e.value)
    r = run_cli(cli, "sim", "--method", "nope", check=False)
    with pytest.raises(ValueError) as e:
        retro.run_catch(method="nope")
    assert r.stderr == f"retro sim: {e.value}\n"
    r = run_cli(cli, "sim", "--scenario", scenario_file, "--trace", tmp_path / "x.csv", "--trace-throw", 5, check=False)
    with pytest.raises(ValueError) as e:
        retro.run_catch(scenario=scenario_file, throw=5)
    assert r.stderr == f"retro sim: {e.value}\n"
    with pytest.raises(ValueError, match="missing.yaml"):
        retro.run_catch(scenario=tmp_path / "missing.yaml")
    with pytest.raises(ValueError, match="cannot open the trace file"):
        retro.read_trace(tmp_path / "missing.csv")
    garbage = tmp_path / "garbage.csv"
    garbage.write_text("a,b,c\n1,2,3\n")
    with pytest.raises(ValueError, match="header"):
        retro.read_trace(garbage)


def test_plan_paths(both, tmp_path):
    """The plan's hand path: the CSV's "#plan|" lines (parsed here) equal Trace.plans, each path ends near
    the intercept point in force then, and a trace without the lines reads with no plans."""
    _, cli_trace, _, py_trace, _ = both
    lines = [line.split()[1:] for line in open(cli_trace) if line.startswith("#plan| ")]
    assert len(lines) >= 2  # the first plan and at least one adjustment
    t = retro.read_trace(cli_trace)
    assert len(t.plans) == len(lines)
    for (ts, path), fields in zip(t.plans, lines):
        assert ts == float(fields[0])
        np.testing.assert_array_equal(path, np.array([float(x) for x in fields[1:]]).reshape(-1, 3))
        row = int(np.argmin(np.abs(t["t_s"] - ts)))
        intercept = np.array([t["intercept_x"][row], t["intercept_y"][row], t["intercept_z"][row]])
        assert path.shape == (51, 3) and np.linalg.norm(path[-1] - intercept) < 0.05
    assert len(py_trace.plans) >= 2 and py_trace.plans[0][1].shape == (51, 3)
    stripped = tmp_path / "no_plans.csv"
    stripped.write_text("".join(line for line in open(cli_trace) if not line.startswith("#plan| ")))
    assert retro.read_trace(stripped).plans == []
