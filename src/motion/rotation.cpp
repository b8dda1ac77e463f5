// Rotation helpers (see rotation.h).
#include "motion/rotation.h"

#include <algorithm>
#include <cctype>
#include <cmath>

namespace ha2g::motion {

double norm(const Vec3& v) { return std::sqrt(dot(v, v)); }

Vec3 normalized(const Vec3& v, const Vec3& fallback) {
  const double n = norm(v);
  if (!(n >= 1e-12)) return fallback;
  return {v[0] / n, v[1] / n, v[2] / n};
}

Mat3 identity3() { return {{{1, 0, 0}, {0, 1, 0}, {0, 0, 1}}}; }

Mat3 mul(const Mat3& a, const Mat3& b) {
  Mat3 c{};
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) c[i][j] = a[i][0] * b[0][j] + a[i][1] * b[1][j] + a[i][2] * b[2][j];
  return c;
}

Mat3 transpose(const Mat3& a) {
  Mat3 t{};
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) t[i][j] = a[j][i];
  return t;
}

Vec3 rotate(const Mat3& m, const Vec3& v) { return {dot(m[0], v), dot(m[1], v), dot(m[2], v)}; }

Mat3 axis_angle(const Vec3& axis, double angle) {
  const double c = std::cos(angle), s = std::sin(angle), t = 1 - c;
  const double x = axis[0], y = axis[1], z = axis[2];
  return {{{t * x * x + c, t * x * y - s * z, t * x * z + s * y},
           {t * x * y + s * z, t * y * y + c, t * y * z - s * x},
           {t * x * z - s * y, t * y * z + s * x, t * z * z + c}}};
}

Mat3 rotation_vector(const Vec3& r) {
  const double angle = norm(r);
  // Below 1e-12 rad the rotation is the identity to double precision (and the axis is undefined).
  if (angle < 1e-12) return identity3();
  return axis_angle({r[0] / angle, r[1] / angle, r[2] / angle}, angle);
}

Mat3 axis_rotation(int axis, double radians) {
  Vec3 a{0, 0, 0};
  a[size_t(axis)] = 1;
  return axis_angle(a, radians);
}

std::string EulerOrder::name() const {
  std::string s;
  for (int a : axes) s.push_back(char('X' + a));
  return s;
}

bool parse_euler_order(const std::string& s, EulerOrder& out) {
  if (s.size() != 3) return false;
  bool seen[3] = {false, false, false};
  for (size_t i = 0; i < 3; ++i) {
    const int a = std::toupper(static_cast<unsigned char>(s[i])) - 'X';
    if (a < 0 || a > 2 || seen[a]) return false;
    seen[a] = true;
    out.axes[i] = a;
  }
  return true;
}

Mat3 euler_to_matrix(const EulerOrder& order, const Vec3& degrees) {
  constexpr double rad = M_PI / 180.0;
  Mat3 m = axis_rotation(order.axes[0], degrees[0] * rad);
  m = mul(m, axis_rotation(order.axes[1], degrees[1] * rad));
  return mul(m, axis_rotation(order.axes[2], degrees[2] * rad));
}

Vec3 matrix_to_euler(const EulerOrder& order, const Mat3& m) {
  // R = R_i(α)·R_j(β)·R_k(γ) with i, j, k distinct; `sign` is +1 for cyclic orders (XYZ, YZX, ZXY).
  const int i = order.axes[0], j = order.axes[1], k = order.axes[2];
  const double sign = (j == (i + 1) % 3) ? 1.0 : -1.0;
  constexpr double deg = 180.0 / M_PI;
  const double sb = std::clamp(sign * m[size_t(i)][size_t(k)], -1.0, 1.0);
  const double b = std::asin(sb);
  double a, c;
  if (std::fabs(sb) < 1 - 1e-12) {
    a = std::atan2(-sign * m[size_t(j)][size_t(k)], m[size_t(k)][size_t(k)]);
    c = std::atan2(-sign * m[size_t(i)][size_t(j)], m[size_t(i)][size_t(i)]);
  } else {
    // Gimbal lock: α and γ turn about the same axis; put it all into α.
    a = std::atan2(sign * m[size_t(k)][size_t(j)], m[size_t(j)][size_t(j)]);
    c = 0;
  }
  return {a * deg, b * deg, c * deg};
}

