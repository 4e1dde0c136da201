"""dsh-plan from the command line: bad input, JSON and SVG output, and its DSH
schedules compared with reference/dsh_plan.py (the rules implemented again,
plainly) on random layouts. DSH_PLAN names the binary (set by ctest)."""
import json
import os
import random
import subprocess
import sys
import xml.etree.ElementTree as ET

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
sys.path.insert(0, os.path.join(ROOT, "reference"))
import dsh_plan  # noqa: E402

DSH_PLAN = os.environ.get("DSH_PLAN", os.path.join(ROOT, "build", "bin", "dsh-plan"))


def run(*args):
    return subprocess.run([DSH_PLAN, *map(str, args)], capture_output=True, text=True, timeout=120)


def write(tmp_path, obj, name="layout.json"):
    p = tmp_path / name
    p.write_text(obj if isinstance(obj, str) else json.dumps(obj))
    return p


def expect_error(r, *words):
    assert r.returncode == 2, (r.returncode, r.stdout, r.stderr)
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1, r.stderr
    assert lines[0].startswith("dsh-plan: error: "), lines[0]
    for w in words:
        assert w in lines[0], (w, lines[0])


GOOD = {"screen": [16, 8], "ranks": [{"rect": [0, 0, 8, 8], "order": 1}, {"rect": [4, 2, 16, 6], "order": 0},
                                     {"rect": None, "order": 2}]}


def test_layout_file_plans_and_writes_json_and_svg(tmp_path):
    out, svg = tmp_path / "s.json", tmp_path / "s.svg"
    r = run("--layout", write(tmp_path, GOOD), "--method", "dsh-rf", "--tiles", "2x2", "--out", out, "--svg", svg)
    assert r.returncode == 0, r.stderr
    assert "schedule valid" in r.stdout
    s = json.loads(out.read_text())
    assert s["method"] == "dsh-rf" and s["tiles"] == [2, 2] and s["ranks"] == 3 and s["screen"] == [16, 8]
    for t in s["tasks"]:
        assert set(t) == {"tile", "stage", "src", "dst", "rect", "src_in_front"}
    assert [o["rect"] for o in s["owners"]] == [[0, 0, 8, 4], [8, 0, 16, 4], [0, 4, 8, 8], [8, 4, 16, 8]]
    assert s["stats"]["stages"] >= 1
    root = ET.parse(svg).getroot()
    assert root.tag.endswith("svg")


@pytest.mark.parametrize("method", ["dsh-rf", "dsh-sf", "bswap", "radixk", "direct", "tree"])
def test_every_method_from_a_block_grid(tmp_path, method):
    r = run("--grid", "3x2x2", "--volume", "100,80,60", "--screen", "97x61", "--azimuth", "33", "--elevation", "-12",
            "--method", method, "--tiles", "5x3", "--out", tmp_path / "s.json", "--layout-out", tmp_path / "l.json")
    assert r.returncode == 0, r.stderr
    s = json.loads((tmp_path / "s.json").read_text())
    assert s["method"] == method
    assert len(json.loads((tmp_path / "l.json").read_text())["ranks"]) == 12


def test_perspective_and_k(tmp_path):
    r = run("--grid", "2x2x3", "--perspective", "--fov", "50", "--method", "radixk", "--k", "3,4", "--out",
            tmp_path / "s.json")
    assert r.returncode == 0, r.stderr
    assert json.loads((tmp_path / "s.json").read_text())["parameters"] == "k=3,4"


def test_bad_inputs_give_one_line_errors(tmp_path):
    expect_error(run("--layout", write(tmp_path, '{"screen": [4, 4], "ranks": [')), "malformed JSON")
    bad = json.loads(json.dumps(GOOD))
    bad["ranks"][2]["order"] = 1
    expect_error(run("--layout", write(tmp_path, bad)), "rank 2", "ranks[2].order = 1", "permutation")
    bad = json.loads(json.dumps(GOOD))
    bad["ranks"][0]["rect"] = [0, 0, 17, 8]
    expect_error(run("--layout", write(tmp_path, bad)), "rank 0", "ranks[0].rect = [0,0,17,8]", "outside the 16x8 screen")
    bad["ranks"][0]["rect"] = [5, 0, 2, 8]
    expect_error(run("--layout", write(tmp_path, bad)), "rank 0", "inverted")
    bad["ranks"][0]["rect"] = "wide"
    expect_error(run("--layout", write(tmp_path, bad)), "ranks[0].rect = \"wide\"")
    expect_error(run("--layout", write(tmp_path, GOOD), "--tiles", "0x2"), "tiles = 0x2")
    expect_error(run("--layout", write(tmp_path, GOOD), "--tiles", "17x1"), "more tiles than pixels")
    expect_error(run("--layout", write(tmp_path, GOOD), "--tiles", "2by2"), "--tiles = 2by2")
    expect_error(run("--layout", write(tmp_path, GOOD), "--method", "swap"), "method = swap")
    expect_error(run("--layout", write(tmp_path, GOOD), "--method", "radixk", "--k", "2,2"), "k = 2,2",
                 "number of ranks 3")
    expect_error(run("--layout", tmp_path / "missing.json"), "cannot open")
    expect_error(run("--grid", "2x2"), "--grid = 2x2")
    expect_error(run("--grid", "2x2x2", "--layout", write(tmp_path, GOOD)), "exactly one of")
    expect_error(run("--no-such-option"), "see --help")


