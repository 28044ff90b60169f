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

from .support import wait_for_handlers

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


LIVE_URL = re.compile(r"live view: (http://127\.0\.0\.1:\d+/)\?token=([\w-]+)")


def live_run(paper_ssp, out: Path, stop: float) -> tuple[subprocess.Popen, str, str]:
    """A paced run with its live view: (process, address, token) once it serves."""
    run = subprocess.Popen([*COSIM, "run", str(paper_ssp), "--out", str(out), "--stop-time", str(stop),
                            "--real-time", "1", "--live", "--quiet"], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                           text=True)
    while True:
        line = run.stderr.readline()
        assert line, "the run ended before it served the live view"
        found = LIVE_URL.search(line)
        if found:
            return run, found.group(1), found.group(2)


FOREIGN_PAGE = """<!DOCTYPE html><html><body><iframe name="sink"></iframe>
<form id="form" method="POST" action="TARGETstop" enctype="text/plain" target="sink"><input name="a" value="b"></form>
<script>
fetch('TARGETstop', {method: 'POST', mode: 'no-cors', headers: {'Content-Type': 'text/plain'}, body: 'stop'})
  .finally(() => { document.getElementById('form').submit(); document.title = 'sent'; });
fetch('TARGETstop', {method: 'POST', headers: {'X-Live-Token': 'guess'}}).catch(() => {});
</script></body></html>"""


def serve_foreign_page(target: str):
    """Another origin (a server on another port) whose page tries to stop the run: (server, its URL)."""
    import threading
    from http.server import BaseHTTPRequestHandler, HTTPServer

    body = FOREIGN_PAGE.replace("TARGET", target).encode()

    class Page(BaseHTTPRequestHandler):
        def do_GET(self):  # noqa: N802
            self.send_response(200)
            self.send_header("Content-Type", "text/html")
            self.end_headers()
            self.wfile.write(body)

        def log_message(self, *args):
            pass

    server = HTTPServer(("127.0.0.1", 0), Page)
    threading.Thread(target=server.serve_forever, daemon=True).start()
    return server, f"http://127.0.0.1:{server.server_address[1]}/"


def test_a_foreign_page_cannot_stop_the_run_but_the_live_pages_stop_button_ends_it_like_ctrl_c(paper_ssp, tmp_path):
    out = tmp_path / "live"
    run, address, token = live_run(paper_ssp, out, 25)
    foreign, foreign_url = serve_foreign_page(address)
    try:
        driver = browser()
        try:
            driver.get(foreign_url)  # its POSTs reach the server (counted as refused below)
            deadline = time.monotonic() + 20
            while driver.title != "sent":
                assert time.monotonic() < deadline, "the foreign page did not send its requests"
                time.sleep(0.1)
            time.sleep(1.0)
            assert run.poll() is None, "a foreign page stopped the run"
            driver.get(f"{address}?token={token}")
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
            assert text("status") == "running"
            driver.find_element(By.ID, "stop").click()
            code = run.wait(timeout=60)
        finally:
            driver.quit()
    finally:
        foreign.shutdown()
        if run.poll() is None:
            run.kill()
    err = run.stderr.read()
    assert second - first > 0.5  # updated live, in real time (at least 5 times a second: 200 ms polling)
    assert -0.1 < height < 1.0 and float(speed) >= 0.0
    assert code == 130, err
    meta = json.loads((out / "metadata.json").read_text())
    assert meta["status"] == "interrupted" and meta["rows_written"] > 20
    assert meta["live_view"] == address and token not in json.dumps(meta) and "live page's Stop button" in err
    assert meta["live_view_refused"] >= 2  # the foreign page's no-cors POST and its form (the guess: preflighted)


def request(url: str, method: str = "GET", headers: dict | None = None, host: str | None = None) -> int:
    """The HTTP status of one request (``host``: a forged Host header, as a DNS-rebinding page sends)."""
    import http.client
    from urllib.parse import urlsplit

    parts = urlsplit(url)
    connection = http.client.HTTPConnection(parts.hostname, parts.port, timeout=5)
    path = parts.path + (f"?{parts.query}" if parts.query else "")
    connection.putrequest(method, path, skip_host=host is not None)
    if host is not None:
        connection.putheader("Host", host)
    for key, value in (headers or {}).items():
        connection.putheader(key, value)
    connection.putheader("Content-Length", "4" if method == "POST" else "0")
    connection.endheaders(b"stop" if method == "POST" else None)
    status = connection.getresponse().status
    connection.close()
    return status


