"""The schedule explorer (dsh-plan --html) in a real headless Chromium.

Runs the three commands of examples/05-teaching/README.md, opens each page,
moves the stage slider with the keyboard, clicks a pixel on the canvas and a
rank link, and checks what the page shows against the schedule JSON and
against dsh-plan --explain (dsh::explain_pixel): the contributors, their
arrival stages and the merge steps must be equal, field for field. Screenshots
of two stages land in DSH_ARTEFACTS. The n = 1024 page is checked for size and
timed (printed, not asserted).

Needs Debian's chromium and chromium-driver and selenium from PyPI
(.ci/setup.sh installs them); without them the tests are skipped, saying so.
DSH_PLAN names the binary (set by ctest)."""
import json
import os
import random
import re
import shlex
import shutil
import subprocess
import time

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
DSH_PLAN = os.environ.get("DSH_PLAN", os.path.join(ROOT, "build", "bin", "dsh-plan"))
ARTEFACTS = os.environ.get("DSH_ARTEFACTS", os.path.join(ROOT, "build", "tests", "artefacts"))
WALKTHROUGH = os.path.join(ROOT, "examples", "05-teaching", "README.md")


def walkthrough_commands():
    """The dsh-plan command lines of the walkthrough's sh block, as argument lists."""
    text = open(WALKTHROUGH, encoding="utf-8").read()
    block = re.search(r"```sh\n(.*?)```", text, re.S).group(1)
    return [shlex.split(line) for line in block.splitlines() if line.startswith("build/bin/dsh-plan ")]


def plan(args, tmp_path, name, *extra):
    """Runs dsh-plan with args (--html redirected into tmp_path) plus --out and
    --layout-out; returns (html path, layout JSON, schedule JSON, stdout)."""
    args = list(args)
    i = args.index("--html")
    html = tmp_path / (name + ".html")
    args[i + 1] = str(html)
    out, lay = tmp_path / (name + ".schedule.json"), tmp_path / (name + ".layout.json")
    r = subprocess.run([DSH_PLAN, *args[1:], "--out", str(out), "--layout-out", str(lay), "--print-tasks", "0", *extra],
                       capture_output=True, text=True, timeout=300, cwd=ROOT)
    assert r.returncode == 0, r.stderr
    return html, json.loads(lay.read_text()), json.loads(out.read_text()), r.stdout


def cpp_explain(args, x, y, tmp_path):
    """dsh::explain_pixel of pixel (x, y) for each schedule, via dsh-plan --explain."""
    args = [a for a in args[1:]]
    i = args.index("--html")
    del args[i:i + 2]
    f = tmp_path / "explain.json"
    r = subprocess.run([DSH_PLAN, *args, "--print-tasks", "0", "--explain", f"{x},{y}", "--explain-json", str(f)],
                       capture_output=True, text=True, timeout=300, cwd=ROOT)
    assert r.returncode == 0, r.stderr
    got = json.loads(f.read_text())
    for e in got:
        del e["method"]
    return got


@pytest.fixture(scope="module")
def browser():
    try:
        from selenium import webdriver
        from selenium.webdriver.chrome.service import Service
    except ImportError:
        pytest.skip("selenium is not installed (pip install selenium; .ci/setup.sh does)")
    chromium = shutil.which("chromium") or shutil.which("chromium-browser")
    driver = shutil.which("chromedriver")
    if not chromium or not driver:
        pytest.skip("Debian's chromium and chromium-driver are not installed (.ci/setup.sh installs them)")
    options = webdriver.ChromeOptions()
    options.binary_location = chromium
    for a in ["--headless=new", "--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage", "--window-size=1400,1200",
              "--force-device-scale-factor=1"]:
        options.add_argument(a)
    options.set_capability("goog:loggingPrefs", {"browser": "ALL"})
    d = webdriver.Chrome(options=options, service=Service(driver))
    yield d
    d.quit()


def open_page(d, html):
    d.get("file://" + str(html))
    errors = [e for e in d.get_log("browser") if e["level"] == "SEVERE"]
    assert not errors, errors
    assert d.execute_script("return typeof window.dshExplorer") == "object"


