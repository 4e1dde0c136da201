"""dsh-check from the command line, and the JSON Schemas of docs/schema/.

Every schedule dsh-plan writes passes dsh-check and the schema; hand-broken
schedules are rejected with the pixel, its contributions in order and the rule
named; files that are not a layout or a schedule give one-line errors (exit 2).
DSH_PLAN and DSH_CHECK name the binaries (set by ctest)."""
import json
import os
import subprocess

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
BIN = os.path.join(ROOT, "build", "bin")
DSH_PLAN = os.environ.get("DSH_PLAN", os.path.join(BIN, "dsh-plan"))
DSH_CHECK = os.environ.get("DSH_CHECK", os.path.join(BIN, "dsh-check"))
SCHEMA = os.path.join(ROOT, "docs", "schema")


def run(binary, *args):
    return subprocess.run([binary, *map(str, args)], capture_output=True, text=True, timeout=120)


def schema_validator(name):
    import jsonschema
    from referencing import Registry, Resource
    schemas = {f: json.load(open(os.path.join(SCHEMA, f))) for f in ("layout.schema.json", "schedule.schema.json")}
    registry = Registry().with_resources([(s["$id"], Resource.from_contents(s)) for s in schemas.values()])
    cls = jsonschema.validators.validator_for(schemas[name])
    cls.check_schema(schemas[name])
    return cls(schemas[name], registry=registry)


@pytest.mark.parametrize("method", ["dsh-rf", "dsh-sf", "bswap", "radixk", "direct", "tree"])
def test_every_planned_schedule_passes(tmp_path, method):
    s, l = tmp_path / "s.json", tmp_path / "l.json"
    r = run(DSH_PLAN, "--grid", "3x3x2", "--volume", "90,80,70", "--screen", "101x77", "--azimuth", "37", "--elevation",
            "15", "--method", method, "--tiles", "3x2", "--out", s, "--layout-out", l, "--print-tasks", "0")
    assert r.returncode == 0, r.stderr
    r = run(DSH_CHECK, "--layout", l, "--schedule", s, "--json", tmp_path / "report.json")
    assert r.returncode == 0, r.stdout + r.stderr
    assert r.stdout.startswith(f"dsh-check: valid: {method}, 18 ranks, 101x77, ")
    assert json.loads((tmp_path / "report.json").read_text())["valid"] is True
    schema_validator("layout.schema.json").validate(json.loads(l.read_text()))
    schema_validator("schedule.schema.json").validate(json.loads(s.read_text()))


def planned(tmp_path):
    """A 4-rank row (each rect overlaps the next), DSH-RF: layout path, schedule dict."""
    layout = {"screen": [40, 10], "ranks": [{"rect": [0, 0, 16, 10], "order": 0}, {"rect": [8, 0, 24, 10], "order": 1},
                                            {"rect": [16, 0, 32, 10], "order": 2}, {"rect": [24, 0, 40, 10], "order": 3}]}
    l, s = tmp_path / "l.json", tmp_path / "s.json"
    l.write_text(json.dumps(layout))
    r = run(DSH_PLAN, "--layout", l, "--method", "dsh-rf", "--out", s, "--print-tasks", "0")
    assert r.returncode == 0, r.stderr
    return l, json.loads(s.read_text())


def test_hand_broken_schedule_names_pixel_order_and_rule(tmp_path):
    l, s = planned(tmp_path)
    assert any(t["stage"] > 0 for t in s["tasks"])
    # Flip the side of the last-stage task: its contributions arrive on the wrong side.
    last = max(range(len(s["tasks"])), key=lambda i: s["tasks"][i]["stage"])
    s["tasks"][last]["src_in_front"] = not s["tasks"][last]["src_in_front"]
    broken = tmp_path / "broken.json"
    broken.write_text(json.dumps(s))
    r = run(DSH_CHECK, "--layout", l, "--schedule", broken, "--json", tmp_path / "report.json")
    assert r.returncode == 1, r.stdout + r.stderr
    out = r.stdout
    t = s["tasks"][last]
    assert out.startswith(f"dsh-check: INVALID: rank {t['dst']}: tasks[{last}] {{tile 0, stage {t['stage']}, ")
    assert "pixel (" in out.splitlines()[0]
    assert "contribution 0: rank" in out  # the contributions front to back
    assert f"stage {t['stage']}, tasks[{last}]: rank {t['src']} -> rank {t['dst']}" in out  # the failing merge
    assert "rule broken: tasks[" in out and ("lie behind the receiver's" in out or "lie in front of the receiver's" in out)
    report = json.loads((tmp_path / "report.json").read_text())
    assert report["valid"] is False and not report["explanation"]["valid"]
    assert report["explanation"]["steps"][-1]["task"] == last


