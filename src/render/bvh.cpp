// BVH writer (see bvh.h): hierarchy from the bone table, swing rotations from the bone directions.
#include "render/bvh.h"

#include <array>
#include <cmath>
#include <cstdio>
#include <sstream>

#include "common/atomic_file.h"
#include "common/error.h"

namespace ha2g {
namespace {

using Vec = std::array<double, 3>;
using Mat = std::array<std::array<double, 3>, 3>;

Vec sub(const Vec& a, const Vec& b) { return {a[0] - b[0], a[1] - b[1], a[2] - b[2]}; }
double dot(const Vec& a, const Vec& b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }
Vec cross(const Vec& a, const Vec& b) {
  return {a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]};
}
Vec normalized(const Vec& v) {
  double n = std::sqrt(dot(v, v));
  if (n < 1e-12) return {0, 1, 0};
  return {v[0] / n, v[1] / n, v[2] / n};
}
Mat identity() { return {{{1, 0, 0}, {0, 1, 0}, {0, 0, 1}}}; }
Mat mul(const Mat& a, const Mat& b) {
  Mat c{};
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j)
      for (int k = 0; k < 3; ++k) c[i][j] += a[i][k] * b[k][j];
  return c;
}
Mat transpose(const Mat& a) {
  Mat t{};
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) t[i][j] = a[j][i];
  return t;
}
Vec rotate(const Mat& m, const Vec& v) {
  return {dot(m[0], v), dot(m[1], v), dot(m[2], v)};
}

// The smallest rotation taking unit vector a to unit vector b (Rodrigues). For b ≈ −a any axis ⟂ a works.
Mat rotation_between(const Vec& a, const Vec& b) {
  Vec axis = cross(a, b);
  double s = std::sqrt(dot(axis, axis)), c = dot(a, b);
  if (s < 1e-9) {
    if (c > 0) return identity();
    Vec ref = std::fabs(a[0]) < 0.9 ? Vec{1, 0, 0} : Vec{0, 1, 0};
    axis = normalized(cross(a, ref));
    s = 0;
    c = -1;
  } else {
    axis = {axis[0] / s, axis[1] / s, axis[2] / s};
  }
  const double x = axis[0], y = axis[1], z = axis[2], t = 1 - c;
  return {{{t * x * x + c, t * x * y - s * z, t * x * z + s * y},
           {t * x * y + s * z, t * y * y + c, t * y * z - s * x},
           {t * x * z - s * y, t * y * z + s * x, t * z * z + c}}};
}

// M = Rz(a)·Rx(b)·Ry(c) → (a, b, c) in degrees (the channel order Zrotation Xrotation Yrotation).
Vec euler_zxy(const Mat& m) {
  constexpr double deg = 180.0 / M_PI;
  double sb = std::clamp(m[2][1], -1.0, 1.0);
  double b = std::asin(sb), a, c;
  if (std::fabs(sb) < 1 - 1e-9) {
    a = std::atan2(-m[0][1], m[1][1]);
    c = std::atan2(-m[2][0], m[2][2]);
  } else {  // gimbal lock: put everything into a
    a = std::atan2(m[1][0], m[0][0]);
    c = 0;
  }
  return {a * deg, b * deg, c * deg};
}

// Dataset axes (y down, z away) → BVH axes (y up, z toward the viewer).
Vec to_bvh(const Vec& v) { return {v[0], -v[1], -v[2]}; }

struct Node {
  std::string name;
  int parent = -1;         // node index
  Vec offset{0, 0, 0};     // in BVH units and axes
  int bone = -1;           // the bone whose direction this node's rotation sets, or −1
  Vec rest_dir{0, 1, 0};   // unit rest direction of that bone (BVH axes)
  std::vector<int> children;
};

// The node tree: one node per joint, plus a branch node per child bone of a multi-child joint.
std::vector<Node> build_nodes(const Skeleton& sk, double scale) {
  std::vector<std::vector<int>> child_bones(size_t(sk.n_joints));
  for (int b = 0; b < sk.n_bones(); ++b) child_bones[size_t(sk.bones[size_t(b)].parent)].push_back(b);
  std::vector<Node> nodes;
  auto rest = [&](int b) {
    const double* mv = &sk.mean_dir_vec[size_t(3 * b)];
    return normalized(to_bvh({mv[0], mv[1], mv[2]}));
  };
  std::function<int(int, int, Vec)> add_joint = [&](int joint, int parent, Vec offset) {
    int id = int(nodes.size());
    nodes.push_back({sk.joint_names[size_t(joint)], parent, offset, -1, {0, 1, 0}, {}});
    if (parent >= 0) nodes[size_t(parent)].children.push_back(id);
    const auto& cb = child_bones[size_t(joint)];
    if (cb.size() == 1) {
      int b = cb[0];
      nodes[size_t(id)].bone = b;
      nodes[size_t(id)].rest_dir = rest(b);
      Vec r = rest(b);
      double l = sk.bones[size_t(b)].length * scale;
      add_joint(sk.bones[size_t(b)].child, id, {r[0] * l, r[1] * l, r[2] * l});
    } else {
      for (int b : cb) {
        int br = int(nodes.size());
        const std::string child_name = sk.joint_names[size_t(sk.bones[size_t(b)].child)];
        nodes.push_back({sk.joint_names[size_t(joint)] + "." + child_name, id, {0, 0, 0}, b, rest(b), {}});
        nodes[size_t(id)].children.push_back(br);
        Vec r = rest(b);
        double l = sk.bones[size_t(b)].length * scale;
        add_joint(sk.bones[size_t(b)].child, br, {r[0] * l, r[1] * l, r[2] * l});
      }
    }
    return id;
  };
  add_joint(0, -1, {0, 0, 0});
  return nodes;
}

