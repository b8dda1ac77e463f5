#!/usr/bin/env python3
"""Developer tool: regenerates src/motion/smplx_tables.cpp from shared/ha2g/smplx_rest_skeleton.json.
The product never runs this; the generated file is committed."""
import json, sys
src = sys.argv[1] if len(sys.argv) > 1 else "../shared/ha2g/smplx_rest_skeleton.json"
d = json.load(open(src))
names, parents, offsets, lms = d["joint_names"], d["parents"], d["offsets"], d["landmarks"]
assert len(names) == len(parents) == len(offsets) == 55 and len(lms) == 5
sel = d["ted_expressive_selection"]
assert sel[:38] == [9, 12] + list(range(16, 22)) + list(range(25, 55)), sel
def v3(v): return "{" + ", ".join(repr(float(x)) for x in v) + "}"
out = ["// SMPL-X rest skeleton generated from shared/ha2g/smplx_rest_skeleton.json by scripts/gen_smplx_tables.py — do not edit.",
       "// " + d["description"][:300].replace("\n", " ") + ("…" if len(d["description"]) > 300 else ""),
       '#include "motion/smplx_tables.h"', "", "namespace ha2g::motion::tables {", "",
       "const char* const smplx_joint_names[55] = {" + ", ".join('"%s"' % n for n in names) + "};",
       "const int smplx_parents[55] = {" + ", ".join(str(p) for p in parents) + "};",
       "const double smplx_rest_offsets[55][3] = {" + ", ".join(v3(o) for o in offsets) + "};",
       "const double smplx_rest_landmarks[5][3] = {" + ", ".join(v3(o) for o in lms) + "};",
       "", "}  // namespace ha2g::motion::tables"]
open("src/motion/smplx_tables.cpp", "w").write("\n".join(out) + "\n")
