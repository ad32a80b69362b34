// Self-collision (cpp/include/dshumanoid/collision/): the STL reader on files written here and on an
// iCub mesh, the convex hull and its conservative simplification, the pair filter, the queries on
// known postures (standing, neutral, forearm into the chest, hands into each other), witness points,
// the pair-filter cache, bad input, and no allocation in the queries. This binary links
// tests/cpp/support/allocation_counter.cpp, which replaces the global operator new and, on glibc,
// malloc/calloc/realloc, to count allocations while a flag is on.

#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <random>
#include <set>
#include <string>
#include <vector>

#include <unistd.h>

#include "dshumanoid/collision/mesh_io.hpp"
#include "dshumanoid/collision/self_collision.hpp"
#include "dshumanoid/model/kinematics.hpp"
#include "dshumanoid/model/urdf_loader.hpp"
#include "support/allocation_counter.hpp"

namespace {

namespace dsh = dshumanoid;
namespace fs = std::filesystem;
using Eigen::Vector3d;

// ---------------------------------------------------------------- helpers

fs::path temp_dir(const std::string& tag) {
  static int counter = 0;
  const fs::path p = fs::temp_directory_path() /
                     ("dsh_selfcollision_" + tag + "_" + std::to_string(::getpid()) + "_" + std::to_string(counter++));
  fs::remove_all(p);
  fs::create_directories(p);
  return p;
}

void write_file(const fs::path& p, const std::string& bytes) {
  std::ofstream out(p, std::ios::binary);
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
}

void put_u32(std::string& s, uint32_t v) {
  for (int k = 0; k < 4; ++k) s.push_back(static_cast<char>((v >> (8 * k)) & 0xff));
}
void put_f32(std::string& s, float f) {
  uint32_t u;
  std::memcpy(&u, &f, 4);
  put_u32(s, u);
}

// A unit cube [0, 1]^3 as 12 outward triangles.
std::vector<std::array<Vector3d, 3>> cube_triangles() {
  const Vector3d c[8] = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0}, {0, 0, 1}, {1, 0, 1}, {1, 1, 1}, {0, 1, 1}};
  const int f[12][3] = {{0, 2, 1}, {0, 3, 2}, {4, 5, 6}, {4, 6, 7}, {0, 1, 5}, {0, 5, 4},
                        {1, 2, 6}, {1, 6, 5}, {2, 3, 7}, {2, 7, 6}, {3, 0, 4}, {3, 4, 7}};
  std::vector<std::array<Vector3d, 3>> out;
  for (const auto& t : f) out.push_back({c[t[0]], c[t[1]], c[t[2]]});
  return out;
}

std::string binary_stl(const std::vector<std::array<Vector3d, 3>>& tris, const std::string& header = "") {
  std::string s = header;
  s.resize(80, '\0');
  put_u32(s, static_cast<uint32_t>(tris.size()));
  for (const auto& t : tris) {
    for (int k = 0; k < 3; ++k) put_f32(s, 0.0f);  // normal (ignored)
    for (const auto& v : t)
      for (int k = 0; k < 3; ++k) put_f32(s, static_cast<float>(v[k]));
    s += std::string(2, '\0');
  }
  return s;
}

std::string ascii_stl(const std::vector<std::array<Vector3d, 3>>& tris) {
  std::string s = "solid cube\n";
  for (const auto& t : tris) {
    s += "  facet normal 0 0 0\n    outer loop\n";
    for (const auto& v : t)
      s += "      vertex " + std::to_string(v.x()) + " " + std::to_string(v.y()) + " " + std::to_string(v.z()) + "\n";
    s += "    endloop\n  endfacet\n";
  }
  return s + "endsolid cube\n";
}

template <typename F>
std::string error_of(F&& f) {
  try {
    f();
  } catch (const std::invalid_argument& e) {
    return e.what();
  } catch (const std::exception& e) {
    return std::string("WRONG TYPE: ") + e.what();
  }
  return "NO ERROR";
}

// Largest offset of any point outside the hull's facet planes [m].
double max_outside(const dsh::TriangleMesh& hull, const std::vector<Vector3d>& pts) {
  double worst = -1e300;
  for (const auto& t : hull.triangles) {
    const Vector3d& a = hull.vertices[t[0]];
    Vector3d n = (hull.vertices[t[1]] - a).cross(hull.vertices[t[2]] - a);
    if (n.norm() == 0) continue;
    n.normalize();
    for (const auto& p : pts) worst = std::max(worst, n.dot(p - a));
  }
  return worst;
}

