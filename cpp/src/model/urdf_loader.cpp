#include "dshumanoid/model/urdf_loader.hpp"

#include <console_bridge/console.h>
#include <tinyxml.h>
#include <urdf_parser/urdf_parser.h>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <mutex>
#include <set>
#include <sstream>
#include <stdexcept>
#include <thread>
#include <unordered_map>

#include "dshumanoid/io/file_not_found.hpp"

namespace dshumanoid {
namespace fs = std::filesystem;
namespace {

// ---------------------------------------------------------------- messages

// Length of the well-formed UTF-8 sequence at s[i] (1 to 4), 0 if there is none.
size_t utf8_sequence_length(const std::string& s, size_t i) {
  const auto byte = [&](size_t k) { return static_cast<unsigned char>(s[k]); };
  const unsigned char b0 = byte(i);
  if (b0 < 0x80) return 1;
  size_t n = 0;
  unsigned cp = 0, min_cp = 0;
  if ((b0 & 0xE0) == 0xC0) n = 2, cp = b0 & 0x1Fu, min_cp = 0x80;
  else if ((b0 & 0xF0) == 0xE0) n = 3, cp = b0 & 0x0Fu, min_cp = 0x800;
  else if ((b0 & 0xF8) == 0xF0) n = 4, cp = b0 & 0x07u, min_cp = 0x10000;
  else return 0;
  if (i + n > s.size()) return 0;
  for (size_t k = 1; k < n; ++k) {
    if ((byte(i + k) & 0xC0) != 0x80) return 0;
    cp = (cp << 6) | (byte(i + k) & 0x3Fu);
  }
  // overlong forms, UTF-16 surrogates and code points past U+10FFFF are not UTF-8
  if (cp < min_cp || cp > 0x10FFFF || (cp >= 0xD800 && cp <= 0xDFFF)) return 0;
  return n;
}

// s with every byte that is not part of valid UTF-8 written as \xNN (Python decodes messages as UTF-8).
std::string escape_invalid_utf8(const std::string& s) {
  std::string out;
  out.reserve(s.size());
  for (size_t i = 0; i < s.size();) {
    const size_t n = utf8_sequence_length(s, i);
    if (n == 0) {
      char hex[8];
      std::snprintf(hex, sizeof hex, "\\x%02X", static_cast<unsigned char>(s[i]));
      out += hex;
      ++i;
    } else {
      out.append(s, i, n);
      i += n;
    }
  }
  return out;
}

[[noreturn]] void fail(const std::string& source, const std::string& what) {
  throw std::invalid_argument(escape_invalid_utf8("URDF " + source + ": " + what));
}

// A number in a message, six significant digits ("0.1", "-2", "nan", "1e+300").
std::string num(double x) {
  std::ostringstream s;
  s.precision(6);
  s << x;
  return s.str();
}
std::string num3(double a, double b, double c) { return num(a) + " " + num(b) + " " + num(c); }

// "line L, column C" of a byte offset (columns count characters, from 1).
std::string position(const std::string& xml, size_t offset) {
  size_t line = 1, column = 1;
  for (size_t i = 0; i < offset && i < xml.size(); ++i) {
    if (xml[i] == '\n') ++line, column = 1;
    else if ((static_cast<unsigned char>(xml[i]) & 0xC0) != 0x80) ++column;
  }
  return "line " + std::to_string(line) + ", column " + std::to_string(column);
}

// ---------------------------------------------------------------- raw text, before any XML parser

// Checks what would crash, hang or mislead TinyXML (recursive, no DTD support) and Python (UTF-8
// messages): NUL bytes, invalid UTF-8, DTD declarations, element nesting deeper than the limit.
void check_raw_xml(const std::string& xml, const std::string& source) {
  for (size_t i = 0; i < xml.size();) {
    if (i + 8 <= xml.size()) {  // eight ASCII bytes without NUL at a time (the common case)
      std::uint64_t w;
      std::memcpy(&w, xml.data() + i, 8);
      const std::uint64_t ones = 0x0101010101010101ull, highs = 0x8080808080808080ull;
      if (((w | ((w - ones) & ~w)) & highs) == 0) {
        i += 8;
        continue;
      }
    }
    const unsigned char c = static_cast<unsigned char>(xml[i]);
    if (c == 0) fail(source, "NUL byte at " + position(xml, i) + " (a URDF is UTF-8 text)");
    if (c < 0x80) {
      ++i;
      continue;
    }
    const size_t n = utf8_sequence_length(xml, i);
    if (n == 0) {
      const size_t from = i >= 40 ? i - 40 : 0;
      const size_t line_start = xml.rfind('\n', i);
      const size_t start = line_start == std::string::npos ? from : std::max(from, line_start + 1);
      char hex[8];
      std::snprintf(hex, sizeof hex, "\\x%02X", c);
      fail(source, std::string("invalid UTF-8 byte ") + hex + " at " + position(xml, i) + ", after '" +
                       xml.substr(start, i - start) + "' (a URDF must be UTF-8)");
    }
    i += n;
  }
  const auto starts_with = [&](size_t at, const char* text) {
    return xml.compare(at, std::strlen(text), text) == 0;
  };
  const char* const data = xml.data();
  const size_t size = xml.size();
  int depth = 0;
  size_t i = 0;
  while ((i = xml.find('<', i)) != std::string::npos) {
    size_t end = std::string::npos;
    const char next = i + 1 < size ? data[i + 1] : '\0';
    if (next == '!') {
      if (starts_with(i, "<!--")) {
        end = xml.find("-->", i + 4);
        if (end != std::string::npos) end += 2;
      } else if (starts_with(i, "<![CDATA[")) {
        end = xml.find("]]>", i + 9);
        if (end != std::string::npos) end += 2;
      } else {
        const size_t word_end = xml.find_first_of(" \t\r\n>[", i);
        fail(source, "the declaration '" + xml.substr(i, std::min<size_t>(word_end, i + 40) - i) + "' at " +
                         position(xml, i) + " is refused: URDF uses no DTD, and DTD entities can expand without bound");
      }
    } else if (next == '?') {
      end = xml.find("?>", i + 2);
      if (end != std::string::npos) end += 1;
    } else if (next == '/') {
      depth = std::max(0, depth - 1);
      end = xml.find('>', i + 2);
    } else {
      // A start tag ends at the first '>' outside quoted attribute values; "/>" closes it at once.
      size_t k = i + 1;
      while (k < size && data[k] != '>') {
        if (data[k] == '"' || data[k] == '\'') {
          const void* closing = std::memchr(data + k + 1, data[k], size - k - 1);
          k = closing ? static_cast<size_t>(static_cast<const char*>(closing) - data) + 1 : size;
        } else {
          ++k;
        }
      }
      if (k < size) end = k;
      if (end != std::string::npos && data[end - 1] != '/' && ++depth > kUrdfMaxXmlNesting)
        fail(source, "XML elements nested deeper than " + std::to_string(kUrdfMaxXmlNesting) + " levels at " +
                         position(xml, i) + " (a URDF nests about 6; the limit protects the recursive XML parser)");
    }
    if (end == std::string::npos) break;  // unterminated markup: TinyXML reports it with its position
    i = end + 1;
  }
}

// ---------------------------------------------------------------- topology, on the XML tree

// The link graph of <robot>'s <link>s and <joint>s must be one tree no deeper than the limit;
// checked on the XML, before urdfdom, whose tree keeps cycles and links with two parents as written.
// Joints without a known parent/child link are skipped (urdfdom names them), and so is the root count.
void check_topology(const TiXmlDocument& doc, const std::string& source) {
  const TiXmlElement* robot = doc.FirstChildElement("robot");
  if (!robot) return;  // urdfdom: "Could not find the 'robot' element"
  std::unordered_map<std::string, int> link_id;
  std::vector<std::string> links;
  for (const TiXmlElement* l = robot->FirstChildElement("link"); l; l = l->NextSiblingElement("link"))
    if (const char* name = l->Attribute("name"))
      if (link_id.emplace(name, static_cast<int>(links.size())).second) links.emplace_back(name);
  struct Edge {
    std::string joint;
    int parent, child;
  };
  std::vector<Edge> edges;
  bool complete = true;
  const auto link_of = [&](const TiXmlElement* joint, const char* role) {
    const TiXmlElement* e = joint->FirstChildElement(role);
    const char* name = e ? e->Attribute("link") : nullptr;
    const auto it = name ? link_id.find(name) : link_id.end();
    return it == link_id.end() ? -1 : it->second;
  };
  for (const TiXmlElement* j = robot->FirstChildElement("joint"); j; j = j->NextSiblingElement("joint")) {
    const int parent = link_of(j, "parent"), child = link_of(j, "child");
    const char* name = j->Attribute("name");
    if (parent < 0 || child < 0 || !name) {
      complete = false;
      continue;
    }
    if (parent == child)
      fail(source, "joint '" + std::string(name) + "' has link '" + links[parent] +
                       "' as both parent and child (a self-loop; a URDF is a tree)");
    edges.push_back({name, parent, child});
  }
  const int n = static_cast<int>(links.size());
  std::vector<std::vector<int>> child_edges(n);
  for (int e = 0; e < static_cast<int>(edges.size()); ++e) child_edges[edges[e].parent].push_back(e);

  // Cycles: iterative depth-first search; a child met while still on the path closes a cycle.
  enum : char { kNew, kOnPath, kDone };
  std::vector<char> state(n, kNew);
  struct Step {
    int link;
    size_t next;  // next index in child_edges[link]
    int via;      // edge that led here, -1 at a start
  };
  std::vector<Step> path;
  for (int start = 0; start < n; ++start) {
    if (state[start] != kNew) continue;
    path.push_back({start, 0, -1});
    state[start] = kOnPath;
    while (!path.empty()) {
      Step& top = path.back();
      if (top.next == child_edges[top.link].size()) {
        state[top.link] = kDone;
        path.pop_back();
        continue;
      }
      const int e = child_edges[top.link][top.next++];
      const int child = edges[e].child;
      if (state[child] == kOnPath) {
        size_t first = 0;
        while (path[first].link != child) ++first;
        std::string cycle = "'" + links[child] + "'";
        const size_t length = path.size() - first;
        for (size_t k = first + 1; k <= path.size(); ++k) {
          if (length > 12 && k == first + 6) {
            cycle += " -> ... (" + std::to_string(length) + " joints)";
            k = path.size() - 2;
            continue;
          }
          const int via = k < path.size() ? path[k].via : e;
          cycle += " -(" + edges[via].joint + ")-> '" + links[edges[via].child] + "'";
        }
        fail(source, "the joints form a cycle: " + cycle + " (a URDF is a tree)");
      }
      if (state[child] == kNew) {
        state[child] = kOnPath;
        path.push_back({child, 0, e});
      }
    }
  }

  std::vector<int> parent_edge(n, -1);
  for (int e = 0; e < static_cast<int>(edges.size()); ++e) {
    const int c = edges[e].child;
    if (parent_edge[c] >= 0)
      fail(source, "link '" + links[c] + "' has two parents: joint '" + edges[parent_edge[c]].joint +
                       "' (from link '" + links[edges[parent_edge[c]].parent] + "') and joint '" + edges[e].joint +
                       "' (from link '" + links[edges[e].parent] + "'); a link is the child of one joint only");
    parent_edge[c] = e;
  }

  std::vector<int> roots;
  for (int l = 0; l < n; ++l)
    if (parent_edge[l] < 0) roots.push_back(l);
  if (complete && roots.size() > 1) {
    std::string names;
    for (size_t k = 0; k < roots.size() && k < 10; ++k) names += (k ? ", '" : "'") + links[roots[k]] + "'";
    if (roots.size() > 10) names += ", ...";
    fail(source, std::to_string(roots.size()) + " root links (links that are no joint's child): " + names +
                     "; a URDF is one tree, the others are not connected to it");
  }

  // Depth: a forest now; breadth first, one level at a time.
  std::vector<int> level = roots, next;
  for (int depth = 0; !level.empty(); ++depth) {
    if (depth > kUrdfMaxTreeDepth) {
      int deepest = level.front(), root = deepest;
      while (parent_edge[root] >= 0) root = edges[parent_edge[root]].parent;
      fail(source, "the chain from root link '" + links[root] + "' to link '" + links[deepest] +
                       "' is more than " + std::to_string(kUrdfMaxTreeDepth) +
                       " joints long, the limit (far above any robot: a deeper tree is taken for a generated or corrupt file)");
    }
    next.clear();
    for (int l : level)
      for (int e : child_edges[l]) next.push_back(edges[e].child);
    std::swap(level, next);
  }
}

// ---------------------------------------------------------------- urdfdom, its messages captured

// urdfdom reports through console_bridge and often goes on (a link whose <inertial> it cannot read
// becomes massless): its error messages of this thread are collected and turned into an exception.
// console_bridge has one global handler, so parses are serialised and other threads' messages pass on.
class CapturedLog : public console_bridge::OutputHandler {
 public:
  CapturedLog()
      : lock_(mutex()),
        thread_(std::this_thread::get_id()),
        previous_(console_bridge::getOutputHandler()),
        level_(console_bridge::getLogLevel()) {
    if (level_ > console_bridge::CONSOLE_BRIDGE_LOG_ERROR)
      console_bridge::setLogLevel(console_bridge::CONSOLE_BRIDGE_LOG_ERROR);  // errors must reach us
    console_bridge::useOutputHandler(this);
  }
  ~CapturedLog() override {
    // twice: console_bridge keeps one "previous" handler, which must not be left pointing at us
    console_bridge::useOutputHandler(previous_);
    console_bridge::useOutputHandler(previous_);
    console_bridge::setLogLevel(level_);
  }
  CapturedLog(const CapturedLog&) = delete;
  CapturedLog& operator=(const CapturedLog&) = delete;

