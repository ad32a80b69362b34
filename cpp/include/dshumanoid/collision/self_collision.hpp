#pragma once
// Self-collision of a floating-base robot with FCL, in the Model/Data split of model/:
//   CollisionModel (immutable, built once from a RobotModel): the simplified collision geometry of
//     every body and the list of body pairs worth checking;
//   CollisionData (per robot, mutable): world placements of the collision objects and scratch
//     buffers; the queries below do not allocate after create_data().
//
// Geometry. Every URDF <collision> element becomes one collision object attached to the body of
// its link, expressed in that body's frame (body_T_frame * frame_T_geometry). Meshes are read
// (STL, scale applied) and simplified at load time to their convex hull (fcl::Convexd, vertices
// in the body frame) or, with CollisionShape::Capsule, to a capsule fitted around that hull;
// boxes, spheres and cylinders stay FCL primitives.
//
// Pairs (CollisionModel::pairs), the rule: start from all pairs of bodies that have geometry and
// drop, in this order,
//   1. Adjacent: parent-child bodies (they touch at their joint by construction);
//   2. Neutral: pairs in collision at the neutral configuration (RobotModel::neutral(): joints at
//      0 clamped into limits), i.e. overlapping hulls of neighbours by construction (the hull of
//      a hip part swallows its neighbour's); these can never be separated usefully;
//   3. Often: near neighbours (bodies two joints apart: grandparent-grandchild or siblings) that
//      collide in more than `often_fraction` of `samples` random configurations (joints uniform
//      within limits, seeded): hulls overlapping around the joints between them (e.g. the
//      iCub's hip_1 bracket hull and the thigh: 92% of the samples);
//   4. Never: pairs whose distance stays above `margin` over the same samples.
//   3 and 4 are computed once, cacheable to a file keyed by the hash of the URDF content, the
//   model's joints and limits, the simplified geometry and the settings.
// CollisionModel::excluded lists every dropped pair with its reason.
//
// Results. Queries read the body placements of a RobotData after forward_kinematics. Distances
// are in metres; in collision the reported distance is NEGATIVE: minus the penetration depth
// (libccd's MPR through FCL: the depth along MPR's contact normal; close to the minimal
// translation for shallow contacts, an over-estimate for deep ones: 1.07x for a forearm 2.3 cm into
// the chest, 2.2x for the hands overlapping by 5.9 cm; exact for capsule pairs), and the witness
// points are the deepest points along that normal of each object inside the other
// (|point_a - point_b| = depth); a touching contact (MPR: no penetration, GJK: no separation)
// reports 0 with both points at the contact.
//
// Solvers (see self_collision.cpp for the measurements): FCL's libccd-based GJK/MPR with our own
// support functions (a warm-started walk on each hull's vertex graph); no allocation after
// create_data() in any query.

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <limits>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "dshumanoid/collision/mesh_io.hpp"
#include "dshumanoid/model/robot_model.hpp"