// Closed, consistently oriented 2-manifold: every directed edge once, its reverse once.
void expect_closed_manifold(const dsh::TriangleMesh& m) {
  std::map<std::pair<int, int>, int> edges;
  for (const auto& t : m.triangles)
    for (int k = 0; k < 3; ++k) edges[{t[k], t[(k + 1) % 3]}]++;
  for (const auto& [e, count] : edges) {
    ASSERT_EQ(count, 1) << "directed edge " << e.first << "->" << e.second << " used " << count << " times";
    ASSERT_EQ(edges.count({e.second, e.first}), 1u) << "edge " << e.first << "->" << e.second << " has no twin";
  }
  const long V = static_cast<long>(m.vertices.size()), E = static_cast<long>(edges.size()) / 2,
             F = static_cast<long>(m.triangles.size());
  EXPECT_EQ(V - E + F, 2) << "Euler characteristic of a convex polytope";
}

std::string icub_urdf() {
  const std::string path = DSH_ICUB_URDF;
  if (path.empty() || !fs::is_regular_file(path)) return "";
  return path;
}

// Standing posture of the issue (everything else 0, within limits).
const std::map<std::string, double> kStanding = {
    {"l_hip_pitch", 0.35},      {"r_hip_pitch", 0.35},     {"l_knee", -0.7},         {"r_knee", -0.7},
    {"l_ankle_pitch", -0.35},   {"r_ankle_pitch", -0.35},  {"l_shoulder_pitch", -0.3}, {"r_shoulder_pitch", -0.3},
    {"l_shoulder_roll", 0.4},   {"r_shoulder_roll", 0.4},  {"l_elbow", 0.8},          {"r_elbow", 0.8}};

class CollisionICub : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    if (icub_urdf().empty()) return;
    robot_ = std::make_unique<dsh::RobotModel>(dsh::load_urdf_file(icub_urdf()));
    cmodel_ = std::make_unique<dsh::CollisionModel>(dsh::CollisionModel::build(*robot_));
  }
  static void TearDownTestSuite() {
    cmodel_.reset();
    robot_.reset();
  }
  void SetUp() override {
    ASSERT_FALSE(icub_urdf().empty()) << "DSH_ICUB_URDF ('" << DSH_ICUB_URDF
                                      << "') is not a file: configure with -DDSH_ICUB_URDF=<icub-models>/share/iCub/"
                                         "robots/iCubGazeboV2_5/model.urdf";
    rdata_ = std::make_unique<dsh::RobotData>(*robot_);
    cdata_ = std::make_unique<dsh::CollisionData>(*cmodel_);
  }

  // Standing posture with some joints replaced, clamped into limits.
  Eigen::VectorXd posture(const std::map<std::string, double>& changes = {}) const {
    std::map<std::string, double> joints = kStanding;
    for (const auto& [k, v] : changes) joints[k] = v;
    Eigen::VectorXd q = robot_->neutral();
    for (const auto& [name, value] : joints) {
      const int j = robot_->joint_id(name);
      q[7 + j] = std::clamp(value, robot_->lower_limits[j], robot_->upper_limits[j]);
    }
    return q;
  }
  std::set<std::pair<std::string, std::string>> colliding(const Eigen::VectorXd& q) {
    dsh::forward_kinematics(*robot_, *rdata_, q);
    dsh::collision_pairs(*cmodel_, *cdata_, *robot_, *rdata_);
    std::set<std::pair<std::string, std::string>> out;
    for (const auto& [a, b] : cdata_->colliding) out.insert({cmodel_->body_names[a], cmodel_->body_names[b]});
    return out;
  }
  // Distance of one body pair at q (all pairs computed).
  dsh::PairDistance pair_distance(const Eigen::VectorXd& q, const std::string& a, const std::string& b) {
    dsh::forward_kinematics(*robot_, *rdata_, q);
    dsh::min_distance(*cmodel_, *cdata_, *robot_, *rdata_, 0);
    const int ia = cmodel_->body_id(a), ib = cmodel_->body_id(b);
    for (const auto& d : cdata_->closest)
      if ((d.body_a == ia && d.body_b == ib) || (d.body_a == ib && d.body_b == ia)) return d;
    ADD_FAILURE() << "pair " << a << " - " << b << " is not checked";
    return {};
  }

  static std::unique_ptr<dsh::RobotModel> robot_;
  static std::unique_ptr<dsh::CollisionModel> cmodel_;
  std::unique_ptr<dsh::RobotData> rdata_;
  std::unique_ptr<dsh::CollisionData> cdata_;
};
std::unique_ptr<dsh::RobotModel> CollisionICub::robot_;
std::unique_ptr<dsh::CollisionModel> CollisionICub::cmodel_;

// Forearm driven into the chest: shoulder roll at its lower limit (0), shoulder yaw inward, elbow
// bent; with the elbow at the standing 0.8 rad the same arm is 3.7 cm clear of the chest.
std::map<std::string, double> forearm_into_chest(const std::string& side, double elbow = 1.8) {
  return {{side + "_shoulder_roll", 0.0}, {side + "_shoulder_yaw", 1.1}, {side + "_elbow", elbow}};
}
// Both arms forward and inward until the hands overlap; with the yaw at 0.2 they are apart.
std::map<std::string, double> hands_together(double yaw = 1.15) {
  std::map<std::string, double> j;
  for (const std::string s : {"l", "r"}) {
    j[s + "_shoulder_pitch"] = -0.6;
    j[s + "_shoulder_roll"] = 0.25;
    j[s + "_shoulder_yaw"] = yaw;
    j[s + "_elbow"] = 0.7;
  }
  return j;
}

