"""dsh-plan on hostile files and options (issue 10): the reported cases
(tile counts past int, a thousand full-screen ranks, screens of 10^12 and
5e8 x 1 pixels, JSON nested 100k deep, duplicate keys, 2^64-1, 1e400,
trailing separators), then generated layouts. Each run ends in a result or
one "dsh-plan: error: ..." line, never a signal, a hang or a raw nlohmann
message. See hostile_cli.py for the seeds and the soak.
"""
import random

import pytest

from hostile_cli import GIB, SEED, SOAK, expect_clean_exit, expect_error, hostile_text, plan, write


def layout(w, h, rects):
    return {"screen": [w, h], "ranks": [{"rect": r, "order": q} for q, r in enumerate(rects)]}


@pytest.mark.parametrize("screen,tiles,count", [(70000, "65536x65536", "4294967296"),
                                                (50000, "46341x46341", "2147488281"),
                                                (50000, "20000x20000", "400000000")])
def test_plan_tiles_past_int(tmp_path, screen, tiles, count):
    # Before: a segfault, a vector-size error, 3.1 GB.
    r = plan("--layout", write(tmp_path / "l.json", layout(screen, screen, [[0, 0, 10, 10]])), "--tiles", tiles)
    expect_error(r, "dsh-plan", "tiles = " + tiles, count + " tiles; at most 1048576 (2^20)")


def test_plan_validates_1000_full_screen_ranks(tmp_path):
    # Before: more than 60 s (the validator's per-pixel message and sweep).
    r = plan("--layout", write(tmp_path / "l.json", layout(1000, 1000, [[0, 0, 1000, 1000]] * 1000)), "--print-tasks", "0",
             timeout=60)
    assert r.returncode == 0 and "schedule valid" in r.stdout, r.stderr


@pytest.mark.parametrize("w,h,rects", [(1000000, 1000000, [[10 * q, 7 * q, 10 * q + 3, 7 * q + 3] for q in range(8)]),
                                       (500000000, 1, [None, None]),
                                       (500000000, 1, [[0, 0, 500000000, 1], [5, 0, 400000000, 1]])])
def test_plan_huge_screens_in_bounded_memory(tmp_path, w, h, rects):
    # Before: > 60 s for 10^6 x 10^6, 3.9 GB for 5e8 x 1.
    for method in ("dsh-rf", "bswap", "radixk", "direct", "tree"):
        r = plan("--layout", write(tmp_path / "l.json", layout(w, h, rects)), "--method", method, "--tiles", "8x1",
                 "--print-tasks", "0", memory=GIB, timeout=60)
        assert r.returncode == 0 and "schedule valid" in r.stdout, (method, r.stderr)


@pytest.mark.parametrize("text,where", [("[" * 100000 + "]" * 100000, "[0][0][0]"),
                                        ('{"a":' * 100000 + "1" + "}" * 100000, "a.a.a"),
                                        ('{"screen":' + "[" * 100000 + "]" * 100000 + ',"ranks":[]}', "screen[0][0]"),
                                        ('{"screen":[4,4],"ranks":[{"rect":' + "{\"x\":" * 100000 + "1" + "}" * 100000 + "}]}",
                                         "ranks[0].rect.x.x")])
def test_plan_deep_json(tmp_path, text, where):
    # Before: SIGSEGV (shown() dumped the whole value, recursively).
    expect_error(plan("--layout", write(tmp_path / "deep.json", text)), "dsh-plan", "nested deeper than 64 levels",
                 "(at " + where)


def test_plan_json_values(tmp_path):
    r = plan("--layout", write(tmp_path / "l.json", '{"screen":[4,4],"ranks":[{"rect":null,"order":0,"order":1}]}'))
    expect_error(r, "dsh-plan", "ranks[0].order: duplicate key")
    r = plan("--layout", write(tmp_path / "l.json", '{"screen":[4,4],"screen":[8,8],"ranks":[{"rect":null,"order":0}]}'))
    expect_error(r, "dsh-plan", "screen: duplicate key")
    # Before: shown as -1 ("visibility position outside 0..0").
    r = plan("--layout", write(tmp_path / "l.json", '{"screen":[4,4],"ranks":[{"rect":null,"order":18446744073709551615}]}'))
    expect_error(r, "dsh-plan", "ranks[0].order = 18446744073709551615: integer out of range")
    # Before: "[json.exception.out_of_range.406] number overflow parsing '1e400'".
    r = plan("--layout", write(tmp_path / "l.json", '{"screen":[4,4],"ranks":[{"rect":[0,0,1e400,1],"order":0}]}'))
    expect_error(r, "dsh-plan", "l.json", "number overflow parsing '1e400'", "in ranks[0].rect[2]")


@pytest.mark.parametrize("option,value", [("--grid", "1x1x4x"), ("--grid", "1xx4"), ("--grid", "x1x1x4"),
                                          ("--screen", "64x"), ("--tiles", "2x2x"), ("--k", "4,"), ("--volume", "1,2,3,"),
                                          ("--grid", "100000x100000x100000")])
def test_plan_bad_option_values(option, value):
    # Before: trailing separators were ignored ("1x1x4x" planned 4 ranks), and
    # 10^15 blocks failed with "cannot create std::vector larger than max_size()".
    args = ["--grid", "1x1x4"] if option != "--grid" else []
    if option == "--k":
        args += ["--method", "radixk"]
    expect_error(plan(*args, option, value), "dsh-plan", option + " = " + value)


# --- generated layouts -------------------------------------------------------------
def random_layout(rng):
    w, h = rng.choice([1, rng.randint(1, 64)]), rng.choice([1, rng.randint(1, 64)])
    n = rng.randint(1, 12)
    order = list(range(n))
    rng.shuffle(order)
    ranks = []
    for q in range(n):
        if rng.random() < 0.2:
            rect = None
        else:
            x0, y0 = rng.randrange(w), rng.randrange(h)
            rect = [x0, y0, rng.randint(x0 + 1, w), rng.randint(y0 + 1, h)]
        ranks.append({"rect": rect, "order": order[q]})
    return {"screen": [w, h], "ranks": ranks}


@pytest.mark.parametrize("case", range(60 * SOAK))
def test_plan_generated_layouts(tmp_path, case):
    rng = random.Random(SEED * 1000 + case)
    text = hostile_text(rng, random_layout(rng))
    method = rng.choice(["dsh-rf", "dsh-sf", "bswap", "radixk", "direct", "tree"])
    tiles = rng.choice(["1x1", "2x1", "3x3", "65536x65536"])
    r = plan("--layout", write(tmp_path / "l.json", text), "--method", method, "--tiles", tiles, "--print-tasks", "0")
    expect_clean_exit(r, "dsh-plan")