def random_layout(rng, tight=False):
    w, h = rng.randint(1, 90), rng.randint(1, 70)
    n = rng.choice([1, 2, 3, 5, 8, 13, 40, rng.randint(1, 120)])
    order = list(range(n))
    rng.shuffle(order)
    ranks = []
    for q in range(n):
        if rng.random() < 0.15:
            rect = None
        else:
            x0, y0 = rng.randrange(w), rng.randrange(h)
            rect = [x0, y0, rng.randint(x0 + 1, w), rng.randint(y0 + 1, h)]
        ranks.append({"rect": rect, "order": order[q]})
    return {"screen": [w, h], "ranks": ranks}


def same_as_reference(tmp_path, rng, unordered):
    """dsh-plan's DSH schedules (RF and SF) on a random layout equal reference/dsh_plan.py's."""
    layout = random_layout(rng)
    w, h = layout["screen"]
    tx, ty = rng.randint(1, min(w, 12)), rng.randint(1, min(h, 12))
    for scheme in ("rf", "sf"):
        out = tmp_path / ("s-%s.json" % scheme)
        r = run("--layout", write(tmp_path, layout), "--method", "dsh-" + scheme, "--tiles", "%dx%d" % (tx, ty),
                *(["--unordered"] if unordered else []), "--out", out, "--print-tasks", "0")
        assert r.returncode == 0, r.stderr
        got = json.loads(out.read_text())
        tasks, owners = dsh_plan.plan(layout, tx, ty, scheme, unordered=unordered)
        assert got.get("ordered", True) is not unordered
        assert got["tasks"] == tasks
        assert got["owners"] == owners


@pytest.mark.parametrize("seed", range(60))
def test_dsh_matches_the_reference_rules(tmp_path, seed):
    same_as_reference(tmp_path, random.Random(seed), unordered=False)


@pytest.mark.parametrize("seed", range(40))
def test_unordered_dsh_matches_the_reference_rules(tmp_path, seed):
    same_as_reference(tmp_path, random.Random(5000 + seed), unordered=True)


@pytest.mark.parametrize("seed", range(10))
def test_dsh_matches_the_reference_rules_on_block_grids(tmp_path, seed):
    rng = random.Random(1000 + seed)
    lay = tmp_path / "l.json"
    g = "%dx%dx%d" % (rng.randint(1, 6), rng.randint(1, 6), rng.randint(1, 6))
    r = run("--grid", g, "--volume", "512,512,269", "--screen", "128x96", "--azimuth", rng.randint(0, 359),
            "--elevation", rng.randint(-60, 60), "--layout-out", lay, "--print-tasks", "0")
    assert r.returncode == 0, r.stderr
    layout = json.loads(lay.read_text())
    for scheme in ("rf", "sf"):
        tx, ty = rng.choice([(1, 1), (2, 2), (4, 4), (8, 8), (16, 12)])
        out = tmp_path / "s.json"
        r = run("--layout", lay, "--method", "dsh-" + scheme, "--tiles", "%dx%d" % (tx, ty), "--out", out,
                "--print-tasks", "0")
        assert r.returncode == 0, r.stderr
        got = json.loads(out.read_text())
        tasks, owners = dsh_plan.plan(layout, tx, ty, scheme)
        assert got["tasks"] == tasks and got["owners"] == owners


def svg_label_boxes(svg):
    """Per panel (<g>), the boxes of its labels as dsh/svg.hpp sizes them (0.6 em a character)."""
    ns = "{http://www.w3.org/2000/svg}"
    panels = []
    for g in ET.parse(svg).getroot().iter(ns + "g"):
        boxes = []
        for t in g.iter(ns + "text"):
            if t.get("text-anchor") != "middle":
                continue  # the panel's heading
            size, x, y = float(t.get("font-size")), float(t.get("x")), float(t.get("y"))
            w, h = 0.6 * size * len(t.text) + 1, size + 1
            boxes.append((x - w / 2, y - h / 2, x + w / 2, y + h / 2))
        panels.append(boxes)
    return panels