def stage_summary(schedule, k):
    tasks = [t for t in schedule["tasks"] if t["stage"] == k]
    area = lambda r: (r[2] - r[0]) * (r[3] - r[1])
    return {"stage": k, "transfers": len(tasks), "messages": len({(t["src"], t["dst"]) for t in tasks}),
            "pixels": sum(area(t["rect"]) for t in tasks), "receivers": len({t["dst"] for t in tasks})}


def busiest_pixel(layout):
    """A pixel covered by the most ranks (ties: the first in row-major order, on a grid of 4 pixels)."""
    w, h = layout["screen"]
    best = (-1, 0, 0)
    for y in range(0, h, 4):
        for x in range(0, w, 4):
            m = sum(1 for r in layout["ranks"] if r["rect"] and r["rect"][0] <= x < r["rect"][2] and r["rect"][1] <= y < r["rect"][3])
            if m > best[0]:
                best = (m, x, y)
    return best[1], best[2]


def click_pixel(d, canvas_id, x, y):
    from selenium.webdriver.common.action_chains import ActionChains
    canvas = d.find_element("id", canvas_id)
    scale = d.execute_script("return dshExplorer.state().scale")
    # Selenium 4 offsets are from the element's centre, in whole CSS pixels;
    # the border is the same on both sides, so the centre is the content's.
    cw, ch = d.execute_script("const c = arguments[0]; return [c.clientWidth, c.clientHeight]", canvas)
    ox = int(round((x + 0.5) * scale - cw / 2))
    oy = int(round((y + 0.5) * scale - ch / 2))
    ActionChains(d).move_to_element_with_offset(canvas, ox, oy).click().perform()


def slide_to(d, k):
    from selenium.webdriver.common.keys import Keys
    slider = d.find_element("id", "stage")
    slider.click()
    slider.send_keys(Keys.HOME)
    for _ in range(k):
        slider.send_keys(Keys.ARROW_RIGHT)
    return d.execute_script("return dshExplorer.state()")


CASES = ["row", "grid", "uneven"]


