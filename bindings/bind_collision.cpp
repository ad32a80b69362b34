// dshumanoid._core.collision: self-collision of a RobotModel with FCL (cpp/include/dshumanoid/
// collision/self_collision.hpp) and the mesh utilities behind it (mesh_io.hpp). Same calling
// convention as the kinematics: (collision model, collision data, robot model, robot data),
// queries read the body placements of the last forward_kinematics. Units: metres.
#include <pybind11/eigen.h>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>
#include <pybind11/stl/filesystem.h>

#include <cmath>
#include <filesystem>
#include <iomanip>
#include <sstream>
#include <string>

#include "argument_checks.hpp"
#include "dshumanoid/collision/mesh_io.hpp"
#include "dshumanoid/collision/self_collision.hpp"
#include "dshumanoid/model/kinematics.hpp"

namespace py = pybind11;
using namespace dshumanoid;

namespace {

using RowMatrixXd = Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor>;
using RowMatrixXi = Eigen::Matrix<int, Eigen::Dynamic, 3, Eigen::RowMajor>;

py::tuple mesh_arrays(const TriangleMesh& mesh) {
  RowMatrixXd V(mesh.vertices.size(), 3);
  for (size_t i = 0; i < mesh.vertices.size(); ++i) V.row(i) = mesh.vertices[i].transpose();
  RowMatrixXi F(mesh.triangles.size(), 3);
  for (size_t i = 0; i < mesh.triangles.size(); ++i)
    F.row(i) << mesh.triangles[i][0], mesh.triangles[i][1], mesh.triangles[i][2];
  return py::make_tuple(V, F);
}

const char* type_name(CollisionObject::Type t) {
  switch (t) {
    case CollisionObject::Type::Convex: return "convex";
    case CollisionObject::Type::Box: return "box";
    case CollisionObject::Type::Sphere: return "sphere";
    case CollisionObject::Type::Cylinder: return "cylinder";
    case CollisionObject::Type::Capsule: return "capsule";
  }
  return "unknown";
}

const char* reason_name(PairExclusion r) {
  switch (r) {
    case PairExclusion::Adjacent: return "adjacent";
    case PairExclusion::Neutral: return "neutral";
    case PairExclusion::Often: return "often";
    case PairExclusion::Never: return "never";
  }
  return "unknown";
}

py::dict object_dict(const CollisionModel& m, int o) {
  const CollisionObject& obj = m.objects[o];
  py::dict d;
  d["index"] = o;
  d["body"] = m.body_names[obj.body];
  d["link"] = obj.link;
  d["element"] = obj.element;
  d["type"] = type_name(obj.type);
  d["source"] = obj.source;
  d["origin"] = Eigen::Matrix4d(obj.body_T_shape.matrix());
  if (obj.type == CollisionObject::Type::Convex) {
    py::tuple vf = mesh_arrays(obj.hull);
    d["vertices"] = vf[0];
    d["faces"] = vf[1];
  }
  switch (obj.type) {
    case CollisionObject::Type::Box: d["size"] = obj.size; break;
    case CollisionObject::Type::Sphere: d["radius"] = obj.size.x(); break;
    case CollisionObject::Type::Cylinder:
    case CollisionObject::Type::Capsule:
      d["radius"] = obj.size.x();
      d["length"] = obj.size.y();
      break;
    default: break;
  }
  d["volume"] = obj.volume;
  d["hull_volume"] = obj.source_volume;
  d["simplification_error"] = obj.simplification_error;
  d["bounding_centre"] = obj.body_centre;
  d["bounding_radius"] = obj.radius;
  return d;
}

struct NamedPairDistance {
  std::string body_a, body_b;
  int pair;
  double distance;
  Eigen::Vector3d point_a, point_b;
};

py::list pair_names(const CollisionModel& m, const std::vector<std::pair<int, int>>& pairs) {
  py::list out;
  for (const auto& [a, b] : pairs) out.append(py::make_tuple(m.body_names[a], m.body_names[b]));
  return out;
}

}  // namespace