// ================================================================ STL reader

TEST(CollisionReadStl, BinaryAndAsciiCubeAgree) {
  const fs::path dir = temp_dir("stl");
  write_file(dir / "cube_bin.stl", binary_stl(cube_triangles()));
  write_file(dir / "cube_bin_solid_header.stl", binary_stl(cube_triangles(), "solid but binary"));
  write_file(dir / "cube_ascii.stl", ascii_stl(cube_triangles()));
  const Vector3d scale(0.001, 0.002, 0.003);
  for (const char* name : {"cube_bin.stl", "cube_bin_solid_header.stl", "cube_ascii.stl"}) {
    SCOPED_TRACE(name);
    const dsh::TriangleMesh m = dsh::read_stl((dir / name).string(), scale);
    EXPECT_EQ(m.vertices.size(), 8u) << "duplicates merged";
    ASSERT_EQ(m.triangles.size(), 12u);
    Vector3d hi = Vector3d::Zero();
    for (const auto& v : m.vertices) hi = hi.cwiseMax(v);
    EXPECT_NEAR((hi - scale).norm(), 0.0, 1e-15) << "scale applied per axis";
    EXPECT_NEAR(dsh::mesh_volume(m), scale.prod(), 1e-18) << "outward triangles preserved";
  }
  fs::remove_all(dir);
}

TEST(CollisionReadStl, ErrorsNameTheFile) {
  const fs::path dir = temp_dir("stlerr");
  const std::string good = binary_stl(cube_triangles());
  write_file(dir / "truncated.stl", good.substr(0, good.size() - 20));
  write_file(dir / "text.stl", "this is not a mesh file at all, but long enough to have an 84-byte header ............");
  write_file(dir / "tiny.stl", "abc");
  std::string ascii = ascii_stl(cube_triangles());
  write_file(dir / "ascii_truncated.stl", ascii.substr(0, ascii.size() / 2));
  std::string bad_number = ascii;
  bad_number.replace(bad_number.find("vertex ") + 7, 1, "x");
  write_file(dir / "ascii_bad_number.stl", bad_number);

  const std::string missing = (dir / "missing.stl").string();
  std::string e = error_of([&] { dsh::read_stl(missing); });
  EXPECT_NE(e.find(missing), std::string::npos) << e;
  EXPECT_NE(e.find("does not exist"), std::string::npos) << e;
  e = error_of([&] { dsh::read_stl((dir / "truncated.stl").string()); });
  EXPECT_NE(e.find("truncated.stl"), std::string::npos) << e;
  EXPECT_NE(e.find("truncated"), std::string::npos) << e;
  EXPECT_NE(e.find("12 triangles"), std::string::npos) << e;
  e = error_of([&] { dsh::read_stl((dir / "text.stl").string()); });
  EXPECT_NE(e.find("text.stl"), std::string::npos) << e;
  EXPECT_TRUE(e.find("not an STL") != std::string::npos || e.find("truncated") != std::string::npos) << e;
  e = error_of([&] { dsh::read_stl((dir / "tiny.stl").string()); });
  EXPECT_NE(e.find("not an STL"), std::string::npos) << e;
  e = error_of([&] { dsh::read_stl((dir / "ascii_truncated.stl").string()); });
  EXPECT_NE(e.find("ascii_truncated.stl"), std::string::npos) << e;
  EXPECT_NE(e.find("line"), std::string::npos) << e;
  e = error_of([&] { dsh::read_stl((dir / "ascii_bad_number.stl").string()); });
  EXPECT_NE(e.find("ascii_bad_number.stl' line 4"), std::string::npos) << e;
  e = error_of([&] { dsh::read_stl(dir.string()); });
  EXPECT_NE(e.find("directory"), std::string::npos) << e;
  fs::remove_all(dir);
}

TEST(CollisionReadStl, ICubMeshInMetres) {
  const std::string urdf = icub_urdf();
  ASSERT_FALSE(urdf.empty()) << "DSH_ICUB_URDF is not set to a file";
  const fs::path mesh = fs::path(urdf).parent_path().parent_path().parent_path() / "meshes" / "simmechanics" /
                        "sim_sea_2-5_chest_bb_prt-binary.stl";
  ASSERT_TRUE(fs::is_regular_file(mesh)) << mesh;
  const uintmax_t bytes = fs::file_size(mesh);
  const dsh::TriangleMesh m = dsh::read_stl(mesh.string(), Vector3d::Constant(0.001));
  EXPECT_EQ(m.triangles.size(), (bytes - 84) / 50);
  EXPECT_GT(m.vertices.size(), 100u);
  Vector3d lo = m.vertices[0], hi = lo;
  for (const auto& v : m.vertices) {
    lo = lo.cwiseMin(v);
    hi = hi.cwiseMax(v);
  }
  // The iCub chest is a few decimetres across: metres after the 0.001 scale.
  EXPECT_GT((hi - lo).maxCoeff(), 0.1);
  EXPECT_LT((hi - lo).maxCoeff(), 0.5);
}