Mat3 rotation_between(const Vec3& a, const Vec3& b) {
  Vec3 axis = cross(a, b);
  const double s = norm(axis), c = dot(a, b);
  if (s < 1e-12) {
    if (c > 0) return identity3();
    const Vec3 ref = std::fabs(a[0]) < 0.9 ? Vec3{1, 0, 0} : Vec3{0, 1, 0};
    return axis_angle(normalized(cross(a, ref)), M_PI);
  }
  return axis_angle({axis[0] / s, axis[1] / s, axis[2] / s}, std::atan2(s, c));
}

double best_twist(const Vec3& axis, const Vec3* from, const Vec3* to, int n) {
  double sn = 0, cs = 0;
  for (int i = 0; i < n; ++i) {
    const Vec3 p = from[i] - dot(from[i], axis) * axis;
    const Vec3 q = to[i] - dot(to[i], axis) * axis;
    sn += dot(axis, cross(p, q));
    cs += dot(p, q);
  }
  if (std::fabs(sn) < 1e-15 && std::fabs(cs) < 1e-15) return 0.0;
  return std::atan2(sn, cs);
}

Mat3 best_rotation(const Vec3* from, const Vec3* to, int n) {
  if (n <= 0) return identity3();
  double S[3][3] = {{0, 0, 0}, {0, 0, 0}, {0, 0, 0}};
  for (int i = 0; i < n; ++i)
    for (int a = 0; a < 3; ++a)
      for (int b = 0; b < 3; ++b) S[a][b] += from[i][size_t(a)] * to[i][size_t(b)];
  // The unit quaternion maximising qᵀNq is N's eigenvector of the largest eigenvalue.
  double N[4][4] = {{S[0][0] + S[1][1] + S[2][2], S[1][2] - S[2][1], S[2][0] - S[0][2], S[0][1] - S[1][0]},
                    {S[1][2] - S[2][1], S[0][0] - S[1][1] - S[2][2], S[0][1] + S[1][0], S[2][0] + S[0][2]},
                    {S[2][0] - S[0][2], S[0][1] + S[1][0], -S[0][0] + S[1][1] - S[2][2], S[1][2] + S[2][1]},
                    {S[0][1] - S[1][0], S[2][0] + S[0][2], S[1][2] + S[2][1], -S[0][0] - S[1][1] + S[2][2]}};
  double V[4][4] = {{1, 0, 0, 0}, {0, 1, 0, 0}, {0, 0, 1, 0}, {0, 0, 0, 1}};
  // Cyclic Jacobi sweeps: a 4×4 symmetric matrix converges to double precision in a handful.
  for (int sweep = 0; sweep < 50; ++sweep) {
    double off = 0;
    for (int p = 0; p < 4; ++p)
      for (int q = p + 1; q < 4; ++q) off += N[p][q] * N[p][q];
    if (off < 1e-30) break;
    for (int p = 0; p < 4; ++p)
      for (int q = p + 1; q < 4; ++q) {
        if (std::fabs(N[p][q]) < 1e-300) continue;
        const double theta = (N[q][q] - N[p][p]) / (2 * N[p][q]);
        const double t = (theta >= 0 ? 1.0 : -1.0) / (std::fabs(theta) + std::sqrt(theta * theta + 1));
        const double c = 1 / std::sqrt(t * t + 1), s = t * c;
        for (int k = 0; k < 4; ++k) {
          const double a = N[k][p], b = N[k][q];
          N[k][p] = c * a - s * b;
          N[k][q] = s * a + c * b;
        }
        for (int k = 0; k < 4; ++k) {
          const double a = N[p][k], b = N[q][k];
          N[p][k] = c * a - s * b;
          N[q][k] = s * a + c * b;
        }
        for (int k = 0; k < 4; ++k) {
          const double a = V[k][p], b = V[k][q];
          V[k][p] = c * a - s * b;
          V[k][q] = s * a + c * b;
        }
      }
  }
  int best = 0;
  for (int k = 1; k < 4; ++k)
    if (N[k][k] > N[best][best]) best = k;
  double w = V[0][best], x = V[1][best], y = V[2][best], z = V[3][best];
  const double len = std::sqrt(w * w + x * x + y * y + z * z);
  w /= len, x /= len, y /= len, z /= len;
  return {{{w * w + x * x - y * y - z * z, 2 * (x * y - w * z), 2 * (x * z + w * y)},
           {2 * (x * y + w * z), w * w - x * x + y * y - z * z, 2 * (y * z - w * x)},
           {2 * (x * z - w * y), 2 * (y * z + w * x), w * w - x * x - y * y + z * z}}};
}

double rotation_angle(const Mat3& m) {
  const double c = std::clamp((m[0][0] + m[1][1] + m[2][2] - 1) / 2, -1.0, 1.0);
  return std::acos(c);
}

}  // namespace ha2g::motion
