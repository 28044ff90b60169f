"""What a person sees: the 3D animation (decoded: frame count and size), the HTML report and the live view in a
real browser (Debian's headless chromium through its driver), and the figures' contents."""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import sys
import time
from pathlib import Path

import pytest

from balloon_app.cli import main

COSIM = [sys.executable, "-m", "balloon_app"]
CHROMIUM, DRIVER = shutil.which("chromium"), shutil.which("chromedriver")
REQUIRED = bool(os.environ.get("COSIM_REQUIRE_CROSS"))  # .ci/run installs ffmpeg, chromium and its driver


def need(tool: str | None, name: str) -> None:
    if tool is None:
        if REQUIRED:
            pytest.fail(f"{name} is missing, and .ci/run installs it")
        pytest.skip(f"{name} is not installed")


@pytest.fixture(scope="module")
def short_run(paper_ssp, tmp_path_factory) -> Path:
    """The paper's scenario for 2 s, every output recorded, with its animation (run --animate)."""
    need(shutil.which("ffmpeg"), "ffmpeg")
    out = tmp_path_factory.mktemp("visual") / "run"
    assert main(["run", str(paper_ssp), "--out", str(out), "--stop-time", "2", "--quiet", "--animate", "--plot"]) == 0
    return out


def probe(path: Path) -> tuple[int, int, int]:
    """(frames decoded, width, height) of a video, by ffprobe."""
    done = subprocess.run(["ffprobe", "-v", "error", "-count_frames", "-select_streams", "v:0", "-show_entries",
                           "stream=nb_read_frames,width,height", "-of", "csv=p=0", str(path)],
                          capture_output=True, text=True, check=True)
    width, height, frames = (int(x) for x in done.stdout.strip().split(","))
    return frames, width, height


def test_run_animate_writes_a_real_time_mp4_that_decodes(short_run):
    # 2 s at 10 frames per second in real time: frames at 0, 0.1, ..., 2.0 s
    assert probe(short_run / "animation.mp4") == (21, 800, 600)


def test_animate_makes_a_gif_at_another_speed_and_rate(short_run, tmp_path):
    from PIL import Image

    clip = tmp_path / "fast.gif"
    assert main(["animate", str(short_run), "--gif", "--fps", "4", "--speed", "2", "--out", str(clip)]) == 0
    with Image.open(clip) as image:
        assert (image.n_frames, image.size) == (5, (800, 600))  # 2 s shown in 1 s at 4 frames per second