def test_svg_labels_only_where_they_fit(tmp_path):
    # n = 1024: labels are few and never overlap; n = 3 (large rects): every rank is labelled.
    svg = tmp_path / "big.svg"
    r = run("--grid", "16x8x8", "--volume", "512,512,269", "--screen", "512x512", "--azimuth", "30", "--elevation", "20",
            "--method", "dsh-rf", "--tiles", "8x8", "--svg", svg, "--print-tasks", "0")
    assert r.returncode == 0, r.stderr
    panels = svg_label_boxes(svg)
    assert len(panels) == 2 + 9  # layout, 9 stages, owners
    for boxes in panels:
        for i, a in enumerate(boxes):
            for b in boxes[:i]:
                assert not (a[0] < b[2] - 1e-6 and b[0] < a[2] - 1e-6 and a[1] < b[3] - 1e-6 and b[1] < a[3] - 1e-6), (a, b)
    assert 0 < len(panels[0]) < 1024
    small = tmp_path / "small.svg"
    r = run("--layout", write(tmp_path, GOOD), "--method", "dsh-rf", "--svg", small)
    assert r.returncode == 0, r.stderr
    layout_panel = [t.text for t in ET.parse(small).getroot().iter("{http://www.w3.org/2000/svg}text")
                    if t.get("text-anchor") == "middle"]
    assert "0" in layout_panel and "1" in layout_panel


def test_explain_compare_and_html(tmp_path):
    lay = write(tmp_path, GOOD)
    f, html = tmp_path / "e.json", tmp_path / "x.html"
    r = run("--layout", lay, "--method", "dsh-rf", "--compare", "bswap", "--explain", "5,3", "--explain-json", f,
            "--html", html)
    assert r.returncode == 0, r.stderr
    assert "compare: bswap (1x1 tiles), valid:" in r.stdout
    assert "dsh-rf, pixel (5,3): 2 contributors, front to back:" in r.stdout
    assert "contribution 0: rank 1 (visibility position 0)" in r.stdout
    e = json.loads(f.read_text())
    assert [x["method"] for x in e] == ["dsh-rf", "bswap"]
    for x in e:
        assert x["pixel"] == [5, 3] and x["valid"] and x["owner_holds"] == [0, 1]
        assert [c["rank"] for c in x["contributors"]] == [1, 0]
    page = html.read_text()
    data = page.split('<script id="dsh-data" type="application/json">')[1].split("</script>")[0]
    d = json.loads(data)
    assert [s["method"] for s in d["schedules"]] == ["dsh-rf", "bswap"] and d["layout"]["screen"] == [16, 8]
    assert "http://" not in page.replace("http://www.w3.org", "") and "https://" not in page  # nothing fetched
    expect_error(run("--layout", lay, "--explain", "16,0"), "--explain = 16,0", "outside the 16x8 screen")
    expect_error(run("--layout", lay, "--explain", "1;2"), "--explain = 1;2", "expected 2 integers")
    expect_error(run("--layout", lay, "--explain-json", f), "--explain-json", "needs --explain X,Y")
    expect_error(run("--layout", lay, "--compare", "nosuch"), "--compare = nosuch")


def test_unordered_plans_for_the_zbuffer(tmp_path):
    """--unordered: a schedule marked "ordered": false; DSH pairs any ranks of a
    tile, so an 8x8x4 grid needs fewer stages than with neighbours only, and the
    schedule is one dsh-check accepts under the unordered rule only."""
    grid = ["--grid", "8x8x4", "--volume", "512,512,269", "--screen", "512x512", "--azimuth", "30", "--elevation", "20",
            "--tiles", "8x8", "--print-tasks", "0", "--layout-out", tmp_path / "l.json"]
    ordered = run(*grid, "--out", tmp_path / "o.json")
    unordered = run(*grid, "--unordered", "--out", tmp_path / "u.json")
    assert ordered.returncode == 0 and unordered.returncode == 0, ordered.stderr + unordered.stderr
    assert "in any order (unordered, for the z-buffer), each once" in unordered.stdout
    s = json.loads((tmp_path / "u.json").read_text())
    assert s["ordered"] is False and "ordered" not in json.loads((tmp_path / "o.json").read_text())
    stages = lambda out: int(next(l for l in out.splitlines() if l.strip().startswith("stages")).split()[1])
    assert stages(unordered.stdout) < stages(ordered.stdout), (ordered.stdout, unordered.stdout)
    expect_error(run(*grid, "--unordered", "--html", tmp_path / "x.html"), "--html", "ordered rule only")
