"""Meshcat playback and the offline HTML replay (issue 5), checked in a real browser."""

from __future__ import annotations

import contextlib
import os
import shutil
import signal
import subprocess
import time
from pathlib import Path

import numpy as np
import pytest

import nonholo
from nonholo.cli import main
from nonholo.constants import PAPER_GOAL
from nonholo.viewer import keyframe_times, show, visual_geometry

CHROMIUM = next((shutil.which(n) for n in ("chromium", "chromium-browser", "google-chrome")
                 if shutil.which(n)), None)


@pytest.fixture(scope="module")
def replay(paper_plan):
    return show(paper_plan, rate=30.0)


def _clip(replay, path_end: str):
    for path, clip in replay.animation.clips.items():
        if str(path.lower()).endswith(path_end) or "/".join(path.entries).endswith(path_end):
            return clip
    raise AssertionError(f"no animation clip for {path_end}")


def _yaw(quat_xyzw) -> float:
    x, y, z, w = quat_xyzw
    return float(np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z)))


def test_one_keyframe_per_sample_and_the_last_at_the_goal(replay, paper_plan):
    T = paper_plan.durations.total
    times = keyframe_times(T, 30.0, 1.0)
    assert len(replay.times) == len(times) == int(np.floor(T * 30)) + 2  # + the final instant
    assert replay.times[-1] == pytest.approx(T)
    np.testing.assert_allclose(replay.q[-1], paper_plan.goal_unwrapped, atol=1e-9)
    # the animation itself: link 2's visual turns to θ_1 + θ_2 of the goal in its last keyframe
    clip = _clip(replay, "visuals/link2_0")
    quat = clip.tracks["quaternion"]
    assert len(quat.frames) == len(times)
    goal_yaw = PAPER_GOAL[0] + PAPER_GOAL[1]
    assert _yaw(quat.values[-1]) == pytest.approx(goal_yaw, abs=1e-6)
    assert _yaw(quat.values[0]) == pytest.approx(0.0, abs=1e-9)


def test_speed_halves_the_keyframes(paper_plan):
    assert len(keyframe_times(paper_plan.durations.total, 30.0, 2.0)) == len(
        keyframe_times(paper_plan.durations.total, 15.0, 1.0))
    with pytest.raises(nonholo.InputError):
        keyframe_times(1.0, 0.0, 1.0)


def _screenshot(html: Path, png: Path, budget_ms: int, tries: int = 3) -> None:
    """Chromium's screenshot of `html`; each try gets 60 s and a fresh profile.

    Headless Chromium with --virtual-time-budget hangs now and then, sometimes after it has
    written the screenshot: a hung try is killed (with its child processes) and, if no image was
    written, tried again.
    """
    for attempt in range(tries):
        png.unlink(missing_ok=True)
        cmd = [CHROMIUM, "--headless", "--no-sandbox", "--disable-gpu", "--use-gl=angle",
               "--use-angle=swiftshader", "--enable-unsafe-swiftshader", "--disable-quic",
               "--no-first-run", "--disable-background-networking", "--disable-component-update",
               "--disable-sync", f"--user-data-dir={png.parent / f'chromium-profile-{attempt}'}",
               "--window-size=900,700", f"--virtual-time-budget={budget_ms}",
               f"--screenshot={png}", html.as_uri()]
        proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                                start_new_session=True)
        try:
            proc.wait(timeout=60)
        except subprocess.TimeoutExpired:
            time.sleep(1.0)  # a screenshot being written as the try ran out
        finally:
            with contextlib.suppress(ProcessLookupError):
                os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
        if png.is_file() and png.stat().st_size > 0:
            return
    raise AssertionError(f"Chromium wrote no screenshot of {html} in {tries} tries of 60 s")


@pytest.mark.skipif(CHROMIUM is None, reason="no Chromium on this machine: .ci/run installs "
                                             "Debian's chromium where apt-get can")
