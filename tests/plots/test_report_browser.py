"""report.html in a real browser (Debian's chromium, headless, from file://: no server):
it loads without a console message, its embedded plots decode, and a screenshot is taken.
Skipped, with the reason, where chromium is not installed (apt-get install -y chromium)."""
from __future__ import annotations

import re
import shutil
import subprocess

import numpy as np
import pytest

from flexfmu.plots import RunInfo, write_all

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
pytestmark = pytest.mark.skipif(CHROMIUM is None, reason="chromium is not installed (apt-get install -y chromium): "
                                                         "the report's browser test needs it")
# as the machine's notes advise for a closed network: no background connections, a fresh profile
FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
         "--disable-background-networking", "--disable-component-update", "--disable-sync",
         "--enable-logging=stderr", "--v=0"]
CONSOLE = re.compile(r":CONSOLE[:(]\d*\)?\]? (.*)")


def _chromium(tmp_path, url: str, *extra: str) -> subprocess.CompletedProcess:
    return subprocess.run([CHROMIUM, *FLAGS, f"--user-data-dir={tmp_path / 'profile'}", *extra, url],
                          capture_output=True, text=True, timeout=120)


def _console(r: subprocess.CompletedProcess) -> list[str]:
    return [m.group(1) for m in map(CONSOLE.search, r.stderr.splitlines()) if m]


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    d = tmp_path_factory.mktemp("report")
    t = np.linspace(0.0, 164.0, 329)
    names = ["sc.pitch", "sc.roll", "sc.yaw", "sc.B1.z1", "sc.B2.z1", "sc.B1.tip", "sc.B2.tip"]
    Y = np.column_stack([0.0096 * t, 0 * t, 0 * t] + [1e-5 * np.sin(2 * np.pi * 0.5 * t + k) for k in range(4)])
    summary = {"scenario": "B1", "verdict": "tumbled", "message": "tumbled at t = 164 s: |sc.pitch| > 1.5708",
               "stop_time": 300.0, "time_reached": 164.0, "warnings": ["a <warning> & its escaping"],
               "outputs": {"sc.pitch": {"min": 0.0, "max": 1.574, "final": 1.574}}}
    info = RunInfo("B1", "tumbled", summary["message"], 164.0, 5400.0)
    paths = write_all(t, names, Y, d, info, summary, source=("scenario (B1.toml)", 'name = "B1"\n<&>'))
    assert [p.name for p in paths] == ["libration.png", "tips.png", "modes.png", "report.html"]
    return paths[-1]


def test_the_console_check_sees_errors(tmp_path):
    """The detector itself: a page that logs an error and throws is caught (else a silent check)."""
    bad = tmp_path / "bad.html"
    bad.write_text('<!DOCTYPE html><html><body><script>console.error("boom"); nosuch();</script></body></html>')
    msgs = _console(_chromium(tmp_path, bad.as_uri(), "--dump-dom"))
    assert any("boom" in m for m in msgs) and any("nosuch is not defined" in m for m in msgs)


def test_report_loads_without_console_messages_and_is_screenshot(report, tmp_path):
    shot = tmp_path / "report.png"
    r = _chromium(tmp_path, report.as_uri(), f"--screenshot={shot}", "--window-size=1280,2400",
                  "--hide-scrollbars")
    assert _console(r) == [], r.stderr[-2000:]
    assert shot.read_bytes()[:4] == b"\x89PNG" and shot.stat().st_size > 20_000     # a page, not a blank
    shutil.copy(shot, report.with_name("report-screenshot.png"))       # kept beside the report for a look


def test_reports_images_decode_in_the_browser(report, tmp_path):
    """A copy of the report with a probe script: every embedded plot decoded (naturalWidth > 0)."""
    probe = tmp_path / "probe.html"
    probe.write_text(report.read_text().replace(
        "</body>", "<script>window.onload = () => { const ok = [...document.images].filter("
                   "i => i.complete && i.naturalWidth > 0).length; document.title = `decoded ${ok} of "
                   "${document.images.length}`; };</script></body>"))
    r = _chromium(tmp_path, probe.as_uri(), "--dump-dom")
    assert "<title>decoded 3 of 3</title>" in r.stdout
    assert _console(r) == []
    dom = r.stdout
    assert "a &lt;warning&gt; &amp; its escaping" in dom and "&lt;&amp;&gt;" in dom    # text escaped, not markup
