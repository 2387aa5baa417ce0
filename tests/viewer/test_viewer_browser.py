"""The 3D replay page in headless Chromium: no JavaScript errors, and at two replay times the ball and the
arm's TCP are drawn where the trace puts them (projected through the page's camera, checked on the pixels
of the screenshot). The trace is read with the csv module, the camera rebuilt in numpy from its definition
(position, target, field of view), so neither the positions nor the projection are the page's own word."""
import csv
import json
import os
import re
import subprocess

import numpy as np
import pytest
from PIL import Image

CLI = os.environ.get("RETRO_CLI")
CHROMIUM = os.environ.get("RETRO_CHROMIUM", "chromium")
W, H, PANEL = 800, 600, 64  # window, and the control panel's height at the bottom (not canvas to check)
FLYING = 2                  # ball_phase of a ball in flight

# Chromium flags: no network or background services, a fresh profile, WebGL through SwiftShader (software).
FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
         "--disable-background-networking", "--disable-component-update", "--disable-sync",
         "--use-angle=swiftshader", "--enable-unsafe-swiftshader", "--hide-scrollbars",
         "--enable-logging=stderr", "--v=0", f"--window-size={W},{H}"]


def is_ball(p):
    return p[0] > 200 and p[1] < 110 and p[2] < 80


def is_arm(p):
    return p[2] > 140 and p[0] < 90 and p[1] < 130


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    if not CLI:
        pytest.skip("RETRO_CLI is not set; ctest sets it")
    d = tmp_path_factory.mktemp("viewer")
    subprocess.run([CLI, "sim", "--method", "retro_sensitivity", "--trace", d / "catch.csv", "--view",
                    d / "sim.html"], check=True, capture_output=True, timeout=240)
    r = subprocess.run([CLI, "view", d / "catch.csv", "-o", d / "view.html"], capture_output=True, text=True,
                       timeout=120)
    assert r.returncode == 0, r.stderr
    with open(d / "catch.csv", newline="") as f:
        rows = list(csv.DictReader(line for line in f if not line.startswith("#")))
    return d, {k: np.array([float(r[k]) for r in rows]) for k in rows[0]}


