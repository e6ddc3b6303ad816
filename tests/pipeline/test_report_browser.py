"""The smoke run's ``index.html`` in a real browser: headless Chromium (Debian's package).

Chromium is driven through the DevTools protocol over ``--remote-debugging-pipe``
(JSON messages ending in NUL on file descriptors 3 and 4), so no port is opened and
no browser is downloaded. The test checks that every image loads, every link
resolves to a file (or to an element of the page), that the table of contents leads to every
section and figure, and that Table 1 is visible and
shows table1.csv's cells; the page's screenshot is kept in pytest's temporary folder.
"""

from __future__ import annotations

import base64
import csv
import json
import os
import select
import signal
import subprocess
import time
from pathlib import Path
from urllib.parse import unquote, urlparse

import pytest

#: Debian's package (``apt-get install chromium``); ``.ci/run`` installs it.
CHROMIUM = "/usr/bin/chromium"
#: Flags for a closed network and a fresh profile: nothing may reach out or wait for a service.
CHROMIUM_FLAGS = ("--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
                  "--disable-background-networking", "--disable-component-update", "--disable-sync",
                  "--remote-debugging-pipe")
#: Seconds to wait for one DevTools answer or event (start-up of Chromium on a loaded machine included).
REPLY_TIMEOUT_S = 90.0
#: Size of the emulated window.
VIEWPORT = {"width": 1280, "height": 900, "deviceScaleFactor": 1, "mobile": False}
PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"

#: What the page shows, gathered in the page: images, links, the table under the "Table 1" heading, the
#: table of contents' links with the tag of the element each leads to, and the ids of the sections.
PAGE_FACTS_JS = r"""
(() => {
  const images = [...document.images].map(i => ({src: i.getAttribute("src"), url: i.src,
    complete: i.complete, width: i.naturalWidth, height: i.naturalHeight}));
  const links = [...document.querySelectorAll("a[href]")].map(a => ({href: a.getAttribute("href"),
    url: a.href, fragment: a.hash ? a.hash.slice(1) : "",
    fragmentFound: a.hash ? document.getElementById(decodeURIComponent(a.hash.slice(1))) !== null : null}));
  const heading = [...document.querySelectorAll("h2")].find(h => h.textContent.startsWith("Table 1"));
  const table = heading ? heading.nextElementSibling : null;
  let facts = null;
  if (table && table.tagName === "TABLE") {
    table.scrollIntoView();
    const r = table.getBoundingClientRect();
    const style = getComputedStyle(table);
    const hit = document.elementFromPoint(r.left + r.width / 2, r.top + Math.min(r.height / 2, 10));
    facts = {width: r.width, height: r.height, display: style.display, visibility: style.visibility,
      opacity: style.opacity, onTop: hit !== null && table.contains(hit),
      rows: [...table.rows].map(row => [...row.cells].map(c => c.innerText.trim()))};
    window.scrollTo(0, 0);
  }
  const toc = [...document.querySelectorAll("nav#contents a[href]")].map(a => ({href: a.getAttribute("href"),
    target: a.hash && document.getElementById(decodeURIComponent(a.hash.slice(1))) ?
      document.getElementById(decodeURIComponent(a.hash.slice(1))).tagName : null}));
  const sections = [...document.querySelectorAll("h2[id]")].map(h => h.id);
  return {title: document.title, images, links, table: facts, toc, sections,
    pageHeight: document.documentElement.scrollHeight};
})()
"""


class DevTools:
    """A DevTools-protocol connection to a Chromium started with ``--remote-debugging-pipe``."""

    def __init__(self, proc: subprocess.Popen, write_fd: int, read_fd: int):
        self.proc, self.write_fd, self.read_fd = proc, write_fd, read_fd
        self.next_id = 0
        self.buffer = b""
        self.events: list[dict] = []

    def _read_message(self, deadline: float) -> dict:
        while b"\0" not in self.buffer:
            left = deadline - time.monotonic()
            if left <= 0:
                raise TimeoutError("no answer from Chromium in time")
            ready, _, _ = select.select([self.read_fd], [], [], left)
            if ready:
                chunk = os.read(self.read_fd, 1 << 20)
                if not chunk:
                    raise ConnectionError(f"Chromium closed the DevTools pipe (exit {self.proc.poll()})")
                self.buffer += chunk
        raw, self.buffer = self.buffer.split(b"\0", 1)
        return json.loads(raw)

    def call(self, method: str, params: dict | None = None, session: str | None = None) -> dict:
        """Send one command and return its result; protocol errors raise."""
        self.next_id += 1
        message = {"id": self.next_id, "method": method, "params": params or {}}
        if session:
            message["sessionId"] = session
        os.write(self.write_fd, json.dumps(message).encode() + b"\0")
        deadline = time.monotonic() + REPLY_TIMEOUT_S
        while True:
            reply = self._read_message(deadline)
            if reply.get("id") == self.next_id:
                if "error" in reply:
                    raise RuntimeError(f"{method}: {reply['error']}")
                return reply["result"]
            self.events.append(reply)

    def wait_for(self, method: str, session: str) -> dict:
        """The first event ``method`` of ``session`` (already received or still to come)."""
        deadline = time.monotonic() + REPLY_TIMEOUT_S
        while True:
            for k, event in enumerate(self.events):
                if event.get("method") == method and event.get("sessionId") == session:
                    return self.events.pop(k)
            self.events.append(self._read_message(deadline))


def chromium_or_skip() -> str:
    """The browser's path; a skip saying why where it is missing (a failure in CI, which installs it)."""
    if os.access(CHROMIUM, os.X_OK):
        return CHROMIUM
    reason = f"{CHROMIUM} not found: install Debian's package (apt-get install chromium); .ci/run does"
    if os.environ.get("CI"):
        pytest.fail(f"CI must run the browser test: {reason}")
    pytest.skip(reason)


