#include "dshumanoid/collision/mesh_io.hpp"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <sstream>
#include <stdexcept>
#include <unordered_map>

#include "dshumanoid/io/file_not_found.hpp"

namespace dshumanoid {

namespace fs = std::filesystem;

namespace {

// ------------------------------------------------------------------ STL

struct VertexKey {
  double x, y, z;
  bool operator==(const VertexKey& o) const {
    return std::memcmp(this, &o, sizeof(VertexKey)) == 0;
  }
};

struct VertexKeyHash {
  size_t operator()(const VertexKey& k) const {
    uint64_t h = 1469598103934665603ull;
    const unsigned char* p = reinterpret_cast<const unsigned char*>(&k);
    for (size_t i = 0; i < sizeof(VertexKey); ++i) h = (h ^ p[i]) * 1099511628211ull;
    return static_cast<size_t>(h);
  }
};

class MeshBuilder {
 public:
  MeshBuilder(const std::string& path, const Eigen::Vector3d& scale) : path_(path), scale_(scale) {}

  int vertex(double x, double y, double z) {
    if (!std::isfinite(x) || !std::isfinite(y) || !std::isfinite(z))
      throw std::invalid_argument("STL file '" + path_ + "': vertex " + std::to_string(count_) +
                                  " has a NaN/Inf coordinate");
    ++count_;
    // +0.0 so that -0 and +0 merge.
    VertexKey key{x + 0.0, y + 0.0, z + 0.0};
    auto [it, inserted] = index_.emplace(key, static_cast<int>(mesh_.vertices.size()));
    if (inserted) mesh_.vertices.emplace_back(x * scale_.x(), y * scale_.y(), z * scale_.z());
    return it->second;
  }
  void triangle(int a, int b, int c) { mesh_.triangles.push_back({a, b, c}); }
  TriangleMesh take() { return std::move(mesh_); }
  void reserve(size_t triangles) {
    mesh_.triangles.reserve(triangles);
    index_.reserve(triangles);
  }

