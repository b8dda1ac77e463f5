// 3-D rotations in double precision for skeletons: axis-angle, Euler angles in any BVH channel order,
// the minimal rotation between two directions, swing/twist about an axis.
#pragma once
#include <array>
#include <string>

namespace ha2g::motion {

using Vec3 = std::array<double, 3>;
using Mat3 = std::array<std::array<double, 3>, 3>;  // row-major; acts on column vectors

inline Vec3 operator+(const Vec3& a, const Vec3& b) { return {a[0] + b[0], a[1] + b[1], a[2] + b[2]}; }
inline Vec3 operator-(const Vec3& a, const Vec3& b) { return {a[0] - b[0], a[1] - b[1], a[2] - b[2]}; }
inline Vec3 operator*(double s, const Vec3& a) { return {s * a[0], s * a[1], s * a[2]}; }
inline double dot(const Vec3& a, const Vec3& b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }
inline Vec3 cross(const Vec3& a, const Vec3& b) {
  return {a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]};
}
double norm(const Vec3& v);
// v / |v|; `fallback` when |v| < 1e-12.
Vec3 normalized(const Vec3& v, const Vec3& fallback = {0, 1, 0});

Mat3 identity3();
Mat3 mul(const Mat3& a, const Mat3& b);
Mat3 transpose(const Mat3& a);
Vec3 rotate(const Mat3& m, const Vec3& v);

// Rotation by `angle` radians about the unit `axis` (Rodrigues).
Mat3 axis_angle(const Vec3& axis, double angle);
// SMPL-X convention: the rotation vector r (axis · angle in radians).
Mat3 rotation_vector(const Vec3& r);
// Rotation about coordinate axis 0 (x), 1 (y) or 2 (z).
Mat3 axis_rotation(int axis, double radians);

// An Euler order as BVH channels list it: three axis indices, e.g. "ZXY" = {2, 0, 1}. The matrix is the
// product in channel order, R = R_a(α)·R_b(β)·R_c(γ), the convention of BVH readers (Blender, three.js).
struct EulerOrder {
  std::array<int, 3> axes{2, 0, 1};
  std::string name() const;  // "ZXY"
};
// "ZXY", "xyz", ... → order; false when not a permutation of X, Y, Z.
bool parse_euler_order(const std::string& s, EulerOrder& out);
Mat3 euler_to_matrix(const EulerOrder& order, const Vec3& degrees);  // degrees in channel order
// The angles (degrees, in channel order) of a rotation matrix; the middle angle is in [−90, 90]; at gimbal
// lock the last angle is 0.
Vec3 matrix_to_euler(const EulerOrder& order, const Mat3& m);

// The smallest rotation taking unit vector a to unit vector b. For b ≈ −a: a half turn about an axis ⟂ a.
Mat3 rotation_between(const Vec3& a, const Vec3& b);
// The angle (radians) of the rotation about unit `axis` that best turns the directions `from[i]` into `to[i]`
// (both projected onto the plane ⟂ axis, weighted by their projected lengths). 0 when nothing constrains it.
double best_twist(const Vec3& axis, const Vec3* from, const Vec3* to, int n);

// The rotation R minimising Σ |R·from[i] − to[i]|² (Horn's quaternion method; callers centre the points
// when they want an orientation fit of two point sets). The identity when n == 0.
Mat3 best_rotation(const Vec3* from, const Vec3* to, int n);

// Angle of a rotation matrix in radians (0..π).
double rotation_angle(const Mat3& m);

}  // namespace ha2g::motion
