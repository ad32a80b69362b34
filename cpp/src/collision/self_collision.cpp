#include "dshumanoid/collision/self_collision.hpp"

#include <fcl/geometry/shape/box.h>
#include <fcl/geometry/shape/capsule.h>
#include <fcl/geometry/shape/convex.h>
#include <fcl/geometry/shape/cylinder.h>
#include <fcl/geometry/shape/sphere.h>
#include <fcl/broadphase/broadphase_dynamic_AABB_tree.h>
#include <fcl/narrowphase/collision.h>
#include <fcl/narrowphase/collision_object.h>
#include <fcl/narrowphase/detail/convexity_based_algorithm/gjk_libccd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <limits>
#include <random>
#include <sstream>
#include <stdexcept>
#include <unordered_map>

#include "dshumanoid/model/kinematics.hpp"
#include "dshumanoid/model/urdf_loader.hpp"

// Geometry choice, measured on the iCub 2.5 (39 objects, 2000 random configurations, this machine):
// exact hulls (15921 vertices) in_collision 4.4 us mean (8 us on collision-free ones), min_distance(1) 35-45 us;
// 2 mm simplified hulls (3694 vertices, +1.3% volume) 2.9 / 23 us; fitted capsules 1.7 / 7 us but +90% volume
// and 50 (not 33) pairs lost to overlap at neutral -> exact convex hulls (hull_tolerance = 0) by default.
// Solver choice: FCL's GJK "indep" (fcl::detail::GJK on MinkowskiDiff, linear-scan Convex support) took
// 8 us per hull pair (15 us for the 234-vertex chest) and its EPA gave 8.6 cm where a 200k-direction search
// gives 1.35 cm; plain FCL (AABB tree + fcl::collide, libccd) takes 52 us mean / 93 us collision-free.