def test_dropped_task_and_missing_owner(tmp_path):
    l, s = planned(tmp_path)
    s0 = json.loads(json.dumps(s))
    del s0["tasks"][0]
    p = tmp_path / "dropped.json"
    p.write_text(json.dumps(s0))
    r = run(DSH_CHECK, "--layout", l, "--schedule", p)
    assert r.returncode == 1 and "dsh-check: INVALID:" in r.stdout and "(lost: ranks " in r.stdout, r.stdout
    assert "rule broken: the owner, rank " in r.stdout
    s1 = json.loads(json.dumps(s))
    s1["owners"] = []
    p.write_text(json.dumps(s1))
    r = run(DSH_CHECK, "--layout", l, "--schedule", p)
    assert r.returncode == 1 and "contributions but no owner" in r.stdout and "rule broken: has " in r.stdout, r.stdout


def test_not_a_schedule_is_exit_2(tmp_path):
    l, s = planned(tmp_path)
    p = tmp_path / "bad.json"
    bad = json.loads(json.dumps(s))
    bad["tasks"][0]["rect"] = [1, 2, 3]
    p.write_text(json.dumps(bad))
    r = run(DSH_CHECK, "--layout", l, "--schedule", p)
    assert r.returncode == 2 and r.stderr.startswith("dsh-check: error: ") and str(p) in r.stderr, r.stderr
    assert "tasks[0].rect" in r.stderr
    with pytest.raises(Exception):
        schema_validator("schedule.schema.json").validate(bad)
    p.write_text("{")
    r = run(DSH_CHECK, "--layout", l, "--schedule", p)
    assert r.returncode == 2 and "malformed JSON" in r.stderr
    r = run(DSH_CHECK, "--layout", l)
    assert r.returncode == 2 and "--schedule is required" in r.stderr
    # A schedule for another layout: its form is checked first (ranks, screen).
    other = json.loads(json.dumps(s))
    other["ranks"] = 5
    p.write_text(json.dumps(other))
    r = run(DSH_CHECK, "--layout", l, "--schedule", p)
    assert r.returncode == 1 and "the layout has 4 ranks" in r.stdout, r.stdout


def test_accepts_every_schedule_dsh_plan_writes_on_random_layouts(tmp_path):
    import random
    from test_dsh_plan import random_layout  # tests/cli is on sys.path under pytest
    rng = random.Random(27)
    for case in range(12):
        layout = random_layout(rng)
        w, h = layout["screen"]
        l = tmp_path / f"l{case}.json"
        l.write_text(json.dumps(layout))
        for method in ["dsh-rf", "dsh-sf", "bswap", "radixk", "direct", "tree"]:
            s = tmp_path / f"s{case}-{method}.json"
            tiles = f"{rng.randint(1, min(w, 5))}x{rng.randint(1, min(h, 5))}"
            r = run(DSH_PLAN, "--layout", l, "--method", method, "--tiles", tiles, "--out", s, "--print-tasks", "0")
            assert r.returncode == 0, r.stderr
            r = run(DSH_CHECK, "--layout", l, "--schedule", s)
            assert r.returncode == 0, (case, method, r.stdout, r.stderr)


def test_unordered_schedule(tmp_path):
    """"ordered": false (a z-buffer schedule): pairing ranks that are not
    neighbours is valid, a contribution used twice is not, named as sets."""
    layout = {"screen": [4, 2], "ranks": [{"rect": [0, 0, 4, 2], "order": k} for k in range(3)]}
    l = tmp_path / "l.json"
    l.write_text(json.dumps(layout))
    every = [0, 0, 4, 2]
    s = {"method": "hand", "ranks": 3, "screen": [4, 2], "tiles": [1, 1], "ordered": False,
         "tasks": [{"tile": 0, "stage": 0, "src": 0, "dst": 2, "rect": every, "src_in_front": True},
                   {"tile": 0, "stage": 1, "src": 2, "dst": 1, "rect": every, "src_in_front": True}],
         "owners": [{"rect": every, "owner": 1}]}
    schema_validator("schedule.schema.json").validate(s)
    p = tmp_path / "s.json"
    p.write_text(json.dumps(s))
    r = run(DSH_CHECK, "--layout", l, "--schedule", p)
    assert r.returncode == 0, r.stdout + r.stderr
    assert "in any order (an unordered schedule), each once" in r.stdout
    # The same tasks under the ordered rule: 0 and 2 are not neighbours.
    p.write_text(json.dumps({**s, "ordered": True}))
    r = run(DSH_CHECK, "--layout", l, "--schedule", p)
    assert r.returncode == 1 and "not adjacent" in r.stdout, r.stdout
    s["tasks"].append({"tile": 0, "stage": 2, "src": 0, "dst": 1, "rect": every, "src_in_front": False})
    p.write_text(json.dumps(s))
    r = run(DSH_CHECK, "--layout", l, "--schedule", p, "--json", tmp_path / "report.json")
    assert r.returncode == 1, r.stdout + r.stderr
    assert "rank 0 sends contribution 0 of 3, rank 1 holds contributions {0, 1, 2}: a contribution would be used twice" in r.stdout
    assert "sends contributions {0, 2}; rank 1 now holds contributions {0, 1, 2}" in r.stdout
    report = json.loads((tmp_path / "report.json").read_text())
    assert report["explanation"]["ordered"] is False
    assert report["explanation"]["steps"][1]["held_set"] == [0, 1, 2]