 private:
  std::string path_;
  Eigen::Vector3d scale_;
  TriangleMesh mesh_;
  std::unordered_map<VertexKey, int, VertexKeyHash> index_;
  size_t count_ = 0;
};

float read_float_le(const unsigned char* p) {
  uint32_t u = uint32_t(p[0]) | (uint32_t(p[1]) << 8) | (uint32_t(p[2]) << 16) | (uint32_t(p[3]) << 24);
  float f;
  std::memcpy(&f, &u, sizeof f);
  return f;
}

bool starts_with_solid(const std::string& buf) {
  size_t i = 0;
  while (i < buf.size() && std::isspace(static_cast<unsigned char>(buf[i]))) ++i;
  return buf.compare(i, 5, "solid") == 0;
}

TriangleMesh parse_binary(const std::string& path, const std::string& buf, uint32_t n,
                          const Eigen::Vector3d& scale) {
  MeshBuilder b(path, scale);
  b.reserve(n);
  const auto* data = reinterpret_cast<const unsigned char*>(buf.data()) + 84;
  for (uint32_t t = 0; t < n; ++t) {
    const unsigned char* rec = data + 50 * size_t(t) + 12;  // skip the facet normal
    int idx[3];
    for (int k = 0; k < 3; ++k)
      idx[k] = b.vertex(read_float_le(rec + 12 * k), read_float_le(rec + 12 * k + 4),
                        read_float_le(rec + 12 * k + 8));
    b.triangle(idx[0], idx[1], idx[2]);
  }
  return b.take();
}

TriangleMesh parse_ascii(const std::string& path, const std::string& buf, const Eigen::Vector3d& scale) {
  MeshBuilder b(path, scale);
  size_t pos = 0;
  int line = 1;
  // Next whitespace-separated token; tracks the line number of the token start.
  auto next = [&](std::string& tok) -> bool {
    while (pos < buf.size() && std::isspace(static_cast<unsigned char>(buf[pos]))) {
      if (buf[pos] == '\n') ++line;
      ++pos;
    }
    if (pos >= buf.size()) return false;
    const size_t start = pos;
    while (pos < buf.size() && !std::isspace(static_cast<unsigned char>(buf[pos]))) ++pos;
    tok.assign(buf, start, pos - start);
    return true;
  };
  auto fail = [&](const std::string& what) {
    throw std::invalid_argument("ASCII STL file '" + path + "' line " + std::to_string(line) + ": " + what);
  };
  auto number = [&](const char* field) {
    std::string tok;
    if (!next(tok)) fail(std::string("file ends inside '") + field + "' (truncated)");
    char* end = nullptr;
    const double v = std::strtod(tok.c_str(), &end);
    if (end != tok.c_str() + tok.size() || tok.empty()) fail(std::string("'") + tok + "' is not a number in '" + field + "'");
    return v;
  };
  std::string tok;
  next(tok);  // "solid"
  // The name runs to the end of the line.
  while (pos < buf.size() && buf[pos] != '\n') ++pos;
  bool ended = false;
  while (next(tok)) {
    if (tok == "endsolid") {
      ended = true;
      break;
    }
    if (tok != "facet") fail("expected 'facet' or 'endsolid', got '" + tok + "'");
    if (!next(tok) || tok != "normal") fail("expected 'normal' after 'facet'");
    for (int k = 0; k < 3; ++k) number("facet normal");
    if (!next(tok) || tok != "outer") fail("expected 'outer loop'");
    if (!next(tok) || tok != "loop") fail("expected 'loop' after 'outer'");
    int idx[3];
    for (int k = 0; k < 3; ++k) {
      if (!next(tok)) fail("file ends inside a facet (truncated)");
      if (tok != "vertex") fail("expected 'vertex' (a facet needs 3), got '" + tok + "'");
      const double x = number("vertex");
      const double y = number("vertex");
      const double z = number("vertex");
      idx[k] = b.vertex(x, y, z);
    }
    if (!next(tok)) fail("file ends inside a facet (truncated)");
    if (tok != "endloop") fail("expected 'endloop' after 3 vertices, got '" + tok + "'");
    if (!next(tok) || tok != "endfacet") fail("expected 'endfacet'");
    b.triangle(idx[0], idx[1], idx[2]);
  }
  if (!ended) fail("no 'endsolid' (truncated file?)");
  return b.take();
}

// ------------------------------------------------------------------ convex hull

__extension__ typedef __int128 i128;  // GCC/Clang extension (exact orientation signs)

struct IPoint {
  int64_t x, y, z;
};

// Sign of ((b - a) x (c - a)) . (p - a), exact for |coordinates| <= 2^33 (differences <= 2^34,
// products <= 2^103 in 128-bit integers).
int orient(const IPoint& a, const IPoint& b, const IPoint& c, const IPoint& p) {
  const i128 bx = b.x - a.x, by = b.y - a.y, bz = b.z - a.z;
  const i128 cx = c.x - a.x, cy = c.y - a.y, cz = c.z - a.z;
  const i128 px = p.x - a.x, py = p.y - a.y, pz = p.z - a.z;
  const i128 nx = by * cz - bz * cy, ny = bz * cx - bx * cz, nz = bx * cy - by * cx;
  const i128 d = nx * px + ny * py + nz * pz;
  return (d > 0) - (d < 0);
}

bool collinear(const IPoint& a, const IPoint& b, const IPoint& c) {
  const i128 bx = b.x - a.x, by = b.y - a.y, bz = b.z - a.z;
  const i128 cx = c.x - a.x, cy = c.y - a.y, cz = c.z - a.z;
  return by * cz - bz * cy == 0 && bz * cx - bx * cz == 0 && bx * cy - by * cx == 0;
}

struct HullFace {
  int v[3];
  int nb[3];  // nb[i]: face across edge v[i] -> v[(i+1)%3]
  Eigen::Vector3d n;  // unnormalised normal in grid coordinates (for "farthest" only)
  std::vector<int> outside;
  bool alive = true;
  int visible_stamp = 0;
  int hidden_stamp = 0;
};

class QuickHull {
 public:
  QuickHull(const std::vector<Eigen::Vector3d>& pts, const std::string& what) : what_(what) {
    const size_t n = pts.size();
    if (n < 4) fail("needs at least 4 points, got " + std::to_string(n));
    Eigen::Vector3d lo = pts[0], hi = pts[0];
    for (const auto& p : pts) {
      if (!p.allFinite()) fail("has a NaN/Inf point");
      lo = lo.cwiseMin(p);
      hi = hi.cwiseMax(p);
    }
    const Eigen::Vector3d centre = 0.5 * (lo + hi);
    const double half = 0.5 * (hi - lo).maxCoeff();
    if (!(half > 0)) fail("is a single point");
    const double h = half / std::ldexp(1.0, 33);
    q_.resize(n);
    d_.resize(n);
    for (size_t i = 0; i < n; ++i) {
      const Eigen::Vector3d g = ((pts[i] - centre) / h).array().round();
      q_[i] = {static_cast<int64_t>(g.x()), static_cast<int64_t>(g.y()), static_cast<int64_t>(g.z())};
      d_[i] = g;
    }
    start_of_.assign(n, -1);
  }

