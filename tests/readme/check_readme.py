"""Checks that README.md's usage example is examples/01-quickstart/main.cpp verbatim.

The README marks the example with <!-- quickstart:begin --> and <!-- quickstart:end -->
around a ```cpp block; the ctest "examples: quickstart runs" compiles and runs the file.
"""
import re
import sys

readme, source = open(sys.argv[1]).read(), open(sys.argv[2]).read()
m = re.search(r"<!-- quickstart:begin -->\s*```cpp\n(.*?)```\s*<!-- quickstart:end -->", readme, re.S)
if not m:
    sys.exit("README.md: no ```cpp block between <!-- quickstart:begin --> and <!-- quickstart:end -->")
if m.group(1) != source:
    sys.exit("README.md usage example differs from " + sys.argv[2] + "; copy the file into the README")
print("README usage example matches", sys.argv[2])