def start_chromium(browser: str, profile: Path, log: Path) -> DevTools:
    """Chromium with its DevTools pipe on descriptors 3 (commands in) and 4 (answers out)."""
    commands_r, commands_w = os.pipe()
    answers_r, answers_w = os.pipe()
    with open(log, "wb") as err:
        # sh moves the pipes from stdin/stdout to 3 and 4; no preexec_fn in a process with threads
        proc = subprocess.Popen(
            ["sh", "-c", 'exec "$@" 3<&0 4>&1 </dev/null >/dev/null', "sh", browser, *CHROMIUM_FLAGS,
             f"--user-data-dir={profile}", "about:blank"],
            stdin=commands_r, stdout=answers_w, stderr=err, start_new_session=True)
    os.close(commands_r)
    os.close(answers_w)
    return DevTools(proc, commands_w, answers_r)


def stop_chromium(tools: DevTools) -> None:
    """Close the browser politely, then kill its process group (the one this test started) if needed."""
    try:
        tools.call("Browser.close")
    except (OSError, RuntimeError, TimeoutError, ConnectionError):
        pass
    try:
        tools.proc.wait(timeout=15)
    except subprocess.TimeoutExpired:
        pass
    try:
        os.killpg(tools.proc.pid, signal.SIGKILL)  # its own session: renderer and GPU processes too
    except ProcessLookupError:
        pass
    tools.proc.wait(timeout=10)
    os.close(tools.write_fd)
    os.close(tools.read_fd)


def render(index: Path, root: Path) -> tuple[dict, bytes]:
    """Load ``index`` in a fresh headless Chromium; the page's facts and a full-page PNG screenshot."""
    browser = chromium_or_skip()
    tools = start_chromium(browser, root / "profile", root / "chromium.log")
    try:
        target = tools.call("Target.createTarget", {"url": "about:blank"})["targetId"]
        session = tools.call("Target.attachToTarget", {"targetId": target, "flatten": True})["sessionId"]
        tools.call("Page.enable", session=session)
        tools.call("Emulation.setDeviceMetricsOverride", VIEWPORT, session)
        nav = tools.call("Page.navigate", {"url": index.as_uri()}, session)
        assert "errorText" not in nav, nav
        tools.wait_for("Page.loadEventFired", session)
        facts = tools.call("Runtime.evaluate", {"expression": PAGE_FACTS_JS, "returnByValue": True},
                           session)["result"]["value"]
        shot = tools.call("Page.captureScreenshot", {"format": "png", "captureBeyondViewport": True}, session)
        return facts, base64.b64decode(shot["data"])
    except (TimeoutError, ConnectionError) as exc:
        log = (root / "chromium.log").read_text(errors="replace")[-3000:]
        raise AssertionError(f"{exc}\n--- chromium log\n{log}") from None
    finally:
        stop_chromium(tools)


def _file_of(url: str) -> Path | None:
    parsed = urlparse(url)
    return Path(unquote(parsed.path)) if parsed.scheme == "file" else None


def test_report_page_in_chromium(smoke_run, tmp_path, record_property):
    t0 = time.perf_counter()
    index = (smoke_run / "index.html").resolve()
    facts, png = render(index, tmp_path)

    assert facts["title"] == "rotorpipe: smoke"
    n_figures = len(list((smoke_run / "figures").glob("fig*.png")))
    assert len(facts["images"]) == n_figures > 0
    for img in facts["images"]:
        assert img["complete"] and img["width"] > 0 and img["height"] > 0, f"image did not load: {img}"
        assert _file_of(img["url"]) == (smoke_run / img["src"]).resolve()
    assert facts["links"], "the page links its files"
    for link in facts["links"]:
        target = _file_of(link["url"])
        assert target is not None, f"link leaves the offline report: {link}"
        assert target.is_file(), f"link to a missing file: {link}"
        if link["fragment"]:
            assert target != index or link["fragmentFound"], f"link to a missing element: {link}"

    toc = {link["href"]: link["target"] for link in facts["toc"]}
    assert facts["sections"] and all(toc.get(f"#{sid}") == "H2" for sid in facts["sections"]), (facts["toc"],
                                                                                             facts["sections"])
    for png_file in (smoke_run / "figures").glob("fig*.png"):
        assert toc.get(f"#{png_file.stem}") == "FIGURE", f"contents lack {png_file.stem}: {facts['toc']}"
    assert all(href.startswith("#") and target for href, target in toc.items()), facts["toc"]
    assert {"table1", "model", "figures"} <= set(facts["sections"])

    table = facts["table"]
    assert table is not None, "no table right under the 'Table 1' heading"
    assert table["width"] > 0 and table["height"] > 0 and table["onTop"], table
    assert table["display"] != "none" and table["visibility"] == "visible" and float(table["opacity"]) > 0
    with open(smoke_run / "table1.csv", newline="", encoding="utf-8") as f:
        assert table["rows"][1:] == list(csv.reader(f))[1:]

    assert png.startswith(PNG_SIGNATURE)
    width, height = int.from_bytes(png[16:20], "big"), int.from_bytes(png[20:24], "big")
    assert VIEWPORT["width"] - 20 <= width <= VIEWPORT["width"]  # the window less a scroll bar
    assert height == facts["pageHeight"] > VIEWPORT["height"]  # the whole page, not one screen
    shot = tmp_path / "report-screenshot.png"
    shot.write_bytes(png)
    record_property("screenshot", str(shot))
    print(f"screenshot of {index}: {shot} ({time.perf_counter() - t0:.1f} s in Chromium)")
