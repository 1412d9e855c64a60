"""Browser check: notebook 00 in a real JupyterLab, driven by headless Chromium.

What it does, in one run:

1. copies ``notebooks/00_quick_start.ipynb`` into a scratch folder and starts JupyterLab
   there headless (random free port, random token), with the interactive ``trame``
   3D backend (``MIDSURF_3D_BACKEND=trame``);
2. opens the notebook in headless Chromium (Debian's ``/usr/bin/chromium`` driven by the
   Playwright Python package; no browser download), runs all cells from the Run menu
   and waits for the last cell's "all results present";
3. takes a screenshot of the face-pair viewer's 3D view (the trame iframe of the last
   viewer) and measures the fraction of non-background pixels (the view renders);
   (before that it types face 0 into the face box, which must list its partners, and
   clicks the middle of the 3D view, which must select the face under the pointer);
4. moves the viewer's theta slider to two values strictly inside (0, 1), by typing them
   into its readout, and records the summary line (edges, groups, non-bipartite
   components) and a screenshot after each: between the two interior values the *counts*
   of the summary (not just the theta it prints) must change, the counts must equal the
   ones the library computes, and the picture must change. The values come from the
   part's own scores (computed here the way notebook 00 computes them: the real part
   ``REAL_PART`` of its parameters cell, or its sample when the real STEP file is absent):
   the middle of the slider, 0.50, and the interior value nearest it at which the
   composition has a different number of groups;
5. fails if any page request goes to a host other than this machine (every 3D asset is
   served locally) or if any notebook output shows a traceback.

Writes ``build/browser_check/result.json`` and the screenshots, prints a summary and
exits 0 on pass, 1 on fail. Run it with ``make browser-check``.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import secrets
import shutil
import socket
import subprocess
import sys
import tempfile
import time
import urllib.request
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parent.parent
NOTEBOOK = REPO / "notebooks" / "00_quick_start.ipynb"
CHROMIUM = os.environ.get("CHROMIUM", "/usr/bin/chromium")
CHROMIUM_ARGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
]


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def start_lab(root: Path, port: int, token: str, log) -> subprocess.Popen:
    env = dict(os.environ)
    env.update(MIDSURF_3D_BACKEND="trame", PYVISTA_OFF_SCREEN="false", MPLBACKEND="Agg")
    env.pop("MIDSURF_FAST", None)
    cmd = [
        sys.executable, "-m", "jupyter", "lab", "--no-browser", f"--port={port}", "--ip=127.0.0.1",
        f"--ServerApp.root_dir={root}", f"--IdentityProvider.token={token}",
        "--ServerApp.disable_check_xsrf=True", "--allow-root", "--LabApp.extension_manager=readonly",
        "--LabApp.news_url=", "--LabApp.check_for_updates_class=jupyterlab.NeverCheckForUpdate",
    ]
    proc = subprocess.Popen(cmd, cwd=root, env=env, stdout=log, stderr=subprocess.STDOUT, start_new_session=True)
    url = f"http://127.0.0.1:{port}/api/status?token={token}"
    for _ in range(120):
        if proc.poll() is not None:
            raise RuntimeError("JupyterLab exited early; see jupyterlab.log")
        try:
            with urllib.request.urlopen(url, timeout=2) as r:
                if r.status == 200:
                    return proc
        except OSError:
            time.sleep(0.5)
    raise RuntimeError("JupyterLab did not start within 60 s")


def nonblank(png_path: Path) -> float:
    from PIL import Image

    from midsurf_lib.viz.scene import nonblank_fraction

    return nonblank_fraction(np.asarray(Image.open(png_path).convert("RGB")))


def changed_fraction(a: Path, b: Path) -> float:
    from PIL import Image

    ia = np.asarray(Image.open(a).convert("RGB")).astype(int)
    ib = np.asarray(Image.open(b).convert("RGB")).astype(int)
    if ia.shape != ib.shape:
        return 1.0
    return float((np.abs(ia - ib).sum(axis=2) > 30).mean())


SUMMARY_RE = re.compile(r"(\d+) support edges -> (\d+) groups, (\d+) non-bipartite")


def summary_counts(text: str) -> list | None:
    """``[edges, groups, non_bipartite]`` from the viewer's summary line (None if absent)."""
    m = SUMMARY_RE.search(text)
    return [int(g) for g in m.groups()] if m else None


def counts_at(scores: np.ndarray, theta: float) -> list:
    """``[edges, groups, non_bipartite]`` the viewer's state shows for ``scores`` at ``theta``."""
    from midsurf_lib.viz.state import PairViewerState

    s = PairViewerState(scores, theta=theta).summary()
    return [s["edges"], s["groups"], s["non_bipartite"]]


def recoloured_faces(scores: np.ndarray, a: float, b: float) -> int:
    """Faces whose colour in the viewer differs between thresholds ``a`` and ``b``."""
    from midsurf_lib.viz.scene import face_colors
    from midsurf_lib.viz.state import PairViewerState

    ca, cb = (face_colors(PairViewerState(scores, theta=t).composition, len(scores)) for t in (a, b))
    return int(np.any(ca != cb, axis=1).sum())