// ================================================================ convex hull

TEST(CollisionConvexHull, DegenerateCloudsWithDuplicatesAndCoplanarPoints) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-1, 1);
  std::vector<Vector3d> pts;
  // A grid on every face of a cube (massively coplanar), its corners repeated, and inner points.
  for (int i = 0; i <= 6; ++i)
    for (int j = 0; j <= 6; ++j) {
      const double a = -1 + i / 3.0, b = -1 + j / 3.0;
      for (double s : {-1.0, 1.0}) {
        pts.emplace_back(s, a, b);
        pts.emplace_back(a, s, b);
        pts.emplace_back(a, b, s);
      }
    }
  for (int k = 0; k < 500; ++k) pts.emplace_back(0.9 * u(rng), 0.9 * u(rng), 0.9 * u(rng));
  for (int k = 0; k < 20; ++k) pts.push_back(pts[k]);
  const dsh::TriangleMesh hull = dsh::convex_hull(pts);
  expect_closed_manifold(hull);
  EXPECT_LE(max_outside(hull, pts), 1e-12);
  EXPECT_LE(max_outside(hull, hull.vertices), 1e-12) << "convex";
  EXPECT_NEAR(dsh::mesh_volume(hull), 8.0, 1e-12);
  EXPECT_EQ(hull.vertices.size(), 8u) << "coplanar face points are not hull vertices";

  // Random points on a sphere: all of them are vertices.
  std::vector<Vector3d> sphere;
  std::normal_distribution<double> g;
  for (int k = 0; k < 2000; ++k) sphere.push_back(Vector3d(g(rng), g(rng), g(rng)).normalized() * 0.05);
  const dsh::TriangleMesh sh = dsh::convex_hull(sphere);
  expect_closed_manifold(sh);
  EXPECT_EQ(sh.vertices.size(), sphere.size());
  EXPECT_LE(max_outside(sh, sphere), 1e-15);
}

TEST(CollisionConvexHull, RejectsFlatInput) {
  std::vector<Vector3d> flat;
  for (int i = 0; i < 10; ++i)
    for (int j = 0; j < 10; ++j) flat.emplace_back(i, j, 0.5);
  EXPECT_NE(error_of([&] { dsh::convex_hull(flat, "flat plate"); }).find("flat plate"), std::string::npos);
  EXPECT_NE(error_of([&] { dsh::convex_hull(flat); }).find("coplanar"), std::string::npos);
  EXPECT_NE(error_of([&] { dsh::convex_hull({Vector3d::Zero(), Vector3d::UnitX(), Vector3d::UnitY()}); })
                .find("at least 4"),
            std::string::npos);
  std::vector<Vector3d> line;
  for (int i = 0; i < 10; ++i) line.emplace_back(i, 2 * i, 3 * i);
  const std::string e = error_of([&] { dsh::convex_hull(line); });
  EXPECT_TRUE(e.find("collinear") != std::string::npos || e.find("coplanar") != std::string::npos) << e;
  EXPECT_NE(error_of([&] { dsh::convex_hull({Vector3d::Zero(), Vector3d::UnitX(), Vector3d::UnitY(),
                                             Vector3d(0, 0, NAN)}); })
                .find("NaN"),
            std::string::npos);
}

TEST_F(CollisionICub, EveryHullContainsItsMeshAndIsConvex) {
  const auto specs = dsh::resolve_geometry(*robot_, true);
  int meshes = 0;
  for (const auto& g : specs) {
    if (g.type != dsh::GeometryType::Mesh) continue;
    SCOPED_TRACE(g.mesh_uri);
    const dsh::TriangleMesh mesh = dsh::read_stl(g.mesh_uri, g.mesh_scale);
    const dsh::TriangleMesh hull = dsh::convex_hull(mesh.vertices);
    expect_closed_manifold(hull);
    EXPECT_LE(max_outside(hull, mesh.vertices), 1e-9) << "hull contains every mesh vertex";
    EXPECT_LE(max_outside(hull, hull.vertices), 1e-9) << "hull is convex";
    EXPECT_GT(dsh::mesh_volume(hull), 0);
    ++meshes;
    // The conservative simplification contains the hull too, within its tolerance.
    double err = 0;
    const dsh::TriangleMesh simple = dsh::bounding_polytope(hull, 0.002, 128, &err);
    EXPECT_LE(max_outside(simple, hull.vertices), 1e-9);
    EXPECT_LE(max_outside(simple, simple.vertices), 1e-9);
    EXPECT_LE(simple.vertices.size(), hull.vertices.size() + 8);
    EXPECT_LT(err, 0.005);
  }
  EXPECT_EQ(meshes, 37) << "the iCub 2.5 URDF has 37 collision meshes (and 2 sole boxes)";
}

