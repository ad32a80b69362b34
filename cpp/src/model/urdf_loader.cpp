#include "dshumanoid/model/urdf_loader.hpp"

#include <console_bridge/console.h>
#include <tinyxml.h>
#include <urdf_parser/urdf_parser.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <limits>
#include <set>
#include <sstream>
#include <stdexcept>

namespace dshumanoid {
namespace fs = std::filesystem;
namespace {

// Collects urdfdom's console_bridge messages so that they end up in our exception text
// instead of on stderr.
class CapturedLog : public console_bridge::OutputHandler {
 public:
  CapturedLog() { console_bridge::useOutputHandler(this); }
  ~CapturedLog() override { console_bridge::restorePreviousOutputHandler(); }
  void log(const std::string& text, console_bridge::LogLevel level, const char*, int) override {
    if (level >= console_bridge::CONSOLE_BRIDGE_LOG_WARN) messages_.push_back(text);
  }
  std::string joined() const {
    std::string out;
    for (const auto& m : messages_) out += (out.empty() ? "" : "; ") + m;
    return out.empty() ? "no detail from urdfdom" : out;
  }

 private:
  std::vector<std::string> messages_;
};

[[noreturn]] void fail(const std::string& source, const std::string& what) {
  throw std::invalid_argument("URDF " + source + ": " + what);
}

Eigen::Matrix3d to_matrix(const urdf::Rotation& r) {
  return Eigen::Quaterniond(r.w, r.x, r.y, r.z).normalized().toRotationMatrix();
}
Eigen::Vector3d to_vector(const urdf::Vector3& v) { return Eigen::Vector3d(v.x, v.y, v.z); }
Eigen::Isometry3d to_isometry(const urdf::Pose& p) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = to_matrix(p.rotation);
  T.translation() = to_vector(p.position);
  return T;
}

std::string joint_type_name(int type) {
  switch (type) {
    case urdf::Joint::REVOLUTE: return "revolute";
    case urdf::Joint::CONTINUOUS: return "continuous";
    case urdf::Joint::PRISMATIC: return "prismatic";
    case urdf::Joint::FLOATING: return "floating";
    case urdf::Joint::PLANAR: return "planar";
    case urdf::Joint::FIXED: return "fixed";
    default: return "unknown";
  }
}

void append_geometry(const RobotModel& model, const urdf::Link& link, int frame,
                     const std::vector<std::pair<urdf::GeometrySharedPtr, urdf::Pose>>& elements,
                     const std::string& source, const char* kind,
                     std::vector<GeometrySpec>& out) {
  (void)model;
  for (size_t i = 0; i < elements.size(); ++i) {
    const auto& geometry = elements[i].first;
    if (!geometry) continue;
    GeometrySpec g;
    g.link = link.name;
    g.frame = frame;
    g.index = static_cast<int>(i);
    g.frame_T_geometry = to_isometry(elements[i].second);
    switch (geometry->type) {
      case urdf::Geometry::MESH: {
        const auto& m = static_cast<const urdf::Mesh&>(*geometry);
        g.type = GeometryType::Mesh;
        g.mesh_uri = m.filename;
        g.mesh_scale = to_vector(m.scale);
        if (g.mesh_uri.empty())
          fail(source, std::string("link '") + link.name + "' " + kind + " " +
                           std::to_string(i) + ": mesh without filename");
        break;
      }
      case urdf::Geometry::BOX:
        g.type = GeometryType::Box;
        g.size = to_vector(static_cast<const urdf::Box&>(*geometry).dim);
        break;
      case urdf::Geometry::CYLINDER: {
        const auto& c = static_cast<const urdf::Cylinder&>(*geometry);
        g.type = GeometryType::Cylinder;
        g.size = Eigen::Vector3d(c.radius, c.length, 0.0);
        break;
      }
      case urdf::Geometry::SPHERE:
        g.type = GeometryType::Sphere;
        g.size = Eigen::Vector3d(static_cast<const urdf::Sphere&>(*geometry).radius, 0.0, 0.0);
        break;
    }
    out.push_back(g);
  }
}

struct Builder {
  const urdf::ModelInterface& urdf;
  const UrdfOptions& options;
  const std::string& source;
  RobotModel model;
  std::set<std::string> locked_seen;
  // Inertia accumulation per body: mass, first moment (in body frame), inertia about body origin.
  std::vector<double> mass;
  std::vector<Eigen::Vector3d> first_moment;
  std::vector<Eigen::Matrix3d> inertia_origin;