namespace dshumanoid {

namespace fs = std::filesystem;

// ------------------------------------------------------------------------------ internals

struct CollisionModel::Impl {
  std::vector<std::shared_ptr<fcl::ShapeBased>> shapes;  // (nobjects), in the shape frame
  // Convex objects: the fcl::Convexd vertices and their hull graph (CSR), for the supports.
  std::vector<std::shared_ptr<const std::vector<Eigen::Vector3d>>> vertices;  // shared with the Convexd
  std::vector<std::vector<int>> adjacency_start, adjacency;
  std::vector<Eigen::Vector3d> interior;  // a point inside each shape (shape frame), for MPR
  unsigned int gjk_max_iterations = 128;
  double gjk_tolerance = 1e-9;
};

struct CollisionData::Impl {
  std::vector<int> last_vertex;  // warm start of each convex object's support walk
  // Per object pair, the last distance computed and both objects' placements then: a distance is
  // 1-Lipschitz in each object's motion, so it is at least that distance less how far any point of
  // either object moved since (|centre shift| + chord of the rotation x radius): a lower bound
  // tighter than the bounding spheres' for pairs that were far apart and moved little.
  struct PairMemory {
    bool valid = false;
    double distance = 0.0;  // [m]
    Eigen::Vector3d centre_a, centre_b;
    Eigen::Matrix3d R_a, R_b;
  };
  std::vector<PairMemory> pair_memory;
};

namespace {

std::atomic<uint64_t> g_next_model_id{1};

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// ---- FNV-1a 64 for the cache key
struct Hasher {
  uint64_t h = 1469598103934665603ull;
  void bytes(const void* p, size_t n) {
    const auto* c = static_cast<const unsigned char*>(p);
    for (size_t i = 0; i < n; ++i) h = (h ^ c[i]) * 1099511628211ull;
  }
  void str(const std::string& s) {
    const uint64_t n = s.size();
    bytes(&n, sizeof n);
    bytes(s.data(), s.size());
  }
  template <typename T>
  void pod(const T& v) {
    bytes(&v, sizeof v);
  }
  void mat(const Eigen::Ref<const Eigen::MatrixXd>& m) {
    for (Eigen::Index i = 0; i < m.size(); ++i) pod(m.data()[i]);
  }
};

// ---- closest points of two segments p1 + s d1, p2 + t d2 (s, t in [0, 1]); Ericson, RTCD 5.1.9
void closest_segment_points(const Eigen::Vector3d& p1, const Eigen::Vector3d& q1, const Eigen::Vector3d& p2,
                            const Eigen::Vector3d& q2, Eigen::Vector3d& c1, Eigen::Vector3d& c2) {
  const Eigen::Vector3d d1 = q1 - p1, d2 = q2 - p2, r = p1 - p2;
  const double a = d1.squaredNorm(), e = d2.squaredNorm(), f = d2.dot(r);
  const double eps = 1e-300;
  double s, t;
  if (a <= eps && e <= eps) {
    s = t = 0;
  } else if (a <= eps) {
    s = 0;
    t = std::clamp(f / e, 0.0, 1.0);
  } else {
    const double c = d1.dot(r);
    if (e <= eps) {
      t = 0;
      s = std::clamp(-c / a, 0.0, 1.0);
    } else {
      const double b = d1.dot(d2), denom = a * e - b * b;
      s = denom > 0 ? std::clamp((b * f - c * e) / denom, 0.0, 1.0) : 0.0;
      t = (b * s + f) / e;
      if (t < 0) {
        t = 0;
        s = std::clamp(-c / a, 0.0, 1.0);
      } else if (t > 1) {
        t = 1;
        s = std::clamp((b - c) / a, 0.0, 1.0);
      }
    }
  }
  c1 = p1 + s * d1;
  c2 = p2 + t * d2;
}

// ---- 2D minimum enclosing circle (Welzl, iterative, expected linear time)
struct Circle {
  Eigen::Vector2d c;
  double r;
};

Circle circle_two(const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
  return {0.5 * (a + b), 0.5 * (a - b).norm()};
}

Circle circle_three(const Eigen::Vector2d& a, const Eigen::Vector2d& b, const Eigen::Vector2d& c) {
  const Eigen::Vector2d ab = b - a, ac = c - a;
  const double d = 2 * (ab.x() * ac.y() - ab.y() * ac.x());
  if (std::abs(d) < 1e-300) {  // collinear: the widest pair
    Circle best = circle_two(a, b);
    for (const Circle& cand : {circle_two(a, c), circle_two(b, c)})
      if (cand.r > best.r) best = cand;
    return best;
  }
  const double ab2 = ab.squaredNorm(), ac2 = ac.squaredNorm();
  const Eigen::Vector2d u((ac.y() * ab2 - ab.y() * ac2) / d, (ab.x() * ac2 - ac.x() * ab2) / d);
  return {a + u, u.norm()};
}

Circle min_enclosing_circle(std::vector<Eigen::Vector2d> p) {
  std::mt19937 rng(12345);
  std::shuffle(p.begin(), p.end(), rng);
  const double tol = 1e-12;
  auto inside = [&](const Circle& c, const Eigen::Vector2d& q) { return (q - c.c).norm() <= c.r * (1 + tol) + tol; };
  Circle c{p[0], 0};
  for (size_t i = 1; i < p.size(); ++i) {
    if (inside(c, p[i])) continue;
    c = {p[i], 0};
    for (size_t j = 0; j < i; ++j) {
      if (inside(c, p[j])) continue;
      c = circle_two(p[i], p[j]);
      for (size_t k = 0; k < j; ++k)
        if (!inside(c, p[k])) c = circle_three(p[i], p[j], p[k]);
    }
  }
  return c;
}

// Capsule around points (body frame): tries the principal axes and the body axes, keeps the one of
// least volume. Returns body_T_capsule (capsule axis = z) and (radius, segment length).
void fit_capsule(const std::vector<Eigen::Vector3d>& pts, Eigen::Isometry3d& body_T_capsule, double& radius,
                 double& length) {
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const auto& p : pts) mean += p;
  mean /= static_cast<double>(pts.size());
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  for (const auto& p : pts) cov += (p - mean) * (p - mean).transpose();
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(cov);
  std::vector<Eigen::Vector3d> axes;
  for (int k = 0; k < 3; ++k) axes.push_back(eig.eigenvectors().col(k).normalized());
  for (int k = 0; k < 3; ++k) axes.push_back(Eigen::Vector3d::Unit(k));
  double best_volume = kInf;
  for (const auto& u : axes) {
    // Orthonormal frame (e1, e2, u).
    Eigen::Vector3d e1 = u.unitOrthogonal(), e2 = u.cross(e1);
    std::vector<Eigen::Vector2d> proj;
    proj.reserve(pts.size());
    for (const auto& p : pts) proj.emplace_back(e1.dot(p), e2.dot(p));
    const Circle circle = min_enclosing_circle(proj);
    const double R = circle.r * (1 + 1e-12) + 1e-12;
    double lo = kInf, hi = -kInf;  // segment end-points along u
    for (size_t i = 0; i < pts.size(); ++i) {
      const double t = u.dot(pts[i]);
      const double r2 = (proj[i] - circle.c).squaredNorm();
      const double h = std::sqrt(std::max(0.0, R * R - r2));
      lo = std::min(lo, t + h);
      hi = std::max(hi, t - h);
    }
    double rad = R, a = lo, b = hi;
    if (b < a) a = b = 0.5 * (lo + hi);  // a sphere covers everything
    const double L = b - a;
    // Points are covered by construction when b >= a; with a == b re-grow the radius to be sure.
    const Eigen::Vector3d centre = circle.c.x() * e1 + circle.c.y() * e2 + 0.5 * (a + b) * u;
    if (L == 0) {
      for (const auto& p : pts) rad = std::max(rad, (p - centre).norm() * (1 + 1e-12));
    }
    const double volume = M_PI * rad * rad * L + 4.0 / 3.0 * M_PI * rad * rad * rad;
    if (volume < best_volume) {
      best_volume = volume;
      Eigen::Matrix3d R3;
      R3.col(0) = e1;
      R3.col(1) = e2;
      R3.col(2) = u;
      body_T_capsule = Eigen::Isometry3d::Identity();
      body_T_capsule.linear() = R3;
      body_T_capsule.translation() = centre;
      radius = rad;
      length = L;
    }
  }
}


// ---- support functions for libccd (through FCL's fcl::detail::GJKCollide / GJKSignedDistance).
// FCL's own Convex support is a linear scan over the vertices (~3 ns per vertex and call: 15 us
// per GJK on the 234-vertex chest hull) or, on its libccd path, an edge walk that allocates a
// visited array on every call. Ours walks the hull's vertex graph uphill from the vertex found by
// the previous call on the same object (warm start kept in CollisionData), without allocation.
struct CcdObject {
  const CollisionModel* model;
  CollisionData* data;
  int object;
};

Eigen::Vector3d local_support(const CollisionModel& model, CollisionData& data, int o, const Eigen::Vector3d& d) {
  const CollisionObject& obj = model.objects[o];
  switch (obj.type) {
    case CollisionObject::Type::Convex: {
      const auto& verts = *model.impl->vertices[o];
      const auto& start = model.impl->adjacency_start[o];
      const auto& adj = model.impl->adjacency[o];
      int& cur = data.impl->last_vertex[o];
      double best = d.dot(verts[cur]);
      for (;;) {
        int next = -1;
        for (int k = start[cur]; k < start[cur + 1]; ++k) {
          const double v = d.dot(verts[adj[k]]);
          if (v > best) {
            best = v;
            next = adj[k];
          }
        }
        if (next < 0) break;
        cur = next;
      }
      return verts[cur];
    }
    case CollisionObject::Type::Box:
      return 0.5 * Eigen::Vector3d(d.x() >= 0 ? obj.size.x() : -obj.size.x(), d.y() >= 0 ? obj.size.y() : -obj.size.y(),
                                   d.z() >= 0 ? obj.size.z() : -obj.size.z());
    case CollisionObject::Type::Sphere: {
      const double n = d.norm();
      return n > 0 ? Eigen::Vector3d(obj.size.x() / n * d) : Eigen::Vector3d(obj.size.x(), 0, 0);
    }
    case CollisionObject::Type::Cylinder: {
      const double rxy = std::hypot(d.x(), d.y());
      const double z = d.z() >= 0 ? 0.5 * obj.size.y() : -0.5 * obj.size.y();
      if (rxy == 0) return Eigen::Vector3d(0, 0, z);
      return Eigen::Vector3d(obj.size.x() * d.x() / rxy, obj.size.x() * d.y() / rxy, z);
    }
    case CollisionObject::Type::Capsule: {
      const double n = d.norm();
      Eigen::Vector3d v(0, 0, d.z() >= 0 ? 0.5 * obj.size.y() : -0.5 * obj.size.y());
      if (n > 0) v += obj.size.x() / n * d;
      return v;
    }
  }
  return Eigen::Vector3d::Zero();
}

void ccd_support(const void* p, const ccd_vec3_t* dir, ccd_vec3_t* out) {
  const auto* c = static_cast<const CcdObject*>(p);
  const Eigen::Isometry3d& T = c->data->world_T_shape[c->object];
  const Eigen::Vector3d d_local = T.linear().transpose() * Eigen::Map<const Eigen::Vector3d>(dir->v);
  Eigen::Map<Eigen::Vector3d>(out->v) = T * local_support(*c->model, *c->data, c->object, d_local);
}

void ccd_centre(const void* p, ccd_vec3_t* out) {
  const auto* c = static_cast<const CcdObject*>(p);
  const Eigen::Isometry3d& T = c->data->world_T_shape[c->object];
  Eigen::Map<Eigen::Vector3d>(out->v) = T * c->model->impl->interior[c->object];
}

// Narrow phase on two objects at the placements in data. Capsule pairs are solved in closed form;
// every other pair goes through FCL's libccd-based solvers with the supports above: MPR for the
// boolean test (fcl::detail::GJKCollide without contacts = ccdMPRIntersect, which stops at the
// first separating plane), MPR's penetration (GJKCollide with contacts) for the depth of
// penetrating pairs, GJK (fcl::detail::GJKDistance) for separated ones. None of them allocates.
// FCL's libccd EPA (GJKSignedDistance) is not used: it allocates and aborts on an assertion for
// some capsule/box contacts (ComputeVisiblePatch, seen here with fitted capsules).
struct Narrow {
  const CollisionModel& model;
  CollisionData& data;