void fmt3(std::ostream& os, const Vec& v) {
  char buf[96];
  std::snprintf(buf, sizeof buf, "%.6f %.6f %.6f", v[0], v[1], v[2]);
  os << buf;
}

void write_hierarchy(std::ostream& os, const std::vector<Node>& nodes, int id, int depth) {
  std::string ind(size_t(depth), '\t');
  const Node& n = nodes[size_t(id)];
  os << ind << (n.parent < 0 ? "ROOT " : "JOINT ") << n.name << "\n" << ind << "{\n";
  os << ind << "\tOFFSET ";
  fmt3(os, n.offset);
  os << "\n";
  if (n.parent < 0)
    os << ind << "\tCHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n";
  else
    os << ind << "\tCHANNELS 3 Zrotation Xrotation Yrotation\n";
  if (n.children.empty()) {
    os << ind << "\tEnd Site\n" << ind << "\t{\n" << ind << "\t\tOFFSET 0.000000 0.000000 0.000000\n" << ind << "\t}\n";
  }
  for (int c : n.children) write_hierarchy(os, nodes, c, depth + 1);
  os << ind << "}\n";
}

// Depth-first order of the nodes = the order of their channels in each MOTION line.
void dfs_order(const std::vector<Node>& nodes, int id, std::vector<int>& out) {
  out.push_back(id);
  for (int c : nodes[size_t(id)].children) dfs_order(nodes, c, out);
}

}  // namespace

void write_bvh_stream(std::ostream& os, const Motion& m, const BvhOptions& opt) {
  require(m.skeleton && m.keypoints.defined() && m.n_frames() > 0, "bvh", "no motion to write");
  require(opt.scale > 0 && std::isfinite(opt.scale), "bvh", "scale must be positive");
  const Skeleton& sk = *m.skeleton;
  const std::vector<Node> nodes = build_nodes(sk, opt.scale);
  std::vector<int> order;
  dfs_order(nodes, 0, order);

  os << "HIERARCHY\n";
  write_hierarchy(os, nodes, 0, 0);
  const int64_t T = m.n_frames();
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.8f", 1.0 / m.fps);
  os << "MOTION\nFrames: " << T << "\nFrame Time: " << buf << "\n";

  torch::Tensor dirs = unit_directions(m).to(torch::kFloat64).contiguous();  // (T, B, 3)
  const double* d = dirs.data_ptr<double>();
  std::vector<Mat> global(nodes.size());
  for (int64_t t = 0; t < T; ++t) {
    std::string line;
    line.reserve(order.size() * 30 + 32);
    line += "0.000000 0.000000 0.000000";
    for (int id : order) {
      const Node& n = nodes[size_t(id)];
      const Mat parent_g = n.parent < 0 ? identity() : global[size_t(n.parent)];
      Mat local = identity();
      if (n.bone >= 0) {
        const double* v = d + (t * sk.n_bones() + n.bone) * 3;
        Vec target = normalized(to_bvh({v[0], v[1], v[2]}));
        // Swing in the parent's frame: where the parent carries the rest direction → the target.
        local = rotation_between(n.rest_dir, normalized(rotate(transpose(parent_g), target)));
      }
      global[size_t(id)] = mul(parent_g, local);
      Vec e = euler_zxy(local);
      std::snprintf(buf, sizeof buf, " %.6f %.6f %.6f", e[0], e[1], e[2]);
      line += buf;
    }
    os << line << "\n";
  }
}

std::string bvh_string(const Motion& m, const BvhOptions& opt) {
  std::ostringstream os;
  write_bvh_stream(os, m, opt);
  return os.str();
}

void write_bvh(const std::string& path, const Motion& m, const BvhOptions& opt) {
  // Streamed: a one-hour BVH is ~100 MB of text.
  write_file_atomic(path, [&](std::ostream& os) { write_bvh_stream(os, m, opt); });
}

}  // namespace ha2g
