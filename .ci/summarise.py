"""Print how long each part of the test run took, from pytest's JUnit XML."""

import sys
import xml.etree.ElementTree as ET
from collections import defaultdict

totals: dict[str, float] = defaultdict(float)
counts: dict[str, int] = defaultdict(int)
for case in ET.parse(sys.argv[1]).getroot().iter("testcase"):
    name = case.get("classname", "") + "." + case.get("name", "")
    if "test_browser" in name:
        part = "browser test"
    elif ".ipynb" in name or name.startswith("notebooks"):
        part = "notebooks (nbval): " + name.split("::")[0].split(".ipynb")[0].rsplit("/", 1)[-1]
    else:
        part = "unit tests"
    totals[part] += float(case.get("time", 0))
    counts[part] += 1
print("== time per part")
for part in sorted(totals, key=lambda p: (not p.startswith("unit"), p)):
    print(f"   {part:55s} {counts[part]:4d} tests {totals[part]:7.1f} s")