  bool capsules(int a, int b) const {
    return model.objects[a].type == CollisionObject::Type::Capsule &&
           model.objects[b].type == CollisionObject::Type::Capsule;
  }

  // Segment end-points and radius of a capsule in world coordinates.
  void capsule_segment(int o, Eigen::Vector3d& p, Eigen::Vector3d& q, double& r) const {
    const auto& obj = model.objects[o];
    const Eigen::Isometry3d& T = data.world_T_shape[o];
    const Eigen::Vector3d half = 0.5 * obj.size.y() * T.linear().col(2);
    p = T.translation() - half;
    q = T.translation() + half;
    r = obj.size.x();
  }

  // Closest points c1, c2 of the axes of capsules a and b, and their radii.
  void capsule_axes_closest(int a, int b, Eigen::Vector3d& c1, Eigen::Vector3d& c2, double& r1, double& r2) const {
    Eigen::Vector3d p1, q1, p2, q2;
    capsule_segment(a, p1, q1, r1);
    capsule_segment(b, p2, q2, r2);
    closest_segment_points(p1, q1, p2, q2, c1, c2);
  }

  bool collide(int a, int b) const {
    if (capsules(a, b)) {
      Eigen::Vector3d c1, c2;
      double r1, r2;
      capsule_axes_closest(a, b, c1, c2, r1, r2);
      return (c1 - c2).squaredNorm() <= (r1 + r2) * (r1 + r2);
    }
    CcdObject oa{&model, &data, a}, ob{&model, &data, b};
    return fcl::detail::GJKCollide<double>(&oa, ccd_support, ccd_centre, &ob, ccd_support, ccd_centre,
                                           model.impl->gjk_max_iterations, model.impl->gjk_tolerance, nullptr,
                                           nullptr, nullptr);
  }

  // may_penetrate = false skips the penetration test (bounding spheres apart).
  void distance(int a, int b, PairDistance& out, bool may_penetrate = true) const {
    if (capsules(a, b)) {
      Eigen::Vector3d c1, c2;
      double r1, r2;
      capsule_axes_closest(a, b, c1, c2, r1, r2);
      const Eigen::Vector3d d = c2 - c1;
      const double len = d.norm();
      const Eigen::Vector3d n = len > 1e-15 ? Eigen::Vector3d(d / len) : Eigen::Vector3d::UnitZ();
      out.distance = len - r1 - r2;
      // Separated: the closest surface points; penetrating: the deepest points (a's surface
      // point deepest in b and vice versa), |p_a - p_b| = depth either way.
      out.world_p_a = c1 + r1 * n;
      out.world_p_b = c2 - r2 * n;
      return;
    }
    CcdObject oa{&model, &data, a}, ob{&model, &data, b};
    const unsigned int it = model.impl->gjk_max_iterations;
    const double tol = model.impl->gjk_tolerance;
    Eigen::Vector3d pos, normal;
    double depth = 0;
    if (may_penetrate && fcl::detail::GJKCollide<double>(&oa, ccd_support, ccd_centre, &ob, ccd_support, ccd_centre,
                                                         it, tol, &pos, &depth, &normal)) {
      // Penetrating: MPR's depth along its normal (from a to b); pos is the midpoint.
      out.distance = -depth;
      out.world_p_a = pos + 0.5 * depth * normal;
      out.world_p_b = pos - 0.5 * depth * normal;
      return;
    }
    double dist = 0;
    Eigen::Vector3d pa = Eigen::Vector3d::Zero(), pb = Eigen::Vector3d::Zero();
    if (fcl::detail::GJKDistance<double>(&oa, ccd_support, &ob, ccd_support, it, tol, &dist, &pa, &pb)) {
      out.distance = dist;
      out.world_p_a = pa;
      out.world_p_b = pb;
      return;
    }
    // MPR saw no penetration but GJK no separation: touching.
    out.distance = 0.0;
    out.world_p_a = out.world_p_b = 0.5 * (pa + pb);
  }
};

double sphere_gap(const CollisionModel& model, const CollisionData& data, int a, int b) {
  return (data.world_centre[a] - data.world_centre[b]).norm() - model.objects[a].radius - model.objects[b].radius;
}

// How far any point of object o moved from (centre, R) to its placement in data [m]: the centre's
// shift plus the rotation's chord |R_rel - I| = sqrt(3 - tr(R_rel)) times the bounding radius.
double object_motion(const CollisionModel& model, const CollisionData& data, int o, const Eigen::Vector3d& centre,
                     const Eigen::Matrix3d& R) {
  const double trace = data.world_T_shape[o].linear().cwiseProduct(R).sum();  // tr(R_now R')
  return (data.world_centre[o] - centre).norm() + std::sqrt(std::max(0.0, 3.0 - trace)) * model.objects[o].radius;
}

void place(const CollisionModel& model, CollisionData& data, const RobotData& rd) {
  for (size_t o = 0; o < model.objects.size(); ++o) {
    const auto& obj = model.objects[o];
    const Eigen::Matrix3d& R = rd.world_R_body[obj.body];
    const Eigen::Vector3d& p = rd.world_p_body[obj.body];
    Eigen::Isometry3d& T = data.world_T_shape[o];
    T.linear().noalias() = R * obj.body_T_shape.linear();
    T.translation().noalias() = R * obj.body_T_shape.translation();
    T.translation() += p;
    data.world_centre[o].noalias() = R * obj.body_centre;
    data.world_centre[o] += p;
  }
  data.placements_valid = true;
}

// Distance of a body pair: min over its object pairs (no culling).
PairDistance body_pair_distance(const CollisionModel& model, CollisionData& data, int ba, int bb) {
  Narrow nar{model, data};
  PairDistance best;
  best.body_a = ba;
  best.body_b = bb;
  best.distance = kInf;
  for (int oa : model.body_objects[ba])
    for (int ob : model.body_objects[bb]) {
      PairDistance d;
      nar.distance(oa, ob, d);
      if (d.distance < best.distance) {
        best.distance = d.distance;
        best.world_p_a = d.world_p_a;
        best.world_p_b = d.world_p_b;
      }
    }
  return best;
}

bool body_pair_collide(const CollisionModel& model, CollisionData& data, int ba, int bb) {
  Narrow nar{model, data};
  for (int oa : model.body_objects[ba])
    for (int ob : model.body_objects[bb])
      if (sphere_gap(model, data, oa, ob) <= 0 && nar.collide(oa, ob)) return true;
  return false;
}

std::string hex(uint64_t v) {
  std::ostringstream ss;
  ss << std::hex << std::setw(16) << std::setfill('0') << v;
  return ss.str();
}

std::string sanitize(const std::string& s) {
  std::string out;
  for (char c : s) out += (std::isalnum(static_cast<unsigned char>(c)) || c == '-' || c == '_') ? c : '_';
  return out.empty() ? "robot" : out;
}

const char* exclusion_key(PairExclusion r) {
  switch (r) {
    case PairExclusion::Adjacent: return "adjacent";
    case PairExclusion::Neutral: return "neutral";
    case PairExclusion::Often: return "often";
    case PairExclusion::Never: return "never";
  }
  return "?";
}

// Reads the sampled exclusions (often / never) from the cache file; false when absent or stale.
bool read_cache(const std::string& file, uint64_t hash, const CollisionModel& m, std::vector<ExcludedPair>& out) {
  std::ifstream in(file);
  if (!in) return false;
  std::string line, key;
  if (!std::getline(in, line) || line.rfind("# dshumanoid self-collision pair filter v2", 0) != 0) return false;
  if (!std::getline(in, line)) return false;
  std::istringstream hs(line);
  std::string hash_text;
  hs >> key >> hash_text;
  if (key != "hash" || hash_text != hex(hash)) return false;
  std::unordered_map<std::string, int> index;
  for (int b = 0; b < m.nbodies; ++b) index[m.body_names[b]] = b;
  std::vector<ExcludedPair> r;
  bool complete = false;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    if (line == "end") {
      complete = true;
      break;
    }
    std::istringstream ls(line);
    std::string a, b;
    double v;
    ls >> key >> a >> b >> v;
    if (!ls || !index.count(a) || !index.count(b)) return false;
    if (key == "never") r.push_back({index[a], index[b], PairExclusion::Never, v});
    else if (key == "often") r.push_back({index[a], index[b], PairExclusion::Often, v});
    else return false;
  }
  if (!complete) return false;
  out = std::move(r);
  return true;
}