  void add_link(const urdf::Link& link, int body, const Eigen::Isometry3d& body_T_link) {
    const int frame = static_cast<int>(model.frames.size());
    Frame f;
    f.name = link.name;
    f.body = body;
    f.body_R_frame = body_T_link.linear();
    f.body_p_frame = body_T_link.translation();
    model.frames.push_back(f);
    model.frame_names.push_back(link.name);
    model.frame_index[link.name] = frame;

    if (link.inertial) {
      const urdf::Inertial& in = *link.inertial;
      if (!(in.mass >= 0.0) || !std::isfinite(in.mass))
        fail(source, "link '" + link.name + "' has an invalid mass " + std::to_string(in.mass));
      Eigen::Matrix3d I;
      I << in.ixx, in.ixy, in.ixz, in.ixy, in.iyy, in.iyz, in.ixz, in.iyz, in.izz;
      if (!I.allFinite()) fail(source, "link '" + link.name + "' has a non-finite inertia");
      const Eigen::Isometry3d body_T_com = body_T_link * to_isometry(in.origin);
      const Eigen::Vector3d c = body_T_com.translation();
      const Eigen::Matrix3d R = body_T_com.linear();
      mass[body] += in.mass;
      first_moment[body] += in.mass * c;
      // Parallel-axis theorem: inertia about the body origin.
      inertia_origin[body] += R * I * R.transpose() +
                              in.mass * (c.squaredNorm() * Eigen::Matrix3d::Identity() - c * c.transpose());
    }
    std::vector<std::pair<urdf::GeometrySharedPtr, urdf::Pose>> collisions, visuals;
    for (const auto& c : link.collision_array)
      if (c) collisions.emplace_back(c->geometry, c->origin);
    for (const auto& v : link.visual_array)
      if (v) visuals.emplace_back(v->geometry, v->origin);
    append_geometry(model, link, frame, collisions, source, "collision", model.collision_geometry);
    append_geometry(model, link, frame, visuals, source, "visual", model.visual_geometry);

    for (const auto& joint_ptr : link.child_joints) {
      const urdf::Joint& joint = *joint_ptr;
      const urdf::LinkConstSharedPtr child = urdf.getLink(joint.child_link_name);
      if (!child) fail(source, "joint '" + joint.name + "' has unknown child link '" +
                                   joint.child_link_name + "'");
      const Eigen::Isometry3d link_T_joint = to_isometry(joint.parent_to_joint_origin_transform);
      const int type = joint.type;
      if (type == urdf::Joint::FLOATING || type == urdf::Joint::PLANAR ||
          type == urdf::Joint::UNKNOWN)
        fail(source, "joint '" + joint.name + "' has unsupported type '" + joint_type_name(type) +
                         "' (only revolute, continuous, prismatic and fixed)");
      if (type == urdf::Joint::FIXED) {
        add_link(*child, body, body_T_link * link_T_joint);
        continue;
      }
      const Eigen::Vector3d axis = to_vector(joint.axis);
      if (!(axis.norm() > 1e-12) || !axis.allFinite())
        fail(source, "joint '" + joint.name + "' has a zero or invalid axis");
      const Eigen::Vector3d unit_axis = axis.normalized();
      const auto locked = options.locked_joints.find(joint.name);
      if (locked != options.locked_joints.end()) {
        locked_seen.insert(joint.name);
        const double value = locked->second;
        if (!std::isfinite(value))
          fail(source, "locked joint '" + joint.name + "' has a non-finite value");
        Eigen::Isometry3d motion = Eigen::Isometry3d::Identity();
        if (type == urdf::Joint::PRISMATIC) motion.translation() = value * unit_axis;
        else motion.linear() = Eigen::AngleAxisd(value, unit_axis).toRotationMatrix();
        model.locked_joints[joint.name] = value;
        add_link(*child, body, body_T_link * link_T_joint * motion);
        continue;
      }
      double lower = -std::numeric_limits<double>::infinity();
      double upper = std::numeric_limits<double>::infinity();
      double velocity = std::numeric_limits<double>::infinity();
      double effort = std::numeric_limits<double>::infinity();
      if (joint.limits) {
        velocity = joint.limits->velocity;
        effort = joint.limits->effort;
        if (type != urdf::Joint::CONTINUOUS) {
          lower = joint.limits->lower;
          upper = joint.limits->upper;
        }
      } else if (type != urdf::Joint::CONTINUOUS) {
        fail(source, "joint '" + joint.name + "' of type " + joint_type_name(type) +
                         " has no <limit> element");
      }
      if (!(lower <= upper))
        fail(source, "joint '" + joint.name + "' has lower limit " + std::to_string(lower) +
                         " above upper limit " + std::to_string(upper));
      const int jid = model.njoints++;
      model.joint_names.push_back(joint.name);
      model.joint_types.push_back(type == urdf::Joint::PRISMATIC ? JointType::Prismatic
                                                                 : JointType::Revolute);
      lowers.push_back(lower);
      uppers.push_back(upper);
      velocities.push_back(velocity);
      efforts.push_back(effort);

      const int child_body = model.nbodies++;
      const Eigen::Isometry3d parent_T_joint = body_T_link * link_T_joint;
      const Eigen::Matrix3d K = [&] {
        Eigen::Matrix3d S;
        S << 0, -unit_axis.z(), unit_axis.y(), unit_axis.z(), 0, -unit_axis.x(), -unit_axis.y(),
            unit_axis.x(), 0;
        return S;
      }();
      model.body_names.push_back(child->name);
      model.body_parent.push_back(body);
      model.body_joint.push_back(jid);
      model.parent_p_joint.push_back(parent_T_joint.translation());
      model.parent_R_joint.push_back(parent_T_joint.linear());
      model.joint_axis.push_back(unit_axis);
      model.parent_axis.push_back(parent_T_joint.linear() * unit_axis);
      model.rodrigues_R1.push_back(parent_T_joint.linear() * K);
      model.rodrigues_R2.push_back(parent_T_joint.linear() * K * K);
      mass.push_back(0.0);
      first_moment.push_back(Eigen::Vector3d::Zero());
      inertia_origin.push_back(Eigen::Matrix3d::Zero());
      std::vector<int> support = model.body_support[body];
      support.push_back(6 + jid);
      model.body_support.push_back(support);
      add_link(*child, child_body, Eigen::Isometry3d::Identity());
    }
  }

