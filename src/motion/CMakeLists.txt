# Motion files of the outside world: BVH (any hierarchy), SMPL-X .npz (BEAT2/EMAGE/AMASS), joint maps,
# forward kinematics and retargeting onto any BVH character.
ha2g_add_lib(ha2g_motion SOURCES rotation.cpp bvh.cpp keypoints.cpp smplx.cpp smplx_tables.cpp joint_map.cpp
  retarget.cpp convert.cpp
  DEPS ha2g_skeleton ha2g_io ha2g_common yaml-cpp)