void write_cache(const std::string& file, uint64_t hash, const CollisionModel& m, const std::vector<ExcludedPair>& r) {
  std::error_code ec;
  fs::create_directories(fs::path(file).parent_path(), ec);
  const std::string tmp = file + ".tmp" + std::to_string(m.id);
  {
    std::ofstream out(tmp);
    if (!out) throw std::runtime_error("cannot write the self-collision cache file '" + tmp + "'");
    out << "# dshumanoid self-collision pair filter v2 (sampled exclusions; see self_collision.hpp)\n";
    out << "hash " << hex(hash) << "\n";
    out << "# robot " << m.robot_name << " samples " << m.settings.samples << " seed " << m.settings.seed
        << " margin " << m.settings.margin << " often " << m.settings.often_fraction << " shape "
        << (m.settings.shape == CollisionShape::Capsule ? "capsule" : "convex_hull") << "\n";
    out << "# never A B smallest-distance-lower-bound [m] | often A B fraction-of-samples-in-collision\n";
    out << std::setprecision(17);
    for (const auto& e : r)
      out << exclusion_key(e.reason) << " " << m.body_names[e.body_a] << " " << m.body_names[e.body_b] << " " << e.value
          << "\n";
    out << "end\n";
  }
  fs::rename(tmp, file, ec);
  if (ec) throw std::runtime_error("cannot move the self-collision cache file into '" + file + "': " + ec.message());
}

// Number of joints between two bodies along the tree.
int tree_distance(const RobotModel& robot, int a, int b) {
  auto depth = [&](int x) {
    int d = 0;
    while (robot.body_parent[x] >= 0) {
      x = robot.body_parent[x];
      ++d;
    }
    return d;
  };
  int da = depth(a), db = depth(b), n = 0;
  while (a != b) {
    if (da >= db) {
      a = robot.body_parent[a];
      --da;
    } else {
      b = robot.body_parent[b];
      --db;
    }
    ++n;
  }
  return n;
}

}  // namespace

// ------------------------------------------------------------------------------ model / data

CollisionModel::CollisionModel() : impl(std::make_unique<Impl>()) {}
CollisionModel::~CollisionModel() = default;
CollisionModel::CollisionModel(CollisionModel&&) noexcept = default;
CollisionModel& CollisionModel::operator=(CollisionModel&&) noexcept = default;

CollisionData::~CollisionData() = default;
CollisionData::CollisionData(CollisionData&&) noexcept = default;
CollisionData& CollisionData::operator=(CollisionData&&) noexcept = default;

CollisionData::CollisionData(const CollisionModel& model)
    : model_id(model.id),
      world_T_shape(model.objects.size(), Eigen::Isometry3d::Identity()),
      world_centre(model.objects.size(), Eigen::Vector3d::Zero()),
      lower_bound(model.object_pairs.size(), 0.0),
      order(model.object_pairs.size(), 0),
      pair_best(model.pairs.size()),
      pair_seen(model.pairs.size(), 0),
      impl(std::make_unique<Impl>()) {
  impl->last_vertex.assign(model.objects.size(), 0);
  impl->pair_memory.resize(model.object_pairs.size());
  colliding.reserve(model.pairs.size());
  closest.reserve(model.pairs.size());
}

CollisionData CollisionModel::create_data() const { return CollisionData(*this); }

int CollisionModel::body_id(const std::string& name) const {
  for (int b = 0; b < nbodies; ++b)
    if (body_names[b] == name) return b;
  std::string known;
  for (int b = 0; b < nbodies; ++b)
    if (!body_objects[b].empty()) known += (known.empty() ? "" : ", ") + body_names[b];
  throw std::invalid_argument("unknown body '" + name + "' in the collision model of '" + robot_name +
                              "'; bodies with geometry: " + known);
}