  std::vector<double> lowers, uppers, velocities, efforts;

  void build() {
    const urdf::LinkConstSharedPtr root = urdf.getRoot();
    if (!root) fail(source, "no root link");
    model.name = urdf.getName();
    model.root_link = root->name;
    model.body_names.push_back(root->name);
    model.body_parent.push_back(-1);
    model.body_joint.push_back(-1);
    model.parent_p_joint.push_back(Eigen::Vector3d::Zero());
    model.parent_R_joint.push_back(Eigen::Matrix3d::Identity());
    model.joint_axis.push_back(Eigen::Vector3d::Zero());
    model.parent_axis.push_back(Eigen::Vector3d::Zero());
    model.rodrigues_R1.push_back(Eigen::Matrix3d::Zero());
    model.rodrigues_R2.push_back(Eigen::Matrix3d::Zero());
    model.body_support.push_back({0, 1, 2, 3, 4, 5});
    mass.push_back(0.0);
    first_moment.push_back(Eigen::Vector3d::Zero());
    inertia_origin.push_back(Eigen::Matrix3d::Zero());
    add_link(*root, 0, Eigen::Isometry3d::Identity());

    for (const auto& [name, value] : options.locked_joints) {
      (void)value;
      if (!locked_seen.count(name)) {
        const auto joint = urdf.getJoint(name);
        if (!joint) fail(source, "locked joint '" + name + "' does not exist");
        fail(source, "locked joint '" + name + "' is of type " + joint_type_name(joint->type) +
                         ", only revolute, continuous or prismatic joints can be locked");
      }
    }
    model.nq = 7 + model.njoints;
    model.nv = 6 + model.njoints;
    auto to_eigen = [](const std::vector<double>& v) {
      return Eigen::Map<const Eigen::VectorXd>(v.data(), static_cast<Eigen::Index>(v.size())).eval();
    };
    model.lower_limits = to_eigen(lowers);
    model.upper_limits = to_eigen(uppers);
    model.velocity_limits = to_eigen(velocities);
    model.effort_limits = to_eigen(efforts);
    model.total_mass = 0.0;
    for (int b = 0; b < model.nbodies; ++b) {
      const double m = mass[b];
      const Eigen::Vector3d c = m > 0.0 ? Eigen::Vector3d(first_moment[b] / m) : Eigen::Vector3d::Zero();
      model.body_mass.push_back(m);
      model.body_com.push_back(c);
      model.body_inertia.push_back(inertia_origin[b] -
                                   m * (c.squaredNorm() * Eigen::Matrix3d::Identity() - c * c.transpose()));
      model.total_mass += m;
    }
    if (!(model.total_mass > 0.0)) fail(source, "the robot has zero total mass (no <inertial>)");
  }
};

RobotModel build_model(const urdf::ModelInterface& urdf, const UrdfOptions& options,
                       const std::string& source) {
  Builder b{urdf, options, source, RobotModel{}, {}, {}, {}, {}, {}, {}, {}, {}};
  b.build();
  b.model.package_dirs = options.package_dirs;
  return std::move(b.model);
}

}  // namespace

