"""model, plan and sweep against `retro model`, `retro plan`, `retro sweep`, and against numpy."""
import csv
import json

import numpy as np
import pytest

import retro
from conftest import run_cli

Q = np.array([0.1, -0.6, 0.2, -2.1, 0.15, 1.6, 0.7])
QD = np.array([0.3, -0.2, 0.1, 0.4, -0.5, 0.2, 0.1])
TAU = np.array([1.0, -2.0, 0.5, 3.0, -0.5, 0.2, 0.1])


def test_model_equals_cli(cli):
    r = run_cli(cli, "model", "--q", ",".join(map(repr, Q)), "--qd", ",".join(map(repr, QD)),
                "--tau", ",".join(map(repr, TAU)))
    c = json.loads(r.stdout)
    m = retro.model(Q, QD, TAU)
    for key in ("tcp_position", "tcp_rotation", "jacobian", "mass_matrix", "gravity", "coriolis", "qdd", "friction"):
        np.testing.assert_array_equal(m[key], np.array(c[key]), err_msg=key)


def test_model_against_numpy():
    m = retro.model(Q, QD, TAU)
    # the Jacobian's linear rows are the derivative of the TCP position (central differences)
    h = 1e-6
    fd = np.stack([(retro.model(Q + h * e)["tcp_position"] - retro.model(Q - h * e)["tcp_position"]) / (2 * h)
                   for e in np.eye(7)], axis=1)
    np.testing.assert_allclose(m["jacobian"][:3], fd, atol=1e-8)
    M = m["mass_matrix"]
    np.testing.assert_allclose(M, M.T, atol=1e-12)
    assert np.all(np.linalg.eigvalsh(M) > 0)
    np.testing.assert_allclose(m["dqdd_dtau"], np.linalg.inv(M), rtol=1e-9, atol=1e-9)
    # ABA solves M qdd = tau - C qd - g
    np.testing.assert_allclose(m["qdd"], np.linalg.solve(M, TAU - m["coriolis"] - m["gravity"]), rtol=1e-9, atol=1e-9)
    # RNEA at qdd = ABA's qdd gives tau back; d tau / d qd by central differences
    back = retro.model(Q, QD, qdd=m["qdd"])
    np.testing.assert_allclose(back["rnea_tau"], TAU, atol=1e-9)
    fd = np.stack([(retro.model(Q, QD + h * e, qdd=m["qdd"])["rnea_tau"] -
                    retro.model(Q, QD - h * e, qdd=m["qdd"])["rnea_tau"]) / (2 * h) for e in np.eye(7)], axis=1)
    np.testing.assert_allclose(back["dtau_dqd"], fd, atol=1e-6)
    fp = m["frame_positions"]
    assert fp.shape == (10, 3) and m["frame_rotations"].shape == (10, 3, 3)
    np.testing.assert_array_equal(fp[9], m["tcp_position"])


@pytest.mark.parametrize("bad, message", [
    (np.zeros(6), r"q: expected shape \(7,\), got shape \(6,\)"),
    (np.zeros((7, 1)), r"q: expected shape \(7,\), got shape \(7, 1\)"),
    ([0, 0, float("nan"), 0, 0, 0, 0], "q: element 3 is not finite"),
    (None, "q: expected 7 numbers, got None"),
    ("abc", "q: expected 7 numbers, got an object numpy cannot read as floats"),
])
def test_model_bad_input(bad, message):
    with pytest.raises(ValueError, match=message):
        retro.model(bad)


def test_plan_equals_cli(cli):
    r = run_cli(cli, "plan", "--form", "paper", "--target", "0.5,0.1,0.6", "--horizon-s", "0.5", "--steps", "25")
    c = json.loads(r.stdout)
    p = retro.plan([0.5, 0.1, 0.6], 0.5, steps=25)
    assert set(p) == set(c)
    for key in c:
        if key != "solve_us":
            np.testing.assert_array_equal(np.asarray(p[key]), np.asarray(c[key]), err_msg=key)
    assert p["tcp_path"].shape == (26, 3) and p["controls"].shape == (25, 7)
    np.testing.assert_array_equal(p["tcp_path"][-1], p["tcp_final"])


def test_plan_errors_carry_the_cli_message(cli):
    for args, kwargs in ((["--target", "0.5,0.1", "--horizon-s", "0.5"], dict(target=[0.5, 0.1], horizon_s=0.5)),
                         (["--target", "0.5,0.1,0.6", "--horizon-s", "20"], dict(target=[0.5, 0.1, 0.6], horizon_s=20)),
                         (["--target", "0.5,0.1,0.6", "--horizon-s", "1", "--steps", "7"],
                          dict(target=[0.5, 0.1, 0.6], horizon_s=1, steps=7))):
        r = run_cli(cli, "plan", "--form", "paper", *args, check=False)
        assert r.returncode == 1
        with pytest.raises(ValueError) as e:
            retro.plan(**kwargs)
        assert r.stderr == f"retro plan: {e.value}\n"
    with pytest.raises(ValueError, match="--target contains a non-finite number"):
        retro.plan([0.5, float("inf"), 0.6], 0.5)


def test_sweep_equals_cli(cli, tmp_path):
    table = tmp_path / "sweep.csv"
    run_cli(cli, "sweep", "--throws", 1, "--seed", 5, "--methods", "oracle,retro_sensitivity",
            "--noise-std", "0.002,0.004", "-o", table)
    with open(table, newline="") as f:
        cli_rows = list(csv.DictReader(line for line in f if not line.startswith("#")))
    records = retro.sweep(throws=1, seed=5, methods=["oracle", "retro_sensitivity"], noise_std=[0.002, 0.004])
    assert len(records) == len(cli_rows) == 4
    for py, c in zip(records, cli_rows):
        assert py["method"] == c["method"] and py["throw"] == int(c["throw"]) and py["point"] == int(c["point"])
        assert py["caught"] == (c["caught"] == "1")
        assert py["noise_std_m"] == float(c["noise_std_m"]) and py["adjustments"] == int(c["adjustments"])
        # the same bits as the CLI's (test_catch.py says why); the table prints every double round-trip
        for key in ("miss_distance_m", "cost", "control_cost", "intercept_time_s", "regret"):
            if c[key] == "":
                assert py[key] is None, key
            else:
                assert py[key] == float(c[key]), (key, py[key], c[key])
    with pytest.raises(ValueError, match="--methods: unknown method 'nope'"):
        retro.sweep(throws=1, methods=["nope"])
    with pytest.raises(ValueError, match="controller.kl_threshold"):
        retro.sweep(throws=1, methods=["oracle"], kl_threshold=[-1])
