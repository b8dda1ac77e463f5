// Raw SMPL-X rest-skeleton tables (generated into smplx_tables.cpp by scripts/gen_smplx_tables.py).
#pragma once

namespace ha2g::motion::tables {
extern const char* const smplx_joint_names[55];
extern const int smplx_parents[55];
extern const double smplx_rest_offsets[55][3];    // metres, from the parent, in the parent's rest frame (y up)
extern const double smplx_rest_landmarks[5][3];   // nose, right eye, left eye, right ear, left ear in the head frame
}  // namespace ha2g::motion::tables