RobotModel load_urdf_string(const std::string& xml, const UrdfOptions& options,
                            const std::string& source_name) {
  {
    // urdfdom reports XML syntax errors without a position: parse once with its tinyxml first.
    TiXmlDocument doc;
    doc.Parse(xml.c_str());
    if (doc.Error())
      fail(source_name, "malformed XML at line " + std::to_string(doc.ErrorRow()) + ", column " +
                            std::to_string(doc.ErrorCol()) + ": " + doc.ErrorDesc());
  }
  urdf::ModelInterfaceSharedPtr urdf;
  {
    CapturedLog log;
    try {
      urdf = urdf::parseURDF(xml);
    } catch (const std::exception& e) {
      fail(source_name, std::string("parse error: ") + e.what());
    }
    if (!urdf) fail(source_name, "parse error: " + log.joined());
  }
  return build_model(*urdf, options, source_name);
}

namespace {

UrdfGeometryElement geometry_element(const urdf::GeometrySharedPtr& g, const urdf::Pose& origin,
                                     const urdf::MaterialSharedPtr& material, const std::string& where) {
  UrdfGeometryElement e;
  e.link_T_geometry = to_isometry(origin);
  if (!g) fail(where, "<geometry> is empty");
  switch (g->type) {
    case urdf::Geometry::MESH: {
      const auto* m = static_cast<const urdf::Mesh*>(g.get());
      e.type = "mesh";
      e.filename = m->filename;
      e.scale = to_vector(m->scale);
      break;
    }
    case urdf::Geometry::BOX:
      e.type = "box";
      e.size = to_vector(static_cast<const urdf::Box*>(g.get())->dim);
      break;
    case urdf::Geometry::CYLINDER: {
      const auto* c = static_cast<const urdf::Cylinder*>(g.get());
      e.type = "cylinder";
      e.size = Eigen::Vector3d(c->radius, c->length, 0.0);
      break;
    }
    case urdf::Geometry::SPHERE:
      e.type = "sphere";
      e.size = Eigen::Vector3d(static_cast<const urdf::Sphere*>(g.get())->radius, 0.0, 0.0);
      break;
    default: fail(where, "unsupported geometry type");
  }
  if (material) {
    e.has_color = true;
    e.rgba = Eigen::Vector4d(material->color.r, material->color.g, material->color.b, material->color.a);
  }
  return e;
}

}  // namespace

UrdfTree read_urdf_tree_file(const std::string& path) {
  std::ifstream file(path, std::ios::binary);
  if (!file) throw std::invalid_argument("URDF file '" + path + "' cannot be opened (missing or unreadable)");
  if (fs::is_directory(path)) throw std::invalid_argument("URDF path '" + path + "' is a directory");
  std::stringstream buffer;
  buffer << file.rdbuf();
  const std::string source = "'" + path + "'";
  // the same checks and parse as load_urdf_string: a model that builds is a tree that reads
  const RobotModel checked = load_urdf_string(buffer.str(), {}, source);
  (void)checked;
  urdf::ModelInterfaceSharedPtr urdf;
  {
    CapturedLog log;
    urdf = urdf::parseURDF(buffer.str());
    if (!urdf) fail(source, "parse error: " + log.joined());
  }
  UrdfTree tree;
  tree.name = urdf->getName();
  tree.root = urdf->getRoot()->name;
  tree.path = fs::absolute(path).lexically_normal().string();
  for (const auto& [name, link] : urdf->links_) {
    UrdfLinkElement l;
    l.name = name;
    if (link->inertial) {
      const auto& in = *link->inertial;
      l.mass = in.mass;
      l.link_T_inertial = to_isometry(in.origin);
      l.inertia << in.ixx, in.ixy, in.ixz, in.ixy, in.iyy, in.iyz, in.ixz, in.iyz, in.izz;
    }
    const std::string where = source + " link '" + name + "'";
    for (const auto& v : link->visual_array)
      if (v) l.visuals.push_back(geometry_element(v->geometry, v->origin, v->material, where + " <visual>"));
    for (const auto& c : link->collision_array)
      if (c) l.collisions.push_back(geometry_element(c->geometry, c->origin, nullptr, where + " <collision>"));
    tree.links.push_back(std::move(l));
  }
  std::function<void(const urdf::LinkConstSharedPtr&)> visit = [&](const urdf::LinkConstSharedPtr& link) {
    std::vector<urdf::JointSharedPtr> joints = link->child_joints;
    std::sort(joints.begin(), joints.end(), [](const auto& a, const auto& b) { return a->name < b->name; });
    for (const auto& j : joints) {
      UrdfJointElement e;
      e.name = j->name;
      e.type = joint_type_name(j->type);
      e.parent = j->parent_link_name;
      e.child = j->child_link_name;
      e.parent_T_joint = to_isometry(j->parent_to_joint_origin_transform);
      e.axis = to_vector(j->axis);
      e.axis = e.axis.norm() > 0.0 ? Eigen::Vector3d(e.axis.normalized()) : Eigen::Vector3d::UnitX();  // urdfdom: 0 on fixed joints
      if (j->limits) {
        e.has_limits = true;
        e.lower = j->limits->lower;
        e.upper = j->limits->upper;
        e.effort = j->limits->effort;
        e.velocity = j->limits->velocity;
      }
      if (j->dynamics) e.damping = j->dynamics->damping;
      tree.joints.push_back(e);
      visit(urdf->getLink(j->child_link_name));
    }
  };
  visit(urdf->getRoot());
  return tree;
}