// ================================================================ model and pairs

TEST_F(CollisionICub, PairRuleAndGeometry) {
  const dsh::CollisionModel& m = *cmodel_;
  EXPECT_EQ(m.objects.size(), 39u);
  EXPECT_GT(m.num_pairs(), 150);
  int adjacent = 0, neutral = 0, often = 0, never = 0;
  std::set<std::pair<int, int>> excluded;
  for (const auto& e : m.excluded) {
    excluded.insert({e.body_a, e.body_b});
    switch (e.reason) {
      case dsh::PairExclusion::Adjacent:
        ++adjacent;
        EXPECT_TRUE(robot_->body_parent[e.body_b] == e.body_a || robot_->body_parent[e.body_a] == e.body_b);
        break;
      case dsh::PairExclusion::Neutral: ++neutral; EXPECT_LE(e.value, 0.0); break;
      case dsh::PairExclusion::Often: ++often; EXPECT_GT(e.value, 0.5); break;
      case dsh::PairExclusion::Never: ++never; EXPECT_GT(e.value, m.settings.margin); break;
    }
  }
  EXPECT_EQ(adjacent, robot_->nbodies - 1);
  EXPECT_GT(neutral, 0);
  EXPECT_GT(never, 0);
  // Every body pair with geometry is either checked or excluded, never both.
  const int with_geometry = robot_->nbodies;  // every iCub body has a collision element
  EXPECT_EQ(static_cast<int>(m.pairs.size() + m.excluded.size()), with_geometry * (with_geometry - 1) / 2);
  for (const auto& p : m.pairs) EXPECT_EQ(excluded.count(p), 0u);
  // Pairs the posture tests rely on are checked.
  std::set<std::pair<std::string, std::string>> names;
  for (const auto& [a, b] : m.pairs) names.insert({m.body_names[a], m.body_names[b]});
  for (const auto& p : std::vector<std::pair<std::string, std::string>>{
           {"chest", "l_forearm"}, {"chest", "r_forearm"}, {"l_hand", "r_hand"}, {"l_forearm", "r_forearm"}})
    EXPECT_EQ(names.count(p), 1u) << p.first << " - " << p.second;
  // Convex objects: vertices in the body frame, so the shape frame is the body frame.
  for (const auto& o : m.objects) {
    if (o.type != dsh::CollisionObject::Type::Convex) {
      EXPECT_EQ(o.type, dsh::CollisionObject::Type::Box);  // the two sole boxes
      continue;
    }
    EXPECT_TRUE(o.body_T_shape.matrix().isIdentity(0));
    for (const auto& v : o.hull.vertices) EXPECT_LE((v - o.body_centre).norm(), o.radius);
  }
}

TEST_F(CollisionICub, StandingNeutralAndGraspPosturesAreFree) {
  EXPECT_TRUE(colliding(posture()).empty());
  EXPECT_TRUE(colliding(robot_->neutral()).empty());
  dsh::forward_kinematics(*robot_, *rdata_, posture());
  EXPECT_FALSE(dsh::in_collision(*cmodel_, *cdata_, *robot_, *rdata_));
  // A two-handed grasp in front of the chest (box about 0.2 m wide).
  std::map<std::string, double> grasp;
  for (const std::string s : {"l", "r"}) {
    grasp[s + "_shoulder_pitch"] = -0.8;
    grasp[s + "_shoulder_roll"] = 0.3;
    grasp[s + "_shoulder_yaw"] = 0.3;
    grasp[s + "_elbow"] = 1.0;
  }
  EXPECT_TRUE(colliding(posture(grasp)).empty());
  // The floating base does not matter.
  Eigen::VectorXd q = posture();
  q.head<3>() << 0.3, -2.0, 0.7;
  q.segment<4>(3) = Eigen::Vector4d(0.3, -0.5, 0.7, 0.4).normalized();
  EXPECT_TRUE(colliding(q).empty());
}

TEST_F(CollisionICub, ForearmIntoChestIsDetected) {
  for (const std::string side : {"l", "r"}) {
    SCOPED_TRACE(side);
    const auto hit = colliding(posture(forearm_into_chest(side)));
    const std::set<std::pair<std::string, std::string>> expected = {{"chest", side + "_forearm"}};
    EXPECT_EQ(hit, expected);
    EXPECT_LT(pair_distance(posture(forearm_into_chest(side)), "chest", side + "_forearm").distance, -0.01);
    // Elbow at the standing angle: clear of the chest by centimetres.
    EXPECT_TRUE(colliding(posture(forearm_into_chest(side, 0.8))).empty());
    EXPECT_GT(pair_distance(posture(forearm_into_chest(side, 0.8)), "chest", side + "_forearm").distance, 0.02);
  }
}

