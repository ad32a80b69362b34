#include <pybind11/eigen.h>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>
#include <pybind11/stl/filesystem.h>

#include <filesystem>
#include <map>
#include <string>

#include "argument_checks.hpp"
#include "pickle_state.hpp"
#include "dshumanoid/model/kinematics.hpp"
#include "dshumanoid/model/statics.hpp"
#include "dshumanoid/model/robot_model.hpp"
#include "dshumanoid/model/urdf_loader.hpp"

namespace py = pybind11;
using namespace dshumanoid;

namespace {

using RowMatrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

const char* geometry_type_name(GeometryType t) {
  switch (t) {
    case GeometryType::Mesh: return "mesh";
    case GeometryType::Box: return "box";
    case GeometryType::Cylinder: return "cylinder";
    case GeometryType::Sphere: return "sphere";
  }
  return "unknown";
}

py::list geometry_list(const RobotModel& model, const std::vector<GeometrySpec>& specs) {
  py::list out;
  for (const auto& g : specs) {
    py::dict d;
    d["link"] = g.link;
    d["frame"] = model.frames[g.frame].name;
    d["index"] = g.index;
    d["type"] = geometry_type_name(g.type);
    d["origin"] = Eigen::Matrix4d(g.frame_T_geometry.matrix());
    if (g.type == GeometryType::Mesh) {
      d["mesh_path"] = g.mesh_uri;
      d["scale"] = g.mesh_scale;
    } else {
      d["size"] = g.size;
    }
    out.append(d);
  }
  return out;
}

int frame_of(const RobotModel& model, const py::object& frame) {
  if (py::isinstance<py::str>(frame)) return model.frame_id(frame.cast<std::string>());
  if (PyBool_Check(frame.ptr()) || !PyIndex_Check(frame.ptr()))  // True is not frame 1; np.int64 is an index
    throw py::type_error("frame must be a frame name (str) or index (int), got " + py::repr(frame).cast<std::string>());
  return static_cast<int>(
      dshumanoid_bindings::checked_integer(frame, "frame index", 0, static_cast<long long>(model.frames.size()) - 1));
}

// What a RobotModel is rebuilt from when unpickled: the URDF text and the loader's options.
const std::vector<std::string> kRobotModelState = {"urdf_xml", "urdf_path", "package_dirs", "locked_joints"};

py::dict robot_model_state(const RobotModel& model) {
  py::dict state;
  state["urdf_xml"] = model.urdf_xml;
  state["urdf_path"] = model.urdf_path;
  state["package_dirs"] = model.package_dirs;
  state["locked_joints"] = model.locked_joints;
  return state;
}

RobotModel robot_model_from_state(const py::object& state) {
  using dshumanoid_bindings::state_field;
  const py::dict d = dshumanoid_bindings::checked_state(state, "RobotModel", kRobotModelState);
  UrdfOptions options;
  options.package_dirs = state_field<std::vector<std::string>>(d, "RobotModel", "package_dirs");
  options.locked_joints = state_field<std::map<std::string, double>>(d, "RobotModel", "locked_joints");
  const auto xml = state_field<std::string>(d, "RobotModel", "urdf_xml");
  const auto path = state_field<std::string>(d, "RobotModel", "urdf_path");
  // the same source name in errors as load_urdf_file; the path keeps relative meshes resolvable
  RobotModel model = load_urdf_string(xml, options, path.empty() ? "<string>" : "'" + path + "'");
  model.urdf_path = path;
  return model;
}

Eigen::Matrix4d placement_matrix(const RobotModel& model, const RobotData& data, int frame) {
  return frame_placement(model, data, frame).matrix();
}

}  // namespace

