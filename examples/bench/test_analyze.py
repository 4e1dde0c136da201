"""analyze.py and dsh_bench.py's snapshot on small synthetic results (pytest; ctest "bench: analyze").

The frames are made up, so every expected figure is computed here by hand: the floor's
formula, the headline's IceT / dsh ratio from the same run, the optional compositor columns
(present in new CSVs, absent from old ones), and the snapshot's labels.
"""
import csv
import json
import math
import os
import subprocess
import sys

import pytest

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
import analyze  # noqa: E402
import dsh_bench  # noqa: E402

HEADER = ("library,ranks,grid,view,rep,config,method,tiles_requested,tiles,wire,encoding,early_termination,render_s,plan_s,"
          "exchange_s,gather_s,composite_s,total_s,bytes_sent_max,bytes_sent_mean,pixels_sent_max,pixels_sent_mean,"
          "pixels_received_max,messages_max,stages,result,final_format,width,height,active_sum,active_max,active_composite,"
          "diff_vs_dsh,input_format").split(",")
OPTIONAL = ["metadata_s", "planning_s", "metadata_bytes_max", "metadata_bytes_mean", "bytes_copied_max", "bytes_copied_mean",
            "plan_reused"]


def row(library, method, total, view, wire="rgba32f", final="rgba32f", optional=None, diff=0.0, inp=None):
    r = dict(library=library, ranks=4, grid="1x2x2", view=view, rep=0, config=0 if library == "dsh" else -1, method=method,
             tiles_requested="2x2" if library == "dsh" else "-", tiles="2x2" if library == "dsh" else "1x1",
             wire=wire if library == "dsh" else ("float" if final == "rgba32f" else
                                                 "ubyte" if inp in (None, "rgba8") else "ubyte-from-float"),
             encoding="runs" if library == "dsh" else "active-pixels", early_termination="off", render_s=0.01,
             plan_s=total * 0.25 if library == "dsh" else 0, exchange_s=total * 0.5 if library == "dsh" else total,
             gather_s=total * 0.25 if library == "dsh" else 0, composite_s=total * 0.75, total_s=total, bytes_sent_max=4000,
             bytes_sent_mean=3000, pixels_sent_max=250 if library == "dsh" else 0, pixels_sent_mean=200,
             pixels_received_max=300 if library == "dsh" else 0, messages_max=3 if library == "dsh" else 0, stages=2,
             result="gather", final_format=final, width=64, height=64, active_sum=2500, active_max=900, active_composite=1000,
             diff_vs_dsh=diff, input_format=inp or (final if library == "icet" else "rgba32f"))
    if optional is not None:
        r.update({k: optional.get(k, "nan") for k in OPTIONAL})
    return r