TEST_F(CollisionICub, HandsIntoEachOtherAreDetected) {
  const std::set<std::pair<std::string, std::string>> expected = {{"l_hand", "r_hand"}};
  EXPECT_EQ(colliding(posture(hands_together())), expected);
  EXPECT_LT(pair_distance(posture(hands_together()), "l_hand", "r_hand").distance, -0.02);
  EXPECT_TRUE(colliding(posture(hands_together(0.2))).empty());
  EXPECT_GT(pair_distance(posture(hands_together(0.2)), "l_hand", "r_hand").distance, 0.05);
}

// ================================================================ distances and witness points

// Largest offset of a world point outside object o (0 when inside or on it).
double outside_object(const dsh::CollisionModel& m, const dsh::CollisionData& d, int o, const Vector3d& world_p) {
  const auto& obj = m.objects[o];
  const Vector3d p = d.world_T_shape[o].inverse() * world_p;
  if (obj.type == dsh::CollisionObject::Type::Box) return ((p.cwiseAbs() - 0.5 * obj.size).cwiseMax(0.0)).norm();
  return std::max(0.0, max_outside(obj.hull, {p}));
}

TEST_F(CollisionICub, WitnessPointsMatchTheDistance) {
  std::mt19937_64 rng(11);
  int separated = 0, penetrating = 0;
  for (int trial = 0; trial < 300; ++trial) {
    Eigen::VectorXd q = robot_->neutral();
    for (int j = 0; j < robot_->njoints; ++j)
      q[7 + j] = std::uniform_real_distribution<double>(robot_->lower_limits[j], robot_->upper_limits[j])(rng);
    dsh::forward_kinematics(*robot_, *rdata_, q);
    const double dmin = dsh::min_distance(*cmodel_, *cdata_, *robot_, *rdata_, 5);
    ASSERT_EQ(cdata_->closest.size(), 5u);
    EXPECT_EQ(dmin, cdata_->closest[0].distance);
    const bool hit = dsh::in_collision(*cmodel_, *cdata_, *robot_, *rdata_);
    EXPECT_EQ(hit, dmin < 0) << "boolean check and signed distance agree";
    for (size_t k = 0; k < cdata_->closest.size(); ++k) {
      const auto& d = cdata_->closest[k];
      if (k > 0) EXPECT_LE(cdata_->closest[k - 1].distance, d.distance);
      EXPECT_NEAR((d.world_p_a - d.world_p_b).norm(), std::abs(d.distance), 1e-9);
      if (d.distance > 0) {
        ++separated;
        // Closest points lie on their bodies' shapes.
        double on_a = 1e300, on_b = 1e300;
        for (int o : cmodel_->body_objects[d.body_a]) on_a = std::min(on_a, outside_object(*cmodel_, *cdata_, o, d.world_p_a));
        for (int o : cmodel_->body_objects[d.body_b]) on_b = std::min(on_b, outside_object(*cmodel_, *cdata_, o, d.world_p_b));
        EXPECT_LE(on_a, 1e-7);
        EXPECT_LE(on_b, 1e-7);
      } else if (d.distance < 0) {
        ++penetrating;
      }
    }
    // n closest = the head of all pairs sorted.
    std::vector<dsh::PairDistance> five(cdata_->closest.begin(), cdata_->closest.end());
    dsh::min_distance(*cmodel_, *cdata_, *robot_, *rdata_, 0);
    ASSERT_EQ(static_cast<int>(cdata_->closest.size()), cmodel_->num_pairs());
    for (size_t k = 0; k < five.size(); ++k) EXPECT_NEAR(five[k].distance, cdata_->closest[k].distance, 1e-12);
  }
  EXPECT_GT(separated, 100);
  EXPECT_GT(penetrating, 100);
}

TEST_F(CollisionICub, StandingMinDistanceIsPositive) {
  dsh::forward_kinematics(*robot_, *rdata_, posture());
  const double d = dsh::min_distance(*cmodel_, *cdata_, *robot_, *rdata_, 3);
  EXPECT_GT(d, 0.005);
  const auto& c = cdata_->closest[0];
  EXPECT_NEAR((c.world_p_a - c.world_p_b).norm(), c.distance, 1e-9);
}

// ================================================================ no allocation, timing