CollisionModel CollisionModel::build(const RobotModel& robot, const CollisionSettings& settings) {
  const auto t0 = std::chrono::steady_clock::now();
  if (settings.samples < 0) throw std::invalid_argument("CollisionSettings.samples must be >= 0, got " + std::to_string(settings.samples));
  if (!std::isfinite(settings.margin) || settings.margin < 0)
    throw std::invalid_argument("CollisionSettings.margin must be finite and >= 0 [m], got " + std::to_string(settings.margin));
  if (!(settings.often_fraction >= 0 && settings.often_fraction <= 1))
    throw std::invalid_argument("CollisionSettings.often_fraction must be in [0, 1], got " + std::to_string(settings.often_fraction));
  if (!std::isfinite(settings.hull_tolerance) || settings.hull_tolerance < 0 || settings.hull_max_planes < 14)
    throw std::invalid_argument("CollisionSettings: hull_tolerance must be finite >= 0 [m] and hull_max_planes >= 14");
  if (settings.gjk_max_iterations <= 0 || !std::isfinite(settings.gjk_tolerance) || settings.gjk_tolerance <= 0)
    throw std::invalid_argument("CollisionSettings: gjk_max_iterations must be > 0 and gjk_tolerance finite > 0 [m]");

  CollisionModel m;
  m.id = g_next_model_id.fetch_add(1);
  m.settings = settings;
  m.robot_name = robot.name;
  m.body_names = robot.body_names;
  m.nbodies = robot.nbodies;
  m.body_objects.assign(robot.nbodies, {});
  m.impl->gjk_max_iterations = static_cast<unsigned int>(settings.gjk_max_iterations);
  m.impl->gjk_tolerance = settings.gjk_tolerance;

  // ---- geometry
  const std::vector<GeometrySpec> specs = resolve_geometry(robot, true);
  for (const auto& g : specs) {
    CollisionObject obj;
    const Frame& frame = robot.frames[g.frame];
    obj.body = frame.body;
    obj.link = g.link;
    obj.element = g.index;
    Eigen::Isometry3d body_T_frame = Eigen::Isometry3d::Identity();
    body_T_frame.linear() = frame.body_R_frame;
    body_T_frame.translation() = frame.body_p_frame;
    const Eigen::Isometry3d body_T_geometry = body_T_frame * g.frame_T_geometry;
    std::shared_ptr<fcl::ShapeBased> shape;
    std::shared_ptr<const std::vector<Eigen::Vector3d>> vertex_store;
    if (g.type != GeometryType::Mesh) {  // primitives sit where the URDF puts them
      obj.size = g.size;
      obj.body_T_shape = body_T_geometry;
    }
    switch (g.type) {
      case GeometryType::Mesh: {
        obj.source = g.mesh_uri;
        const std::string what = "mesh '" + g.mesh_uri + "' (link '" + g.link + "' collision " + std::to_string(g.index) + ")";
        TriangleMesh mesh;
        try {
          mesh = read_stl(g.mesh_uri, g.mesh_scale);
        } catch (const std::invalid_argument& e) {
          throw std::invalid_argument("link '" + g.link + "' collision " + std::to_string(g.index) + ": " + e.what());
        }
        TriangleMesh hull = convex_hull(mesh.vertices, what);
        for (auto& v : hull.vertices) v = body_T_geometry * v;
        obj.source_volume = mesh_volume(hull);
        if (settings.shape == CollisionShape::Capsule) {
          double r = 0, L = 0;
          fit_capsule(hull.vertices, obj.body_T_shape, r, L);
          obj.type = CollisionObject::Type::Capsule;
          obj.size = Eigen::Vector3d(r, L, 0);
          obj.volume = M_PI * r * r * L + 4.0 / 3.0 * M_PI * r * r * r;
          shape = std::make_shared<fcl::Capsuled>(r, L);
        } else {
          obj.type = CollisionObject::Type::Convex;
          if (settings.hull_tolerance > 0)
            hull = bounding_polytope(hull, settings.hull_tolerance, settings.hull_max_planes,
                                     &obj.simplification_error, what);
          obj.volume = mesh_volume(hull);
          auto verts = std::make_shared<std::vector<fcl::Vector3d>>(hull.vertices.begin(), hull.vertices.end());
          auto faces = std::make_shared<std::vector<int>>();
          faces->reserve(4 * hull.triangles.size());
          for (const auto& t : hull.triangles) faces->insert(faces->end(), {3, t[0], t[1], t[2]});
          shape = std::make_shared<fcl::Convexd>(verts, static_cast<int>(hull.triangles.size()), faces, false);
          vertex_store = verts;
          obj.hull = std::move(hull);
        }
        break;
      }
      case GeometryType::Box:
        obj.type = CollisionObject::Type::Box;
        obj.source = "box";
        shape = std::make_shared<fcl::Boxd>(g.size.x(), g.size.y(), g.size.z());
        break;
      case GeometryType::Sphere:
        obj.type = CollisionObject::Type::Sphere;
        obj.source = "sphere";
        shape = std::make_shared<fcl::Sphered>(g.size.x());
        break;
      case GeometryType::Cylinder:
        obj.type = CollisionObject::Type::Cylinder;
        obj.source = "cylinder";
        shape = std::make_shared<fcl::Cylinderd>(g.size.x(), g.size.y());
        break;
    }
    if (obj.type == CollisionObject::Type::Box) obj.volume = obj.size.prod();
    if (obj.type == CollisionObject::Type::Sphere) obj.volume = 4.0 / 3.0 * M_PI * std::pow(obj.size.x(), 3);
    if (obj.type == CollisionObject::Type::Cylinder) obj.volume = M_PI * obj.size.x() * obj.size.x() * obj.size.y();
    if (obj.type != CollisionObject::Type::Convex && obj.type != CollisionObject::Type::Capsule) obj.source_volume = obj.volume;
    // Bounding sphere (body frame).
    switch (obj.type) {
      case CollisionObject::Type::Convex: {
        Eigen::Vector3d lo = obj.hull.vertices[0], hi = lo;
        for (const auto& v : obj.hull.vertices) {
          lo = lo.cwiseMin(v);
          hi = hi.cwiseMax(v);
        }
        obj.body_centre = 0.5 * (lo + hi);
        for (const auto& v : obj.hull.vertices) obj.radius = std::max(obj.radius, (v - obj.body_centre).norm());
        break;
      }
      case CollisionObject::Type::Box: obj.radius = 0.5 * obj.size.norm(); break;
      case CollisionObject::Type::Sphere: obj.radius = obj.size.x(); break;
      case CollisionObject::Type::Cylinder: obj.radius = std::hypot(obj.size.x(), 0.5 * obj.size.y()); break;
      case CollisionObject::Type::Capsule: obj.radius = obj.size.x() + 0.5 * obj.size.y(); break;
    }
    if (obj.type != CollisionObject::Type::Convex) obj.body_centre = obj.body_T_shape.translation();
    obj.radius = obj.radius * (1 + 1e-12) + 1e-12;
    // Support data: hull graph (Convex) and an interior point.
    std::vector<int> start, adj;
    Eigen::Vector3d interior = Eigen::Vector3d::Zero();  // shape frame: the centre for primitives
    if (obj.type == CollisionObject::Type::Convex) {
      const int nv = static_cast<int>(obj.hull.vertices.size());
      std::vector<std::vector<int>> nb(nv);
      for (const auto& t : obj.hull.triangles)
        for (int k = 0; k < 3; ++k) {
          nb[t[k]].push_back(t[(k + 1) % 3]);
          nb[t[k]].push_back(t[(k + 2) % 3]);
        }
      start.push_back(0);
      for (auto& list : nb) {
        std::sort(list.begin(), list.end());
        list.erase(std::unique(list.begin(), list.end()), list.end());
        adj.insert(adj.end(), list.begin(), list.end());
        start.push_back(static_cast<int>(adj.size()));
      }
      for (const auto& v : obj.hull.vertices) interior += v;
      interior /= nv;
    }
    m.impl->vertices.push_back(vertex_store);
    m.impl->adjacency_start.push_back(std::move(start));
    m.impl->adjacency.push_back(std::move(adj));
    m.impl->interior.push_back(interior);
    m.body_objects[obj.body].push_back(static_cast<int>(m.objects.size()));
    m.objects.push_back(std::move(obj));
    m.impl->shapes.push_back(std::move(shape));
  }

  // ---- cache key: URDF content, kinematics and limits, geometry, settings
  Hasher h;
  h.str("dshumanoid-selfcollision-v1");
  if (!robot.urdf_path.empty()) {
    std::ifstream in(robot.urdf_path, std::ios::binary);
    std::ostringstream ss;
    ss << in.rdbuf();
    h.str(ss.str());
  }
  h.str(robot.name);
  for (int b = 0; b < robot.nbodies; ++b) {
    h.str(robot.body_names[b]);
    h.pod(robot.body_parent[b]);
    h.pod(robot.body_joint[b]);
    h.mat(robot.parent_p_joint[b]);
    h.mat(robot.parent_R_joint[b]);
    h.mat(robot.joint_axis[b]);
  }
  h.mat(robot.lower_limits);
  h.mat(robot.upper_limits);
  for (const auto& [name, value] : robot.locked_joints) {
    h.str(name);
    h.pod(value);
  }
  for (const auto& o : m.objects) {
    h.pod(o.body);
    h.pod(static_cast<int>(o.type));
    h.mat(o.body_T_shape.matrix());
    h.mat(o.size);
    for (const auto& v : o.hull.vertices) h.mat(v);
  }
  h.pod(static_cast<int>(settings.shape));
  h.pod(settings.hull_tolerance);
  h.pod(settings.hull_max_planes);
  h.pod(settings.samples);
  h.pod(settings.seed);
  h.pod(settings.margin);
  h.pod(settings.often_fraction);
  m.hash = h.h;

  // ---- candidate pairs: 1. adjacent, 2. colliding at neutral
  RobotData rd(robot);
  const Eigen::VectorXd q0 = robot.neutral();
  forward_kinematics(robot, rd, q0);
  CollisionData scratch(m);
  place(m, scratch, rd);
  std::vector<std::pair<int, int>> candidates;
  for (int a = 0; a < robot.nbodies; ++a) {
    if (m.body_objects[a].empty()) continue;
    for (int b = a + 1; b < robot.nbodies; ++b) {
      if (m.body_objects[b].empty()) continue;
      if (robot.body_parent[b] == a || robot.body_parent[a] == b) {
        m.excluded.push_back({a, b, PairExclusion::Adjacent, kNaN});
        continue;
      }
      if (body_pair_collide(m, scratch, a, b)) {
        m.excluded.push_back({a, b, PairExclusion::Neutral, body_pair_distance(m, scratch, a, b).distance});
        continue;
      }
      candidates.emplace_back(a, b);
    }
  }

  // ---- 3. near neighbours colliding in most samples, 4. never within the margin (cached)
  std::vector<ExcludedPair> sampled;
  bool have_sampled = false;
  if (!settings.cache_dir.empty() && settings.samples > 0) {
    m.cache_file = (fs::path(settings.cache_dir) / (sanitize(robot.name) + "_selfcollision_" + hex(m.hash) + ".txt")).string();
    have_sampled = read_cache(m.cache_file, m.hash, m, sampled);
    m.cache_hit = have_sampled;
  }
  if (!have_sampled && settings.samples > 0) {
    const size_t nc = candidates.size();
    std::vector<double> seen(nc, kInf);  // smallest distance (or its sphere lower bound) seen
    std::vector<char> close(nc, 0), neighbours(nc, 0);
    std::vector<int> hits(nc, 0);
    for (size_t c = 0; c < nc; ++c) neighbours[c] = tree_distance(robot, candidates[c].first, candidates[c].second) == 2;
    std::mt19937_64 rng(settings.seed);
    Eigen::VectorXd q = q0;
    Narrow nar{m, scratch};
    for (int s = 0; s < settings.samples; ++s) {
      for (int j = 0; j < robot.njoints; ++j) {
        const double lo = std::isfinite(robot.lower_limits[j]) ? robot.lower_limits[j] : -M_PI;
        const double hi = std::isfinite(robot.upper_limits[j]) ? robot.upper_limits[j] : M_PI;
        q[7 + j] = std::uniform_real_distribution<double>(lo, hi)(rng);
      }
      forward_kinematics(robot, rd, q);
      place(m, scratch, rd);
      for (size_t c = 0; c < nc; ++c) {
        const auto [a, b] = candidates[c];
        if (neighbours[c] && body_pair_collide(m, scratch, a, b)) ++hits[c];
        if (close[c]) continue;
        for (int oa : m.body_objects[a])
          for (int ob : m.body_objects[b]) {
            if (close[c]) break;
            const double lb = sphere_gap(m, scratch, oa, ob);
            double d = lb;
            if (lb <= settings.margin) {
              PairDistance pd;
              nar.distance(oa, ob, pd, lb <= 0);
              d = pd.distance;
            }
            seen[c] = std::min(seen[c], d);
            if (d <= settings.margin) close[c] = 1;
          }
      }
    }
    for (size_t c = 0; c < nc; ++c) {
      const double fraction = static_cast<double>(hits[c]) / settings.samples;
      if (neighbours[c] && fraction > settings.often_fraction)
        sampled.push_back({candidates[c].first, candidates[c].second, PairExclusion::Often, fraction});
      else if (!close[c])
        sampled.push_back({candidates[c].first, candidates[c].second, PairExclusion::Never, seen[c]});
    }
    have_sampled = true;
    if (!m.cache_file.empty()) write_cache(m.cache_file, m.hash, m, sampled);
  }
  std::vector<char> dropped(static_cast<size_t>(robot.nbodies) * robot.nbodies, 0);
  for (const auto& e : sampled) {
    dropped[e.body_a * robot.nbodies + e.body_b] = 1;
    m.excluded.push_back(e);
  }
  for (const auto& [a, b] : candidates)
    if (!dropped[a * robot.nbodies + b]) m.pairs.emplace_back(a, b);
  for (int p = 0; p < m.num_pairs(); ++p)
    for (int oa : m.body_objects[m.pairs[p].first])
      for (int ob : m.body_objects[m.pairs[p].second]) m.object_pairs.push_back({oa, ob, p});

  m.build_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return m;
}

