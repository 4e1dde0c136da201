"""Checks that dsh's span kernels vectorize, at -O2 and at -O3, with GCC.

How: each kernel in kernels.cpp is compiled alone with -fopt-info-vec-optimized.
 * Marked loops (dsh/detail/blocks.hpp "// dsh-vectorize: decode" and
   "encode", dsh/detail/denormals.hpp "flush"): the report must say "loop
   vectorized" for each marked loop the kernel uses.
 * rgba8 encode on x86-64 is written with SSE2 intrinsics (blocks.hpp,
   "// dsh-sse2: encode-rgba8"), so it has no loop report either: kernels
   that use it must contain packed conversions and saturating packs
   (cvtps2dq and packuswb), and must not run the scalar "encode" loop.
 * rgba8 over rgba8 is integer SSE2 (dsh/detail/over_rgba8.hpp) and AVX2
   where the compiler targets it: its kernel must contain 16-bit multiplies,
   saturating packs and saturating byte adds (pmullw, packuswb, paddusb; with
   -mavx2 on ymm registers) and no float multiply at all.
 * The over step is written with GCC/Clang vector types (one pixel per 128-bit
   vector), so there is no loop report for it; instead the kernel's assembly
   must contain packed float multiplies and adds (mulps/addps, or vmulps/vaddps)
   and no scalar float multiply or add (mulss/addss).

usage: check_vectorized.py CXX INCLUDE_DIR kernels.cpp
"""
import os
import re
import subprocess
import sys
import tempfile

cxx, include, source = sys.argv[1:4]
# Marked loops: "// dsh-vectorize: <name>" at the end of a line of these headers.
marked = {}  # name -> (file name, line)
for header in ("blocks.hpp", "denormals.hpp"):
    for number, line in enumerate(open(os.path.join(include, "dsh", "detail", header)), 1):
        m = re.search(r"// dsh-vectorize: (\w+)$", line.rstrip())
        if m:
            marked[m.group(1)] = (header, number)
if sorted(marked) != ["decode", "encode", "flush"]:
    sys.exit("expected decode and encode loops marked in blocks.hpp and a flush loop in denormals.hpp, found %s" % marked)
sse2_marked = any(line.rstrip().endswith("// dsh-sse2: encode-rgba8")
                  for line in open(os.path.join(include, "dsh", "detail", "blocks.hpp")))
if not sse2_marked:
    sys.exit("expected the SSE2 rgba8 encode loop marked '// dsh-sse2: encode-rgba8' in blocks.hpp")

# kernel id -> (name, conversion loops it must run vectorized, has an over step, extra flags)
kernels = {
    1: ("over_into_back rgba32f -> rgba32f", [], True, []),
    2: ("over_into_back rgba16f -> rgba32f", ["decode"], True, []),
    3: ("over_into_back rgba8 -> rgba32f", ["decode"], True, []),
    4: ("over_into_front rgba32f <- rgba16f", ["decode"], True, []),
    5: ("over_into_back rgba16f -> rgba16f", ["decode", "encode"], True, []),
    6: ("over_into_back rgba8 -> rgba8", ["integer-over-rgba8"], False, []),
    7: ("convert rgba32f -> rgba16f", ["encode"], False, []),
    8: ("convert rgba32f -> rgba8", ["encode-rgba8"], False, []),
    9: ("copy flushing subnormals rgba32f", ["flush"], False, []),
    10: ("over_into_back rgba8 -> rgba8 -mavx2", ["integer-over-rgba8-avx2"], False, ["-mavx2"]),
}

failed = False
for level in ("-O2", "-O3"):
    for kid, (name, loops, has_over, extra) in kernels.items():
        with tempfile.TemporaryDirectory() as tmp:
            asm = os.path.join(tmp, "k.s")
            cmd = [cxx, "-std=c++20", level, "-DNDEBUG", "-DDSH_KERNEL=%d" % kid, "-I", include, "-S", "-o", asm,
                   source, "-fopt-info-vec-optimized"] + extra
            r = subprocess.run(cmd, capture_output=True, text=True)
            if r.returncode != 0:
                sys.exit("compile failed: %s\n%s" % (" ".join(cmd), r.stderr))
            notes = []
            text = open(asm).read()
            for loop in loops:
                if loop.startswith("integer-over-rgba8"):
                    reg = r"%ymm" if loop.endswith("avx2") else r"%xmm"
                    found = {op: bool(re.search(r"\bv?%s\b[^\n]*%s" % (op, reg), text))
                             for op in ("pmullw", "packuswb", "paddusb")}
                    floats = bool(re.search(r"\bv?mul[ps][sd]\b", text))
                    ok = all(found.values()) and not floats
                    notes.append("integer over %s" % ("on %s: pmullw/packuswb/paddusb" % reg if ok else
                                                      "NOT INTEGER SIMD (%s, float multiply=%s)" % (found, floats)))
                    failed |= not ok
                    continue
                if loop == "encode-rgba8":
                    packed = bool(re.search(r"\bv?cvtps2dq\b", text)) and bool(re.search(r"\bv?packuswb\b", text))
                    scalar_loop = re.search(r"blocks\.hpp:%d:\d+: optimized: loop vectorized" % marked["encode"][1], r.stderr)
                    ok = packed and not scalar_loop
                    notes.append("rgba8 encode " + ("SSE2 cvtps2dq/packuswb" if ok else
                                                    "NOT SSE2 (packed=%s, scalar loop=%s)" % (packed, bool(scalar_loop))))
                    failed |= not ok
                    continue
                pattern = r"%s:%d:\d+: optimized: loop vectorized using (\d+) byte vectors" % (re.escape(marked[loop][0]),
                                                                                         marked[loop][1])
                sizes = sorted(set(re.findall(pattern, r.stderr)))
                notes.append("%s loop %s" % (loop, ("vectorized (%s-byte)" % "/".join(sizes)) if sizes else "NOT VECTORIZED"))
                failed |= not sizes
            if has_over:
                packed = bool(re.search(r"\bv?mulps\b", text)) and bool(re.search(r"\bv?addps\b", text))
                scalar = bool(re.search(r"\bv?(mul|add)ss\b", text))
                notes.append("over step " + ("packed mulps/addps" if packed and not scalar
                                             else "NOT PACKED (packed=%s, scalar=%s)" % (packed, scalar)))
                failed |= not packed or scalar
            print("%s %-36s %s" % (level, name, "; ".join(notes)))
print("FAILED" if failed else "all kernels vectorized at -O2 and -O3")
sys.exit(1 if failed else 0)