TEST_F(CollisionICub, QueriesDoNotAllocate) {
  std::mt19937_64 rng(5);
  std::vector<Eigen::VectorXd> qs;
  for (int k = 0; k < 50; ++k) {
    Eigen::VectorXd q = robot_->neutral();
    for (int j = 0; j < robot_->njoints; ++j)
      q[7 + j] = std::uniform_real_distribution<double>(robot_->lower_limits[j], robot_->upper_limits[j])(rng);
    qs.push_back(q);
  }
  qs.push_back(posture());
  int hits = 0;
  {
    dsh_test::AllocationWindow window;
    for (const auto& q : qs) {
      dsh::forward_kinematics(*robot_, *rdata_, q);
      hits += dsh::in_collision(*cmodel_, *cdata_, *robot_, *rdata_);
      dsh::collision_pairs(*cmodel_, *cdata_, *robot_, *rdata_);
      dsh::min_distance(*cmodel_, *cdata_, *robot_, *rdata_, 3);
      dsh::min_distance(*cmodel_, *cdata_, *robot_, *rdata_, 0);
    }
    window.stop();
    EXPECT_EQ(window.total(), 0);
  }
  EXPECT_GT(hits, 10);
  // The counter works.
  dsh_test::AllocationWindow window;
  auto* v = new std::vector<int>(10);
  window.stop();
  delete v;
  EXPECT_GT(window.total(), 0);
}

TEST_F(CollisionICub, InProcessTiming) {
  Eigen::MatrixXd Q(3, robot_->nq);
  Q.row(0) = posture().transpose();
  Q.row(1) = posture(forearm_into_chest("l")).transpose();
  Q.row(2) = posture(hands_together()).transpose();
  const dsh::CollisionTimings t = dsh::time_self_collision(*cmodel_, *robot_, Q, 3, 1);
  ASSERT_EQ(t.in_collision_us.size(), 3u);
  EXPECT_EQ(t.colliding, (std::vector<char>{0, 1, 1}));
  EXPECT_GT(t.distance[0], 0);
  EXPECT_LT(t.distance[1], 0);
  for (double us : t.in_collision_us) EXPECT_GT(us, 0);
  EXPECT_NE(error_of([&] { dsh::time_self_collision(*cmodel_, *robot_, Q.leftCols(5), 1, 1); }).find("N x nq"),
            std::string::npos);
}

// ================================================================ cache, capsules, bad input

TEST_F(CollisionICub, PairFilterCache) {
  const fs::path dir = temp_dir("cache");
  dsh::CollisionSettings s;
  s.samples = 300;
  s.cache_dir = dir.string();
  const dsh::CollisionModel first = dsh::CollisionModel::build(*robot_, s);
  EXPECT_FALSE(first.cache_hit);
  ASSERT_TRUE(fs::is_regular_file(first.cache_file)) << first.cache_file;
  const dsh::CollisionModel second = dsh::CollisionModel::build(*robot_, s);
  EXPECT_TRUE(second.cache_hit);
  EXPECT_EQ(first.pairs, second.pairs);
  EXPECT_EQ(first.cache_file, second.cache_file);
  // Other settings, other key.
  s.seed = 1;
  const dsh::CollisionModel other = dsh::CollisionModel::build(*robot_, s);
  EXPECT_FALSE(other.cache_hit);
  EXPECT_NE(other.cache_file, first.cache_file);
  // A damaged cache file is recomputed and rewritten.
  write_file(first.cache_file, "# dshumanoid self-collision pair filter v2\nhash 0\n");
  s.seed = 0;
  const dsh::CollisionModel third = dsh::CollisionModel::build(*robot_, s);
  EXPECT_FALSE(third.cache_hit);
  EXPECT_EQ(third.pairs, first.pairs);
  EXPECT_TRUE(dsh::CollisionModel::build(*robot_, s).cache_hit);
  fs::remove_all(dir);
}

TEST_F(CollisionICub, CapsulesAndSimplifiedHulls) {
  dsh::CollisionSettings s;
  s.samples = 200;
  s.shape = dsh::CollisionShape::Capsule;
  const dsh::CollisionModel caps = dsh::CollisionModel::build(*robot_, s);
  s.shape = dsh::CollisionShape::ConvexHull;
  s.hull_tolerance = 0.002;
  const dsh::CollisionModel simple = dsh::CollisionModel::build(*robot_, s);
  dsh::CollisionData dc(caps), ds(simple);
  dsh::forward_kinematics(*robot_, *rdata_, posture());
  EXPECT_FALSE(dsh::in_collision(caps, dc, *robot_, *rdata_));
  EXPECT_FALSE(dsh::in_collision(simple, ds, *robot_, *rdata_));
  for (size_t o = 0; o < caps.objects.size(); ++o) {
    const auto& c = caps.objects[o];
    if (c.type != dsh::CollisionObject::Type::Capsule) continue;
    // Each capsule contains its mesh's hull: every hull vertex within radius of the segment.
    const auto& h = cmodel_->objects[o].hull;
    const Vector3d axis = c.body_T_shape.linear().col(2), mid = c.body_T_shape.translation();
    for (const auto& v : h.vertices) {
      const double t = std::clamp(axis.dot(v - mid), -0.5 * c.size.y(), 0.5 * c.size.y());
      EXPECT_LE((v - (mid + t * axis)).norm(), c.size.x() * (1 + 1e-9));
    }
    EXPECT_GE(c.volume, c.source_volume);
  }
  for (const auto& o : simple.objects)
    if (o.type == dsh::CollisionObject::Type::Convex) EXPECT_GE(o.volume, o.source_volume * (1 - 1e-12));
}