  std::vector<std::array<int, 3>> run() {
    initial_simplex();
    while (!work_.empty()) {
      const int f = work_.back();
      work_.pop_back();
      if (!faces_[f].alive || faces_[f].outside.empty()) continue;
      add_point(f);
    }
    std::vector<std::array<int, 3>> out;
    for (const auto& f : faces_)
      if (f.alive) out.push_back({f.v[0], f.v[1], f.v[2]});
    return out;
  }

 private:
  [[noreturn]] void fail(const std::string& msg) const {
    throw std::invalid_argument("convex hull of " + what_ + ": " + msg);
  }

  int orient_face(const HullFace& f, int p) const { return orient(q_[f.v[0]], q_[f.v[1]], q_[f.v[2]], q_[p]); }

  double height(const HullFace& f, int p) const { return f.n.dot(d_[p] - d_[f.v[0]]); }

  int new_face(int a, int b, int c) {
    HullFace f;
    f.v[0] = a;
    f.v[1] = b;
    f.v[2] = c;
    f.nb[0] = f.nb[1] = f.nb[2] = -1;
    f.n = (d_[b] - d_[a]).cross(d_[c] - d_[a]);
    faces_.push_back(std::move(f));
    return static_cast<int>(faces_.size()) - 1;
  }

  void initial_simplex() {
    const int n = static_cast<int>(q_.size());
    // Two extreme points along the axis of largest spread.
    int ext[6] = {0, 0, 0, 0, 0, 0};
    for (int i = 1; i < n; ++i)
      for (int k = 0; k < 3; ++k) {
        if (d_[i][k] < d_[ext[2 * k]][k]) ext[2 * k] = i;
        if (d_[i][k] > d_[ext[2 * k + 1]][k]) ext[2 * k + 1] = i;
      }
    int a = ext[0], b = ext[1];
    double best = -1;
    for (int k = 0; k < 3; ++k) {
      const double s = (d_[ext[2 * k + 1]] - d_[ext[2 * k]]).squaredNorm();
      if (s > best) {
        best = s;
        a = ext[2 * k];
        b = ext[2 * k + 1];
      }
    }
    if (best <= 0) fail("all points coincide");
    // Farthest from the line ab (approximate pick, exact check).
    int c = -1;
    best = -1;
    const Eigen::Vector3d ab = d_[b] - d_[a];
    for (int i = 0; i < n; ++i) {
      const double s = ab.cross(d_[i] - d_[a]).squaredNorm();
      if (s > best) {
        best = s;
        c = i;
      }
    }
    if (c < 0 || collinear(q_[a], q_[b], q_[c])) {
      c = -1;
      for (int i = 0; i < n && c < 0; ++i)
        if (!collinear(q_[a], q_[b], q_[i])) c = i;
      if (c < 0) fail("all points are collinear");
    }
    // Farthest from the plane abc.
    int d = -1;
    best = -1;
    const Eigen::Vector3d nrm = ab.cross(d_[c] - d_[a]);
    for (int i = 0; i < n; ++i) {
      const double s = std::abs(nrm.dot(d_[i] - d_[a]));
      if (s > best) {
        best = s;
        d = i;
      }
    }
    if (d < 0 || orient(q_[a], q_[b], q_[c], q_[d]) == 0) {
      d = -1;
      for (int i = 0; i < n && d < 0; ++i)
        if (orient(q_[a], q_[b], q_[c], q_[i]) != 0) d = i;
      if (d < 0) fail("all points are coplanar (a flat mesh has no volume)");
    }
    if (orient(q_[a], q_[b], q_[c], q_[d]) > 0) std::swap(b, c);  // now d is below abc
    // Outward faces of the tetrahedron with d below abc.
    const int f0 = new_face(a, b, c), f1 = new_face(a, d, b), f2 = new_face(b, d, c), f3 = new_face(c, d, a);
    const int tet[4] = {f0, f1, f2, f3};
    for (int i = 0; i < 4; ++i)
      for (int e = 0; e < 3; ++e) {
        const int u = faces_[tet[i]].v[e], w = faces_[tet[i]].v[(e + 1) % 3];
        for (int j = 0; j < 4; ++j) {
          if (j == i) continue;
          for (int e2 = 0; e2 < 3; ++e2)
            if (faces_[tet[j]].v[e2] == w && faces_[tet[j]].v[(e2 + 1) % 3] == u) faces_[tet[i]].nb[e] = tet[j];
        }
      }
    for (int i = 0; i < n; ++i) {
      if (i == a || i == b || i == c || i == d) continue;
      for (int f : tet)
        if (orient_face(faces_[f], i) > 0) {
          faces_[f].outside.push_back(i);
          break;
        }
    }
    for (int f : tet)
      if (!faces_[f].outside.empty()) work_.push_back(f);
  }

