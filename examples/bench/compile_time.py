#!/usr/bin/env python3
"""compile_time.py — what including dsh costs a renderer's build.

Compiles, one at a time, at -O2 with g++ (what the renderer builds with):
  include    a file that only includes dsh/mpi/compositor.hpp
  rgba32f    one composite() call on an rgba32f partial
  rgba8      one composite() call on an rgba8 partial
  both       one call on each
  extern     `both` with DSH_EXTERN_COMPOSITOR defined: the calls only
  instances  the one file that then compiles the frame
             (dsh/mpi/compositor_instances.hpp, rgba32f, rgba16f and rgba8)
and prints wall seconds (the best of --repeat runs; the machine is shared)
and the increment of each over `include`. With --trace it also compiles
`rgba32f` with Clang's -ftime-trace and lists the function templates whose
instantiation took longest, summed over their arguments (the
instantiation fan-out), and the instantiations counted per template.

    python3 examples/bench/compile_time.py [--build build] [--repeat 3] [--trace]
"""
import argparse
import collections
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

HEAD = '#include "dsh/mpi/compositor.hpp"\n'
CALL = """
  {{
    dsh::image<dsh::{fmt}> partial(64, 64);
    const dsh::mpi::frame f = c.composite(partial, 0);
    ranks += f.stats.ranks;
  }}"""
MAIN = """
int main(int argc, char** argv) {{
  MPI_Init(&argc, &argv);
  int ranks = 0;
  {{
    dsh::mpi::compositor c(MPI_COMM_WORLD, {{.width = 64, .height = 64}});{calls}
  }}
  MPI_Finalize();
  return ranks;
}}
"""
EXTERN = "#define DSH_EXTERN_COMPOSITOR\n"
UNITS = {
    "include": HEAD + "int main() { return 0; }\n",
    "rgba32f": HEAD + MAIN.format(calls=CALL.format(fmt="rgba32f")),
    "rgba8": HEAD + MAIN.format(calls=CALL.format(fmt="rgba8")),
    "both": HEAD + MAIN.format(calls=CALL.format(fmt="rgba32f") + CALL.format(fmt="rgba8")),
    # DSH_EXTERN_COMPOSITOR: the call only, and the one file that compiles the frame.
    "extern": EXTERN + HEAD + MAIN.format(calls=CALL.format(fmt="rgba32f") + CALL.format(fmt="rgba8")),
    "instances": EXTERN + '#include "dsh/mpi/compositor_instances.hpp"\n',
}


def mpi_flags():
    return subprocess.run(["mpicxx", "--showme:compile"], check=True, capture_output=True, text=True).stdout.split()


def compile_seconds(cxx, flags, source, repeat):
    best = None
    for _ in range(repeat):
        t = time.perf_counter()
        subprocess.run([cxx, *flags, "-c", source, "-o", os.devnull], check=True)
        dt = time.perf_counter() - t
        best = dt if best is None else min(best, dt)
    return best


def trace(flags, source, work, top):
    clang = shutil.which("clang++-14") or shutil.which("clang++")
    if not clang:
        print("--trace: no clang++ (.ci/setup.sh installs clang-14)")
        return
    obj = os.path.join(work, "trace.o")
    subprocess.run([clang, *flags, "-ftime-trace", "-ftime-trace-granularity=100", "-c", source, "-o", obj], check=True)
    events = json.load(open(os.path.join(work, "trace.json")))["traceEvents"]
    by_template = collections.Counter()
    count = collections.Counter()
    total = {}
    for e in events:
        if e.get("name") == "InstantiateFunction":
            name = re.sub(r"<.*", "", e["args"]["detail"])  # the template, whatever its arguments
            by_template[name] += e["dur"]
            count[name] += 1
        elif e.get("name", "").startswith("Total "):
            total[e["name"][6:]] = e["dur"] / 1e6
    print(f"\nClang -ftime-trace of rgba32f (frontend {total.get('Frontend', 0):.2f} s, "
          f"backend {total.get('Backend', 0):.2f} s, instantiating functions {total.get('InstantiateFunction', 0):.2f} s):")
    print("  ms (inclusive)  instantiations  function template")
    for name, us in by_template.most_common(top):
        print(f"  {us / 1e3:13.0f}  {count[name]:14d}  {name[:110]}")


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--build", default=os.path.join(ROOT, "build"), help="build folder (for dsh/version.hpp)")
    ap.add_argument("--cxx", default="g++")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--trace", action="store_true")
    ap.add_argument("--top", type=int, default=25)
    a = ap.parse_args()
    generated = os.path.join(a.build, "include")
    if not os.path.exists(os.path.join(generated, "dsh", "version.hpp")):
        sys.exit(f"compile_time.py: {generated}/dsh/version.hpp missing: configure the build first (.ci/build.sh)")
    flags = ["-std=c++20", "-O2", "-DNDEBUG", f"-I{ROOT}/include", f"-I{generated}", *mpi_flags()]
    with tempfile.TemporaryDirectory() as work:
        seconds = {}
        for name, text in UNITS.items():
            src = os.path.join(work, name + ".cpp")
            open(src, "w").write(text)
            seconds[name] = compile_seconds(a.cxx, flags, src, a.repeat)
        version = subprocess.run([a.cxx, "--version"], capture_output=True, text=True).stdout.splitlines()[0]
        print(f"{version}, -O2, best of {a.repeat}:")
        for name, s in seconds.items():
            extra = "" if name == "include" else f"   (+{s - seconds['include']:.2f} s over the include)"
            print(f"  {name:8s} {s:6.2f} s{extra}")
        if a.trace:
            trace(flags, os.path.join(work, "rgba32f.cpp"), work, a.top)


if __name__ == "__main__":
    main()