@pytest.mark.parametrize("index", range(len(CASES)), ids=CASES)
def test_walkthrough_explorer(browser, tmp_path, index):
    d = browser
    args = walkthrough_commands()[index]
    assert len(walkthrough_commands()) == len(CASES)
    name = CASES[index]
    html, layout, schedule, stdout = plan(args, tmp_path, name)
    assert html.stat().st_size < 5 << 20
    open_page(d, html)
    st = d.execute_script("return dshExplorer.state()")
    assert st["stage"] == 0
    # The compared schedule, as dsh-plan planned it (its JSON is in the page).
    schedules = d.execute_script("return JSON.parse(document.getElementById('dsh-data').textContent).schedules")
    assert schedules[0]["tasks"] == schedule["tasks"] and schedules[0]["owners"] == schedule["owners"]
    assert len(schedules) == 2
    assert st["stages"] == [s["stats"]["stages"] for s in schedules]

    # The slider, moved with the keyboard: each stage's transfers as the JSON has them.
    os.makedirs(ARTEFACTS, exist_ok=True)
    for k in range(0, max(st["stages"]) + 1):
        st = slide_to(d, k)
        assert st["stage"] == k
        for s, summary in zip(schedules, st["stage_summaries"]):
            expected = stage_summary(s, min(k, s["stats"]["stages"]))
            if k >= s["stats"]["stages"]:
                expected = {"stage": s["stats"]["stages"], "transfers": 0, "messages": 0, "pixels": 0, "receivers": 0}
            assert summary == expected, (k, summary, expected)
        label = d.find_element("id", "stage-label").text
        assert label == ("final owners" if k == max(st["stages"]) else f"stage {k} of {max(st['stages'])}")
    d.find_element("id", "prev").click()
    assert d.execute_script("return dshExplorer.state().stage") == max(st["stages"]) - 1

    # A pixel clicked on the canvas: the page's account equals dsh::explain_pixel's.
    if name == "grid":
        x, y = 200, 320  # the walkthrough's question
    else:
        x, y = busiest_pixel(layout)
    st = slide_to(d, 1)
    click_pixel(d, "screen-0", x, y)
    st = d.execute_script("return dshExplorer.state()")
    assert st["pixel"] == [x, y]
    expected = cpp_explain(args, x, y, tmp_path)
    assert st["explanations"] == expected
    assert all(e["valid"] for e in expected)
    assert len(expected[0]["contributors"]) >= 2
    d.save_screenshot(os.path.join(ARTEFACTS, f"explorer-{name}-stage1.png"))
    slide_to(d, 0)
    d.save_screenshot(os.path.join(ARTEFACTS, f"explorer-{name}-stage0.png"))

    # What the page prints for each contributor: its arrival stage at the owner.
    tables = d.find_elements("css selector", "#pixel-info .explain")
    assert len(tables) == 2
    for table, e in zip(tables, expected):
        rows = table.find_elements("css selector", "table.contributors tr")[1:]
        assert len(rows) == len(e["contributors"])
        for row, c in zip(rows, e["contributors"]):
            cells = [td.text for td in row.find_elements("tag name", "td")]
            stage = c["reaches_owner_stage"]
            assert cells[1] == str(c["rank"]) and cells[2] == str(c["position"])
            assert cells[3] == ("its own" if stage == -1 else f"in stage {stage}" if stage >= 0 else "never")
        merges = table.find_elements("css selector", "ol.merges li")
        assert len(merges) == sum(1 for p in e["steps"] if p["sent"])
    if name == "grid":
        # The walkthrough's answer is the library's.
        c5 = next(c for c in expected[0]["contributors"] if c["rank"] == 5)
        text = open(WALKTHROUGH, encoding="utf-8").read()
        assert f'"in stage {c5["reaches_owner_stage"]}" (owner: rank {expected[0]["owner"]})' in text
        c5b = next(c for c in expected[1]["contributors"] if c["rank"] == 5)
        assert c5b["reaches_owner_stage"] == c5["reaches_owner_stage"]  # "in stage 4 too"
    if name == "row":
        # The walkthrough: binary swap sends more pixels in all, its busiest rank receives fewer.
        dsh_s, bswap = schedules
        assert bswap["stats"]["total_pixels"] > dsh_s["stats"]["total_pixels"]
        assert bswap["stats"]["pixels_received"]["max"] < dsh_s["stats"]["pixels_received"]["max"]
    if name == "grid":
        assert [s["stats"]["stages"] for s in schedules] == [6, 6]  # "binary swap takes log2 64 = 6 stages"
        busy = [k for k in schedules[0]["stats"]["tile_stages"] if k > 0]
        assert min(busy) < max(busy) == 6                          # "a tile with few ranks finishes early"
    if name == "uneven":
        text = open(WALKTHROUGH, encoding="utf-8").read()
        rf, sf = schedules
        assert f"({sf['stats']['total_pixels']:,} against {rf['stats']['total_pixels']:,})" in text
        assert f"({int(sf['stats']['pixels_received']['max']):,} against {int(rf['stats']['pixels_received']['max']):,})" in text

    # More pixels, through the page's script: the same account as the library's.
    rng = random.Random(index)
    w, h = layout["screen"]
    for _ in range(6):
        px, py = rng.randrange(w), rng.randrange(h)
        got = [d.execute_script(f"return dshExplorer.explain({px}, {py}, {si})") for si in range(2)]
        assert got == cpp_explain(args, px, py, tmp_path), (px, py)

    # A rank clicked in the pixel panel: its sends and receives per stage.
    owner = expected[0]["owner"]
    d.find_element("css selector", f"#pixel-info .explain a.rank[data-rank='{owner}']").click()
    st = d.execute_script("return dshExplorer.state()")
    assert st["rank"] == owner
    for s, info in zip(schedules, st["rank_info"]):
        per = s["stats"]["per_rank"]
        assert info["pixels_sent"] == per["pixels_sent"][owner]
        assert info["pixels_received"] == per["pixels_received"][owner]
        sends = sorted((t["stage"], t["dst"], tuple(t["rect"])) for t in s["tasks"] if t["src"] == owner)
        recvs = sorted((t["stage"], t["src"], tuple(t["rect"])) for t in s["tasks"] if t["dst"] == owner)
        assert sorted((g["stage"], x["to"], tuple(x["rect"])) for g in info["stages"] for x in g["sends"]) == sends
        assert sorted((g["stage"], x["from"], tuple(x["rect"])) for g in info["stages"] for x in g["receives"]) == recvs
    assert f"rank {owner}" in d.find_element("id", "rank-info").text


