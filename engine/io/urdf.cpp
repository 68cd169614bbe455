// URDF import and export. The rules, in the order applied here, are docs/urdf.md.
#include "engine/io/urdf.hpp"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <map>
#include <mutex>
#include <numbers>
#include <optional>
#include <tuple>
#include <array>
#include <vector>

#include <Eigen/Dense>
#include <console_bridge/console.h>
#include <tinyxml.h>
#include <urdf_parser/urdf_parser.h>

#include "engine/io/documents.hpp"

namespace gaitsynth::io {

namespace {

using Vec2 = Eigen::Vector2d;
using Vec3 = Eigen::Vector3d;
using Mat3 = Eigen::Matrix3d;

constexpr double kPi = std::numbers::pi;
// Below this (m, or relative for the leg comparison) two numbers are the same number: files are
// written by hand or by xacro with a handful of digits, so anything finer is rounding.
constexpr double kTolerance = 1e-9;

// ---------------------------------------------------------------------------------------------
// small helpers

std::string named(const std::string& name) { return "'" + name + "'"; }

std::string num(double v) { return number_text(v); }
std::string exact(double v) { return exact_number_text(v); }

std::string vec_text(const Vec3& v) { return "(" + num(v.x()) + ", " + num(v.y()) + ", " + num(v.z()) + ")"; }

struct Frame {
  Mat3 R = Mat3::Identity();
  Vec3 p = Vec3::Zero();
};

Frame compose(const Frame& a, const Frame& b) { return {a.R * b.R, a.R * b.p + a.p}; }

Frame frame_of(const urdf::Pose& pose) {
  Eigen::Quaterniond q(pose.rotation.w, pose.rotation.x, pose.rotation.y, pose.rotation.z);
  Frame f;
  if (q.norm() > 0) f.R = q.normalized().toRotationMatrix();
  f.p = Vec3(pose.position.x, pose.position.y, pose.position.z);
  return f;
}

double wrap_angle(double a) {
  while (a > kPi) a -= 2 * kPi;
  while (a <= -kPi) a += 2 * kPi;
  return a;
}

// urdfdom reports what it cannot parse through console_bridge; collect it instead of printing it.
// console_bridge's handler is process-wide, hence the lock around every parse.
class CapturedLog : public console_bridge::OutputHandler {
 public:
  void log(const std::string& text, console_bridge::LogLevel level, const char*, int) override {
    if (level >= console_bridge::CONSOLE_BRIDGE_LOG_ERROR && first_error.empty()) first_error = text;
  }
  std::string first_error;
};

urdf::ModelInterfaceSharedPtr parse_with_urdfdom(const std::string& xml, std::string& error) {
  static std::mutex mutex;
  std::lock_guard<std::mutex> lock(mutex);
  CapturedLog log;
  console_bridge::useOutputHandler(&log);
  urdf::ModelInterfaceSharedPtr model;
  try {
    model = urdf::parseURDF(xml);
  } catch (const std::exception& e) {
    log.first_error = e.what();
  }
  console_bridge::restorePreviousOutputHandler();
  error = log.first_error;
  return model;
}

// ---------------------------------------------------------------------------------------------
// the tree at the zero configuration, links welded by fixed joints merged into bodies

struct Body {
  std::string top;                       // the link a movable joint (or the root) starts
  std::vector<std::string> welded;       // top and every link fixed below it
  std::vector<urdf::JointConstSharedPtr> movable_children;
  double mass = 0;
  // in the top link's frame: lengths are differences taken there, so a file whose frames line up
  // with its links gives its own numbers back bit for bit
  Vec3 com = Vec3::Zero();
  Mat3 inertia = Mat3::Zero();  // about com
  int depth = 0;                // movable joints between the root and this body
};

struct Tree {
  urdf::ModelInterfaceSharedPtr model;
  std::map<std::string, Frame> world;        // link frames in the root frame, all joints at 0
  std::map<std::string, Frame> rel;          // link frames in their body's top frame
  std::map<std::string, std::string> body_of;
  std::map<std::string, Body> bodies;        // keyed by the top link
};

// Depth first from the root, without recursion: a 1 MiB file can hold a chain of many thousand links.
void walk(Tree& tree, const urdf::LinkConstSharedPtr& root) {
  std::vector<urdf::LinkConstSharedPtr> stack = {root};
  while (!stack.empty()) {
    const urdf::LinkConstSharedPtr link = stack.back();
    stack.pop_back();
    for (const urdf::JointSharedPtr& joint : link->child_joints) {
      const std::string& child = joint->child_link_name;
      tree.world[child] = compose(tree.world[link->name], frame_of(joint->parent_to_joint_origin_transform));
      Body& parent_body = tree.bodies[tree.body_of[link->name]];
      if (joint->type == urdf::Joint::FIXED) {
        tree.rel[child] = compose(tree.rel[link->name], frame_of(joint->parent_to_joint_origin_transform));
        tree.body_of[child] = parent_body.top;
        parent_body.welded.push_back(child);
      } else {
        parent_body.movable_children.push_back(joint);
        tree.rel[child] = Frame{};
        tree.body_of[child] = child;
        Body& b = tree.bodies[child];
        b.top = child;
        b.welded = {child};
        b.depth = parent_body.depth + 1;
      }
      urdf::LinkConstSharedPtr child_link = tree.model->getLink(child);
      if (child_link) stack.push_back(child_link);
    }
  }
}

// Mass, CoM and inertia of each body: welded links lumped by the parallel-axis theorem.
void lump(Tree& tree, json& read) {
  for (auto& [name, body] : tree.bodies) {
    double m = 0;
    Vec3 mc = Vec3::Zero();
    struct Part {
      double m;
      Vec3 c;
      Mat3 I;
    };
    std::vector<Part> parts;
    for (const std::string& l : body.welded) {
      urdf::LinkConstSharedPtr link = tree.model->getLink(l);
      if (!link || !link->inertial || !(link->inertial->mass > 0)) continue;
      const urdf::Inertial& in = *link->inertial;
      const Frame f = compose(tree.rel[l], frame_of(in.origin));
      Mat3 local;
      local << in.ixx, in.ixy, in.ixz, in.ixy, in.iyy, in.iyz, in.ixz, in.iyz, in.izz;
      parts.push_back({in.mass, f.p, f.R * local * f.R.transpose()});
      m += in.mass;
      mc += in.mass * (f.p - parts.front().c);
      if (l != body.top)
        read.push_back("link " + named(l) + " (" + num(in.mass) + " kg) is welded to " + named(body.top) +
                       " by a fixed joint: lumped into it (parallel-axis theorem)");
    }
    body.mass = m;
    if (m <= 0) continue;
    body.com = parts.front().c + mc / m;  // exactly the one CoM when there is one
    for (const Part& p : parts) {
      const Vec3 d = p.c - body.com;
      body.inertia += p.I + p.m * (d.squaredNorm() * Mat3::Identity() - d * d.transpose());
    }
  }
}

// The name a body goes by in messages: its heaviest link (the torso of a base welded to a
// massless "world" is the torso), else its top link.
std::string display_name(const Tree& tree, const Body& body) {
  std::string best = body.top;
  double best_mass = 0;
  for (const std::string& l : body.welded) {
    urdf::LinkConstSharedPtr link = tree.model->getLink(l);
    if (link && link->inertial && link->inertial->mass > best_mass) {
      best_mass = link->inertial->mass;
      best = l;
    }
  }
  return best;
}

// ---------------------------------------------------------------------------------------------
// the sagittal plane

struct Plane {
  Vec3 normal, forward, up;  // normal = forward × up: counterclockwise is positive about it
  Vec2 operator()(const Vec3& p) const { return {p.dot(forward), p.dot(up)}; }
  Vec3 lift(const Vec2& d) const { return d.x() * forward + d.y() * up; }
};

// Up is the root frame's +z (else +y), forward its +x (else +y), both projected onto the plane
// normal to the joints' axis (docs/urdf.md: this only fixes which way the joint stops face).
Plane plane_of(const Vec3& axis) {
  auto project = [&](const Vec3& v, const Vec3& off) {
    Vec3 r = v - v.dot(axis) * axis;
    if (off.squaredNorm() > 0) r -= r.dot(off) * off;
    return r;
  };
  Plane pl;
  pl.up = project(Vec3::UnitZ(), Vec3::Zero());
  if (pl.up.norm() < 1e-6) pl.up = project(Vec3::UnitY(), Vec3::Zero());
  pl.up.normalize();
  pl.forward = project(Vec3::UnitX(), pl.up);
  if (pl.forward.norm() < 1e-6) pl.forward = project(Vec3::UnitY(), pl.up);
  pl.forward.normalize();
  pl.normal = pl.forward.cross(pl.up);
  return pl;
}

double cross2(const Vec2& a, const Vec2& b) { return a.x() * b.y() - a.y() * b.x(); }

// Farthest reach of a body's visual (else collision) geometry along `dir` from `start`, and the
// centre of its first shape; meshes cannot be measured and are said in the report.
struct Reach {
  std::optional<double> extent;
  std::optional<Vec3> centre;
};

// `start` in the body's top frame, `dir` and the centre returned in root axes, from `start`.
Reach geometry_reach(const Tree& tree, const Body& body, const Vec3& start, const Vec3& dir, json& ignored) {
  const Mat3& R = tree.world.at(body.top).R;
  Reach r;
  for (bool use_collision : {false, true}) {
    for (const std::string& l : body.welded) {
      urdf::LinkConstSharedPtr link = tree.model->getLink(l);
      if (!link) continue;
      std::vector<std::pair<urdf::Pose, urdf::GeometrySharedPtr>> shapes;
      if (use_collision)
        for (const auto& c : link->collision_array) shapes.push_back({c->origin, c->geometry});
      else
        for (const auto& v : link->visual_array) shapes.push_back({v->origin, v->geometry});
      for (const auto& [origin, geometry] : shapes) {
        if (!geometry) continue;
        const Frame local = compose(tree.rel.at(l), frame_of(origin));
        const Frame g{R * local.R, R * (local.p - start)};
        const Vec3& c = g.p;
        double e;
        if (geometry->type == urdf::Geometry::SPHERE) {
          e = c.dot(dir) + static_cast<const urdf::Sphere&>(*geometry).radius;
        } else if (geometry->type == urdf::Geometry::BOX) {
          const urdf::Vector3& d = static_cast<const urdf::Box&>(*geometry).dim;
          e = c.dot(dir) + 0.5 * (std::abs(dir.dot(g.R.col(0))) * d.x + std::abs(dir.dot(g.R.col(1))) * d.y +
                                  std::abs(dir.dot(g.R.col(2))) * d.z);
        } else if (geometry->type == urdf::Geometry::CYLINDER) {
          const auto& cy = static_cast<const urdf::Cylinder&>(*geometry);
          const double along = dir.dot(g.R.col(2));
          // |dir − along·axis| rather than sqrt(1 − along²): exact when the cylinder lies along dir
          e = c.dot(dir) + 0.5 * std::abs(along) * cy.length + cy.radius * (dir - along * g.R.col(2)).norm();
        } else {
          ignored.push_back("mesh geometry of link " + named(l) + ": not measured");
          continue;
        }
        if (!r.centre) r.centre = c;
        r.extent = r.extent ? std::max(*r.extent, e) : e;
      }
    }
    if (r.extent) return r;
  }
  return r;
}

// ---------------------------------------------------------------------------------------------
// one leg

struct Leg {
  urdf::JointConstSharedPtr hip, knee;
  const Body* femur = nullptr;
  const Body* tibia = nullptr;
  std::string femur_name, tibia_name;
  Vec3 hip_in_torso;  // the hip in the torso's top frame
  Vec2 femur_dir, tibia_dir;
  LinkParameters femur_params, tibia_params;
  double hip_sign = 1, knee_sign = 1;      // joint angle = sign·q + offset
  double hip_offset = 0, knee_offset = 0;  // rad, the joint angles at q = 0
  std::string foot_source;
};

bool movable_revolute(const urdf::Joint& j) {
  return j.type == urdf::Joint::REVOLUTE || j.type == urdf::Joint::CONTINUOUS;
}

std::string type_name(const urdf::Joint& j) {
  switch (j.type) {
    case urdf::Joint::REVOLUTE: return "revolute";
    case urdf::Joint::CONTINUOUS: return "continuous";
    case urdf::Joint::PRISMATIC: return "prismatic";
    case urdf::Joint::FLOATING: return "floating";
    case urdf::Joint::PLANAR: return "planar";
    case urdf::Joint::FIXED: return "fixed";
    default: return "unknown";
  }
}

Vec3 joint_axis(const Tree& tree, const urdf::Joint& j) {
  const Vec3 local(j.axis.x, j.axis.y, j.axis.z);
  if (local.norm() == 0) throw UrdfError(j.name, "joint " + named(j.name) + " has a zero axis");
  return tree.world.at(j.child_link_name).R * local.normalized();
}

// The child body's origin (the joint) in the parent body's top frame.
Vec3 joint_point(const Tree& tree, const urdf::Joint& j) {
  return compose(tree.rel.at(j.parent_link_name), frame_of(j.parent_to_joint_origin_transform)).p;
}

// A point of a body (its top frame), from `start` (same frame), in the plane.
Vec2 in_plane(const Tree& tree, const Body& body, const Plane& plane, const Vec3& point, const Vec3& start) {
  return plane(tree.world.at(body.top).R * (point - start));
}

// Length, mass, CoM along the link and inertia about the plane normal, from `start` (the body's
// top frame) along `dir`.
LinkParameters measure(const Tree& tree, const Body& body, const std::string& name, const Plane& plane,
                       const Vec3& start, const Vec2& dir, double length, const std::string& from_joint) {
  if (!(body.mass > 0))
    throw UrdfError(name, "link " + named(name) + " has no mass (no <inertial> on it or on a link welded to it)");
  const Vec2 c = in_plane(tree, body, plane, body.com, start);
  const double along = c.dot(dir), off = cross2(dir, c);
  if (std::abs(off) > kTolerance)
    throw UrdfError(name, "link " + named(name) + ": its centre of mass lies " + num(off) +
                              " m off the line through " + from_joint +
                              " along the link; the model keeps every CoM on its link's line");
  if (along < -kTolerance)
    throw UrdfError(name, "link " + named(name) + ": its centre of mass lies " + num(-along) + " m behind " +
                              from_joint + ", outside the link");
  LinkParameters p;
  p.length = length;
  p.mass = body.mass;
  p.com = std::max(0.0, along);
  const Vec3 n = tree.world.at(body.top).R.transpose() * plane.normal;
  p.inertia = n.dot(body.inertia * n);
  return p;
}

bool is_foot_name(std::string n) {
  std::transform(n.begin(), n.end(), n.begin(), [](unsigned char ch) { return std::tolower(ch); });
  for (const char* w : {"foot", "toe", "sole", "contact", "ankle"})
    if (n.find(w) != std::string::npos) return true;
  return false;
}

// ---------------------------------------------------------------------------------------------
// transmissions: urdfdom does not model them, TinyXML (which urdfdom parses with) reads them

struct Transmission {
  std::string name;
  double rotor_inertia = 0;  // n²·I_m
  bool has_inertia = false;
};

const TiXmlElement* child_element(const TiXmlElement* e, const char* name) { return e ? e->FirstChildElement(name) : nullptr; }

std::optional<double> element_number(const TiXmlElement* e, const std::string& where) {
  if (!e) return std::nullopt;
  const char* text = e->GetText();
  if (!text) throw UrdfError(where, "transmission " + named(where) + ": <" + e->ValueStr() + "> is empty");
  char* end = nullptr;
  const double v = std::strtod(text, &end);
  while (end && std::isspace(static_cast<unsigned char>(*end))) ++end;
  if (end == text || (end && *end) || !std::isfinite(v))
    throw UrdfError(where, "transmission " + named(where) + ": <" + e->ValueStr() + "> is not a number: " + text);
  return v;
}

std::map<std::string, Transmission> read_transmissions(const TiXmlElement* robot, json& read, json& assumed) {
  std::map<std::string, Transmission> out;
  for (const TiXmlElement* t = robot->FirstChildElement("transmission"); t; t = t->NextSiblingElement("transmission")) {
    const std::string name = t->Attribute("name") ? t->Attribute("name") : "";
    // ROS's current format keeps reduction and motor inertia in <actuator>, the old one directly
    // in <transmission>
    const TiXmlElement* actuator = child_element(t, "actuator");
    auto find = [&](const char* tag) {
      std::optional<double> v = element_number(child_element(actuator, tag), name);
      return v ? v : element_number(child_element(t, tag), name);
    };
    const std::optional<double> reduction = find("mechanicalReduction");
    const std::optional<double> motor = find("motorInertia");
    Transmission tr;
    tr.name = name;
    const double n = reduction.value_or(1.0);
    if (motor) {
      if (*motor < 0) throw UrdfError(name, "transmission " + named(name) + ": motorInertia must not be negative");
      tr.rotor_inertia = n * n * *motor;
      tr.has_inertia = true;
    }
    for (const TiXmlElement* j = t->FirstChildElement("joint"); j; j = j->NextSiblingElement("joint")) {
      if (!j->Attribute("name")) continue;
      out[j->Attribute("name")] = tr;
      if (motor)
        read.push_back("transmission " + named(name) + " of joint " + named(j->Attribute("name")) +
                       ": reduction " + num(n) + (reduction ? "" : " (absent, taken as 1)") + ", motor inertia " +
                       num(*motor) + " kg m^2 -> rotor inertia n^2 I_m = " + num(tr.rotor_inertia) + " kg m^2");
      else
        assumed.push_back("transmission " + named(name) + " of joint " + named(j->Attribute("name")) +
                          " has no motorInertia: rotor inertia 0");
    }
  }
  return out;
}

// A loop closes where one link is the child of two joints: urdfdom keeps only one of them (or
// finds no root), so look for it in the XML to name the link.
void refuse_closed_loop(const TiXmlElement* robot) {
  std::map<std::string, std::string> parent_joint;
  for (const TiXmlElement* j = robot->FirstChildElement("joint"); j; j = j->NextSiblingElement("joint")) {
    const TiXmlElement* c = j->FirstChildElement("child");
    if (!c || !c->Attribute("link") || !j->Attribute("name")) continue;
    const std::string child = c->Attribute("link");
    auto [it, fresh] = parent_joint.emplace(child, j->Attribute("name"));
    if (!fresh)
      throw UrdfError(child, "closed loop: link " + named(child) + " is the child of joints " + named(it->second) +
                                 " and " + named(j->Attribute("name")) +
                                 "; the model is one open chain (a torso and two legs)");
  }
}

// Leg values that must agree between the two legs, named for the refusal message.
// `kind` is "link" or "joint"; the refusal names leg b's element.
void require_same(const std::string& what, const std::string& unit, const std::string& kind, const std::string& name_a,
                  double a, const std::string& name_b, double b) {
  if (std::abs(a - b) <= kTolerance * std::max({1.0, std::abs(a), std::abs(b)})) return;
  throw UrdfError(name_b, "legs differ: " + kind + " " + named(name_a) + " has " + what + " " + num(a) + unit + ", " +
                              kind + " " + named(name_b) + " " + num(b) + unit +
                              "; the gait family assumes identical legs");
}

// Joint stops of one joint in the document's joint angles, shifted into (-π, π] and clamped there.
std::optional<std::array<double, 2>> stops_of(const urdf::Joint& j, double sign, double offset, json& assumed) {
  if (j.type != urdf::Joint::REVOLUTE || !j.limits || !(j.limits->upper > j.limits->lower)) return std::nullopt;
  double lo = sign * j.limits->lower + offset, hi = sign * j.limits->upper + offset;
  if (lo > hi) std::swap(lo, hi);
  const double mid = 0.5 * (lo + hi), shift = wrap_angle(mid) - mid;
  if (std::abs(shift) > 1e-12) {
    lo += shift;
    hi += shift;
  }
  if (lo < -kPi || hi > kPi) {
    assumed.push_back("joint " + named(j.name) + ": stops [" + num(lo) + ", " + num(hi) +
                      "] rad (joint angle) clamped to [-pi, pi]");
    lo = std::max(lo, -kPi);
    hi = std::min(hi, kPi);
  }
  return std::array<double, 2>{lo, hi};
}

}  // namespace

// ---------------------------------------------------------------------------------------------

UrdfImport import_urdf(const std::string& xml, const UrdfImportOptions& options) {
  if (xml.size() > kMaxUrdfBytes)
    throw UrdfError("", "the URDF is " + std::to_string(xml.size()) + " bytes, more than the " +
                            std::to_string(kMaxUrdfBytes) + " accepted");
  json read = json::array(), assumed = json::array(), ignored = json::array();

  TiXmlDocument xml_doc;
  xml_doc.Parse(xml.c_str());
  if (xml_doc.Error())
    throw UrdfError("", std::string("not XML: ") + xml_doc.ErrorDesc() + " (line " + std::to_string(xml_doc.ErrorRow()) +
                            ")");
  const TiXmlElement* robot_element = xml_doc.RootElement();
  if (!robot_element || robot_element->ValueStr() != "robot")
    throw UrdfError("", "not a URDF: the root element must be <robot>");
  refuse_closed_loop(robot_element);

  std::string parse_error;
  Tree tree;
  tree.model = parse_with_urdfdom(xml, parse_error);
  if (!tree.model) throw UrdfError("", "not a valid URDF: " + (parse_error.empty() ? "urdfdom refused it" : parse_error));
  const urdf::LinkConstSharedPtr root = tree.model->getRoot();
  tree.world[root->name] = Frame{};
  tree.rel[root->name] = Frame{};
  tree.body_of[root->name] = root->name;
  tree.bodies[root->name] = Body{root->name, {root->name}, {}, 0, Vec3::Zero(), Mat3::Zero(), 0};
  walk(tree, root);
  lump(tree, read);

  // the torso: the body nearest the root that carries two or more legs
  const Body* torso = nullptr;
  for (const auto& [name, b] : tree.bodies)
    if (b.movable_children.size() >= 2 && (!torso || b.depth < torso->depth)) torso = &b;
  if (!torso) {
    int movable = 0;
    for (const auto& [name, j] : tree.model->joints_) movable += j->type != urdf::Joint::FIXED;
    throw UrdfError(root->name, "no torso: no link carries two legs (the tree from " + named(root->name) + " has " +
                                    std::to_string(movable) + " movable joints and no branch)");
  }
  const std::string torso_name = display_name(tree, *torso);
  if (torso->movable_children.size() > 2)
    throw UrdfError(torso->movable_children[2]->name,
                    "sixth actuated joint: " + named(torso->movable_children[2]->name) + " on the torso " +
                        named(torso_name) + " besides the hips " + named(torso->movable_children[0]->name) +
                        " and " + named(torso->movable_children[1]->name) + "; the model has two hips and two knees");

  // legs: hip, femur, knee, tibia, nothing movable below
  std::array<Leg, 2> legs;
  for (int i = 0; i < 2; ++i) {
    Leg& leg = legs[i];
    leg.hip = torso->movable_children[i];
    if (!movable_revolute(*leg.hip))
      throw UrdfError(leg.hip->name, "joint " + named(leg.hip->name) + " is " + type_name(*leg.hip) +
                                         ": hips and knees must be revolute or continuous");
    leg.femur = &tree.bodies.at(leg.hip->child_link_name);
    leg.femur_name = display_name(tree, *leg.femur);
    if (leg.femur->movable_children.empty())
      throw UrdfError(leg.femur_name, "leg of one link: link " + named(leg.femur_name) + " below hip " +
                                          named(leg.hip->name) + " has no knee joint; each leg is a femur and a tibia");
    if (leg.femur->movable_children.size() > 1)
      throw UrdfError(leg.femur->movable_children[1]->name,
                      "sixth actuated joint: " + named(leg.femur->movable_children[1]->name) + " on link " +
                          named(leg.femur_name) + " besides the knee " +
                          named(leg.femur->movable_children[0]->name) + "; the model has two hips and two knees");
    leg.knee = leg.femur->movable_children[0];
    if (!movable_revolute(*leg.knee))
      throw UrdfError(leg.knee->name, "joint " + named(leg.knee->name) + " is " + type_name(*leg.knee) +
                                          ": hips and knees must be revolute or continuous");
    leg.tibia = &tree.bodies.at(leg.knee->child_link_name);
    leg.tibia_name = display_name(tree, *leg.tibia);
    if (!leg.tibia->movable_children.empty())
      throw UrdfError(leg.tibia->movable_children[0]->name,
                      "sixth actuated joint: " + named(leg.tibia->movable_children[0]->name) + " below the knee " +
                          named(leg.knee->name) + "; the model has two hips and two knees and point feet");
  }

  // one common axis
  const Vec3 axis = joint_axis(tree, *legs[0].hip);
  for (const Leg& leg : legs)
    for (const auto& j : {leg.hip, leg.knee}) {
      const Vec3 a = joint_axis(tree, *j);
      if (a.cross(axis).norm() > 1e-9)
        throw UrdfError(j->name, "joint " + named(j->name) + " turns about " + vec_text(a) + ", joint " +
                                     named(legs[0].hip->name) + " about " + vec_text(axis) +
                                     " (root frame): the joints must share one axis (a planar walker)");
    }
  const Plane plane = plane_of(axis);
  read.push_back("common joint axis " + vec_text(axis) + " (root frame); forward " + vec_text(plane.forward) + ", up " +
                 vec_text(plane.up));

  // everything above the torso: a planar floating base, a weld to the world, or nothing
  {
    std::vector<urdf::JointConstSharedPtr> base;
    for (urdf::LinkConstSharedPtr l = tree.model->getLink(torso->top); l && l->parent_joint; l = l->getParent()) {
      const urdf::JointConstSharedPtr& j = l->parent_joint;
      if (j->type == urdf::Joint::FIXED) continue;
      base.push_back(j);
      const Vec3 a = joint_axis(tree, *j);
      const bool planar_slide = j->type == urdf::Joint::PRISMATIC && std::abs(a.dot(plane.normal)) < 1e-9;
      const bool planar_turn = movable_revolute(*j) && a.cross(plane.normal).norm() < 1e-9;
      const bool free = j->type == urdf::Joint::FLOATING || j->type == urdf::Joint::PLANAR;
      if (!(planar_slide || planar_turn || free))
        throw UrdfError(j->name, "joint " + named(j->name) + " (" + type_name(*j) + ", axis " + vec_text(a) +
                                     ") above the torso is not part of a planar floating base");
    }
    if (base.size() > 3)
      throw UrdfError(base.back()->name, "sixth actuated joint: " + std::to_string(base.size()) +
                                             " movable joints above the torso, a planar floating base has three");
    for (const auto& j : base)
      ignored.push_back("joint " + named(j->name) + " (" + type_name(*j) + "): floating base above the torso, skipped");
    for (const auto& [name, b] : tree.bodies)
      if (b.depth < torso->depth && b.mass > 0)
        ignored.push_back("link " + named(display_name(tree, b)) + " (" + num(b.mass) + " kg) above the torso");
  }

  // legs in the plane
  for (Leg& leg : legs) {
    leg.hip_in_torso = joint_point(tree, *leg.hip);
    const Vec2 thigh = in_plane(tree, *leg.femur, plane, joint_point(tree, *leg.knee), Vec3::Zero());
    if (thigh.norm() < kTolerance)
      throw UrdfError(leg.knee->name, "joint " + named(leg.knee->name) + " sits on the hip " + named(leg.hip->name) +
                                          ": the femur " + named(leg.femur_name) + " has no length");
    leg.femur_dir = thigh.normalized();
    leg.femur_params = measure(tree, *leg.femur, leg.femur_name, plane, Vec3::Zero(), leg.femur_dir, thigh.norm(),
                               "hip " + named(leg.hip->name));

    // the foot: a frame welded to the shin, preferably named like one, else the farthest massless one
    std::optional<std::string> foot;
    double best = -1;
    int best_rank = -1;
    for (const std::string& l : leg.tibia->welded) {
      if (l == leg.tibia->top) continue;
      urdf::LinkConstSharedPtr link = tree.model->getLink(l);
      const bool massless = !link->inertial || !(link->inertial->mass > 0);
      const int rank = is_foot_name(l) ? 2 : massless ? 1 : 0;
      const double d = in_plane(tree, *leg.tibia, plane, tree.rel.at(l).p, Vec3::Zero()).norm();
      if (rank > best_rank || (rank == best_rank && d > best)) {
        best_rank = rank;
        best = d;
        foot = l;
      }
    }
    double tibia_length = 0;
    if (foot && best > kTolerance) {
      const Vec2 shin = in_plane(tree, *leg.tibia, plane, tree.rel.at(*foot).p, Vec3::Zero());
      tibia_length = shin.norm();
      leg.tibia_dir = shin / tibia_length;
      leg.foot_source = "foot frame " + named(*foot);
    } else {
      const Vec2 c = in_plane(tree, *leg.tibia, plane, leg.tibia->com, Vec3::Zero());
      Reach reach;
      if (c.norm() > kTolerance) {
        leg.tibia_dir = c.normalized();
      } else {
        reach = geometry_reach(tree, *leg.tibia, Vec3::Zero(), plane.lift(leg.femur_dir), ignored);
        if (reach.centre && plane(*reach.centre).norm() > kTolerance)
          leg.tibia_dir = plane(*reach.centre).normalized();
        else
          throw UrdfError(leg.tibia_name, "link " + named(leg.tibia_name) +
                                              ": no foot frame, and neither its centre of mass nor its geometry "
                                              "shows which way the shin points");
      }
      reach = geometry_reach(tree, *leg.tibia, Vec3::Zero(), plane.lift(leg.tibia_dir), ignored);
      if (options.tibia_length) {
        tibia_length = *options.tibia_length;
        leg.foot_source = "--tibia-length";
      } else if (reach.extent && *reach.extent > kTolerance) {
        tibia_length = *reach.extent;
        leg.foot_source = "the reach of its visual or collision geometry";
      } else {
        throw UrdfError(leg.tibia_name, "link " + named(leg.tibia_name) +
                                            ": no foot frame (a link welded to the shin's end), no --tibia-length "
                                            "and no geometry to measure the shin by");
      }
    }
    leg.tibia_params = measure(tree, *leg.tibia, leg.tibia_name, plane, Vec3::Zero(), leg.tibia_dir, tibia_length,
                               "knee " + named(leg.knee->name));
    leg.hip_sign = joint_axis(tree, *leg.hip).dot(plane.normal) > 0 ? 1 : -1;
    leg.knee_sign = joint_axis(tree, *leg.knee).dot(plane.normal) > 0 ? 1 : -1;
  }
  if (options.tibia_length && legs[0].foot_source != "--tibia-length")
    ignored.push_back("--tibia-length: the shins end in foot frames");
  for (const Leg& leg : legs)
    (leg.foot_source == "--tibia-length" || leg.foot_source.rfind("the reach", 0) == 0 ? assumed : read)
        .push_back("shin " + named(leg.tibia_name) + ": length " + num(leg.tibia_params.length) + " m from " +
                   leg.foot_source);
  const double hips_apart = in_plane(tree, *torso, plane, legs[0].hip_in_torso, legs[1].hip_in_torso).norm();
  if (hips_apart > kTolerance)
    throw UrdfError(legs[1].hip->name, "hips " + named(legs[0].hip->name) + " and " + named(legs[1].hip->name) +
                                           " are " + num(hips_apart) +
                                           " m apart in the sagittal plane; the model has both hips on one axis");

  // identical legs
  const Leg &a = legs[0], &b = legs[1];
  for (const auto& [what, unit, x, y, na, nb] :
       std::vector<std::tuple<std::string, std::string, double, double, std::string, std::string>>{
           {"length", " m", a.femur_params.length, b.femur_params.length, a.femur_name, b.femur_name},
           {"mass", " kg", a.femur_params.mass, b.femur_params.mass, a.femur_name, b.femur_name},
           {"CoM", " m", a.femur_params.com, b.femur_params.com, a.femur_name, b.femur_name},
           {"inertia", " kg m^2", a.femur_params.inertia, b.femur_params.inertia, a.femur_name, b.femur_name},
           {"length", " m", a.tibia_params.length, b.tibia_params.length, a.tibia_name, b.tibia_name},
           {"mass", " kg", a.tibia_params.mass, b.tibia_params.mass, a.tibia_name, b.tibia_name},
           {"CoM", " m", a.tibia_params.com, b.tibia_params.com, a.tibia_name, b.tibia_name},
           {"inertia", " kg m^2", a.tibia_params.inertia, b.tibia_params.inertia, a.tibia_name, b.tibia_name}})
    require_same(what, unit, "link", na, x, nb, y);

  Robot robot;
  robot.name = tree.model->getName().empty() ? "urdf" : tree.model->getName().substr(0, 64);
  robot.gravity = 9.81;
  assumed.push_back("gravity 9.81 m/s^2 (a URDF carries none)");
  robot.femur = a.femur_params;
  robot.tibia = a.tibia_params;
  read.push_back("femur " + named(a.femur_name) + ": length " + num(robot.femur.length) + " m (hip to knee), mass " +
                 num(robot.femur.mass) + " kg, CoM " + num(robot.femur.com) + " m from the hip, inertia " +
                 num(robot.femur.inertia) + " kg m^2");
  read.push_back("tibia " + named(a.tibia_name) + ": mass " + num(robot.tibia.mass) + " kg, CoM " +
                 num(robot.tibia.com) + " m from the knee, inertia " + num(robot.tibia.inertia) + " kg m^2");

  // torso: from the hip along the CoM, else along its geometry, else upright over the legs
  {
    if (!(torso->mass > 0))
      throw UrdfError(torso_name, "no torso: link " + named(torso_name) + " carries both legs but has no mass");
    const Vec3& hip = a.hip_in_torso;
    const Vec2 c = in_plane(tree, *torso, plane, torso->com, hip);
    Vec2 dir;
    if (c.norm() > kTolerance) {
      dir = c.normalized();
      read.push_back("torso " + named(torso_name) + ": direction from the hip to its CoM");
    } else {
      Reach r = geometry_reach(tree, *torso, hip, plane.lift(-a.femur_dir), ignored);
      if (r.centre && plane(*r.centre).norm() > kTolerance) {
        dir = plane(*r.centre).normalized();
        read.push_back("torso " + named(torso_name) + ": CoM on the hip, direction from its geometry");
      } else {
        dir = -a.femur_dir;
        assumed.push_back("torso " + named(torso_name) + ": CoM on the hip and no geometry, taken along the femurs' line");
      }
    }
    const Reach reach = geometry_reach(tree, *torso, hip, plane.lift(dir), ignored);
    double length;
    const double com = std::max(0.0, c.dot(dir));
    if (reach.extent && *reach.extent > kTolerance) {
      length = *reach.extent;
      read.push_back("torso length " + num(length) + " m from its visual or collision geometry");
      if (options.torso_length) ignored.push_back("--torso-length: the torso's geometry gives its length");
    } else if (options.torso_length) {
      length = *options.torso_length;
      assumed.push_back("torso length " + num(length) + " m from --torso-length");
    } else {
      length = com > kTolerance ? 2 * com : robot.leg_length();
      assumed.push_back("torso length " + num(length) +
                        " m (no geometry, no --torso-length: twice its CoM distance, else the leg length; it only draws)");
    }
    robot.torso = measure(tree, *torso, torso_name, plane, hip, dir, length, "the hips");
    robot.torso.length = std::max(length, robot.torso.com);
    read.push_back("torso " + named(torso_name) + ": mass " + num(robot.torso.mass) + " kg, CoM " +
                   num(robot.torso.com) + " m from the hip, inertia " + num(robot.torso.inertia) + " kg m^2");

    // joint-angle offsets at q = 0: hip = φ_femur − φ_torso + π, knee = φ_tibia − φ_femur
    const double phi_t = std::atan2(dir.y(), dir.x());
    for (Leg& leg : legs) {
      const double phi_f = std::atan2(leg.femur_dir.y(), leg.femur_dir.x());
      const double phi_s = std::atan2(leg.tibia_dir.y(), leg.tibia_dir.x());
      leg.hip_offset = wrap_angle(phi_f - phi_t + kPi);
      leg.knee_offset = wrap_angle(phi_s - phi_f);
    }
  }

  // friction: <dynamics damping> viscous, <dynamics friction> Coulomb, per hip and knee
  auto dyn = [](const urdf::JointConstSharedPtr& j, bool coulomb) {
    if (!j->dynamics) return 0.0;
    return coulomb ? j->dynamics->friction : j->dynamics->damping;
  };
  for (bool coulomb : {true, false}) {
    const std::string what = coulomb ? "Coulomb friction" : "viscous friction (damping)";
    const std::string unit = coulomb ? " N m" : " N m s/rad";
    require_same(what, unit, "joint", a.hip->name, dyn(a.hip, coulomb), b.hip->name, dyn(b.hip, coulomb));
    require_same(what, unit, "joint", a.knee->name, dyn(a.knee, coulomb), b.knee->name, dyn(b.knee, coulomb));
    JointFriction& f = coulomb ? robot.coulomb : robot.viscous;
    f.hip = dyn(a.hip, coulomb);
    f.knee = dyn(a.knee, coulomb);
  }
  for (const auto& j : {a.hip, a.knee, b.hip, b.knee})
    if (!j->dynamics) assumed.push_back("joint " + named(j->name) + " has no <dynamics>: no friction");
  read.push_back("friction: Coulomb hip " + num(robot.coulomb.hip) + ", knee " + num(robot.coulomb.knee) +
                 " N m; viscous hip " + num(robot.viscous.hip) + ", knee " + num(robot.viscous.knee) + " N m s/rad");

  // rotor inertia from the transmissions
  {
    const auto transmissions = read_transmissions(robot_element, read, assumed);
    std::array<double, 4> rotor{};
    const std::array<urdf::JointConstSharedPtr, 4> joints = {a.hip, a.knee, b.hip, b.knee};
    for (int i = 0; i < 4; ++i) {
      auto it = transmissions.find(joints[i]->name);
      if (it != transmissions.end()) rotor[i] = it->second.rotor_inertia;
      else assumed.push_back("joint " + named(joints[i]->name) + " has no <transmission>: rotor inertia 0");
    }
    for (const auto& [name, t] : transmissions) {
      bool ours = false;
      for (const auto& j : joints) ours = ours || j->name == name;
      if (!ours) ignored.push_back("transmission " + named(t.name) + " of joint " + named(name) + ": not a hip or knee");
    }
    require_same("rotor inertia", " kg m^2", "joint", a.hip->name, rotor[0], b.hip->name, rotor[2]);
    require_same("rotor inertia", " kg m^2", "joint", a.knee->name, rotor[1], b.knee->name, rotor[3]);
    if (std::abs(rotor[0] - rotor[1]) > kTolerance * std::max({1.0, rotor[0], rotor[1]}))
      throw UrdfError(a.knee->name, "joints " + named(a.hip->name) + " and " + named(a.knee->name) +
                                        " carry rotor inertias " + num(rotor[0]) + " and " + num(rotor[1]) +
                                        " kg m^2; the model has one rotor inertia for all four joints");
    robot.rotor_inertia = rotor[0];
  }

  // validate through the document's own field table, naming the link at fault
  try {
    robot = robot_from_json(robot_to_json(robot), rabbit(), "robot");
  } catch (const DocumentError& e) {
    std::string element = torso_name;
    if (e.path().find("femur") != std::string::npos) element = a.femur_name;
    if (e.path().find("tibia") != std::string::npos) element = a.tibia_name;
    if (e.path().find("friction") != std::string::npos || e.path().find("rotor") != std::string::npos)
      element = a.hip->name;
    throw UrdfError(element, named(element) + " gives " + e.what());
  }

  // limits: stops, effort and velocity where the URDF gives them
  json limits_doc = {{"schema", kLimitsSchema}};
  {
    std::array<std::optional<std::array<double, 2>>, 4> stops;
    const std::array<const Leg*, 4> leg_of = {&a, &a, &b, &b};
    const std::array<urdf::JointConstSharedPtr, 4> joints = {a.hip, a.knee, b.hip, b.knee};
    for (int i = 0; i < 4; ++i) {
      const bool hip = i % 2 == 0;
      stops[i] = stops_of(*joints[i], hip ? leg_of[i]->hip_sign : leg_of[i]->knee_sign,
                          hip ? leg_of[i]->hip_offset : leg_of[i]->knee_offset, assumed);
    }
    for (int k = 0; k < 2; ++k) {
      const auto &sa = stops[k], &sb = stops[k + 2];
      const std::string kind = k == 0 ? "hip" : "knee";
      if (sa.has_value() != sb.has_value())
        throw UrdfError(joints[k + 2]->name, "legs differ: joint " + named(joints[k]->name) +
                                                 (sa ? " has stops" : " has none") + ", joint " +
                                                 named(joints[k + 2]->name) + (sb ? " has stops" : " has none"));
      if (!sa) continue;
      require_same("lower stop", " rad", "joint", joints[k]->name, (*sa)[0],
                   joints[k + 2]->name, (*sb)[0]);
      require_same("upper stop", " rad", "joint", joints[k]->name, (*sa)[1],
                   joints[k + 2]->name, (*sb)[1]);
      // the limits document keeps the paper's convention: δ = −(joint angle) − π
      limits_doc["joint_stops"][kind] = {{"min", -(*sa)[1] - kPi}, {"max", -(*sa)[0] - kPi}};
      read.push_back(kind + " stops [" + num((*sa)[0]) + ", " + num((*sa)[1]) + "] rad (joint angle) from joints " +
                     named(joints[k]->name) + " and " + named(joints[k + 2]->name));
    }
    double effort = 0, velocity = 0;
    for (const auto& j : joints) {
      if (!j->limits) continue;
      if (j->limits->effort > 0) effort = effort > 0 ? std::min(effort, j->limits->effort) : j->limits->effort;
      if (j->limits->velocity > 0)
        velocity = velocity > 0 ? std::min(velocity, j->limits->velocity) : j->limits->velocity;
    }
    for (const auto& j : joints)
      if (j->limits && ((j->limits->effort > 0 && j->limits->effort != effort) ||
                        (j->limits->velocity > 0 && j->limits->velocity != velocity)))
        assumed.push_back("joint " + named(j->name) + ": effort or velocity above another joint's; the model has one "
                          "motor template, the smallest is kept");
    if (effort > 0) {
      limits_doc["torque_template"] = velocity > 0 ? json::array({json::array({0.0, effort}), json::array({velocity, effort})})
                                                   : json::array({json::array({0.0, effort})});
      read.push_back("motor template: |torque| <= " + num(effort) + " N m (rectangular, from <limit effort>)");
    }
    if (velocity > 0) {
      limits_doc["max_joint_rate"] = velocity;
      read.push_back("joint rates: |omega| <= " + num(velocity) + " rad/s (from <limit velocity>)");
    }
  }
  UrdfImport out;
  out.robot = robot;
  try {
    out.limits = limits_from_json(limits_doc, default_limits(), "limits");
  } catch (const DocumentError& e) {
    throw UrdfError(a.hip->name, std::string("the joint limits give ") + e.what());
  }
  out.limits_document = limits_doc.size() > 1 ? limits_doc : json();
  // a mesh is met once per measurement: say it once
  json unique_ignored = json::array();
  for (const json& line : ignored)
    if (std::find(unique_ignored.begin(), unique_ignored.end(), line) == unique_ignored.end())
      unique_ignored.push_back(line);
  out.report = {{"read", read}, {"assumed", assumed}, {"ignored", unique_ignored}};
  return out;
}

json urdf_import_to_json(const UrdfImport& imported) {
  json out = {{"robot", robot_to_json(imported.robot)}};
  if (!imported.limits_document.is_null()) out["limits"] = imported.limits_document;
  out["report"] = imported.report;
  return out;
}

// ---------------------------------------------------------------------------------------------
// export

namespace {

TiXmlElement* add(TiXmlNode* parent, const char* tag, std::initializer_list<std::pair<const char*, std::string>> attrs) {
  auto* e = new TiXmlElement(tag);
  for (const auto& [k, v] : attrs) e->SetAttribute(k, v);
  parent->LinkEndChild(e);
  return e;
}

void add_text(TiXmlNode* parent, const char* tag, const std::string& text) {
  auto* e = new TiXmlElement(tag);
  e->LinkEndChild(new TiXmlText(text));
  parent->LinkEndChild(e);
}

std::string xyz(double x, double y, double z) { return exact(x) + " " + exact(y) + " " + exact(z); }

// A link pointing along +z (torso) or −z (legs) from its frame's origin, the proximal joint.
void add_link(TiXmlNode* robot, const std::string& name, const LinkParameters& p, double sign, double radius) {
  TiXmlElement* link = add(robot, "link", {{"name", name}});
  TiXmlElement* inertial = add(link, "inertial", {});
  add(inertial, "origin", {{"xyz", xyz(0, 0, sign * p.com)}, {"rpy", "0 0 0"}});
  add(inertial, "mass", {{"value", exact(p.mass)}});
  // only iyy (about the joints' axis) enters the planar model; the other two equal it
  add(inertial, "inertia",
      {{"ixx", exact(p.inertia)}, {"ixy", "0"}, {"ixz", "0"}, {"iyy", exact(p.inertia)}, {"iyz", "0"},
       {"izz", exact(p.inertia)}});
  TiXmlElement* visual = add(link, "visual", {});
  add(visual, "origin", {{"xyz", xyz(0, 0, sign * 0.5 * p.length)}, {"rpy", "0 0 0"}});
  TiXmlElement* geometry = add(visual, "geometry", {});
  add(geometry, "cylinder", {{"length", exact(p.length)}, {"radius", exact(radius)}});
}

}  // namespace

std::string export_urdf(const Robot& robot, const Limits& limits) {
  TiXmlDocument doc;
  doc.LinkEndChild(new TiXmlDeclaration("1.0", "utf-8", ""));
  doc.LinkEndChild(new TiXmlComment(
      " gaitsynth robot as URDF (docs/urdf.md). Zero configuration: torso up (+z), legs straight down, "
      "x forward. Every joint turns about -y, so its position is the joint angle (seen from -y, x to the "
      "right and z up, counterclockwise is positive): hip 0 with the femur continuing the torso's line, "
      "knee 0 straight, knee negative when bent forward. "));
  auto* robot_element = new TiXmlElement("robot");
  robot_element->SetAttribute("name", robot.name);
  doc.LinkEndChild(robot_element);

  add_link(robot_element, "torso", robot.torso, +1, 0.05);
  const JointStops& s = limits.joint_stops;
  // the limits keep the paper's δ = −(joint angle) − π
  const double hip_lower = -s.hip_max - kPi, hip_upper = -s.hip_min - kPi;
  const double knee_lower = -s.knee_max - kPi, knee_upper = -s.knee_min - kPi;
  double effort = 0;
  for (const auto& pt : limits.torque_template) effort = std::max(effort, pt[1]);
  bool rectangular = true;
  for (const auto& pt : limits.torque_template) rectangular = rectangular && pt[1] == effort;
  if (!rectangular)
    robot_element->LinkEndChild(new TiXmlComment(
        " the motor template is not rectangular: <limit effort> carries its largest torque "));

  for (const char* leg : {"a", "b"}) {
    const std::string l = leg;
    const double side = l == "a" ? 0.1 : -0.1;  // hips apart along the axis only; the plane sees one hip
    auto joint = [&](const std::string& name, const std::string& parent, const std::string& child, double y, double z,
                     double lower, double upper, double coulomb, double viscous) {
      TiXmlElement* j = add(robot_element, "joint", {{"name", name}, {"type", "revolute"}});
      add(j, "parent", {{"link", parent}});
      add(j, "child", {{"link", child}});
      add(j, "origin", {{"xyz", xyz(0, y, z)}, {"rpy", "0 0 0"}});
      add(j, "axis", {{"xyz", "0 -1 0"}});
      add(j, "limit", {{"lower", exact(lower)}, {"upper", exact(upper)}, {"effort", exact(effort)},
                       {"velocity", exact(limits.max_joint_rate)}});
      add(j, "dynamics", {{"damping", exact(viscous)}, {"friction", exact(coulomb)}});
    };
    joint(l + "_hip", "torso", l + "_femur", side, 0, hip_lower, hip_upper, robot.coulomb.hip, robot.viscous.hip);
    add_link(robot_element, l + "_femur", robot.femur, -1, 0.03);
    joint(l + "_knee", l + "_femur", l + "_tibia", 0, -robot.femur.length, knee_lower, knee_upper, robot.coulomb.knee,
          robot.viscous.knee);
    add_link(robot_element, l + "_tibia", robot.tibia, -1, 0.025);
    TiXmlElement* ankle = add(robot_element, "joint", {{"name", l + "_foot_joint"}, {"type", "fixed"}});
    add(ankle, "parent", {{"link", l + "_tibia"}});
    add(ankle, "child", {{"link", l + "_foot"}});
    add(ankle, "origin", {{"xyz", xyz(0, 0, -robot.tibia.length)}, {"rpy", "0 0 0"}});
    add(robot_element, "link", {{"name", l + "_foot"}});
  }
  // the document keeps only the reflected inertia n²·I_m, so the reduction is written as 1
  for (const char* leg : {"a", "b"})
    for (const char* joint : {"hip", "knee"}) {
      const std::string name = std::string(leg) + "_" + joint;
      TiXmlElement* t = add(robot_element, "transmission", {{"name", name + "_transmission"}});
      add_text(t, "type", "transmission_interface/SimpleTransmission");
      TiXmlElement* j = add(t, "joint", {{"name", name}});
      add_text(j, "hardwareInterface", "hardware_interface/EffortJointInterface");
      TiXmlElement* act = add(t, "actuator", {{"name", name + "_motor"}});
      add_text(act, "mechanicalReduction", "1");
      add_text(act, "motorInertia", exact(robot.rotor_inertia));
    }
  TiXmlPrinter printer;
  printer.SetIndent("  ");
  doc.Accept(&printer);
  return printer.CStr();
}

}  // namespace gaitsynth::io