// ------------------------------------------------------------------------------ queries

void check_collision_inputs(const CollisionModel& model, const CollisionData& data, const RobotModel& robot,
                            const RobotData& robot_data) {
  if (data.model_id != model.id)
    throw std::invalid_argument("CollisionData was not created by this CollisionModel (use model.create_data())");
  if (robot.nbodies != model.nbodies || robot.name != model.robot_name)
    throw std::invalid_argument("RobotModel '" + robot.name + "' (" + std::to_string(robot.nbodies) +
                                " bodies) is not the robot of this CollisionModel ('" + model.robot_name + "', " +
                                std::to_string(model.nbodies) + " bodies)");
  if (static_cast<int>(robot_data.world_R_body.size()) != model.nbodies ||
      static_cast<int>(robot_data.world_p_body.size()) != model.nbodies)
    throw std::invalid_argument("RobotData has " + std::to_string(robot_data.world_R_body.size()) +
                                " bodies, the CollisionModel of '" + model.robot_name + "' expects " +
                                std::to_string(model.nbodies) + " (data of another robot?)");
  if (!robot_data.kinematics_valid)
    throw std::invalid_argument("RobotData has no body placements: call forward_kinematics(model, data, q) first");
}

void update_placements(const CollisionModel& model, CollisionData& data, const RobotModel& robot,
                       const RobotData& robot_data) {
  check_collision_inputs(model, data, robot, robot_data);
  place(model, data, robot_data);
}