def write_run(res, name, rows, optional):
    fields = HEADER + (OPTIONAL if optional else [])
    with open(os.path.join(res, name + ".csv"), "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=fields)
        w.writeheader()
        for r in rows:
            w.writerow(r)
    json.dump({"latency_s": 1e-6, "seconds_per_byte": 1e-10, "seconds_per_pixel": 1e-9},
              open(os.path.join(res, name + "-calibration.json"), "w"))
    return dict(name=name, platform="paper", n=4, size="512x512", dataset="ct-body", csv=name + ".csv",
                calibration=name + "-calibration.json", command="smpirun ... " + name, commit="abc1234",
                date="2026-12-15", wall_s=12.5, cpu_s=11.0, load=[0.5, 0.6])


def test_tight_rects_are_their_own_config():
    """A config with tiles "8x8:tight" (options.tight_tiles set) is kept apart from plain 8x8, and labelled so."""
    plain = row("dsh", "dsh-rf", 0.01, 0)
    tight = dict(plain, tiles_requested="2x2:tight")
    assert analyze.config_key(plain) != analyze.config_key(tight)
    assert analyze.config_key(tight)[2] == "2x2:tight"
    assert "2x2:tight" in analyze.label(analyze.config_key(tight))
    assert "dsh-rf,8x8:tight," in dsh_bench.versus(64, quick=False)
    assert ":tight" not in dsh_bench.versus(64, quick=True)


def test_floor_formula():
    alpha, beta = analyze.platform_network("paper")
    assert alpha == pytest.approx(7e-6)  # 3.5 us per private link, charged at both ends
    assert beta == pytest.approx(8 / 2e9)  # 2 Gb/s
    r = dict(ranks=4, active_composite=1000.0, active_sum=2500.0, alpha=alpha, beta=beta, gamma=1e-9, wire="rgba32f",
             result="gather", final_format="rgba32f")
    per_rank = (2500 - 1000) / 4
    expected = 2 * alpha + per_rank * (16 * beta + 1e-9) + 1000 * 3 / 4 * 16 * beta
    assert analyze.floor(r) == pytest.approx(expected)
    r["result"] = "distributed"
    assert analyze.floor(r) == pytest.approx(expected - 1000 * 3 / 4 * 16 * beta)


@pytest.mark.parametrize("optional", [True, False])
def test_tables_from_one_run(tmp_path, optional):
    res = str(tmp_path)
    extra = dict(metadata_s=0.0001, planning_s=0.0002, metadata_bytes_max=4096, metadata_bytes_mean=2048,
                 bytes_copied_max=65536, bytes_copied_mean=30000, plan_reused=1) if optional else None
    rows = []
    for v, scale in enumerate((1.0, 1.1, 0.9)):  # medians: dsh 2 ms, IceT float 3 ms, dsh 8-bit 4 ms, IceT ubyte 1 ms
        rows += [row("dsh", "dsh-rf", 0.002 * scale, v, optional=extra),
                 row("dsh", "dsh-rf", 0.004 * scale, v, wire="rgba8", final="rgba8", optional=extra, diff=0.004, inp="rgba8"),
                 row("icet", "icet-radixkr", 0.003 * scale, v, optional={} if optional else None, diff=1e-7),
                 row("icet", "icet-radixkr", 0.001 * scale, v, final="rgba8", optional={} if optional else None, diff=0.008),
                 # from float partials: dsh 5 ms, IceT 10 ms (its rounding inside the timer)
                 row("dsh", "dsh-rf", 0.005 * scale, v, wire="rgba8", final="rgba8", optional=extra, diff=0.004, inp="rgba32f"),
                 row("icet", "icet-radixkr", 0.010 * scale, v, final="rgba8", optional={} if optional else None, diff=0.008,
                     inp="rgba32f")]
    manifest = {"paper-512x512-n4-icet": write_run(res, "paper-512x512-n4-icet", rows, optional),
                "_total": dict(wall_s=20.0, jobs=2, mode="full")}
    json.dump(manifest, open(os.path.join(res, "runs.json"), "w"))
    subprocess.run([sys.executable, os.path.join(HERE, "analyze.py"), "--results", res], check=True)

    head = list(csv.DictReader(open(os.path.join(res, "summary-headline.csv"))))
    assert len(head) == 1
    assert float(head[0]["icet_over_dsh_float"]) == pytest.approx(1.5)
    assert float(head[0]["icet_over_dsh_8bit"]) == pytest.approx(0.25)
    # each 8-bit pair starts from the same partial: 8-bit with ubyte, float with ubyte-from-float
    assert float(head[0]["icet_over_dsh_8bit_from_float"]) == pytest.approx(2.0)
    assert head[0]["icet_ubyte_from_float"] == "IceT radixkr ubyte-from-float"
    text = open(os.path.join(res, "headline.md")).read()
    assert "**1.50**" in text and "**0.25**" in text
    # IceT's ubyte path wins here, and the note says so with dsh's phases
    wins = text.split("## Where IceT wins", 1)[1]
    assert "8-bit result: IceT radixkr ubyte is 4.00× faster" in wins and "float result" not in wins

    phases = open(os.path.join(res, "phases-paper-512x512.md")).read()
    line = next(x for x in phases.splitlines() if x.startswith("| dsh-rf 2x2 rgba32f |"))
    cells = [c.strip() for c in line.strip("|").split("|")]
    assert cells[2] == "2.000"  # total ms
    if optional:
        assert cells[3] == "0.500 (0.100 / 0.200)" and cells[6] == "4.1e+03" and cells[7] == "6.55e+04" and cells[8] == "1"
    else:
        assert cells[3] == "0.500 (- / -)" and cells[6] == "-" and cells[7] == "-"
    # schedule bound: 3 messages x alpha + 4000 bytes x beta + 300 pixels x gamma (the paper cluster's alpha and beta)
    alpha, beta = analyze.platform_network("paper")
    bound = 3 * alpha + 4000 * beta + 300 * 1e-9
    assert cells[9] == "%.3f" % (bound * 1e3)
    assert cells[10] == "%.3g" % (0.001 / bound)
    assert os.path.exists(os.path.join(res, "speed-vs-error-paper-512x512.png"))

    dest = os.path.join(res, "snap")
    dsh_bench.snapshot(res, dest, "2-core Debian 12 x86-64 VM", "build/bin/dsh-bench --snapshot", quick=True)
    readme = open(os.path.join(dest, "README.md")).read()
    assert "Development snapshot" in readme and "`--quick` run" in readme
    assert "Commit measured: abc1234" in readme and "2-core Debian 12 x86-64 VM" in readme
    assert "0.3 minutes of wall time with --jobs 2" in readme
    for link in ("headline.md", "summary.csv", "summary-headline.csv", "runs.md"):
        assert os.path.exists(os.path.join(dest, link)), link
    assert not any(f.endswith(".csv") and f.startswith("paper-") for f in os.listdir(dest))  # raw frames stay out
    assert sum(os.path.getsize(os.path.join(dest, f)) for f in os.listdir(dest)) < 400 * 1024
    assert math.isfinite(float(head[0]["floor_float_ms"]))


@pytest.mark.parametrize("share, contended", [(None, True), (0.01, False), (0.5, True)])
def test_snapshot_contention_label(tmp_path, share, contended):
    """Contention is other work's measured CPU time when runs.json has it (a high load average from the
    run's own oversubscribed ranks is not contention); without it, the load average decides."""
    res = str(tmp_path)
    rows = [row("dsh", "dsh-rf", 0.002, v) for v in range(3)]
    run = write_run(res, "paper-512x512-n4-icet", rows, None)
    run["load"] = [2.0, 5.7]  # e.g. the real-MPI n = 8 run's own 8 ranks on 2 cores
    total = dict(wall_s=1000.0, jobs=2, mode="full")
    other = None if share is None else share * 1000.0 * (os.cpu_count() or 1)  # that share of the machine
    if other is not None:
        total["other_cpu_s"] = other
    json.dump({"paper-512x512-n4-icet": run, "_total": total}, open(os.path.join(res, "runs.json"), "w"))
    subprocess.run([sys.executable, os.path.join(HERE, "analyze.py"), "--results", res], check=True)
    dest = os.path.join(res, "snap")
    dsh_bench.snapshot(res, dest, "2-core VM", "build/bin/dsh-bench --snapshot", quick=False)
    readme = open(os.path.join(dest, "README.md")).read()
    assert ("**Contended**" in readme) == contended
    assert "Development snapshot" not in readme
    if other is not None and not contended:
        assert "Other work took %.0f CPU seconds" % other in readme



class Killed(Exception):
    killed = True
    rss_gb = 16.0


def test_a_run_killed_beside_another_goes_again_alone():
    """dsh-bench's scheduler: a SimGrid run the OOM killer stopped while another ran beside it
    runs once more with nothing beside it; a run killed alone, or any other failure, is returned."""
    import threading
    import time as _time

    lock = threading.Lock()
    active, log = set(), []  # log: (name, the runs active at any time during it)

    def execute(spec):
        with lock:
            active.add(spec["name"])
            seen = set(active)
            attempt = 1 + sum(1 for name, _ in log if name == spec["name"])
        for _ in range(5):
            _time.sleep(0.02)
            with lock:
                seen |= active
        with lock:
            active.discard(spec["name"])
            log.append((spec["name"], frozenset(seen)))
        if spec["name"] == "big" and attempt == 1:
            raise Killed("killed")

    specs = [dict(name=nm, mem_gb=m) for nm, m in (("big", 3.3), ("mid", 3.3), ("small", 1.0))]
    assert dsh_bench.run_simgrid(specs, 2, 19.0, execute) == []
    runs_of_big = [seen for name, seen in log if name == "big"]
    assert len(runs_of_big) == 2, log
    assert runs_of_big[0] != {"big"}, log  # the first time it had company
    assert runs_of_big[1] == {"big"}, log  # the second time it ran alone
    assert sorted(name for name, _ in log) == ["big", "big", "mid", "small"]

    def fails(spec):
        raise Killed("killed") if spec["name"] == "big" else RuntimeError("bad")

    # killed with nothing beside it: a failure, not a retry; other errors are failures too
    failures = dsh_bench.run_simgrid([dict(name="big", mem_gb=3.3)], 2, 19.0, fails)
    assert len(failures) == 1 and isinstance(failures[0], Killed)
    failures = dsh_bench.run_simgrid([dict(name="bad", mem_gb=0.5)], 2, 19.0, fails)
    assert [str(e) for e in failures] == ["bad"]


def test_compare_runs_reports_each_shared_ratio(tmp_path):
    """compare_runs.py: both runs' IceT / dsh ratios per shared headline row, their relative difference,
    and the count outside the tolerance."""
    fields = ["platform", "size", "dataset", "ranks", "icet_over_dsh_float", "icet_over_dsh_8bit", "icet_over_dsh_8bit_from_float"]
    for name, vals in (("a", ("1.00", "0.50", "nan")), ("b", ("1.05", "0.60", "nan"))):
        os.makedirs(os.path.join(tmp_path, name))
        with open(os.path.join(tmp_path, name, "summary-headline.csv"), "w", newline="") as f:
            w = csv.writer(f)
            w.writerow(fields)
            w.writerow(["paper", "512x512", "ct-body", "64", *vals])
            if name == "a":  # a row only one run has is left out
                w.writerow(["modern", "512x512", "ct-body", "64", "1", "1", "1"])
    out = subprocess.run([sys.executable, os.path.join(HERE, "compare_runs.py"), os.path.join(tmp_path, "a"),
                          os.path.join(tmp_path, "b")], check=True, capture_output=True, text=True).stdout
    assert "| paper | 512x512 | ct-body | 64 | float | 1.000 | 1.050 | 4.9 % |" in out
    assert "| paper | 512x512 | ct-body | 64 | 8-bit | 0.500 | 0.600 | **18.2 %** |" in out
    assert "modern" not in out
    assert "2 ratios compared; 1 differ by more than 10 % (largest 18.2 %)" in out


def test_archive_round_trip(tmp_path):
    """--archive: a run stored as it ends comes back, byte for byte, into a new results folder (a new
    checkout's), with its calibration and runs.json entry; a run the folder already holds with the
    same command is left alone, one with another command is replaced."""
    res, archive, fresh = (str(tmp_path / d) for d in ("results", "archive", "fresh"))
    for d in (res, fresh):
        os.makedirs(d)
    rows = [row("dsh", "dsh-rf", 0.002 + 0.001 * v, v) for v in range(3)]
    entry = write_run(res, "paper-512x512-n4-icet", rows, None)
    dsh_bench.archive_store(archive, res, "paper-512x512-n4-icet", entry)
    assert os.path.exists(os.path.join(archive, "paper-512x512-n4-icet.csv.xz"))
    assert not os.path.exists(os.path.join(archive, "paper-512x512-n4-icet.csv"))
    manifest = {}
    assert dsh_bench.archive_restore(archive, fresh, manifest) == ["paper-512x512-n4-icet"]
    assert manifest["paper-512x512-n4-icet"] == entry
    for f in ("paper-512x512-n4-icet.csv", "paper-512x512-n4-icet-calibration.json"):
        assert open(os.path.join(fresh, f), "rb").read() == open(os.path.join(res, f), "rb").read()
    assert dsh_bench.archive_restore(archive, fresh, manifest) == []  # the same command: kept as it is
    manifest["paper-512x512-n4-icet"] = dict(entry, command="smpirun ... another")
    assert dsh_bench.archive_restore(archive, fresh, manifest) == ["paper-512x512-n4-icet"]
    assert manifest["paper-512x512-n4-icet"]["command"] == entry["command"]
    json.dump(manifest, open(os.path.join(fresh, "runs.json"), "w"))
    subprocess.run([sys.executable, os.path.join(HERE, "analyze.py"), "--results", fresh], check=True,
                   stdout=subprocess.DEVNULL)
    dest = os.path.join(fresh, "snap")
    dsh_bench.snapshot(fresh, dest, "2-core VM", "build/bin/dsh-bench --snapshot", quick=False, archive=archive)
    assert "lzma-compressed" in open(os.path.join(dest, "README.md")).read()


def test_table2_from_a_sweep(tmp_path):
    """The paper's Table 2 and 3 shapes from a D sweep (result distributed): binary swap against DSH-RF at
    the D that measured best, per n. (Their rows went missing when the configuration key gained the input
    format, b2a1c30, and nothing noticed: this test would have.)"""
    res = str(tmp_path)
    rows = []
    for v in range(3):
        for method, tiles, t in (("bswap", "1x1", 0.006), ("dsh-rf", "4x4", 0.003), ("dsh-rf", "16x16", 0.004)):
            r = row("dsh", method, t, v)
            r.update(result="distributed", final_format="-", tiles_requested=tiles if method == "dsh-rf" else "-",
                     tiles=tiles, composite_s=t, render_s=0.01)
            rows.append(r)
    manifest = {"paper-512x512-n4-sweep": write_run(res, "paper-512x512-n4-sweep", rows, None)}
    json.dump(manifest, open(os.path.join(res, "runs.json"), "w"))
    subprocess.run([sys.executable, os.path.join(HERE, "analyze.py"), "--results", res], check=True, stdout=subprocess.DEVNULL)
    t2 = [x for x in open(os.path.join(res, "table2-paper.md")).read().splitlines() if x.startswith("| 4 |")]
    assert len(t2) == 1, t2
    cells = [c.strip() for c in t2[0].strip("|").split("|")]
    assert cells[6] == "16" and cells[7] == "6.000" and cells[8].startswith("3.000")  # D_m, T_BS, T_DSH
    assert cells[3] == "%.2f" % (1 / 0.016) and cells[4] == "%.2f" % (1 / 0.013)  # fps with the 10 ms render
    t3 = [x for x in open(os.path.join(res, "table3-paper.md")).read().splitlines() if x.startswith("| 4 |")]
    assert len(t3) == 1, t3