  void add_point(int f0) {
    // Farthest outside point of f0 (approximate distance; any choice keeps the hull correct).
    auto& out0 = faces_[f0].outside;
    size_t best_k = 0;
    double best = -std::numeric_limits<double>::infinity();
    for (size_t k = 0; k < out0.size(); ++k) {
      const double hgt = height(faces_[f0], out0[k]);
      if (hgt > best) {
        best = hgt;
        best_k = k;
      }
    }
    const int p = out0[best_k];
    out0[best_k] = out0.back();
    out0.pop_back();

    // Faces strictly visible from p: a connected disk on a convex polytope (exact tests).
    ++stamp_;
    visible_.clear();
    visible_.push_back(f0);
    faces_[f0].visible_stamp = stamp_;
    for (size_t k = 0; k < visible_.size(); ++k) {
      const HullFace& f = faces_[visible_[k]];
      for (int e = 0; e < 3; ++e) {
        const int g = f.nb[e];
        HullFace& fg = faces_[g];
        if (fg.visible_stamp == stamp_ || fg.hidden_stamp == stamp_) continue;
        if (orient_face(fg, p) > 0) {
          fg.visible_stamp = stamp_;
          visible_.push_back(g);
        } else {
          fg.hidden_stamp = stamp_;
        }
      }
    }
    // Horizon edges (a -> b as in the visible face) and the cone of new faces on them.
    new_faces_.clear();
    for (int vf : visible_) {
      for (int e = 0; e < 3; ++e) {
        const int g = faces_[vf].nb[e];
        if (faces_[g].visible_stamp == stamp_) continue;
        const int a = faces_[vf].v[e], b = faces_[vf].v[(e + 1) % 3];
        const int nf = new_face(a, b, p);
        faces_[nf].nb[0] = g;
        HullFace& fg = faces_[g];
        int j = 0;
        while (j < 3 && !(fg.v[j] == b && fg.v[(j + 1) % 3] == a)) ++j;
        if (j == 3) fail("internal error: inconsistent adjacency");
        fg.nb[j] = nf;
        if (start_of_[a] != -1) fail("internal error: horizon is not a simple loop");
        start_of_[a] = nf;
        new_faces_.push_back(nf);
      }
    }
    for (int nf : new_faces_) {
      const int b = faces_[nf].v[1];
      const int next = start_of_[b];
      if (next < 0) fail("internal error: horizon is not closed");
      faces_[nf].nb[1] = next;
      faces_[next].nb[2] = nf;
    }
    for (int nf : new_faces_) start_of_[faces_[nf].v[0]] = -1;
    // Hand the outside points of the removed faces to the new ones; the rest are inside.
    for (int vf : visible_) {
      faces_[vf].alive = false;
      for (int pt : faces_[vf].outside) {
        for (int nf : new_faces_)
          if (orient_face(faces_[nf], pt) > 0) {
            faces_[nf].outside.push_back(pt);
            break;
          }
      }
      std::vector<int>().swap(faces_[vf].outside);
    }
    for (int nf : new_faces_)
      if (!faces_[nf].outside.empty()) work_.push_back(nf);
  }

