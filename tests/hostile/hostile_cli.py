"""Shared by the hostile CLI tests (test_plan_cli.py, test_render_cli.py):
running dsh-plan and dsh-render under an address-space limit, checking that
a run ended in a result or exactly one "<program>: error: ..." line, and the
seeded generator of hostile JSON text.

CI runs the fixed seed; DSH_HOSTILE_SOAK=N runs N times as many generated
cases, DSH_HOSTILE_SEED=S moves the seed. Environment: DSH_PLAN, DSH_RENDER,
MPIEXEC (set by ctest).
"""
import json
import os
import resource
import subprocess

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
DSH_PLAN = os.environ.get("DSH_PLAN", os.path.join(ROOT, "build", "bin", "dsh-plan"))
DSH_RENDER = os.environ.get("DSH_RENDER", os.path.join(ROOT, "build", "bin", "dsh-render"))
MPIEXEC = os.environ.get("MPIEXEC", "mpiexec")
SOAK = max(1, int(os.environ.get("DSH_HOSTILE_SOAK", "1")))
SEED = int(os.environ.get("DSH_HOSTILE_SEED", "20261215"))
ENV = dict(os.environ, OMPI_ALLOW_RUN_AS_ROOT="1", OMPI_ALLOW_RUN_AS_ROOT_CONFIRM="1",
           OMPI_MCA_rmaps_base_oversubscribe="1", OMP_NUM_THREADS="1")
GIB = 1 << 30


def limited(address_space):
    """preexec_fn: cap the child's address space (inherited by mpiexec's ranks)."""
    def apply():
        resource.setrlimit(resource.RLIMIT_AS, (address_space, address_space))
    return apply


def plan(*args, memory=2 * GIB, timeout=60):
    return subprocess.run([DSH_PLAN, *map(str, args)], capture_output=True, text=True, timeout=timeout,
                          preexec_fn=limited(memory))


def render(volume, scene, out, n=1, extra=(), memory=2 * GIB, timeout=120, tiles="1x1"):
    cmd = [MPIEXEC, "-n", str(n), DSH_RENDER, "--volume", str(volume), "--scene", str(scene), "--tiles", tiles,
           "--out", str(out), *map(str, extra)]
    return subprocess.run(cmd, capture_output=True, text=True, env=ENV, timeout=timeout, preexec_fn=limited(memory))


def own_lines(r, program):
    """The lines the program itself wrote (mpiexec adds its own banner on failure)."""
    return [line for line in r.stderr.splitlines() if line.startswith(program + ":")]


def expect_clean_exit(r, program):
    """Exit 0, or 2 with exactly one error line; no signal, no third-party text."""
    assert r.returncode in (0, 2), (r.returncode, r.stdout[-2000:], r.stderr[-2000:])
    for bad in ("json.exception", "** ERROR", "(nifti_", "terminate called", "Segmentation", "std::bad_alloc"):
        assert bad not in r.stderr, (bad, r.stderr[-2000:])
    if r.returncode == 2:
        lines = own_lines(r, program)
        assert len(lines) == 1, r.stderr
        assert lines[0].startswith(program + ": error: "), lines[0]
        assert len(lines[0]) < 600, lines[0]
        return lines[0]
    return None


def expect_error(r, program, *words):
    line = expect_clean_exit(r, program)
    assert line is not None, (r.stdout, r.stderr)
    for w in words:
        assert w in line, (w, line)
    return line


def write(path, obj):
    path.write_text(obj if isinstance(obj, str) else json.dumps(obj))
    return path


HOSTILE_NUMBERS = ["2147483648", "-2147483649", "4294967360", "9223372036854775807", "9223372036854775808",
                   "18446744073709551615", "18446744073709551616", "-9223372036854775809", "1e400", "-1e400", "1e-400",
                   "4.9e-324", "-0", "0.5", "1e308", "-1", "0", "1e-300", "NaN", "Infinity", "0x10"]


def random_value(rng, depth=2):
    kinds = ["null", "bool", "int", "str", "float"] + (["list", "dict"] if depth > 0 else [])
    k = rng.choice(kinds)
    if k == "null":
        return None
    if k == "bool":
        return rng.random() < 0.5
    if k == "int":
        return rng.randint(-3, 100)
    if k == "str":
        return rng.choice(["wide", "", "z" * rng.randint(1, 300), "\u00e9\u4e2d"])
    if k == "float":
        return rng.uniform(-1000, 1000)
    if k == "list":
        return [random_value(rng, depth - 1) for _ in range(rng.randint(0, 5))]
    return {rng.choice(["rect", "order", "x", "image", "step"]): random_value(rng, depth - 1) for _ in range(rng.randint(0, 3))}


def paths(obj, at=()):
    yield at
    if isinstance(obj, list):
        for i, v in enumerate(obj):
            yield from paths(v, at + (i,))
    elif isinstance(obj, dict):
        for k, v in obj.items():
            yield from paths(v, at + (k,))


def replace(obj, at, value):
    if not at:
        return value
    obj[at[0]] = replace(obj[at[0]], at[1:], value)
    return obj


def hostile_text(rng, good):
    """good (a JSON-able value) with 1-3 hostile edits, as text."""
    obj = json.loads(json.dumps(good))
    raw = []
    for _ in range(rng.randint(1, 3)):
        at = rng.choice(list(paths(obj)))
        edit = rng.randrange(4)
        if edit == 0:
            obj = replace(obj, at, random_value(rng))
        elif edit == 1:
            raw.append(rng.choice(HOSTILE_NUMBERS))
            obj = replace(obj, at, "@@%d@@" % (len(raw) - 1))
        elif edit == 2:
            node = obj
            for k in at:
                node = node[k]
            v = node
            for _ in range(rng.randint(60, 70) if rng.random() < 0.3 else rng.randint(1, 4)):
                v = [v]
            obj = replace(obj, at, v)
        else:
            node = obj
            for k in at:
                node = node[k]
            if isinstance(node, dict) and node:
                raw.append("dup")
                node["~~dup%d~~" % (len(raw) - 1)] = next(iter(node.values()))
    text = json.dumps(obj)
    for i, r in enumerate(raw):
        text = text.replace('"@@%d@@"' % i, r)
        marker = '"~~dup%d~~"' % i
        while marker in text:  # the object's first key, a second time
            pos = text.index(marker)
            depth, open_ = 0, pos
            while open_ > 0:
                open_ -= 1
                c = text[open_]
                if c in "}]":
                    depth += 1
                elif c in "[{":
                    if depth == 0 and c == "{":
                        break
                    depth -= 1
            key_end = text.index('"', open_ + 2)
            text = text[:pos] + text[open_ + 1:key_end + 1] + text[pos + len(marker):]
    if rng.random() < 0.15:
        text = text[:rng.randint(0, len(text))]
    if rng.random() < 0.05:
        text = "[" * rng.randint(1000, 100000)
    return text