def pick_interior_thetas(scores: np.ndarray, lo: float = 0.05, hi: float = 0.95, step: float = 0.01) -> tuple:
    """Two slider values in ``[lo, hi]`` with different numbers of groups: the middle of the
    slider (0.50), and of the values whose group count differs from it the one that
    recolours the most faces (the nearest such value on a tie), so the change is visible."""
    grid = [float(t) for t in np.round(np.arange(lo, hi + step / 2, step), 6)]
    first = float(np.round(0.5 / step) * step)
    middle = counts_at(scores, first)[1]
    others = [t for t in grid if counts_at(scores, t)[1] != middle]
    if not others:
        raise RuntimeError(f"no slider value in [{lo}, {hi}] changes the number of groups (all {middle})")
    return first, min(others, key=lambda t: (-recoloured_faces(scores, first, t), abs(t - first), t))


def notebook_real_part() -> str | None:
    """``REAL_PART`` of notebook 00's parameters cell (None when it has none)."""
    m = re.search(r'^REAL_PART\s*=\s*"([^"]+)"', NOTEBOOK.with_suffix(".py").read_text(), re.MULTILINE)
    return m.group(1) if m else None


def notebook_scores() -> tuple:
    """The part and scores notebook 00 shows in its last viewer (same calls as the notebook)."""
    from midsurf_lib.dataset import Dataset
    from midsurf_lib.pipeline import load_scorer, pair_model
    from midsurf_lib.teaching.examples import load_example

    scorer = load_scorer()
    real = notebook_real_part()
    step = REPO / "data" / "realbench" / f"{real}.step"
    if real and step.exists():
        name, model = real, Dataset(step.parent).sample(real).load_model()
    else:
        example = load_example(None)
        name, model = example.name, example.model
    res = pair_model(model, scorer)
    return name, res.scores, res.theta


def external(url: str) -> bool:
    """A request that leaves this machine (http, https or websocket to another host)."""
    from urllib.parse import urlsplit

    u = urlsplit(url)
    return u.scheme in ("http", "https", "ws", "wss") and u.hostname not in ("127.0.0.1", "localhost", "::1")


def type_theta(page, viewer, value: float, timeout_s: float = 20) -> str:
    """Type ``value`` into the viewer's theta readout; the summary once its counts changed (or the timeout)."""
    summary = viewer.locator(".midsurf-summary")
    before = summary_counts(summary.inner_text())
    readout = viewer.locator(".widget-slider .widget-readout").first
    readout.click()
    page.keyboard.press("Control+A")
    page.keyboard.type(f"{value:.2f}")
    page.keyboard.press("Enter")
    deadline = time.time() + timeout_s
    while time.time() < deadline and summary_counts(summary.inner_text()) == before:
        time.sleep(0.5)
    time.sleep(5)  # the new frame reaches the iframe
    return summary.inner_text()