def screenshot(page, t, out, profile):
    """Loads page#t=<t> in headless Chromium; returns (image, last status the page logged, browser log)."""
    r = subprocess.run([CHROMIUM, *FLAGS, f"--user-data-dir={profile}", f"--screenshot={out}",
                        f"file://{page}#t={t}"], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr[-2000:]
    statuses = re.findall(r'"retro-status (\{.*\})", source', r.stderr)
    assert statuses, "the page logged no status:\n" + r.stderr[-3000:]
    return Image.open(out).convert("RGB"), json.loads(statuses[-1].replace('\\"', '"')), r.stderr


def look_at_perspective(eye, target, up, fov_deg, aspect, near, far):
    f = target - eye
    f = f / np.linalg.norm(f)
    s = np.cross(f, up)
    s = s / np.linalg.norm(s)
    u = np.cross(s, f)
    view = np.eye(4)
    view[0, :3], view[1, :3], view[2, :3] = s, u, -f
    view[:3, 3] = -view[:3, :3] @ eye
    t = 1 / np.tan(np.radians(fov_deg) / 2)
    proj = np.array([[t / aspect, 0, 0, 0], [0, t, 0, 0],
                     [0, 0, (far + near) / (near - far), 2 * far * near / (near - far)], [0, 0, -1, 0]])
    return proj, view


def pixel(proj, view, p):
    c = proj @ view @ np.append(p, 1.0)
    ndc = c[:3] / c[3]
    return (ndc[0] + 1) / 2 * W, (1 - ndc[1]) / 2 * H


def near(img, xy, test, r=2):
    x0, y0 = int(round(xy[0])), int(round(xy[1]))
    return any(test(img.getpixel((x, y))) for x in range(x0 - r, x0 + r + 1) for y in range(y0 - r, y0 + r + 1)
               if 0 <= x < W and 0 <= y < H)


def test_page_renders_ball_and_arm_where_the_trace_says(run, tmp_path):
    d, tr = run
    flying = np.flatnonzero(tr["ball_phase"] == FLYING)
    assert flying.size > 100
    t_release, t_end = tr["t_s"][flying[0]], tr["t_s"][flying[-1]]
    times = [round(t_release + 0.15, 2), round(t_release + 0.55 * (t_end - t_release), 2)]
    proj_expected, view_expected = look_at_perspective(np.array([1.2, -4.6, 1.6]), np.array([1.3, 0.0, 0.85]),
                                                       np.array([0.0, 0.0, 1.0]), 40, W / H, 0.05, 50)
    seen = []
    for k, (page, t) in enumerate(((d / "sim.html", times[0]), (d / "view.html", times[1]))):
        img, status, log = screenshot(page, t, tmp_path / f"shot{k}.png", tmp_path / f"profile{k}")
        assert status["ok"] and status["errors"] == [], status
        assert "Uncaught" not in log
        assert (status["width"], status["height"]) == (W, H) and img.size == (W, H)
        proj = np.array(status["projection"]).reshape(4, 4).T  # three.js stores column-major
        view = np.array(status["view"]).reshape(4, 4).T
        np.testing.assert_allclose(proj, proj_expected, rtol=1e-5, atol=1e-6)
        np.testing.assert_allclose(view, view_expected, rtol=1e-5, atol=1e-6)
        i = int(np.argmin(np.abs(tr["t_s"] - status["t"])))
        assert abs(tr["t_s"][i] - status["t"]) < 1e-3 and tr["ball_phase"][i] == FLYING
        ball = np.array([tr["ball_x"][i], tr["ball_y"][i], tr["ball_z"][i]])
        tcp = np.array([tr["tcp_x"][i], tr["tcp_y"][i], tr["tcp_z"][i]])
        assert np.linalg.norm(ball - tcp) > 0.3  # apart, so neither hides the other
        bp, hp = pixel(proj, view, ball), pixel(proj, view, tcp)
        for p in (bp, hp):
            assert 0 <= p[0] < W and 0 <= p[1] < H - PANEL, p
        assert near(img, bp, is_ball), f"t={t}: no ball colour at {bp}"
        assert near(img, hp, is_arm), f"t={t}: no arm colour at {hp}"
        assert not near(img, hp, is_ball) and not near(img, bp, is_arm)
        seen.append((img, bp, hp))
    # the ball moved on the screen, and the picture with it: no ball at its earlier pixel later
    (img0, bp0, _), (img1, bp1, _) = seen
    assert np.hypot(bp1[0] - bp0[0], bp1[1] - bp0[1]) > 30
    assert not near(img1, bp0, is_ball)
    img1.save(d / "last.png")


def test_view_bad_input_exits_1_with_a_message(run, tmp_path):
    d, _ = run

    def view(*args, env=None):
        r = subprocess.run([CLI, "view", *map(str, args)], capture_output=True, text=True, timeout=60,
                           env={**os.environ, **(env or {})})
        return r.returncode, r.stderr

    bad = tmp_path / "bad.csv"
    bad.write_text("a,b\n1,2\n")
    header_only = tmp_path / "header.csv"
    header_only.write_text(open(d / "catch.csv").readline())
    out = tmp_path / "x.html"
    assert view(bad, "-o", out) == (1, f"retro view: {bad}:1: header: expected column 't_s' (column 1), got 'a'\n")
    assert view(header_only, "-o", out) == (1, "retro view: the trace has no rows\n")
    assert view(d / "catch.csv", "-o", tmp_path / "no" / "x.html") == (1, f"retro view: {tmp_path}/no/x.html: cannot write the page\n")
    code, err = view(d / "catch.csv", "-o", out, env={"RETRO_THREE_JS_DIR": str(tmp_path)})
    assert code == 1 and "cannot read three.js (Debian package libjs-three" in err
    assert view(tmp_path / "missing.csv", "-o", out)[0] == 1
    assert view(d / "catch.csv", "-o", out, "--stride", 0)[0] == 1
    assert not out.exists()