def test_explorer_at_1024_ranks(browser, tmp_path):
    """A 16x8x8 grid (1024 ranks, 8x8 tiles) against radix-k: under 5 MB, and the
    page's account of a pixel is still the library's. Times are printed only."""
    d = browser
    args = ["build/bin/dsh-plan", "--grid", "16x8x8", "--volume", "512,512,269", "--screen", "512x512", "--azimuth", "30",
            "--elevation", "20", "--method", "dsh-rf", "--tiles", "8x8", "--compare", "radixk", "--html", "x.html"]
    html, layout, schedule, _ = plan(args, tmp_path, "n1024")
    size = html.stat().st_size
    assert size < 5 << 20, size
    t0 = time.perf_counter()
    open_page(d, html)
    load = time.perf_counter() - t0
    t0 = time.perf_counter()
    st = slide_to(d, 3)
    step = (time.perf_counter() - t0) / 4
    redraw = d.execute_script("const t = performance.now(); dshExplorer.setStage(2); dshExplorer.setStage(3); "
                              "return (performance.now() - t) / 2")
    assert st["stage"] == 3
    assert st["stage_summaries"][0] == stage_summary(schedule, 3)
    x, y = busiest_pixel(layout)
    click_pixel(d, "screen-0", x, y)
    st = d.execute_script("return dshExplorer.state()")
    px, py = st["pixel"]
    assert abs(px - x) <= 1 and abs(py - y) <= 1
    assert st["explanations"] == cpp_explain(args, px, py, tmp_path)
    print(f"n = 1024: page {size / 1e6:.2f} MB, opened in {load:.2f} s, one slider step {1000 * step:.0f} ms "
          f"through selenium, {redraw:.0f} ms of it redrawing both panels")


def test_explorer_with_tight_per_tile_rects(browser, tmp_path):
    """A layout with tight per-tile rects (what dsh-render's bounds give): the
    page's contributors come from the tile rects, as the library's do."""
    layout = {"screen": [16, 8], "tight_tiles": [2, 1], "ranks": [
        {"rect": [2, 1, 14, 7], "order": 1, "tile_rects": [{"tile": 0, "rect": [2, 2, 6, 6]}, {"tile": 1, "rect": [10, 1, 14, 7]}]},
        {"rect": [4, 0, 12, 8], "order": 0, "tile_rects": [{"tile": 0, "rect": [4, 0, 8, 8]}, {"tile": 1, "rect": [8, 0, 12, 8]}]},
        {"rect": [0, 3, 16, 5], "order": 2, "tile_rects": [{"tile": 0, "rect": [0, 3, 8, 5]}, {"tile": 1, "rect": [8, 3, 16, 5]}]}]}
    lay = tmp_path / "tight.json"
    lay.write_text(json.dumps(layout))
    args = ["build/bin/dsh-plan", "--layout", str(lay), "--method", "dsh-rf", "--tiles", "2x1", "--compare", "direct",
            "--html", "x.html"]
    html, _, _, _ = plan(args, tmp_path, "tight")
    open_page(browser, html)
    # Pixel (6, 1) is in rank 0's rect but outside its tight rect in tile 0.
    for x, y in [(6, 1), (3, 3), (11, 4), (9, 0), (15, 7), (5, 4)]:
        got = [browser.execute_script(f"return dshExplorer.explain({x}, {y}, {si})") for si in range(2)]
        assert got == cpp_explain(args, x, y, tmp_path), (x, y)
    assert [c["rank"] for c in browser.execute_script("return dshExplorer.explain(6, 1, 0)")["contributors"]] == [1]