bool in_collision(const CollisionModel& model, CollisionData& data, const RobotModel& robot,
                  const RobotData& robot_data) {
  update_placements(model, data, robot, robot_data);
  const int n = static_cast<int>(model.object_pairs.size());
  if (n == 0) return false;
  Narrow nar{model, data};
  const int start = std::clamp(data.last_hit, 0, n - 1);
  for (int k = 0; k < n; ++k) {
    int i = start + k;
    if (i >= n) i -= n;
    const auto& op = model.object_pairs[i];
    if (sphere_gap(model, data, op.a, op.b) > 0) continue;
    if (nar.collide(op.a, op.b)) {
      data.last_hit = i;
      return true;
    }
  }
  return false;
}

int collision_pairs(const CollisionModel& model, CollisionData& data, const RobotModel& robot,
                    const RobotData& robot_data) {
  update_placements(model, data, robot, robot_data);
  data.colliding.clear();
  std::fill(data.pair_seen.begin(), data.pair_seen.end(), 0);
  Narrow nar{model, data};
  for (const auto& op : model.object_pairs) {
    if (data.pair_seen[op.pair]) continue;
    if (sphere_gap(model, data, op.a, op.b) > 0) continue;
    if (nar.collide(op.a, op.b)) {
      data.pair_seen[op.pair] = 1;
      data.colliding.push_back(model.pairs[op.pair]);
    }
  }
  return static_cast<int>(data.colliding.size());
}

double min_distance(const CollisionModel& model, CollisionData& data, const RobotModel& robot,
                    const RobotData& robot_data, int n, double max_distance) {
  update_placements(model, data, robot, robot_data);
  data.closest.clear();
  const int np = model.num_pairs();
  const int nop = static_cast<int>(model.object_pairs.size());
  if (np == 0) return kInf;
  const int want = (n <= 0 || n > np) ? np : n;
  Narrow nar{model, data};
  for (int p = 0; p < np; ++p) {
    data.pair_best[p].pair = p;
    data.pair_best[p].body_a = model.pairs[p].first;
    data.pair_best[p].body_b = model.pairs[p].second;
    data.pair_best[p].distance = kInf;
  }
  // Object pairs whose bounding spheres are max_distance apart or more cannot be listed: left out.
  const bool capped = max_distance < kInf;
  int candidates = 0;
  auto& memory = data.impl->pair_memory;
  for (int k = 0; k < nop; ++k) {
    const auto& op = model.object_pairs[k];
    double bound = sphere_gap(model, data, op.a, op.b);
    const auto& mem = memory[k];
    if (mem.valid && mem.distance > bound)
      bound = std::max(bound, mem.distance - object_motion(model, data, op.a, mem.centre_a, mem.R_a) -
                                  object_motion(model, data, op.b, mem.centre_b, mem.R_b));
    data.lower_bound[k] = bound;
    if (!capped || bound < max_distance) data.order[candidates++] = k;
  }
  auto update = [&](int k) {
    const auto& op = model.object_pairs[k];
    PairDistance d;
    nar.distance(op.a, op.b, d, data.lower_bound[k] <= 0);
    auto& mem = memory[k];
    mem.valid = d.distance > 0.0;  // GJK's separations are exact; MPR's depths are not distances
    mem.distance = d.distance;
    mem.centre_a = data.world_centre[op.a];
    mem.centre_b = data.world_centre[op.b];
    mem.R_a = data.world_T_shape[op.a].linear();
    mem.R_b = data.world_T_shape[op.b].linear();
    PairDistance& best = data.pair_best[op.pair];
    if (d.distance < best.distance) {
      best.distance = d.distance;
      best.world_p_a = d.world_p_a;
      best.world_p_b = d.world_p_b;
    }
    return op.pair;
  };
  auto by_distance = [](const PairDistance& x, const PairDistance& y) {
    return x.distance < y.distance || (x.distance == y.distance && x.pair < y.pair);
  };
  if (want == np && !capped) {
    for (int k = 0; k < nop; ++k) update(k);
    data.closest.assign(data.pair_best.begin(), data.pair_best.end());  // capacity reserved: no allocation
    std::sort(data.closest.begin(), data.closest.end(), by_distance);
    return data.closest.front().distance;
  }
  // Ascending lower bounds; data.closest is kept sorted and holds at most `want` body pairs.
  std::sort(data.order.begin(), data.order.begin() + candidates,
            [&](int x, int y) { return data.lower_bound[x] < data.lower_bound[y]; });
  for (int k = 0; k < candidates; ++k) {
    const int i = data.order[k];
    if (static_cast<int>(data.closest.size()) == want && data.lower_bound[i] > data.closest.back().distance) break;
    const int p = update(i);
    const PairDistance& best = data.pair_best[p];
    if (!(best.distance < max_distance)) continue;
    // Already listed: refresh it; otherwise insert when it beats the last one.
    auto it = std::find_if(data.closest.begin(), data.closest.end(), [&](const PairDistance& c) { return c.pair == p; });
    if (it != data.closest.end()) {
      *it = best;
    } else if (static_cast<int>(data.closest.size()) < want) {
      data.closest.push_back(best);
    } else if (by_distance(best, data.closest.back())) {
      data.closest.back() = best;
    } else {
      continue;
    }
    std::sort(data.closest.begin(), data.closest.end(), by_distance);  // at most `want` entries
  }
  return data.closest.empty() ? kInf : data.closest.front().distance;
}