namespace dshumanoid {

enum class CollisionShape {
  ConvexHull,  // one convex hull per mesh (default, see the measurements in self_collision.cpp)
  Capsule,     // one capsule fitted around each mesh's hull (conservative, coarser, faster)
};

struct CollisionSettings {
  CollisionShape shape = CollisionShape::ConvexHull;
  double hull_tolerance = 0.0;    // [m] ConvexHull: > 0 simplifies each hull (bounding_polytope in
                                  // mesh_io.hpp) until no vertex sticks out more than this; 0 = exact
  int hull_max_planes = 128;      // cap on the planes of a simplified hull
  int samples = 2000;         // random configurations for the "never close" filter (0: skip it)
  uint64_t seed = 0;          // of those samples (std::mt19937_64)
  double margin = 0.05;       // [m] pairs never closer than this over the samples are dropped
  double often_fraction = 0.5;  // near neighbours (two joints apart) colliding in more than this
                                // fraction of the samples are dropped
  std::string cache_dir;      // "" = no cache; otherwise the pair filter is read from / written to
                              // <cache_dir>/<robot>_selfcollision_<hash>.txt
  int gjk_max_iterations = 128;  // libccd GJK/MPR/EPA (through FCL) iteration cap
  double gjk_tolerance = 1e-11;  // [m] their distance / MPR tolerance (1e-9 left GJK distances
                                 // 1.1e-6 off exact triangle-mesh distances; 1e-11: 4e-16, same speed)
};

/// One collision object: a URDF <collision> element, simplified, fixed to a body.
struct CollisionObject {
  enum class Type { Convex, Box, Sphere, Cylinder, Capsule };
  int body = 0;                 // body index in the RobotModel
  std::string link;             // URDF link of the element
  int element = 0;              // index among the link's <collision> elements
  std::string source;           // mesh file (resolved path) or primitive name
  Type type = Type::Convex;
  Eigen::Isometry3d body_T_shape = Eigen::Isometry3d::Identity();  // shape frame in the body
                                // frame (identity for Convex: its vertices are in the body frame)
  TriangleMesh hull;            // Convex: vertices (body frame) [m] and outward triangles
  Eigen::Vector3d size = Eigen::Vector3d::Zero();  // Box: x,y,z; Sphere: r; Cylinder: r, length;
                                                   // Capsule: r, length of the segment (along z) [m]
  double source_volume = 0.0;   // volume of the mesh's exact convex hull [m^3]
  double volume = 0.0;          // volume of the shape used [m^3]
  double simplification_error = 0.0;  // Convex: largest offset of a simplified-hull vertex
                                      // outside the exact hull's facet planes [m]
  Eigen::Vector3d body_centre = Eigen::Vector3d::Zero();  // bounding sphere in the body frame [m]
  double radius = 0.0;                                    // [m]
};

enum class PairExclusion { Adjacent, Neutral, Often, Never };

struct ExcludedPair {
  int body_a, body_b;
  PairExclusion reason;
  double value;  // Neutral: the (negative) distance at the neutral configuration [m];
                 // Often: fraction of the samples in collision; Never: smallest distance seen over
                 // the samples (a lower bound, > margin) [m]; Adjacent: NaN
};

struct PairDistance {
  int pair = -1;                 // index into CollisionModel::pairs
  int body_a = -1, body_b = -1;  // body indices (as in the pair)
  double distance = 0.0;         // [m]; negative = penetration depth in collision
  Eigen::Vector3d world_p_a = Eigen::Vector3d::Zero();  // witness point on body_a [m]
  Eigen::Vector3d world_p_b = Eigen::Vector3d::Zero();  // witness point on body_b [m]
};

class CollisionData;

class CollisionModel {
 public:
  /// Builds the geometry and the pair list (see the rule above). Throws std::invalid_argument
  /// naming the link and file when a mesh cannot be read or is degenerate.
  static CollisionModel build(const RobotModel& robot, const CollisionSettings& settings = {});

  CollisionModel();
  ~CollisionModel();
  CollisionModel(CollisionModel&&) noexcept;
  CollisionModel& operator=(CollisionModel&&) noexcept;
  CollisionModel(const CollisionModel&) = delete;
  CollisionModel& operator=(const CollisionModel&) = delete;

  CollisionSettings settings;
  std::string robot_name;
  std::vector<std::string> body_names;     // of the RobotModel (nbodies)
  int nbodies = 0;
  std::vector<CollisionObject> objects;    // (nobjects)
  std::vector<std::vector<int>> body_objects;  // objects of each body (nbodies)
  std::vector<std::pair<int, int>> pairs;  // checked body pairs (a < b)
  std::vector<ExcludedPair> excluded;      // dropped body pairs and why
  // Object pairs actually tested: (object a, object b, index into pairs).
  struct ObjectPair {
    int a, b, pair;
  };
  std::vector<ObjectPair> object_pairs;
  std::string cache_file;   // file used (read or written) for the pair filter, "" if none
  bool cache_hit = false;   // the pair filter came from cache_file
  uint64_t hash = 0;        // key of the cache (URDF content, joints, geometry, settings)
  double build_seconds = 0; // time spent in build() (geometry + pair filter)

  int num_pairs() const { return static_cast<int>(pairs.size()); }
  /// Body index by name; std::invalid_argument naming the body and listing the bodies with geometry.
  int body_id(const std::string& name) const;
  CollisionData create_data() const;