  std::string what_;
  std::vector<IPoint> q_;             // grid coordinates (exact)
  std::vector<Eigen::Vector3d> d_;    // the same as doubles (exact: < 2^53)
  std::vector<HullFace> faces_;
  std::vector<int> work_, visible_, new_faces_, start_of_;
  int stamp_ = 0;
};

}  // namespace

TriangleMesh read_stl(const std::string& path, const Eigen::Vector3d& scale) {
  std::error_code ec;
  if (!fs::exists(path, ec)) throw FileNotFound("STL file '" + path + "' does not exist");
  if (fs::is_directory(path, ec)) throw std::invalid_argument("STL path '" + path + "' is a directory");
  if (!scale.allFinite()) throw std::invalid_argument("STL file '" + path + "': scale has a NaN/Inf entry");
  std::ifstream file(path, std::ios::binary);
  if (!file) throw std::invalid_argument("STL file '" + path + "' cannot be opened (unreadable)");
  std::ostringstream ss;
  ss << file.rdbuf();
  const std::string buf = ss.str();
  const size_t size = buf.size();
  if (size >= 84) {
    const auto* u = reinterpret_cast<const unsigned char*>(buf.data()) + 80;
    const uint32_t n = uint32_t(u[0]) | (uint32_t(u[1]) << 8) | (uint32_t(u[2]) << 16) | (uint32_t(u[3]) << 24);
    const uint64_t expected = 84 + 50 * uint64_t(n);
    if (size == expected) return parse_binary(path, buf, n, scale);
    if (!starts_with_solid(buf)) {
      if (size < expected)
        throw std::invalid_argument("binary STL file '" + path + "' is truncated: its header declares " +
                                    std::to_string(n) + " triangles (" + std::to_string(expected) +
                                    " bytes) but the file has " + std::to_string(size) + " bytes");
      throw std::invalid_argument("'" + path + "' is not an STL file: " + std::to_string(size) +
                                  " bytes match neither a binary STL (84 + 50 x " + std::to_string(n) +
                                  " = " + std::to_string(expected) + " bytes) nor an ASCII one ('solid ...')");
    }
  } else if (!starts_with_solid(buf)) {
    throw std::invalid_argument("'" + path + "' is not an STL file: " + std::to_string(size) +
                                " bytes, shorter than a binary STL header (84) and not ASCII ('solid ...')");
  }
  return parse_ascii(path, buf, scale);
}

TriangleMesh convex_hull(const std::vector<Eigen::Vector3d>& points, const std::string& what) {
  QuickHull qh(points, what);
  const auto tris = qh.run();
  // Keep only the vertices used by the hull, in first-use order.
  TriangleMesh out;
  std::vector<int> remap(points.size(), -1);
  out.triangles.reserve(tris.size());
  for (const auto& t : tris) {
    std::array<int, 3> r;
    for (int k = 0; k < 3; ++k) {
      if (remap[t[k]] < 0) {
        remap[t[k]] = static_cast<int>(out.vertices.size());
        out.vertices.push_back(points[t[k]]);
      }
      r[k] = remap[t[k]];
    }
    out.triangles.push_back(r);
  }
  return out;
}

TriangleMesh bounding_polytope(const TriangleMesh& hull, double tolerance, int max_planes, double* max_error,
                               const std::string& what) {
  if (!(tolerance > 0)) {
    if (max_error) *max_error = 0;
    return hull;
  }
  if (hull.vertices.size() < 4 || hull.triangles.size() < 4)
    throw std::invalid_argument("bounding polytope of " + what + ": needs a closed 3D hull");
  // Facet planes of the hull (unit normal n, offset h: n.x <= h inside).
  const size_t nf = hull.triangles.size();
  std::vector<Eigen::Vector3d> fn(nf);
  std::vector<double> fh(nf);
  for (size_t f = 0; f < nf; ++f) {
    const auto& t = hull.triangles[f];
    const Eigen::Vector3d& a = hull.vertices[t[0]];
    Eigen::Vector3d n = (hull.vertices[t[1]] - a).cross(hull.vertices[t[2]] - a);
    const double len = n.norm();
    fn[f] = len > 0 ? Eigen::Vector3d(n / len) : Eigen::Vector3d::Zero();
    fh[f] = len > 0 ? fn[f].dot(a) : 0.0;
  }
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();
  for (const auto& v : hull.vertices) centre += v;
  centre /= static_cast<double>(hull.vertices.size());
  auto support = [&](const Eigen::Vector3d& n) {
    double best = -std::numeric_limits<double>::infinity();
    for (const auto& v : hull.vertices) best = std::max(best, n.dot(v));
    return best;
  };
  std::vector<Eigen::Vector3d> pn;
  std::vector<double> ph;
  auto add_plane = [&](const Eigen::Vector3d& n, double h) {
    pn.push_back(n);
    ph.push_back(h);
  };
  for (int k = 0; k < 3; ++k) {
    add_plane(Eigen::Vector3d::Unit(k), support(Eigen::Vector3d::Unit(k)));
    add_plane(-Eigen::Vector3d::Unit(k), support(-Eigen::Vector3d::Unit(k)));
  }
  for (int sx = -1; sx <= 1; sx += 2)
    for (int sy = -1; sy <= 1; sy += 2)
      for (int sz = -1; sz <= 1; sz += 2) {
        const Eigen::Vector3d n = Eigen::Vector3d(sx, sy, sz).normalized();
        add_plane(n, support(n));
      }
  std::vector<Eigen::Vector3d> verts;
  double worst = 0;
  for (;;) {
    // Vertices of the plane arrangement: facets of the dual hull (points n / (h - n.c)).
    std::vector<Eigen::Vector3d> dual(pn.size());
    for (size_t i = 0; i < pn.size(); ++i) {
      const double gap = ph[i] - pn[i].dot(centre);
      if (!(gap > 0)) throw std::invalid_argument("bounding polytope of " + what + ": centre not interior (flat hull?)");
      dual[i] = pn[i] / gap;
    }
    const auto tris = QuickHull(dual, "dual of " + what).run();
    verts.clear();
    std::unordered_map<VertexKey, int, VertexKeyHash> seen;
    for (const auto& t : tris) {
      Eigen::Matrix3d A;
      Eigen::Vector3d b;
      for (int r = 0; r < 3; ++r) {
        A.row(r) = pn[t[r]].transpose();
        b[r] = ph[t[r]] - pn[t[r]].dot(centre);
      }
      const Eigen::Vector3d x = centre + A.fullPivLu().solve(b);
      // Several facets of the dual may give the same vertex (4+ planes through it).
      const double q = 1e-12;
      VertexKey key{std::round(x.x() / q), std::round(x.y() / q), std::round(x.z() / q)};
      if (seen.emplace(key, 0).second) verts.push_back(x);
    }
    // The most protruding vertex and the hull facet it violates most.
    worst = 0;
    int worst_face = -1;
    for (const auto& v : verts) {
      for (size_t f = 0; f < nf; ++f) {
        const double e = fn[f].dot(v) - fh[f];
        if (e > worst) {
          worst = e;
          worst_face = static_cast<int>(f);
        }
      }
    }
    if (worst <= tolerance || static_cast<int>(pn.size()) >= max_planes || worst_face < 0) break;
    add_plane(fn[worst_face], fh[worst_face]);
  }
  if (max_error) *max_error = worst;
  return convex_hull(verts, what);
}

double mesh_volume(const TriangleMesh& mesh) {
  double v = 0;
  for (const auto& t : mesh.triangles)
    v += mesh.vertices[t[0]].dot(mesh.vertices[t[1]].cross(mesh.vertices[t[2]]));
  return v / 6.0;
}

}  // namespace dshumanoid