def test_exported_html_draws_the_arm_in_headless_chromium(replay, tmp_path):
    html = replay.write_html(tmp_path / "replay.html")
    png = tmp_path / "shot.png"
    _screenshot(html, png, 8000)  # long after the 2.6 s animation has run
    from PIL import Image

    img = np.asarray(Image.open(png).convert("RGB")).astype(int)
    r, g, b = img[..., 0], img[..., 1], img[..., 2]
    # link 2 is orange (0.95, 0.55, 0.15); the background is a blue gradient
    orange = (r > 170) & (g > 70) & (g < 190) & (b < 110)
    h, w = orange.shape
    ys, xs = np.nonzero(orange)
    assert orange.sum() > 150, orange.sum()
    # ... where the arm is: above and right of the base at the screen's centre (top view)
    assert np.median(xs) > 0.45 * w and np.median(ys) < 0.55 * h
    # and at the goal: link 2 points at 0.524 + 1.571 rad, up and to the left on screen
    slope = np.polyfit(xs, ys, 1)[0]
    assert slope > 0.5  # image y grows downwards: a line up-left has a positive slope


def test_ur5_replays_with_its_meshes(tmp_path):
    arm = nonholo.load("ur5", passive="elbow_joint", gravity=False)
    geom = visual_geometry(arm)
    meshes = [Path(g.meshPath) for g in geom.geometryObjects]
    assert meshes and all(p.suffix.lower() in (".dae", ".stl") and p.is_file() for p in meshes)
    assert any("example-robot-data" in str(p) for p in meshes)
    p = nonholo.plan(arm, np.zeros(6), [0.4, -0.3, 1.0, 0.2, -0.2, 0.1], verify=False,
                     scene=None)  # zeros: on the table
    replay = show(p, rate=10.0)
    html = replay.write_html(tmp_path / "ur5.html")
    assert html.stat().st_size > 5_000_000  # the meshes are inside: it opens offline
    assert len(replay.times) == len(keyframe_times(p.durations.total, 10.0, 1.0))


def test_play_and_demo_write_html(tmp_path, capsys, monkeypatch):
    out = tmp_path / "play.html"
    assert main(["play", "--robot", "planar_2r", "--start", "0", "0", "--goal", "0.524",
                 "1.571", "--simulate", "feedback", "--passive-error", "0.05", "--html",
                 str(out)]) == 0
    assert out.stat().st_size > 100_000 and "wrote" in capsys.readouterr().out
    monkeypatch.chdir(tmp_path)
    assert main(["demo"]) == 0
    said = capsys.readouterr().out
    assert "nonholo-demo.html" in said and (tmp_path / "nonholo-demo.html").is_file()
    assert main(["play", "--robot", "planar_2r", "--start", "0", "0", "--goal", "0.5", "1.5",
                 "--html", str(tmp_path / "no" / "x.html")]) == 2


def test_play_serves_until_ctrl_c(tmp_path):
    """Headless: `nonholo play` prints the URL, serves the scene, and stops on Ctrl-C, taking
    its meshcat server with it."""
    import signal
    import sys
    import time
    import urllib.request

    exe = shutil.which("nonholo", path=str(Path(sys.executable).parent)) or "nonholo"
    out, err = tmp_path / "out.txt", tmp_path / "err.txt"
    with open(out, "w") as fo, open(err, "w") as fe:  # files, not pipes: nothing can block
        proc = subprocess.Popen(
            [exe, "play", "--robot", "planar_2r", "--start", "0", "0", "--goal", "0.524",
             "1.571"], stdout=fo, stderr=fe, cwd=tmp_path, start_new_session=True)
        try:
            deadline = time.time() + 120
            url = None
            while time.time() < deadline and url is None and proc.poll() is None:
                for line in out.read_text().splitlines():
                    if "serving the replay at" in line:
                        url = line.split(" at ", 1)[1].split()[0]
                time.sleep(0.2)
            assert url and url.startswith("http://127.0.0.1:"), out.read_text() + err.read_text()
            with urllib.request.urlopen(url, timeout=10) as page:
                assert page.status == 200 and b"<html" in page.read().lower()
            proc.send_signal(signal.SIGINT)
            assert proc.wait(timeout=60) == 130
            assert "Traceback" not in err.read_text()
        finally:
            if proc.poll() is None:
                os.killpg(proc.pid, signal.SIGKILL)
    # the meshcat server went with it: nothing of this session is left
    if shutil.which("pgrep"):
        time.sleep(0.5)
        left = subprocess.run(["pgrep", "-s", str(proc.pid)], capture_output=True, text=True)
        assert left.stdout.strip() == ""