void bind_collision(py::module_& m) {
  m.def(
      "read_stl",
      [](const std::filesystem::path& path, const Eigen::Vector3d& scale) { return mesh_arrays(read_stl(path.string(), scale)); },
      py::arg("path"), py::arg("scale") = Eigen::Vector3d::Ones(),
      "Read a binary or ASCII STL file -> (vertices (n, 3) float64 with `scale` applied per axis, faces (m, 3)\n"
      "int32). Exact duplicate vertices are merged. ValueError naming the file when it is missing, truncated or\n"
      "not an STL.");
  m.def(
      "convex_hull",
      [](const Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor>& points) {
        std::vector<Eigen::Vector3d> pts(points.rows());
        for (Eigen::Index i = 0; i < points.rows(); ++i) pts[i] = points.row(i).transpose();
        return mesh_arrays(convex_hull(pts));
      },
      py::arg("points"),
      "Convex hull of points (n, 3) -> (vertices (k, 3), faces (m, 3)), faces counter-clockwise seen from\n"
      "outside, vertices copies of input points. ValueError when the points do not span 3D.");

  py::class_<NamedPairDistance>(m, "PairDistance", "Distance of one checked body pair (see min_distance).")
      .def_readonly("body_a", &NamedPairDistance::body_a, "First body of the pair (name).")
      .def_readonly("body_b", &NamedPairDistance::body_b, "Second body of the pair (name), after body_a in the tree order.")
      .def_readonly("pair", &NamedPairDistance::pair, "Index into CollisionModel.pairs.")
      .def_readonly("distance", &NamedPairDistance::distance,
                    "[m]; negative in collision: minus the penetration depth (MPR), 0 when touching.")
      .def_readonly("point_a", &NamedPairDistance::point_a,
                    "Witness point on body_a, world frame (3,) [m]: the closest point, or in collision the\n"
                    "deepest point of body_a inside body_b.")
      .def_readonly("point_b", &NamedPairDistance::point_b, "Witness point on body_b, world frame (3,) [m].")
      .def("__repr__", [](const NamedPairDistance& d) {
        std::ostringstream ss;
        ss << "<PairDistance " << d.body_a << " - " << d.body_b << " distance=" << std::setprecision(6) << d.distance
           << " m>";
        return ss.str();
      });

  py::class_<CollisionData>(m, "CollisionData", "Mutable state of the self-collision queries (CollisionModel.create_data()).")
      .def_readonly("placements_valid", &CollisionData::placements_valid,
                    "True once update_placements (or a query) has set the placements from a RobotData.")
      .def_readwrite("last_hit", &CollisionData::last_hit,
                     "Object pair in_collision tries first (the last colliding one: a warm start); 0 resets it.")
      .def_property_readonly(
          "shape_placements",
          [](const CollisionData& d) {
            py::array_t<double> out({static_cast<py::ssize_t>(d.world_T_shape.size()), py::ssize_t(4), py::ssize_t(4)});
            auto r = out.mutable_unchecked<3>();
            for (size_t o = 0; o < d.world_T_shape.size(); ++o) {
              const Eigen::Matrix4d M = d.world_T_shape[o].matrix();
              for (int i = 0; i < 4; ++i)
                for (int j = 0; j < 4; ++j) r(o, i, j) = M(i, j);
            }
            return out;
          },
          "world_T_shape of every collision object at the last query, (nobjects, 4, 4) [m].");

  py::class_<CollisionModel>(
      m, "CollisionModel",
      "Simplified collision geometry of a robot (one convex hull per URDF collision mesh, in its body frame;\n"
      "FCL primitives for boxes/spheres/cylinders) and the body pairs checked: all pairs minus parent-child ones,\n"
      "minus pairs colliding at the neutral configuration, minus near neighbours (two joints apart) colliding in\n"
      "most random samples, minus pairs never within `margin` over `samples` random configurations.\n"
      "See cpp/include/dshumanoid/collision/self_collision.hpp.")
      .def_static(
          "from_robot",
          [](const RobotModel& robot, const std::string& shape, int samples, const py::object& seed, double margin,
             double often_fraction, double hull_tolerance, double gjk_tolerance, py::object cache_dir) {
            CollisionSettings s;
            if (shape == "convex_hull" || shape == "hull") s.shape = CollisionShape::ConvexHull;
            else if (shape == "capsule") s.shape = CollisionShape::Capsule;
            else throw std::invalid_argument("shape must be 'convex_hull' or 'capsule', got '" + shape + "'");
            s.samples = samples;
            s.seed = dshumanoid_bindings::checked_seed(seed);
            s.margin = margin;
            s.often_fraction = often_fraction;
            s.hull_tolerance = hull_tolerance;
            s.gjk_tolerance = gjk_tolerance;
            if (!cache_dir.is_none()) s.cache_dir = py::str(cache_dir).cast<std::string>();
            py::gil_scoped_release release;
            return CollisionModel::build(robot, s);
          },
          py::arg("model"), py::kw_only(), py::arg("shape") = "convex_hull", py::arg("samples") = 2000,
          py::arg("seed") = 0, py::arg("margin") = 0.05, py::arg("often_fraction") = 0.5,
          py::arg("hull_tolerance") = 0.0, py::arg("gjk_tolerance") = CollisionSettings{}.gjk_tolerance,
          py::arg("cache_dir") = py::none(),
          "Build from a RobotModel (its meshes are read and simplified here). shape: 'convex_hull' or 'capsule';\n"
          "samples/seed: random configurations of the pair filter; margin [m]: pairs never closer are dropped;\n"
          "often_fraction: near neighbours colliding more often are dropped; hull_tolerance [m]: > 0 simplifies\n"
          "hulls conservatively to this accuracy; gjk_tolerance [m]: of the GJK/MPR solvers; cache_dir: folder for the pair-filter cache (keyed by a hash of\n"
          "the URDF, joints, geometry and settings). ValueError naming the link and file for unreadable meshes.")
      .def_readonly("robot_name", &CollisionModel::robot_name, "Name of the RobotModel it was built from.")
      .def_readonly("body_names", &CollisionModel::body_names, "Bodies of the RobotModel (nbodies).")
      .def_property_readonly("num_pairs", &CollisionModel::num_pairs, "Number of checked body pairs (len(pairs)).")
      .def_property_readonly("num_objects", [](const CollisionModel& c) { return c.objects.size(); },
                             "Number of collision objects (len(objects)).")
      .def_property_readonly("pairs", [](const CollisionModel& c) { return pair_names(c, c.pairs); },
                             "Checked body pairs [(name_a, name_b)], body_a before body_b in the tree order.")
      .def_property_readonly(
          "excluded",
          [](const CollisionModel& c) {
            py::list out;
            for (const auto& e : c.excluded)
              out.append(py::make_tuple(c.body_names[e.body_a], c.body_names[e.body_b], reason_name(e.reason), e.value));
            return out;
          },
          "Dropped body pairs [(name_a, name_b, reason, value)]: reason 'adjacent' (value nan), 'neutral'\n"
          "(distance at neutral, <= 0 [m]), 'often' (fraction of samples in collision), 'never' (lower bound of\n"
          "the smallest distance over the samples [m]).")
      .def_property_readonly("objects", [](const CollisionModel& c) {
        py::list out;
        for (size_t o = 0; o < c.objects.size(); ++o) out.append(object_dict(c, static_cast<int>(o)));
        return out;
      }, "Every collision object as a dict (see geometry()).")
      .def(
          "geometry",
          [](const CollisionModel& c, const std::string& body) {
            py::list out;
            for (int o : c.body_objects[c.body_id(body)]) out.append(object_dict(c, o));
            return out;
          },
          py::arg("body"),
          "Collision objects of a body, as dicts: body, link, element, type ('convex', 'box', 'sphere',\n"
          "'cylinder', 'capsule'), source (mesh file), origin (4, 4) body_T_shape; convex: vertices (n, 3) and\n"
          "faces (m, 3) in the BODY frame (origin = identity); box: size (3,); sphere: radius; cylinder/capsule:\n"
          "radius, length (shape z axis). ValueError for an unknown body.")
      .def("body_id", &CollisionModel::body_id, py::arg("name"),
           "Body index by name; ValueError naming the body and listing the bodies with geometry.")
      .def_readonly("cache_file", &CollisionModel::cache_file, "File the pair filter was read from or written to (\"\" if none: no cache_dir).")
      .def_readonly("cache_hit", &CollisionModel::cache_hit, "True when the pair filter came from cache_file.")
      .def_readonly("build_seconds", &CollisionModel::build_seconds, "Time spent building (geometry + pair filter) [s].")
      .def_property_readonly("hash", [](const CollisionModel& c) {
        std::ostringstream ss;
        ss << std::hex << std::setw(16) << std::setfill('0') << c.hash;
        return ss.str();
      }, "Key of the cache, 16 hex digits: hash of the URDF content, joints, geometry and settings.")
      .def("create_data", &CollisionModel::create_data, py::keep_alive<0, 1>(), "A new CollisionData for this model.")
      .def("__repr__", [](const CollisionModel& c) {
        return "<CollisionModel '" + c.robot_name + "' objects=" + std::to_string(c.objects.size()) +
               " pairs=" + std::to_string(c.pairs.size()) + ">";
      });

  m.def("update_placements", &update_placements, py::arg("cmodel"), py::arg("cdata"), py::arg("model"),
        py::arg("data"), "Copy the body placements of data (after forward_kinematics) into cdata.");
  m.def("in_collision", &in_collision, py::arg("cmodel"), py::arg("cdata"), py::arg("model"), py::arg("data"),
        "True when any checked pair collides at the placements of data (after forward_kinematics); stops at the\n"
        "first. ValueError when cdata is not from cmodel, model/data are not the robot of cmodel, or FK has not run.");
  m.def(
      "collision_pairs",
      [](const CollisionModel& c, CollisionData& cd, const RobotModel& r, const RobotData& rd) {
        collision_pairs(c, cd, r, rd);
        return pair_names(c, cd.colliding);
      },
      py::arg("cmodel"), py::arg("cdata"), py::arg("model"), py::arg("data"),
      "Every colliding checked body pair [(name_a, name_b)], in the order of CollisionModel.pairs.");
  m.def(
      "min_distance",
      [](const CollisionModel& c, CollisionData& cd, const RobotModel& r, const RobotData& rd, int n, double max_distance) {
        if (std::isnan(max_distance)) throw std::invalid_argument("min_distance: max_distance must not be NaN");
        min_distance(c, cd, r, rd, n, max_distance);
        std::vector<NamedPairDistance> out;
        out.reserve(cd.closest.size());
        for (const auto& d : cd.closest)
          out.push_back({c.body_names[d.body_a], c.body_names[d.body_b], d.pair, d.distance, d.world_p_a, d.world_p_b});
        return out;
      },
      py::arg("cmodel"), py::arg("cdata"), py::arg("model"), py::arg("data"), py::arg("n") = 1,
      py::arg("max_distance") = std::numeric_limits<double>::infinity(),
      "The n closest checked body pairs (n <= 0: all) nearer than max_distance [m] (default: any), ascending by\n"
      "distance, as [PairDistance] (body_a, body_b,\n"
      "distance [m], point_a (3,), point_b (3,): witness points in world coordinates). distance < 0 in collision (minus the penetration\n"
      "depth along MPR's normal; the points are then the deepest points of each body inside the other), 0 when\n"
      "touching.");
  m.def(
      "time_self_collision",
      [](const CollisionModel& c, const RobotModel& r, const Eigen::MatrixXd& q, int repeats, int n) {
        CollisionTimings t;
        {
          py::gil_scoped_release release;
          t = time_self_collision(c, r, q, repeats, n);
        }
        py::dict out;
        out["fk_us"] = t.fk_us;
        out["in_collision_us"] = t.in_collision_us;
        out["min_distance_us"] = t.min_distance_us;
        out["fcl_in_collision_us"] = t.fcl_in_collision_us;
        out["fcl_colliding"] = std::vector<bool>(t.fcl_colliding.begin(), t.fcl_colliding.end());
        std::vector<bool> hit(t.colliding.begin(), t.colliding.end());
        out["colliding"] = hit;
        out["distance"] = t.distance;
        return out;
      },
      py::arg("cmodel"), py::arg("model"), py::arg("configurations"), py::arg("repeats") = 20, py::arg("n") = 1,
      "C++ timing per configuration (rows, N x nq): mean over `repeats` calls [us] of forward_kinematics, of\n"
      "in_collision (placement update included, no warm start from the previous call), of min_distance(n), and\n"
      "of plain FCL on the same shapes and pairs (fcl_in_collision_us: dynamic AABB tree + fcl::collide with the\n"
      "default request, first hit). Also the results: colliding, fcl_colliding, distance [m].");
}