  void log(const std::string& text, console_bridge::LogLevel level, const char* file, int line) override {
    if (std::this_thread::get_id() != thread_) {
      if (previous_ && level >= level_) previous_->log(text, level, file, line);
      return;
    }
    if (level >= console_bridge::CONSOLE_BRIDGE_LOG_ERROR) errors_ = true;
    if (level >= console_bridge::CONSOLE_BRIDGE_LOG_WARN) messages_.push_back(text);
  }
  bool errors() const { return errors_; }
  std::string joined() const {
    std::string out;
    for (const auto& m : messages_) out += (out.empty() ? "" : "; ") + m;
    return out.empty() ? "no detail from urdfdom" : out;
  }

 private:
  static std::mutex& mutex() {
    static std::mutex m;
    return m;
  }
  std::lock_guard<std::mutex> lock_;
  std::thread::id thread_;
  console_bridge::OutputHandler* previous_;
  console_bridge::LogLevel level_;
  std::vector<std::string> messages_;
  bool errors_ = false;
};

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
bool finite(const urdf::Pose& p) {
  return std::isfinite(p.position.x) && std::isfinite(p.position.y) && std::isfinite(p.position.z) &&
         std::isfinite(p.rotation.x) && std::isfinite(p.rotation.y) && std::isfinite(p.rotation.z) &&
         std::isfinite(p.rotation.w);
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

// ---------------------------------------------------------------- physical checks (as MuJoCo's compiler)

// Relative slack of the triangle inequality of principal moments (rounding of the URDF's digits).
constexpr double kTriangleTolerance = 1e-6;

// A link without <inertial>, or with mass 0 and a zero inertia, is a massless frame; otherwise the
// mass is positive and the inertia positive-definite with principal moments A + B >= C.
void check_inertial(const urdf::Link& link, const std::string& source) {
  if (!link.inertial) return;
  const urdf::Inertial& in = *link.inertial;
  const std::string where = "link '" + link.name + "' <inertial>: ";
  Eigen::Matrix3d I;
  I << in.ixx, in.ixy, in.ixz, in.ixy, in.iyy, in.iyz, in.ixz, in.iyz, in.izz;
  if (!std::isfinite(in.mass)) fail(source, where + "mass " + num(in.mass) + " is not finite");
  if (!I.allFinite()) fail(source, where + "the inertia has a non-finite entry");
  if (!finite(in.origin)) fail(source, where + "<origin> is not finite");
  if (in.mass < 0.0) fail(source, where + "mass " + num(in.mass) + " is negative");
  if (in.mass == 0.0) {
    if (!I.isZero(0.0))
      fail(source, where + "mass 0 with a nonzero inertia (a massless frame has a zero inertia, or no <inertial>)");
    return;
  }
  const Eigen::Vector3d m = Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(I, Eigen::EigenvaluesOnly).eigenvalues();
  const auto moments = [&] { return "principal moments " + num3(m[0], m[1], m[2]); };
  if (!(m[0] > 0.0)) fail(source, where + "the inertia is not positive-definite (" + moments() + " kg.m^2)");
  if (m[0] + m[1] < m[2] * (1.0 - kTriangleTolerance))
    fail(source, where + "the inertia violates the triangle inequality (" + moments() + ": " + num(m[0]) +
                     " + " + num(m[1]) + " < " + num(m[2]) + "), no rigid body has it");
}

void check_geometry(const urdf::Link& link, const urdf::GeometrySharedPtr& g, const urdf::Pose& origin,
                    const char* kind, size_t index, const std::string& source) {
  const std::string where = "link '" + link.name + "' " + kind + " " + std::to_string(index) + ": ";
  if (!finite(origin)) fail(source, where + "<origin> is not finite");
  if (!g) fail(source, where + "<geometry> is empty");
  const auto non_negative = [&](const char* what, std::initializer_list<double> values, const std::string& text) {
    for (double v : values)
      if (!(v >= 0.0) || !std::isfinite(v))
        fail(source, where + what + " " + text + " must be finite and non-negative");
  };
  switch (g->type) {
    case urdf::Geometry::MESH: {
      const auto& m = static_cast<const urdf::Mesh&>(*g);
      if (m.filename.empty()) fail(source, where + "mesh without filename");
      for (double s : {m.scale.x, m.scale.y, m.scale.z})
        if (!(s != 0.0) || !std::isfinite(s))
          fail(source, where + "mesh scale " + num3(m.scale.x, m.scale.y, m.scale.z) + " must be finite and nonzero");
      break;
    }
    case urdf::Geometry::BOX: {
      const auto& d = static_cast<const urdf::Box&>(*g).dim;
      non_negative("box size", {d.x, d.y, d.z}, num3(d.x, d.y, d.z));
      break;
    }
    case urdf::Geometry::CYLINDER: {
      const auto& c = static_cast<const urdf::Cylinder&>(*g);
      non_negative("cylinder radius", {c.radius}, num(c.radius));
      non_negative("cylinder length", {c.length}, num(c.length));
      break;
    }
    case urdf::Geometry::SPHERE: {
      const double r = static_cast<const urdf::Sphere&>(*g).radius;
      non_negative("sphere radius", {r}, num(r));
      break;
    }
    default: fail(source, where + "unsupported geometry type");
  }
}

void check_joint(const urdf::Joint& joint, const std::string& source) {
  const std::string where = "joint '" + joint.name + "' ";
  if (!finite(joint.parent_to_joint_origin_transform)) fail(source, where + "<origin> is not finite");
  const int type = joint.type;
  if (type != urdf::Joint::FIXED && type != urdf::Joint::FLOATING) {
    const Eigen::Vector3d axis = to_vector(joint.axis);
    if (!axis.allFinite() || !(axis.norm() > 1e-12)) fail(source, where + "has a zero or invalid axis");
  }
  if (joint.limits) {
    const urdf::JointLimits& l = *joint.limits;
    for (const auto& [name, value] : {std::pair<const char*, double>{"lower", l.lower}, {"upper", l.upper},
                                      {"effort", l.effort}, {"velocity", l.velocity}})
      if (!std::isfinite(value)) fail(source, where + "<limit> " + name + " " + num(value) + " is not finite");
    if (l.velocity < 0.0)
      fail(source, where + "<limit> velocity " + num(l.velocity) + " is negative (a speed bound is >= 0)");
    if (l.effort < 0.0) fail(source, where + "<limit> effort " + num(l.effort) + " is negative (a bound is >= 0)");
    if ((type == urdf::Joint::REVOLUTE || type == urdf::Joint::PRISMATIC) && !(l.lower <= l.upper))
      fail(source, where + "has lower limit " + num(l.lower) + " above upper limit " + num(l.upper));
  }
  if (joint.dynamics) {
    const urdf::JointDynamics& d = *joint.dynamics;
    if (!(d.damping >= 0.0) || !std::isfinite(d.damping))
      fail(source, where + "<dynamics> damping " + num(d.damping) + " must be finite and non-negative");
    if (!(d.friction >= 0.0) || !std::isfinite(d.friction))
      fail(source, where + "<dynamics> friction " + num(d.friction) + " must be finite and non-negative");
  }
}

void check_physics(const urdf::ModelInterface& urdf, const std::string& source) {
  for (const auto& [name, link] : urdf.links_) {
    check_inertial(*link, source);
    for (size_t i = 0; i < link->collision_array.size(); ++i)
      if (const auto& c = link->collision_array[i]) check_geometry(*link, c->geometry, c->origin, "collision", i, source);
    for (size_t i = 0; i < link->visual_array.size(); ++i) {
      const auto& v = link->visual_array[i];
      if (!v) continue;
      check_geometry(*link, v->geometry, v->origin, "visual", i, source);
      if (const auto& m = v->material) {
        const urdf::Color& c = m->color;
        for (double x : {c.r, c.g, c.b, c.a})
          if (!(x >= 0.0 && x <= 1.0))
            fail(source, "link '" + name + "' visual " + std::to_string(i) + ": material color rgba " +
                             num(c.r) + " " + num(c.g) + " " + num(c.b) + " " + num(c.a) + " is not in [0, 1]");
      }
    }
  }
  for (const auto& [name, joint] : urdf.joints_) check_joint(*joint, source);
}

// Every check, then urdfdom's model: the one parse behind load_urdf_* and read_urdf_tree_file.
urdf::ModelInterfaceSharedPtr parse_checked(const std::string& xml, const std::string& source) {
  check_raw_xml(xml, source);
  {
    // urdfdom reports XML syntax errors without a position: parse once with its tinyxml first.
    TiXmlDocument doc;
    doc.Parse(xml.c_str());
    if (doc.Error())
      fail(source, "malformed XML at line " + std::to_string(doc.ErrorRow()) + ", column " +
                       std::to_string(doc.ErrorCol()) + ": " + doc.ErrorDesc());
    check_topology(doc, source);
  }
  urdf::ModelInterfaceSharedPtr urdf;
  {
    CapturedLog log;
    try {
      urdf = urdf::parseURDF(xml);
    } catch (const std::exception& e) {
      fail(source, std::string("parse error: ") + e.what());
    }
    if (!urdf || log.errors()) fail(source, "parse error: " + log.joined());
  }
  if (!urdf->getRoot()) fail(source, "no root link");
  check_physics(*urdf, source);
  return urdf;
}

// ---------------------------------------------------------------- RobotModel

void append_geometry(const urdf::Link& link, int frame,
                     const std::vector<std::pair<urdf::GeometrySharedPtr, urdf::Pose>>& elements,
                     std::vector<GeometrySpec>& out) {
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
  std::vector<double> lowers, uppers, velocities, efforts;

  // The link as a frame of its body, its inertia added to the body's, its geometry listed.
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

    if (link.inertial && link.inertial->mass > 0.0) {
      const urdf::Inertial& in = *link.inertial;
      Eigen::Matrix3d I;
      I << in.ixx, in.ixy, in.ixz, in.ixy, in.iyy, in.iyz, in.ixz, in.iyz, in.izz;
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
    append_geometry(link, frame, collisions, model.collision_geometry);
    append_geometry(link, frame, visuals, model.visual_geometry);
  }

  void add_body_state() {
    mass.push_back(0.0);
    first_moment.push_back(Eigen::Vector3d::Zero());
    inertia_origin.push_back(Eigen::Matrix3d::Zero());
  }

  // The child of joint (on the parent's body, or a new body for a moving joint) and its body_T_link.
  std::pair<int, Eigen::Isometry3d> attach(const urdf::Joint& joint, int body, const Eigen::Isometry3d& body_T_parent) {
    const Eigen::Isometry3d body_T_joint = body_T_parent * to_isometry(joint.parent_to_joint_origin_transform);
    const int type = joint.type;
    if (type == urdf::Joint::FLOATING || type == urdf::Joint::PLANAR || type == urdf::Joint::UNKNOWN)
      fail(source, "joint '" + joint.name + "' has unsupported type '" + joint_type_name(type) +
                       "' (only revolute, continuous, prismatic and fixed)");
    if (type == urdf::Joint::FIXED) return {body, body_T_joint};
    const Eigen::Vector3d unit_axis = to_vector(joint.axis).normalized();
    const auto locked = options.locked_joints.find(joint.name);
    if (locked != options.locked_joints.end()) {
      locked_seen.insert(joint.name);
      const double value = locked->second;
      if (!std::isfinite(value)) fail(source, "locked joint '" + joint.name + "' has a non-finite value");
      Eigen::Isometry3d motion = Eigen::Isometry3d::Identity();
      if (type == urdf::Joint::PRISMATIC) motion.translation() = value * unit_axis;
      else motion.linear() = Eigen::AngleAxisd(value, unit_axis).toRotationMatrix();
      model.locked_joints[joint.name] = value;
      return {body, body_T_joint * motion};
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
      fail(source, "joint '" + joint.name + "' of type " + joint_type_name(type) + " has no <limit> element");
    }
    const int jid = model.njoints++;
    model.joint_names.push_back(joint.name);
    model.joint_types.push_back(type == urdf::Joint::PRISMATIC ? JointType::Prismatic : JointType::Revolute);
    lowers.push_back(lower);
    uppers.push_back(upper);
    velocities.push_back(velocity);
    efforts.push_back(effort);

    const int child_body = model.nbodies++;
    Eigen::Matrix3d K;
    K << 0, -unit_axis.z(), unit_axis.y(), unit_axis.z(), 0, -unit_axis.x(), -unit_axis.y(), unit_axis.x(), 0;
    model.body_names.push_back(joint.child_link_name);
    model.body_parent.push_back(body);
    model.body_joint.push_back(jid);
    model.parent_p_joint.push_back(body_T_joint.translation());
    model.parent_R_joint.push_back(body_T_joint.linear());
    model.joint_axis.push_back(unit_axis);
    model.parent_axis.push_back(body_T_joint.linear() * unit_axis);
    model.rodrigues_R1.push_back(body_T_joint.linear() * K);
    model.rodrigues_R2.push_back(body_T_joint.linear() * K * K);
    add_body_state();
    std::vector<int> support = model.body_support[body];
    support.push_back(6 + jid);
    model.body_support.push_back(std::move(support));
    return {child_body, Eigen::Isometry3d::Identity()};
  }

  void build() {
    const urdf::LinkConstSharedPtr root = urdf.getRoot();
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
    add_body_state();
    add_link(*root, 0, Eigen::Isometry3d::Identity());

    struct Pending {
      const urdf::Joint* joint;
      int body;                        // body of the joint's parent link
      Eigen::Isometry3d body_T_parent;  // parent link in that body
    };
    // Depth first without recursion (any depth): children pushed in reverse, popped in urdfdom's order.
    std::vector<Pending> stack;
    const auto push_children = [&stack](const urdf::Link& link, int body, const Eigen::Isometry3d& body_T_link) {
      for (auto it = link.child_joints.rbegin(); it != link.child_joints.rend(); ++it)
        stack.push_back({it->get(), body, body_T_link});
    };
    push_children(*root, 0, Eigen::Isometry3d::Identity());
    while (!stack.empty()) {
      const Pending p = stack.back();
      stack.pop_back();
      const urdf::LinkConstSharedPtr child = urdf.getLink(p.joint->child_link_name);
      if (!child)
        fail(source, "joint '" + p.joint->name + "' has unknown child link '" + p.joint->child_link_name + "'");
      const auto [body, body_T_link] = attach(*p.joint, p.body, p.body_T_parent);
      add_link(*child, body, body_T_link);
      push_children(*child, body, body_T_link);
    }
    if (model.frames.size() != urdf.links_.size()) {
      std::string missing;
      for (const auto& [name, link] : urdf.links_)
        if (!model.frame_index.count(name)) missing += (missing.empty() ? "'" : ", '") + name + "'";
      fail(source, "links not connected to the root link '" + root->name + "': " + missing);
    }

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
      // finite inputs can still overflow (mass 1e300 at 1e10 m)
      if (!std::isfinite(m) || !c.allFinite() || !model.body_inertia.back().allFinite() ||
          !model.parent_p_joint[b].allFinite())
        fail(source, "body '" + model.body_names[b] + "': mass, centre of mass or inertia overflow (mass " +
                         num(m) + "); the URDF's numbers are out of any physical range");
    }
    if (!(model.total_mass > 0.0)) fail(source, "the robot has zero total mass (no <inertial>)");
    if (!std::isfinite(model.total_mass)) fail(source, "the total mass overflows (" + num(model.total_mass) + ")");
  }
};

RobotModel build_model(const urdf::ModelInterface& urdf, const UrdfOptions& options, const std::string& source) {
  Builder b{urdf, options, source, RobotModel{}, {}, {}, {}, {}, {}, {}, {}, {}};
  b.build();
  b.model.package_dirs = options.package_dirs;
  return std::move(b.model);
}

std::string read_file(const std::string& path) {
  std::error_code ec;
  if (!fs::exists(path, ec)) throw FileNotFound(escape_invalid_utf8("URDF file '" + path + "' does not exist"));
  std::ifstream file(path, std::ios::binary);
  if (!file) throw std::invalid_argument(escape_invalid_utf8("URDF file '" + path + "' cannot be opened (unreadable)"));
  if (fs::is_directory(path)) throw std::invalid_argument(escape_invalid_utf8("URDF path '" + path + "' is a directory"));
  std::stringstream buffer;
  buffer << file.rdbuf();
  return buffer.str();
}

}  // namespace

RobotModel load_urdf_string(const std::string& xml, const UrdfOptions& options, const std::string& source_name) {
  const urdf::ModelInterfaceSharedPtr urdf = parse_checked(xml, source_name);
  RobotModel model = build_model(*urdf, options, source_name);
  model.urdf_xml = xml;
  return model;
}

namespace {

UrdfGeometryElement geometry_element(const urdf::GeometrySharedPtr& g, const urdf::Pose& origin,
                                     const urdf::MaterialSharedPtr& material) {
  UrdfGeometryElement e;
  e.link_T_geometry = to_isometry(origin);
  switch (g->type) {  // non-null and known: check_geometry ran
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
  }
  if (material) {
    e.has_color = true;
    e.rgba = Eigen::Vector4d(material->color.r, material->color.g, material->color.b, material->color.a);
  }
  return e;
}

}  // namespace

UrdfTree read_urdf_tree_file(const std::string& path) {
  const std::string xml = read_file(path);
  const std::string source = "'" + path + "'";
  const urdf::ModelInterfaceSharedPtr urdf = parse_checked(xml, source);
  // the model's checks too (joint types, limits, masses): a tree that reads is a model that builds
  build_model(*urdf, {}, source);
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
    for (const auto& v : link->visual_array)
      if (v) l.visuals.push_back(geometry_element(v->geometry, v->origin, v->material));
    for (const auto& c : link->collision_array)
      if (c) l.collisions.push_back(geometry_element(c->geometry, c->origin, nullptr));
    tree.links.push_back(std::move(l));
  }
  const auto by_name = [](const urdf::Link& link) {
    std::vector<const urdf::Joint*> joints;
    for (const auto& j : link.child_joints) joints.push_back(j.get());
    std::sort(joints.begin(), joints.end(), [](const auto* a, const auto* b) { return a->name > b->name; });
    return joints;  // reversed: popped from a stack in name order
  };
  std::vector<const urdf::Joint*> stack = by_name(*urdf->getRoot());
  while (!stack.empty()) {
    const urdf::Joint& j = *stack.back();
    stack.pop_back();
    UrdfJointElement e;
    e.name = j.name;
    e.type = joint_type_name(j.type);
    e.parent = j.parent_link_name;
    e.child = j.child_link_name;
    e.parent_T_joint = to_isometry(j.parent_to_joint_origin_transform);
    e.axis = to_vector(j.axis);
    e.axis = e.axis.norm() > 0.0 ? Eigen::Vector3d(e.axis.normalized()) : Eigen::Vector3d::UnitX();  // urdfdom: 0 on fixed joints
    if (j.limits) {
      e.has_limits = true;
      e.lower = j.limits->lower;
      e.upper = j.limits->upper;
      e.effort = j.limits->effort;
      e.velocity = j.limits->velocity;
    }
    if (j.dynamics) e.damping = j.dynamics->damping;
    tree.joints.push_back(e);
    const std::vector<const urdf::Joint*> children = by_name(*urdf->getLink(j.child_link_name));
    stack.insert(stack.end(), children.begin(), children.end());
  }
  return tree;
}

RobotModel load_urdf_file(const std::string& path, const UrdfOptions& options) {
  RobotModel model = load_urdf_string(read_file(path), options, "'" + path + "'");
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
      throw std::invalid_argument(escape_invalid_utf8("mesh URI '" + uri + "' has no package name"));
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
  throw std::invalid_argument(escape_invalid_utf8(msg.str()));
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