PairDistance object_distance(const CollisionModel& model, CollisionData& data, int a, int b) {
  const int n = static_cast<int>(model.objects.size());
  if (a < 0 || a >= n || b < 0 || b >= n || a == b)
    throw std::invalid_argument("object indices must be two different values in [0, " + std::to_string(n) + ")");
  if (data.model_id != model.id) throw std::invalid_argument("CollisionData was not created by this CollisionModel");
  if (!data.placements_valid) throw std::invalid_argument("CollisionData has no placements: call update_placements first");
  PairDistance d;
  d.body_a = model.objects[a].body;
  d.body_b = model.objects[b].body;
  Narrow{model, data}.distance(a, b, d);
  return d;
}

bool object_collide(const CollisionModel& model, CollisionData& data, int a, int b) {
  const int n = static_cast<int>(model.objects.size());
  if (a < 0 || a >= n || b < 0 || b >= n || a == b)
    throw std::invalid_argument("object indices must be two different values in [0, " + std::to_string(n) + ")");
  if (data.model_id != model.id) throw std::invalid_argument("CollisionData was not created by this CollisionModel");
  if (!data.placements_valid) throw std::invalid_argument("CollisionData has no placements: call update_placements first");
  return Narrow{model, data}.collide(a, b);
}

namespace {

// Plain FCL on the same shapes and pairs, as FCL is usually driven: a dynamic AABB tree broad
// phase over all objects, a callback that skips pairs not in the model, fcl::collide with its
// default request (libccd solver, FCL's Convex support), stopping at the first hit.
struct FclReference {
  std::vector<std::unique_ptr<fcl::CollisionObjectd>> objects;
  std::vector<int> index;  // user data
  std::vector<char> allowed;
  int n = 0;
  bool hit = false;
  fcl::DynamicAABBTreeCollisionManagerd manager;

  explicit FclReference(const CollisionModel& m) : n(static_cast<int>(m.objects.size())) {
    index.resize(n);
    for (int o = 0; o < n; ++o) {
      index[o] = o;
      objects.push_back(std::make_unique<fcl::CollisionObjectd>(m.impl->shapes[o]));
      objects.back()->setUserData(&index[o]);
    }
    allowed.assign(static_cast<size_t>(n) * n, 0);
    for (const auto& op : m.object_pairs) allowed[op.a * n + op.b] = allowed[op.b * n + op.a] = 1;
    std::vector<fcl::CollisionObjectd*> raw;
    for (auto& o : objects) raw.push_back(o.get());
    manager.registerObjects(raw);
    manager.setup();
  }
  static bool callback(fcl::CollisionObjectd* a, fcl::CollisionObjectd* b, void* self) {
    auto* ref = static_cast<FclReference*>(self);
    const int ia = *static_cast<int*>(a->getUserData()), ib = *static_cast<int*>(b->getUserData());
    if (!ref->allowed[ia * ref->n + ib]) return false;
    fcl::CollisionRequestd request;
    fcl::CollisionResultd result;
    if (fcl::collide(a, b, request, result) > 0) ref->hit = true;
    return ref->hit;
  }
  bool in_collision(const CollisionData& data) {
    for (int o = 0; o < n; ++o) {
      const Eigen::Isometry3d& T = data.world_T_shape[o];
      objects[o]->setTransform(T.linear(), T.translation());
      objects[o]->computeAABB();
    }
    manager.update();
    hit = false;
    manager.collide(this, &FclReference::callback);
    return hit;
  }
};

}  // namespace

CollisionTimings time_self_collision(const CollisionModel& model, const RobotModel& robot,
                                     const Eigen::Ref<const Eigen::MatrixXd>& q, int repeats, int n) {
  if (q.cols() != robot.nq)
    throw std::invalid_argument("configurations must be N x nq = N x " + std::to_string(robot.nq) + ", got " +
                                std::to_string(q.rows()) + " x " + std::to_string(q.cols()));
  if (repeats <= 0) throw std::invalid_argument("repeats must be > 0");
  for (Eigen::Index i = 0; i < q.rows(); ++i) check_configuration(robot, q.row(i).transpose());
  RobotData rd(robot);
  CollisionData data(model);
  FclReference fcl_ref(model);
  CollisionTimings t;
  using clock = std::chrono::steady_clock;
  Eigen::VectorXd qi(robot.nq);
  volatile double sink = 0;
  auto us = [&](clock::time_point a, clock::time_point b) { return std::chrono::duration<double>(b - a).count() * 1e6 / repeats; };
  for (Eigen::Index i = 0; i < q.rows(); ++i) {
    qi = q.row(i).transpose();
    auto t0 = clock::now();
    for (int r = 0; r < repeats; ++r) forward_kinematics(robot, rd, qi);
    auto t1 = clock::now();
    bool hit = false;
    for (int r = 0; r < repeats; ++r) {
      data.last_hit = 0;  // no help from the previous call: every repeat does the full search
      hit = in_collision(model, data, robot, rd);
    }
    auto t2 = clock::now();
    double d = 0;
    for (int r = 0; r < repeats; ++r) d = min_distance(model, data, robot, rd, n);
    auto t3 = clock::now();
    bool fcl_hit = false;
    for (int r = 0; r < repeats; ++r) fcl_hit = fcl_ref.in_collision(data);
    auto t4 = clock::now();
    sink = sink + d;
    t.fk_us.push_back(us(t0, t1));
    t.in_collision_us.push_back(us(t1, t2));
    t.min_distance_us.push_back(us(t2, t3));
    t.fcl_in_collision_us.push_back(us(t3, t4));
    t.colliding.push_back(hit ? 1 : 0);
    t.fcl_colliding.push_back(fcl_hit ? 1 : 0);
    t.distance.push_back(d);
  }
  (void)sink;
  return t;
}

}  // namespace dshumanoid