TEST_F(CollisionICub, BadInput) {
  // Collision data from another model.
  dsh::CollisionSettings s;
  s.samples = 0;
  const dsh::CollisionModel other = dsh::CollisionModel::build(*robot_, s);
  dsh::CollisionData foreign(other);
  dsh::forward_kinematics(*robot_, *rdata_, posture());
  EXPECT_NE(error_of([&] { dsh::in_collision(*cmodel_, foreign, *robot_, *rdata_); }).find("not created by this"),
            std::string::npos);
  // Robot data before forward kinematics.
  dsh::RobotData fresh(*robot_);
  EXPECT_NE(error_of([&] { dsh::in_collision(*cmodel_, *cdata_, *robot_, fresh); }).find("forward_kinematics"),
            std::string::npos);
  // Another robot.
  const dsh::RobotModel chain = dsh::load_urdf_file(std::string(DSH_TEST_DATA_DIR) + "/chain.urdf");
  dsh::RobotData chain_data(chain);
  dsh::forward_kinematics(chain, chain_data, chain.neutral());
  EXPECT_NE(error_of([&] { dsh::in_collision(*cmodel_, *cdata_, chain, chain_data); }).find("is not the robot"),
            std::string::npos);
  EXPECT_NE(error_of([&] { dsh::in_collision(*cmodel_, *cdata_, *robot_, chain_data); }).find("bodies"),
            std::string::npos);
  // Unknown body.
  const std::string e = error_of([&] { cmodel_->body_id("l_hnad"); });
  EXPECT_NE(e.find("l_hnad"), std::string::npos) << e;
  EXPECT_NE(e.find("l_hand"), std::string::npos) << "lists the bodies: " << e;
  // Settings.
  s.margin = -1;
  EXPECT_NE(error_of([&] { dsh::CollisionModel::build(*robot_, s); }).find("margin"), std::string::npos);
  s.margin = 0.05;
  s.often_fraction = 2;
  EXPECT_NE(error_of([&] { dsh::CollisionModel::build(*robot_, s); }).find("often_fraction"), std::string::npos);
}

TEST(SelfCollision, UnreadableMeshNamesLinkAndFile) {
  const fs::path dir = temp_dir("urdf");
  write_file(dir / "broken.stl", "definitely not an STL file, and long enough to pass the 84-byte header test .....");
  write_file(dir / "cube.stl", binary_stl(cube_triangles()));
  auto urdf = [&](const std::string& mesh) {
    const std::string inertial =
        "<inertial><mass value='1'/><inertia ixx='0.01' iyy='0.01' izz='0.01' ixy='0' ixz='0' iyz='0'/></inertial>";
    return "<robot name='r'><link name='base'>" + inertial + "<collision><geometry><mesh filename='" + mesh +
           "' scale='0.1 0.1 0.1'/></geometry></collision></link>"
           "<link name='arm'>" + inertial + "<collision><origin xyz='0 0 1'/><geometry><box size='0.1 0.1 0.1'/></geometry></collision>"
           "</link><joint name='j' type='revolute'><parent link='base'/><child link='arm'/><axis xyz='0 1 0'/>"
           "<limit lower='-1' upper='1' effort='1' velocity='1'/></joint></robot>";
  };
  write_file(dir / "bad.urdf", urdf("broken.stl"));
  write_file(dir / "good.urdf", urdf("cube.stl"));
  const std::string e = error_of([&] { dsh::CollisionModel::build(dsh::load_urdf_file((dir / "bad.urdf").string())); });
  EXPECT_NE(e.find("broken.stl"), std::string::npos) << e;
  EXPECT_NE(e.find("link 'base'"), std::string::npos) << e;
  // The same robot with a readable cube: one pair, adjacent, so nothing is checked.
  const dsh::RobotModel good = dsh::load_urdf_file((dir / "good.urdf").string());
  const dsh::CollisionModel cm = dsh::CollisionModel::build(good);
  EXPECT_EQ(cm.objects.size(), 2u);
  EXPECT_EQ(cm.num_pairs(), 0);
  ASSERT_EQ(cm.excluded.size(), 1u);
  EXPECT_EQ(cm.excluded[0].reason, dsh::PairExclusion::Adjacent);
  dsh::RobotData rd(good);
  dsh::forward_kinematics(good, rd, good.neutral());
  dsh::CollisionData cd(cm);
  EXPECT_FALSE(dsh::in_collision(cm, cd, good, rd));
  EXPECT_TRUE(std::isinf(dsh::min_distance(cm, cd, good, rd, 1)));
  fs::remove_all(dir);
}

}  // namespace