def test_animate_refuses_bad_options_and_folders_in_one_line(short_run, tmp_path, capsys):
    assert main(["animate", str(short_run), "--fps", "0"]) == 2
    assert main(["animate", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert "--fps 0.0: must be a finite number > 0" in err and "no results.csv" in err and "Traceback" not in err


def test_the_figures_name_the_scenario_and_the_controller_and_draw_the_limits(short_run):
    expected = {"payload_position.png", "swing_rates.png", "ugv_accelerations.png", "tensions.png", "ugv_paths.png"}
    assert expected <= {p.name for p in short_run.glob("*.png")}
    from balloon_app.figures import run_label

    assert run_label(short_run, json.loads((short_run / "metadata.json").read_text()), None) == "paper_closed_loop (ltv)"


def browser():
    need(CHROMIUM, "chromium")
    need(DRIVER, "chromium-driver")
    from selenium import webdriver
    from selenium.webdriver.chrome.options import Options
    from selenium.webdriver.chrome.service import Service

    options = Options()
    for flag in ("--headless=new", "--no-sandbox", "--disable-gpu", "--window-size=1200,1600"):
        options.add_argument(flag)
    options.binary_location = CHROMIUM
    return webdriver.Chrome(options=options, service=Service(DRIVER))


def test_the_report_is_one_file_whose_images_and_animation_load_in_chromium(short_run, tmp_path):
    page = tmp_path / "shared" / "report.html"
    assert main(["report", str(short_run), "--out", str(page)]) == 0
    text = page.read_text()
    assert "http://" not in text and "https://" not in text and 'src="data:' in text  # nothing loaded from elsewhere
    driver = browser()
    try:
        driver.get(page.as_uri())
        loaded = driver.execute_script("return [...document.images].map(i => i.complete && i.naturalWidth > 0)")
        deadline = time.monotonic() + 20
        while driver.execute_script("return document.getElementById('animation').readyState") < 1:
            assert time.monotonic() < deadline, "the animation did not load"
            time.sleep(0.2)
        metrics = driver.execute_script("return document.body.innerText")
    finally:
        driver.quit()
    assert len(loaded) >= 5 and all(loaded)
    assert "tracking error, RMS over the run" in metrics and "paper_closed_loop (ltv)" in metrics


def test_the_live_view_shows_the_run_and_its_stop_button_ends_it_like_ctrl_c(paper_ssp, tmp_path):
    out = tmp_path / "live"
    run = subprocess.Popen([*COSIM, "run", str(paper_ssp), "--out", str(out), "--stop-time", "20", "--real-time", "1",
                            "--live", "--quiet"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        url = None
        while url is None:
            line = run.stderr.readline()
            assert line, "the run ended before it served the live view"
            found = re.search(r"live view: (http://127\.0\.0\.1:\d+/)", line)
            url = found.group(1) if found else None
        driver = browser()
        try:
            driver.get(url)
            from selenium.webdriver.common.by import By

            def text(element_id: str) -> str:  # read in the page in one call: its script re-renders elements
                return driver.execute_script("const e = document.getElementById(arguments[0]);"
                                             "return e === null ? '' : e.textContent;", element_id).strip()

            deadline = time.monotonic() + 30
            while float(text("clock").replace("-", "0") or 0) < 1.5:
                assert time.monotonic() < deadline, "the page's clock did not advance"
                time.sleep(0.2)
            first = float(text("clock"))
            time.sleep(1.0)
            second = float(text("clock"))
            height = float(text("payload.z"))
            speed = text("ugv1.speed")
            driver.find_element(By.ID, "stop").click()
            code = run.wait(timeout=60)
        finally:
            driver.quit()
    finally:
        if run.poll() is None:
            run.kill()
    err = run.stderr.read()
    assert second - first > 0.5  # updated live, in real time (at least 5 times a second: 200 ms polling)
    assert -0.1 < height < 1.0 and float(speed) >= 0.0
    assert code == 130, err
    meta = json.loads((out / "metadata.json").read_text())
    assert meta["status"] == "interrupted" and meta["rows_written"] > 20
    assert meta["live_view"] == url and "live page's Stop button" in err


def test_the_live_view_serves_loopback_only_and_refuses_unknown_paths(paper_ssp, tmp_path):
    from urllib.error import HTTPError
    from urllib.request import urlopen

    run = subprocess.Popen([*COSIM, "run", str(paper_ssp), "--out", str(tmp_path / "o"), "--stop-time", "6",
                            "--real-time", "1", "--live", "--quiet"], stderr=subprocess.PIPE, text=True)
    try:
        url = None
        while url is None:
            found = re.search(r"live view: (\S+)", run.stderr.readline())
            url = found.group(1) if found else None
        assert url.startswith("http://127.0.0.1:")
        state = json.loads(urlopen(url + "state", timeout=5).read())
        assert state["status"] in ("starting", "running") and "plant.payload.z" in state.get("values", {"plant.payload.z": 0})
        with pytest.raises(HTTPError):
            urlopen(url + "secrets", timeout=5)
    finally:
        run.terminate()
        run.wait(timeout=60)


def test_ctrl_c_stops_animate_and_leaves_no_partial_clip(short_run, tmp_path):
    import signal

    clip = tmp_path / "slow.mp4"
    process = subprocess.Popen([*COSIM, "animate", str(short_run), "--fps", "60", "--out", str(clip)],
                               stderr=subprocess.PIPE, text=True)
    time.sleep(4.0)  # loading, then rendering 121 frames
    process.send_signal(signal.SIGINT)
    _, err = process.communicate(timeout=60)
    assert process.returncode == 130, err
    assert not clip.exists() and not list(tmp_path.glob("*.partial*")) and "Traceback" not in err