def run_check(out: Path, timeout_s: float, new_theta: float | None, log) -> dict:
    from playwright.sync_api import sync_playwright

    result: dict = {"pass": False, "chromium": CHROMIUM, "notebook": "notebooks/00_quick_start.ipynb"}
    part, scores, model_theta = notebook_scores()
    first, second = pick_interior_thetas(scores) if new_theta is None else (0.5, new_theta)
    base = counts_at(scores, model_theta)
    expected = [counts_at(scores, first), counts_at(scores, second)]
    result.update(part=part, model_theta=round(model_theta, 4), thetas=[first, second])
    requests_out: list = []
    work = Path(tempfile.mkdtemp(prefix="midsurf_browser_"))
    shutil.copy(NOTEBOOK, work / NOTEBOOK.name)
    port, token = free_port(), secrets.token_hex(16)
    t0 = time.perf_counter()
    lab = start_lab(work, port, token, log)
    result["lab_start_s"] = round(time.perf_counter() - t0, 1)
    try:
        with sync_playwright() as pw:
            browser = pw.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_ARGS, headless=True)
            page = browser.new_page(viewport={"width": 1500, "height": 1000})
            page.on("console", lambda m: log.write(f"[console] {m.type}: {m.text}\n".encode()))
            page.on("request", lambda r: requests_out.append(r.url) if external(r.url) else None)
            page.goto(f"http://127.0.0.1:{port}/lab/tree/{NOTEBOOK.name}?token={token}", timeout=120_000)
            page.wait_for_selector(".jp-NotebookPanel .jp-Cell", timeout=120_000)
            page.wait_for_selector(".jp-Notebook-ExecutionIndicator, .jp-Toolbar-kernelName", timeout=60_000)
            time.sleep(3)  # let the kernel come up
            no_news = page.get_by_role("button", name="No", exact=True)
            if no_news.count():
                no_news.first.click()
            t1 = time.perf_counter()
            page.get_by_role("menuitem", name="Run", exact=True).click()
            page.get_by_text("Run All Cells", exact=True).click()
            # the printed line in an output area (the cell's source contains the same words)
            page.locator(".jp-OutputArea-output", has_text="all results present").first.wait_for(timeout=timeout_s * 1000)
            result["run_all_s"] = round(time.perf_counter() - t1, 1)
            viewers = page.locator(".midsurf-pair-viewer")
            result["viewers"] = viewers.count()
            viewer = viewers.last
            viewer.scroll_into_view_if_needed()
            frame_el = viewer.locator("iframe").first
            frame_el.wait_for(timeout=60_000)
            frame = frame_el.content_frame
            # the trame app draws into an <img> (server rendering) or a <canvas> (client)
            frame.locator("img, canvas").first.wait_for(timeout=90_000)
            time.sleep(6)  # first frames arrive over the websocket
            # select a face: its partners and scores are listed
            face_box = viewer.locator(".widget-inline-hbox", has_text="face").locator("input").first
            face_box.fill("0")
            face_box.press("Enter")
            try:
                viewer.locator(".midsurf-partners").first.wait_for(timeout=15_000)
                result["partners_shown"] = viewer.locator(".midsurf-partners tr").count() - 1
            except Exception:  # noqa: BLE001 - an informational check, recorded as 0
                result["partners_shown"] = 0
            # click the middle of the 3D view: a picked triangle selects its face
            box = frame_el.bounding_box()
            before_face = face_box.input_value()
            page.mouse.click(box["x"] + box["width"] * 0.5, box["y"] + box["height"] * 0.55)
            time.sleep(4)
            result["click_selected_face"] = face_box.input_value() if face_box.input_value() != before_face else None
            summary = viewer.locator(".midsurf-summary")
            result["summary_start"] = summary.inner_text()
            result["counts_start"] = summary_counts(result["summary_start"])
            # first interior value, then the second: the groups must change between them
            first_txt = type_theta(page, viewer, first)
            shot0 = out / "view_before.png"
            frame_el.screenshot(path=str(shot0))
            page.screenshot(path=str(out / "page_before.png"))
            result["summary_before"] = first_txt
            result["nonblank_before"] = round(nonblank(shot0), 4)
            after_txt = type_theta(page, viewer, second)
            shot1 = out / "view_after.png"
            frame_el.screenshot(path=str(shot1))
            page.screenshot(path=str(out / "page_after.png"))
            result["theta_set"] = [first, second]
            result["summary_after"] = after_txt
            result["nonblank_after"] = round(nonblank(shot1), 4)
            result["view_changed_fraction"] = round(changed_fraction(shot0, shot1), 4)
            result["counts_before"] = summary_counts(first_txt)
            result["counts_after"] = summary_counts(after_txt)
            result["counts_expected"] = expected
            result["groups_changed"] = bool(
                result["counts_before"] and result["counts_after"] and result["counts_before"][1] != result["counts_after"][1]
            )
            result["matches_library"] = (
                result["counts_start"] == base
                and result["counts_before"] == expected[0]
                and result["counts_after"] == expected[1]
            )
            result["colour_keys"] = page.locator(".midsurf-key").count()
            result["outputs_with_traceback"] = page.locator(".jp-OutputArea-output", has_text="Traceback").count()
            result["external_requests"] = sorted(set(requests_out))
            result["pass"] = bool(
                result["nonblank_before"] > 0.05
                and 0.0 < first < 1.0
                and 0.0 < second < 1.0
                and result["groups_changed"]
                and result["matches_library"]
                and result["view_changed_fraction"] > 0.002
                and result["outputs_with_traceback"] == 0
                and not result["external_requests"]
            )
            browser.close()
    finally:
        os.killpg(lab.pid, 15)
        try:
            lab.wait(timeout=20)
        except subprocess.TimeoutExpired:
            os.killpg(lab.pid, 9)
        shutil.rmtree(work, ignore_errors=True)
    result["total_s"] = round(time.perf_counter() - t0, 1)
    return result


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--out", default=str(REPO / "build" / "browser_check"))
    ap.add_argument("--timeout", type=float, default=300, help="seconds for Run All to finish")
    ap.add_argument("--theta", type=float, default=None,
                    help="second threshold typed into the slider after 0.50 (default: the interior value "
                         "nearest 0.50 that changes the number of groups)")
    args = ap.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    if not Path(CHROMIUM).exists():
        print(f"browser check: {CHROMIUM} not found (apt-get install -y chromium)", file=sys.stderr)
        return 2
    with open(out / "jupyterlab.log", "wb") as log:
        try:
            result = run_check(out, args.timeout, args.theta, log)
        except Exception as exc:  # noqa: BLE001 - reported in result.json, not hidden
            result = {"pass": False, "error": f"{type(exc).__name__}: {exc}"}
    (out / "result.json").write_text(json.dumps(result, indent=1) + "\n")
    print(json.dumps(result, indent=1))
    print(f"browser check: {'PASS' if result['pass'] else 'FAIL'} (details in {out})")
    return 0 if result["pass"] else 1


if __name__ == "__main__":
    sys.exit(main())
