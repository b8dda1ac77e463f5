#!/usr/bin/env python3
"""Developer tool: regenerates src/skeleton/tables.cpp from shared/ha2g/constants.json.
The product never runs this; the generated file is committed."""
import json, sys
src = sys.argv[1] if len(sys.argv) > 1 else "../shared/ha2g/constants.json"
d = json.load(open(src))
def fl(v): return ", ".join(repr(float(x)) for x in v)
out = ["// Skeleton tables generated from shared/ha2g/constants.json by scripts/gen_skeleton_tables.py — do not edit.",
       '#include "skeleton/tables.h"', "", "namespace ha2g::tables {", ""]
for name, key_dv, key_mp, key_ap in [("ted_expressive", "mean_dir_vec_126", "mean_pose_129", "angle_pairs_41"),
                                     ("ted_gesture", "mean_dir_vec_27", "mean_pose_30", "angle_pairs")]:
    s = d[name]
    bones = s["dir_vec_pairs_parent_child_length"]
    out.append(f"const BoneRow {name}_bones[] = {{" + ", ".join(f"{{{p}, {c}, {l!r}}}" for p, c, l in bones) + "};")
    out.append(f"const double {name}_mean_dir_vec[] = {{{fl(s[key_dv])}}};")
    out.append(f"const double {name}_mean_pose[] = {{{fl(s[key_mp])}}};")
    out.append(f"const int {name}_angle_pairs[][2] = {{" + ", ".join(f"{{{a}, {b}}}" for a, b in s[key_ap]) + "};")
    for k in ["avg_angle", "var_angle", "change_angle"]:
        out.append(f"const double {name}_{k}[] = {{{fl(s[k])}}};")
    lv = s["level_bone_indices"]
    for i in sorted(lv, key=int):
        out.append(f"const int {name}_level{i}[] = {{" + ", ".join(str(x) for x in lv[i]) + "};")
    out.append(f"const LevelRow {name}_levels[] = {{" + ", ".join(f"{{{name}_level{i}, {len(lv[i])}}}" for i in sorted(lv, key=int)) + "};")
    out.append(f"const SkeletonTable {name} = {{{len(bones)}, {name}_bones, {name}_mean_dir_vec, {len(s[key_dv])}, {name}_mean_pose, {len(s[key_mp])}, "
               f"{name}_angle_pairs, {len(s[key_ap])}, {name}_avg_angle, {name}_var_angle, {name}_change_angle, {name}_levels, {len(lv)}}};")
    out.append("")
out.append("}  // namespace ha2g::tables")
open("src/skeleton/tables.cpp", "w").write("\n".join(out) + "\n")