  struct Impl;  // FCL shapes (FCL stays a private dependency)
  std::unique_ptr<Impl> impl;
  uint64_t id = 0;  // unique per build, checked against CollisionData::model_id
};

class CollisionData {
 public:
  explicit CollisionData(const CollisionModel& model);
  ~CollisionData();
  CollisionData(CollisionData&&) noexcept;
  CollisionData& operator=(CollisionData&&) noexcept;
  CollisionData(const CollisionData&) = delete;
  CollisionData& operator=(const CollisionData&) = delete;

  uint64_t model_id = 0;
  std::vector<Eigen::Isometry3d> world_T_shape;  // (nobjects), set by update_placements
  std::vector<Eigen::Vector3d> world_centre;     // bounding-sphere centres (nobjects) [m]
  std::vector<std::pair<int, int>> colliding;    // filled by collision_pairs (body pairs, a < b)
  std::vector<PairDistance> closest;             // filled by min_distance, ascending distance
  bool placements_valid = false;
  int last_hit = 0;  // object pair that collided last (checked first next time)

  // scratch (sized at construction)
  std::vector<double> lower_bound;   // (object pairs)
  std::vector<int> order;            // (object pairs)
  std::vector<PairDistance> pair_best;  // (pairs)
  std::vector<char> pair_seen;       // (pairs)

  struct Impl;  // warm starts of the support walks
  std::unique_ptr<Impl> impl;
};

/// Throws std::invalid_argument when data was not created by model, when robot does not match the
/// robot the model was built from (body count/names), or robot_data has not been through
/// forward_kinematics (or belongs to another robot).
void check_collision_inputs(const CollisionModel& model, const CollisionData& data,
                            const RobotModel& robot, const RobotData& robot_data);

/// Copies body placements from robot_data (after forward_kinematics) into data. Validates.
void update_placements(const CollisionModel& model, CollisionData& data, const RobotModel& robot,
                       const RobotData& robot_data);

/// True when any checked pair is in collision (exits at the first one found).
bool in_collision(const CollisionModel& model, CollisionData& data, const RobotModel& robot,
                  const RobotData& robot_data);

/// Fills data.colliding with every colliding checked body pair; returns their number.
int collision_pairs(const CollisionModel& model, CollisionData& data, const RobotModel& robot,
                    const RobotData& robot_data);

/// Fills data.closest with the n closest checked body pairs (n <= 0 or > num_pairs: all),
/// ascending by distance, with witness points; returns the smallest distance (+inf when there is
/// no pair). Bounding spheres give lower bounds that skip pairs that cannot be among the n.
/// With max_distance [m] finite, only pairs nearer than it are listed (maybe none: +inf), and
/// pairs whose bounding spheres are that far apart are not computed at all (the IK's rows).
double min_distance(const CollisionModel& model, CollisionData& data, const RobotModel& robot,
                    const RobotData& robot_data, int n = 1,
                    double max_distance = std::numeric_limits<double>::infinity());

/// Distance between two collision objects at the placements in data (negative in collision),
/// with witness points in world coordinates. For tests and tools.
PairDistance object_distance(const CollisionModel& model, CollisionData& data, int object_a, int object_b);
/// Whether two collision objects intersect at the placements in data.
bool object_collide(const CollisionModel& model, CollisionData& data, int object_a, int object_b);

/// In-process timing for `dshumanoid bench collision`: per configuration (rows of q, N x nq) the
/// mean over `repeats` calls [us] of forward_kinematics, of in_collision (placement update
/// included), of min_distance(n), and of plain FCL on the same shapes and pairs (dynamic AABB tree
/// broad phase + fcl::collide with its default request, first hit) as a reference.
struct CollisionTimings {
  std::vector<double> fk_us, in_collision_us, min_distance_us, fcl_in_collision_us;
  std::vector<char> colliding;      // in_collision result per configuration
  std::vector<char> fcl_colliding;  // the FCL reference's result
  std::vector<double> distance;     // min_distance result per configuration [m]
};
CollisionTimings time_self_collision(const CollisionModel& model, const RobotModel& robot,
                                     const Eigen::Ref<const Eigen::MatrixXd>& q, int repeats, int n = 1);

}  // namespace dshumanoid