def test_the_live_view_refuses_foreign_hosts_origins_and_requests_without_the_token(paper_ssp, tmp_path):
    run, address, token = live_run(paper_ssp, tmp_path / "o", 8)
    port = address.rsplit(":", 1)[1].rstrip("/")
    good = {"X-Live-Token": token}
    try:
        assert address.startswith("http://127.0.0.1:")
        assert request(f"{address}?token={token}") == 200
        assert request(address) == 403  # the page without its token
        assert request(f"{address}?token=guess") == 403
        assert request(address + "state") == 403
        assert request(address + "state", headers=good) == 200
        assert request(address + "state", headers=good, host=f"localhost:{port}") == 200
        assert request(address + "state", headers=good, host=f"rebound.example:{port}") == 403  # DNS rebinding
        assert request(address + "state", headers=good, host="127.0.0.1:1") == 403
        assert request(address + "stop", "POST", {"Content-Type": "text/plain"}) == 403
        assert request(address + "stop", "POST", {**good, "Origin": "http://evil.example"}) == 403
        assert request(address + "stop", "POST", {**good, "Origin": f"http://evil.example:{port}"}) == 403
        assert request(address + "secrets", headers=good) == 404
        assert run.poll() is None  # nothing above stopped it
        code = run.wait(timeout=120)
    finally:
        if run.poll() is None:
            run.kill()
    assert code == 0, run.stderr.read()
    meta = json.loads((tmp_path / "o" / "metadata.json").read_text())
    assert meta["status"] == "completed" and meta["live_view_refused"] == 8


def interrupted_at(command: list[str], moment: str, env: dict | None = None) -> tuple[int, str]:
    """Run ``command`` (a clip or report that prints frame progress) and send SIGINT at ``moment``: 'loading'
    (0.3 s after its handlers are installed, before any frame), 'first' (after the first frame) or 'middle'
    (after half of them)."""
    import signal

    process = subprocess.Popen(command, stderr=subprocess.PIPE, text=True, env=env,
                               preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    lines = []
    if moment == "loading":
        wait_for_handlers(process, signal.SIGINT)
        time.sleep(0.3)
    else:
        while True:
            line = process.stderr.readline()
            assert line, f"ended before the moment {moment!r}: {''.join(lines)}"
            lines.append(line)
            found = re.search(r"frame (\d+) of (\d+)", line)
            if found and (moment == "first" or int(found.group(1)) * 2 >= int(found.group(2))):
                break
    process.send_signal(signal.SIGINT)
    _, err = process.communicate(timeout=120)
    return process.returncode, "".join(lines) + err


@pytest.mark.parametrize("moment", ["loading", "first", "middle"])
@pytest.mark.parametrize("kind", ["mp4", "gif"])
def test_ctrl_c_stops_animate_at_any_frame_with_130_and_no_partial_clip(short_run, tmp_path, moment, kind):
    clip = tmp_path / f"slow.{kind}"
    code, err = interrupted_at([*COSIM, "animate", str(short_run), "--fps", "60", "--out", str(clip),
                                *(["--gif"] if kind == "gif" else [])], moment)
    assert code == 130, err
    assert not clip.exists() and not list(tmp_path.glob("*.partial*")) and "Traceback" not in err


@pytest.mark.parametrize("moment", ["loading", "first", "middle"])
def test_report_without_ffmpeg_says_it_makes_a_gif_shows_progress_and_stops_at_ctrl_c(short_run, tmp_path, moment):
    results = tmp_path / "results"
    shutil.copytree(short_run, results, ignore=shutil.ignore_patterns("animation.*"))
    no_ffmpeg = {**os.environ, "PATH": str(Path(sys.executable).parent)}
    code, err = interrupted_at([*COSIM, "report", str(results), "--out", str(tmp_path / "page.html")], moment,
                               no_ffmpeg)
    assert code == 130, err
    assert not (tmp_path / "page.html").exists() and not list(results.glob("*.partial*")) and "Traceback" not in err
    if moment != "loading":
        assert "ffmpeg is not installed: making the animation as a GIF" in err and "frame 1 of " in err