void bind_model(py::module_& m) {
  py::class_<RobotData>(m, "RobotData",
                        "Mutable kinematic state of one robot (create with RobotModel.create_data()).")
      .def_property_readonly("q", [](const RobotData& d) { return d.q; },
                             "Configuration of the last forward_kinematics, (nq,).")
      .def_property_readonly("kinematics_valid", [](const RobotData& d) { return d.kinematics_valid; },
                             "True once forward_kinematics has run on this data (the placements are those of q).")
      .def_property_readonly(
          "body_positions",
          [](const RobotData& d) {
            RowMatrix P(d.world_p_body.size(), 3);
            for (size_t i = 0; i < d.world_p_body.size(); ++i) P.row(i) = d.world_p_body[i].transpose();
            return P;
          },
          "World positions of the body origins [m], (nbodies, 3).")
      .def("__copy__", [](const RobotData& d) { return RobotData(d); })
      .def("__deepcopy__", [](const RobotData& d, const py::dict&) { return RobotData(d); }, py::arg("memo"),
           "An independent RobotData of the same model holding the same state.");

  py::class_<RobotModel>(m, "RobotModel",
                         "Immutable kinematic tree of a floating-base robot loaded from URDF.\n\n"
                         "q (nq = 7 + njoints): [base xyz [m], base quaternion (w,x,y,z), joints].\n"
                         "v (nv = 6 + njoints): [base linear velocity [m/s], base angular velocity\n"
                         "[rad/s], joint rates]; both base parts in WORLD axes, the linear one of the\n"
                         "base origin.\n\n"
                         "Picklable (multiprocessing, Ray): the state is the URDF text, urdf_path, package_dirs and\n"
                         "locked_joints, and unpickling rebuilds the same model; copy.deepcopy copies it.")
      .def_static(
          "from_urdf",
          [](const std::filesystem::path& path, py::object locked_joints,
             std::vector<std::string> package_dirs) {
            UrdfOptions options;
            options.package_dirs = std::move(package_dirs);
            if (!locked_joints.is_none()) {
              if (py::isinstance<py::dict>(locked_joints)) {
                options.locked_joints = locked_joints.cast<std::map<std::string, double>>();
              } else {
                for (auto name : locked_joints) options.locked_joints[name.cast<std::string>()] = 0.0;
              }
            }
            return load_urdf_file(path.string(), options);
          },
          py::arg("path"), py::kw_only(), py::arg("locked_joints") = py::none(),
          py::arg("package_dirs") = std::vector<std::string>{},
          "Load a URDF file. locked_joints: {name: value [rad or m]} or a list of names (locked at 0)\n"
          "treated as fixed joints. package_dirs: folders searched for package://PKG/... meshes.\n\n"
          "ValueError naming the file and element for: malformed or non-UTF-8 XML, a DTD, nesting deeper\n"
          "than 100 elements, links that are not one tree (self-loop, cycle, two parents, stray link) or a\n"
          "chain over 1000 joints, anything urdfdom cannot read (mass=\"nan\"), non-physical values (mass\n"
          "< 0, inertia not positive-definite or not A + B >= C, negative velocity/effort limit, lower >\n"
          "upper, negative size, zero mesh scale). Links without <inertial> (or mass 0 and a zero inertia)\n"
          "are massless frames.")
      .def_static(
          "from_urdf_string",
          [](const std::string& xml, py::object locked_joints) {
            UrdfOptions options;
            if (!locked_joints.is_none()) options.locked_joints = locked_joints.cast<std::map<std::string, double>>();
            return load_urdf_string(xml, options);
          },
          py::arg("xml"), py::kw_only(), py::arg("locked_joints") = py::none(), "Load URDF XML from a string (the checks of from_urdf).")
      .def_readonly("nq", &RobotModel::nq, "Configuration size (7 + njoints).")
      .def_readonly("nv", &RobotModel::nv, "Velocity size (6 + njoints).")
      .def_readonly("njoints", &RobotModel::njoints, "Number of actuated (not locked) joints.")
      .def_readonly("nbodies", &RobotModel::nbodies, "Rigid bodies after collapsing fixed joints.")
      .def_readonly("name", &RobotModel::name, "Robot name (<robot name=...> of the URDF).")
      .def_readonly("urdf_path", &RobotModel::urdf_path, "File the model was loaded from (\"\" when built from a string).")
      .def_readonly("root_link", &RobotModel::root_link, "URDF root link: the floating base.")
      .def_readonly("package_dirs", &RobotModel::package_dirs, "Folders searched for package://PKG/... mesh URIs.")
      .def_readonly("joint_names", &RobotModel::joint_names, "Actuated joints; joint i is q[7+i], v[6+i].")
      .def_property_readonly("joint_types", [](const RobotModel& model) {
        std::vector<std::string> out;
        for (auto t : model.joint_types) out.push_back(t == JointType::Revolute ? "revolute" : "prismatic");
        return out;
      }, "'revolute' or 'prismatic' per actuated joint (njoints).")
      .def_readonly("frame_names", &RobotModel::frame_names, "Every URDF link, as a frame.")
      .def_readonly("body_names", &RobotModel::body_names, "Root link of each body.")
      .def_readonly("body_parents", &RobotModel::body_parent, "Parent body of each body (-1 for the base).")
      .def_readonly("total_mass", &RobotModel::total_mass, "[kg]")
      .def_readonly("lower_limits", &RobotModel::lower_limits, "Joint position lower limits (njoints,) [rad or m].")
      .def_readonly("upper_limits", &RobotModel::upper_limits, "Joint position upper limits (njoints,) [rad or m].")
      .def_readonly("velocity_limits", &RobotModel::velocity_limits, "(njoints,) [rad/s or m/s].")
      .def_readonly("effort_limits", &RobotModel::effort_limits, "(njoints,) [N.m or N].")
      .def_readonly("locked_joints", &RobotModel::locked_joints, "{name: value} of locked joints.")
      .def_readonly("body_masses", &RobotModel::body_mass, "[kg] per body.")
      .def("neutral", &RobotModel::neutral, "Base at the origin, identity orientation, joints at 0 clamped into limits, (nq,).")
      .def("create_data", &RobotModel::create_data, "A new RobotData for this model.")
      .def("frame_id", &RobotModel::frame_id, py::arg("name"),
           "Frame index by name; ValueError naming the frame (and the closest match) when absent.")
      .def("joint_id", &RobotModel::joint_id, py::arg("name"),
           "Joint index (into joint_names; q[7+i], v[6+i]) by name; ValueError naming the joint (locked, or\n"
           "the closest match) when absent.")
      .def("frame_body", [](const RobotModel& model, const py::object& f) { return model.frames[frame_of(model, f)].body; },
           py::arg("frame"), "Body index a frame is attached to.")
      .def("jacobian_columns", [](const RobotModel& model, const py::object& f) { return model.jacobian_columns(frame_of(model, f)); },
           py::arg("frame"), "Sorted columns of frame_jacobian(frame) that can be non-zero (base 0..5 and ancestor joints).")
      .def("collision_geometry", [](const RobotModel& model) { return geometry_list(model, resolve_geometry(model, true)); },
           "Collision elements as dicts (link, frame, type, origin 4x4 in the frame, mesh_path + scale or size);\n"
           "mesh URIs resolved to files, ValueError naming the link when one cannot be found.")
      .def("visual_geometry", [](const RobotModel& model) { return geometry_list(model, resolve_geometry(model, false)); },
           "Visual elements, as collision_geometry().")
      .def(py::pickle([](const RobotModel& model) { return robot_model_state(model); },
                      [](const py::object& state) { return robot_model_from_state(state); }))
      .def("__copy__", [](const RobotModel& model) { return RobotModel(model); })
      .def("__deepcopy__", [](const RobotModel& model, const py::dict&) { return RobotModel(model); }, py::arg("memo"),
           "A copy of every member (pickling instead rebuilds the model from its URDF text and options).")
      .def("__repr__", [](const RobotModel& model) {
        return "<RobotModel '" + model.name + "' nq=" + std::to_string(model.nq) + " nv=" + std::to_string(model.nv) +
               " frames=" + std::to_string(model.frames.size()) + ">";
      });

  m.def("check_configuration", &check_configuration, py::arg("model"), py::arg("q"),
        "ValueError when q (nq,) has the wrong size, a NaN/Inf, or a non-unit base quaternion.");
  m.def("forward_kinematics", &forward_kinematics, py::arg("model"), py::arg("data"), py::arg("q"),
        "Placements of every body for q (nq,); stored in data.");
  m.def("update_frame_placements", &update_frame_placements, py::arg("model"), py::arg("data"));
  m.def("frame_placement",
        [](const RobotModel& model, const RobotData& data, const py::object& f) {
          return placement_matrix(model, data, frame_of(model, f));
        },
        py::arg("model"), py::arg("data"), py::arg("frame"), "world_T_frame, 4x4 homogeneous [m].");
  m.def("frame_jacobian",
        [](const RobotModel& model, RobotData& data, const py::object& f, const std::string& reference) {
          const ReferenceFrame r = reference_frame_from_string(reference);
          frame_jacobian(model, data, frame_of(model, f), data.J, r);
          return Eigen::MatrixXd(data.J);
        },
        py::arg("model"), py::arg("data"), py::arg("frame"), py::kw_only(), py::arg("reference") = "local_world_aligned",
        "6 x nv Jacobian [linear; angular] of the frame for our v (base twist in world axes), in Pinocchio's\n"
        "conventions: 'local_world_aligned' (default; velocity of the frame origin and angular velocity, world axes),\n"
        "'world' (spatial velocity: velocity of the body point at the world origin, world axes), 'local' (frame\n"
        "origin, frame axes). [m/s, rad/s] per unit of v.");
  m.def("frame_jacobians",
        [](const RobotModel& model, RobotData& data, const std::vector<py::object>& frames, const std::string& reference) {
          const ReferenceFrame r = reference_frame_from_string(reference);
          std::vector<int> ids;
          ids.reserve(frames.size());
          for (const auto& f : frames) ids.push_back(frame_of(model, f));
          // (k, 6, nv) C-ordered: fill each 6 x nv slice through a row-major map.
          py::array_t<double> out({static_cast<py::ssize_t>(ids.size()), py::ssize_t(6), static_cast<py::ssize_t>(model.nv)});
          double* ptr = out.mutable_data();
          for (size_t k = 0; k < ids.size(); ++k) {
            frame_jacobian(model, data, ids[k], data.J, r);
            Eigen::Map<Eigen::Matrix<double, 6, Eigen::Dynamic, Eigen::RowMajor>>(ptr + k * 6 * model.nv, 6, model.nv) = data.J;
          }
          return out;
        },
        py::arg("model"), py::arg("data"), py::arg("frames"), py::kw_only(), py::arg("reference") = "local_world_aligned",
        "Jacobians of several frames in one call, (len(frames), 6, nv); each as frame_jacobian (same reference).");
  m.def("center_of_mass", [](const RobotModel& model, RobotData& data) { return Eigen::Vector3d(center_of_mass(model, data)); },
        py::arg("model"), py::arg("data"), "Whole-body centre of mass [m], (3,).");
  m.def("com_jacobian",
        [](const RobotModel& model, RobotData& data) {
          com_jacobian(model, data, data.J_com);
          return Eigen::MatrixXd(data.J_com);
        },
        py::arg("model"), py::arg("data"), "3 x nv Jacobian of the centre of mass.");
  m.def("static_joint_torques",
        [](const RobotModel& model, RobotData& data, const std::vector<py::tuple>& wrenches, double g) {
          std::vector<ExternalWrench> w(wrenches.size());
          for (size_t k = 0; k < wrenches.size(); ++k) {
            const py::tuple& t = wrenches[k];
            if (t.size() != 2 && t.size() != 3)
              throw std::invalid_argument("static_joint_torques: wrench " + std::to_string(k) +
                                          " must be (frame, force (3,)[, moment (3,)]), got " + std::to_string(t.size()) +
                                          " items");
            const int f = frame_of(model, t[0]);
            w[k].body = model.frames[f].body;
            w[k].point = frame_position(model, data, f);
            w[k].force = t[1].cast<Eigen::Vector3d>();
            if (t.size() == 3) w[k].moment = t[2].cast<Eigen::Vector3d>();
          }
          if (!data.com_valid && data.kinematics_valid) center_of_mass(model, data);
          Eigen::VectorXd tau(model.njoints);
          static_joint_torques(model, data, w.data(), static_cast<int>(w.size()), g, tau);
          return tau;
        },
        py::arg("model"), py::arg("data"), py::arg("wrenches") = std::vector<py::tuple>{}, py::kw_only(),
        py::arg("g") = 9.81,
        "Joint torques (njoints,) [N.m] holding data's configuration (after forward_kinematics) static under\n"
        "gravity g [m/s^2] along world -z and the wrenches, each (frame, force (3,) [N] at the frame's origin[,\n"
        "moment (3,) [N.m]]) in world axes; each joint carries the bodies distal of it (the base's own wrench\n"
        "is not returned): Pinocchio's rnea(q, 0, 0, fext)[6:].");
  m.def("integrate",
        [](const RobotModel& model, const Eigen::VectorXd& q, const Eigen::VectorXd& v, double dt) {
          Eigen::VectorXd out(model.nq);
          integrate(model, q, v, dt, out);
          return out;
        },
        py::arg("model"), py::arg("q"), py::arg("v"), py::arg("dt") = 1.0,
        "q (+) v dt, (nq,): base position += v_lin dt, quaternion = exp(w dt/2) (x) quat, joints += v dt.");
  m.def(
      "read_urdf_tree",
      [](const std::string& path) {
        const UrdfTree tree = read_urdf_tree_file(path);
        auto iso = [](const Eigen::Isometry3d& T) { return Eigen::Matrix4d(T.matrix()); };
        auto geometry = [&](const UrdfGeometryElement& g) {
          py::dict d;
          d["type"] = g.type;
          d["link_T_geometry"] = iso(g.link_T_geometry);
          d["size"] = g.size;
          d["filename"] = g.filename;
          d["scale"] = g.scale;
          d["rgba"] = g.has_color ? py::object(py::cast(g.rgba)) : py::object(py::none());
          return d;
        };
        py::list links, joints;
        for (const auto& l : tree.links) {
          py::dict d;
          d["name"] = l.name;
          d["mass"] = l.mass;
          d["link_T_inertial"] = iso(l.link_T_inertial);
          d["inertia"] = l.inertia;
          py::list visuals, collisions;
          for (const auto& g : l.visuals) visuals.append(geometry(g));
          for (const auto& g : l.collisions) collisions.append(geometry(g));
          d["visuals"] = visuals;
          d["collisions"] = collisions;
          links.append(d);
        }
        for (const auto& j : tree.joints) {
          py::dict d;
          d["name"] = j.name;
          d["type"] = j.type;
          d["parent"] = j.parent;
          d["child"] = j.child;
          d["parent_T_joint"] = iso(j.parent_T_joint);
          d["axis"] = j.axis;
          d["has_limits"] = j.has_limits;
          d["lower"] = j.lower;
          d["upper"] = j.upper;
          d["effort"] = j.effort;
          d["velocity"] = j.velocity;
          d["damping"] = j.damping;
          joints.append(d);
        }
        py::dict out;
        out["name"] = tree.name;
        out["root"] = tree.root;
        out["path"] = tree.path;
        out["links"] = links;
        out["joints"] = joints;
        return out;
      },
      py::arg("path"),
      "The URDF as urdfdom reads it, every link kept (fixed joints not merged): dict name, root, path, links\n"
      "[{name, mass [kg], link_T_inertial (4, 4), inertia (3, 3) [kg.m^2], visuals, collisions: [{type, link_T_geometry,\n"
      "size, filename, scale, rgba or None}]}], joints (depth first, siblings by name) [{name, type, parent, child,\n"
      "parent_T_joint (4, 4), axis, has_limits, lower, upper, effort, velocity, damping}]. The same parser and\n"
      "errors as RobotModel.from_urdf (ValueError naming the file and element).");
}