RobotModel load_urdf_file(const std::string& path, const UrdfOptions& options) {
  std::ifstream file(path, std::ios::binary);
  if (!file) throw std::invalid_argument("URDF file '" + path + "' cannot be opened (missing or unreadable)");
  if (fs::is_directory(path)) throw std::invalid_argument("URDF path '" + path + "' is a directory");
  std::stringstream buffer;
  buffer << file.rdbuf();
  RobotModel model = load_urdf_string(buffer.str(), options, "'" + path + "'");
  model.urdf_path = fs::absolute(path).lexically_normal().string();
  return model;
}

std::string resolve_mesh_uri(const RobotModel& model, const std::string& uri) {
  std::vector<std::string> tried;
  auto exists = [&](const fs::path& p) {
    tried.push_back(p.string());
    std::error_code ec;
    return fs::is_regular_file(p, ec);
  };
  const fs::path urdf_dir =
      model.urdf_path.empty() ? fs::current_path() : fs::path(model.urdf_path).parent_path();
  const std::string package_prefix = "package://";
  const std::string file_prefix = "file://";
  if (uri.rfind(package_prefix, 0) == 0) {
    const std::string rest = uri.substr(package_prefix.size());
    const size_t slash = rest.find('/');
    if (slash == std::string::npos || slash == 0)
      throw std::invalid_argument("mesh URI '" + uri + "' has no package name");
    const std::string package = rest.substr(0, slash);
    const std::string relative = rest.substr(slash + 1);
    std::vector<fs::path> roots(model.package_dirs.begin(), model.package_dirs.end());
    if (const char* env = std::getenv("ROS_PACKAGE_PATH")) {
      std::stringstream ss(env);
      std::string item;
      while (std::getline(ss, item, ':'))
        if (!item.empty()) roots.emplace_back(item);
    }
    for (fs::path d = urdf_dir; !d.empty(); d = d.parent_path()) {
      roots.push_back(d);
      if (d == d.parent_path()) break;
    }
    for (const auto& root : roots) {
      if (exists(root / package / relative)) return (root / package / relative).lexically_normal().string();
      if (root.filename() == package && exists(root / relative))
        return (root / relative).lexically_normal().string();
    }
  } else {
    fs::path p = uri.rfind(file_prefix, 0) == 0 ? fs::path(uri.substr(file_prefix.size())) : fs::path(uri);
    if (p.is_relative()) p = urdf_dir / p;
    if (exists(p)) return p.lexically_normal().string();
  }
  std::ostringstream msg;
  msg << "cannot resolve mesh '" << uri << "' of URDF '" << model.urdf_path << "'; tried "
      << tried.size() << " paths";
  for (size_t i = 0; i < tried.size() && i < 6; ++i) msg << (i ? ", " : ": ") << tried[i];
  if (tried.size() > 6) msg << ", ...";
  msg << " (pass package_dirs or set ROS_PACKAGE_PATH)";
  throw std::invalid_argument(msg.str());
}

std::vector<GeometrySpec> resolve_geometry(const RobotModel& model, bool collision) {
  std::vector<GeometrySpec> out = collision ? model.collision_geometry : model.visual_geometry;
  for (auto& g : out) {
    if (g.type != GeometryType::Mesh) continue;
    try {
      g.mesh_uri = resolve_mesh_uri(model, g.mesh_uri);
    } catch (const std::invalid_argument& e) {
      throw std::invalid_argument(std::string("link '") + g.link + "' " +
                                  (collision ? "collision " : "visual ") + std::to_string(g.index) +
                                  ": " + e.what());
    }
  }
  return out;
}

}  // namespace dshumanoid
