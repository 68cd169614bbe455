// URDF import and export (docs/urdf.md). Every URDF here is written by the test itself from the
// RABBIT numbers, in the shapes real files have (axis along x, y or z, link frames pointing down,
// up or along x, hips offset from the torso's frame, inertia split over welded links, a planar
// floating base, a foot frame or none); each must import to RABBIT to 1e-12. Each malformed or
// non-planar variant is refused with a message naming the link or joint.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <functional>
#include <numbers>
#include <random>
#include <sstream>

#include <Eigen/Dense>

#include "engine/io/urdf.hpp"
#include "engine/optimizer.hpp"

namespace gaitsynth::io {
namespace {

using ::testing::HasSubstr;
using Vec3 = Eigen::Vector3d;
using Mat3 = Eigen::Matrix3d;
constexpr double kPi = std::numbers::pi;

Mat3 rot_y(double a) { return Eigen::AngleAxisd(a, Vec3::UnitY()).toRotationMatrix(); }

std::string g(double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.17g", v);
  return buf;
}
std::string xyz(const Vec3& v) { return g(v.x()) + " " + g(v.y()) + " " + g(v.z()); }
// URDF rpy of a rotation: R = Rz(yaw) Ry(pitch) Rx(roll)
std::string rpy(const Mat3& R) {
  const Vec3 e = R.eulerAngles(2, 1, 0);
  return g(e[2]) + " " + g(e[1]) + " " + g(e[0]);
}

// How a test writes the walker. The standard pose: x forward, z up, torso up from the hip at the
// origin, legs straight down, joints about y. `G` turns the whole robot (and so the axis); link
// frames are turned about the axis by `beta_*`.
struct Shape {
  Robot robot = rabbit();
  Limits limits = default_limits();
  Mat3 G = Mat3::Identity();
  double beta_torso = 0, beta_femur = 0, beta_tibia = 0;
  std::array<int, 4> axis_sign = {1, 1, 1, 1};  // a_hip, a_knee, b_hip, b_knee: axis ±G·y
  Vec3 torso_origin = Vec3::Zero();              // torso frame, standard coordinates, hip at 0
  double hip_side = 0.1;
  double knee_zero_bend = 0;  // knee joint angle at q = 0
  bool foot = true, torso_visual = true, tibia_visual = false;
  bool lump_femur = false, floating_base = false, transmissions = true, dynamics = true;
  double b_femur_mass = -1;        // override for leg b
  std::string b_knee_axis;         // override, in the tibia's frame
  bool b_knee_missing = false;
  double femur_com_forward = 0;    // CoM off the link's line, m
  std::string extra;               // appended inside <robot>
};

struct Writer {
  const Shape& s;
  std::ostringstream out;
  std::map<std::string, std::pair<Mat3, Vec3>> frames;  // world pose of each link

  void link(const std::string& name, const Mat3& W, const Vec3& P, double mass, const Vec3& com_world,
            double inertia, std::function<void()> more = {}) {
    frames[name] = {W, P};
    out << "  <link name=\"" << name << "\">\n";
    if (mass > 0) {
      // the planar inertia is the one about y of the standard pose; the others differ on purpose
      const Mat3 I_std = Eigen::Vector3d(inertia + 0.1, inertia, inertia + 0.05).asDiagonal();
      const Mat3 I = W.transpose() * s.G * I_std * s.G.transpose() * W;
      out << "    <inertial><origin xyz=\"" << xyz(W.transpose() * (com_world - P)) << "\" rpy=\"0 0 0\"/>"
          << "<mass value=\"" << g(mass) << "\"/><inertia ixx=\"" << g(I(0, 0)) << "\" ixy=\"" << g(I(0, 1))
          << "\" ixz=\"" << g(I(0, 2)) << "\" iyy=\"" << g(I(1, 1)) << "\" iyz=\"" << g(I(1, 2)) << "\" izz=\""
          << g(I(2, 2)) << "\"/></inertial>\n";
    }
    if (more) more();
    out << "  </link>\n";
  }
  // a cylinder from `from` to `to` (world), drawn in link `name`
  void cylinder(const std::string& name, const Vec3& from, const Vec3& to, double radius) {
    const auto& [W, P] = frames.count(name) ? frames[name] : pending;
    const Vec3 axis = (to - from).normalized();
    const Mat3 R = Eigen::Quaterniond::FromTwoVectors(Vec3::UnitZ(), W.transpose() * axis).toRotationMatrix();
    out << "    <visual><origin xyz=\"" << xyz(W.transpose() * (0.5 * (from + to) - P)) << "\" rpy=\"" << rpy(R)
        << "\"/><geometry><cylinder length=\"" << g((to - from).norm()) << "\" radius=\"" << g(radius)
        << "\"/></geometry></visual>\n";
  }
  std::pair<Mat3, Vec3> pending;
  void joint(const std::string& name, const std::string& type, const std::string& parent, const std::string& child,
             const Mat3& Wc, const Vec3& Pc, const Vec3& axis_world, const std::string& inner = "") {
    const auto& [Wp, Pp] = frames.at(parent);
    out << "  <joint name=\"" << name << "\" type=\"" << type << "\"><parent link=\"" << parent
        << "\"/><child link=\"" << child << "\"/><origin xyz=\"" << xyz(Wp.transpose() * (Pc - Pp)) << "\" rpy=\""
        << rpy(Wp.transpose() * Wc) << "\"/>";
    if (type != "fixed") out << "<axis xyz=\"" << xyz(Wc.transpose() * axis_world) << "\"/>";
    out << inner << "</joint>\n";
  }
};

std::string write_urdf(const Shape& s) {
  Writer w{s, {}, {}, {}};
  const Robot& r = s.robot;
  const Mat3& G = s.G;
  const Vec3 y = G * Vec3::UnitY(), up = G * Vec3::UnitZ();
  w.out << "<?xml version=\"1.0\"?>\n<robot name=\"" << r.name << "\">\n";
  const Mat3 Wt = G * rot_y(s.beta_torso);
  const Vec3 Pt = G * s.torso_origin;
  if (s.floating_base) {
    w.link("world", Mat3::Identity(), Vec3::Zero(), 0, Vec3::Zero(), 0);
    w.link("slider_x", Mat3::Identity(), Vec3::Zero(), 0.0, Vec3::Zero(), 0);
    w.joint("base_x", "prismatic", "world", "slider_x", Mat3::Identity(), Vec3::Zero(), G * Vec3::UnitX(),
            "<limit lower=\"-10\" upper=\"10\" effort=\"0\" velocity=\"10\"/>");
    w.link("slider_z", Mat3::Identity(), Vec3::Zero(), 0.001, Vec3::Zero(), 0.0001);
    w.joint("base_z", "prismatic", "slider_x", "slider_z", Mat3::Identity(), Vec3::Zero(), up,
            "<limit lower=\"-10\" upper=\"10\" effort=\"0\" velocity=\"10\"/>");
    w.frames["torso"] = {Wt, Pt};
    w.joint("base_pitch", "continuous", "slider_z", "torso", Wt, Pt, y);
  }
  w.link("torso", Wt, Pt, r.torso.mass, G * Vec3(0, 0, r.torso.com), r.torso.inertia, [&] {
    if (s.torso_visual) w.cylinder("torso", Vec3::Zero(), G * Vec3(0, 0, r.torso.length), 0.05);
  });
  const double d = 0;  // the hips sit on the axis through the standard origin
  const double kappa = s.knee_zero_bend;
  const Vec3 tibia_dir_std(std::cos(-kPi / 2 + kappa), 0, std::sin(-kPi / 2 + kappa));
  auto dynamics = [&](double coulomb, double viscous) {
    return s.dynamics ? "<dynamics damping=\"" + g(viscous) + "\" friction=\"" + g(coulomb) + "\"/>" : std::string();
  };
  for (int leg = 0; leg < 2; ++leg) {
    const std::string p = leg == 0 ? "a" : "b";
    const double side = leg == 0 ? s.hip_side : -s.hip_side;
    const Vec3 H = G * Vec3(d, side, 0), K = G * Vec3(d, side, -r.femur.length);
    const Vec3 F = K + r.tibia.length * (G * tibia_dir_std);
    const Mat3 Wf = G * rot_y(s.beta_femur);
    const Mat3 Ws = G * rot_y(-kappa) * rot_y(s.beta_tibia);
    const int sh = s.axis_sign[2 * leg], sk = s.axis_sign[2 * leg + 1];
    // joint position q = (joint angle − offset)/sign; sign −1 for an axis along +y (counterclockwise
    // is about −y when x is forward and z up)
    auto limit = [&](double angle_lo, double angle_hi, double offset, int axis) {
      const double sign = -axis;
      double lo = (angle_lo - offset) / sign, hi = (angle_hi - offset) / sign;
      if (lo > hi) std::swap(lo, hi);
      return "<limit lower=\"" + g(lo) + "\" upper=\"" + g(hi) + "\" effort=\"" + g(s.limits.torque_template[0][1]) +
             "\" velocity=\"" + g(s.limits.max_joint_rate) + "\"/>";
    };
    const JointStops& js = s.limits.joint_stops;
    const double femur_mass = leg == 1 && s.b_femur_mass > 0 ? s.b_femur_mass : r.femur.mass;
    const Vec3 femur_com = G * Vec3(d + s.femur_com_forward, side, -r.femur.com);
    w.frames[p + "_femur"] = {Wf, H};
    w.joint(p + "_hip", "revolute", "torso", p + "_femur", Wf, H, sh * y,
            limit(-js.hip_max - kPi, -js.hip_min - kPi, 0, sh) + dynamics(r.coulomb.hip, r.viscous.hip));
    if (s.lump_femur) {
      // the femur as two welded parts with the same total mass, CoM and planar inertia
      const double m1 = 4.0, m2 = femur_mass - m1, c1 = 0.05, c2 = (femur_mass * r.femur.com - m1 * c1) / m2;
      const double I1 = 0.2, I2 = r.femur.inertia - I1 - m1 * std::pow(c1 - r.femur.com, 2) -
                                  m2 * std::pow(c2 - r.femur.com, 2);
      w.link(p + "_femur", Wf, H, m1, G * Vec3(d, side, -c1), I1);
      const Mat3 Wx = G * rot_y(0.3);
      const Vec3 Px = G * Vec3(d, side + 0.02, -0.2);
      w.frames[p + "_femur_shell"] = {Wx, Px};
      w.joint(p + "_femur_weld", "fixed", p + "_femur", p + "_femur_shell", Wx, Px, Vec3::Zero());
      // 0.03 m sideways (along the axis): the planar inertia does not see it
      w.link(p + "_femur_shell", Wx, Px, m2, G * Vec3(d, side + 0.03, -c2), I2);
    } else {
      w.link(p + "_femur", Wf, H, femur_mass, femur_com, r.femur.inertia);
    }
    if (leg == 1 && s.b_knee_missing) continue;
    w.frames[p + "_tibia"] = {Ws, K};
    std::string knee_axis;
    w.joint(p + "_knee", "revolute", p + "_femur", p + "_tibia", Ws, K, sk * y,
            limit(-js.knee_max - kPi, -js.knee_min - kPi, kappa, sk) + dynamics(r.coulomb.knee, r.viscous.knee));
    if (leg == 1 && !s.b_knee_axis.empty()) {
      std::string text = w.out.str();
      const size_t at = text.rfind("<axis xyz=\"");
      const size_t end = text.find("\"/>", at);
      text.replace(at, end + 3 - at, "<axis xyz=\"" + s.b_knee_axis + "\"/>");
      w.out.str("");
      w.out << text;
    }
    w.link(p + "_tibia", Ws, K, r.tibia.mass, K + r.tibia.com * (G * tibia_dir_std), r.tibia.inertia, [&] {
      if (s.tibia_visual) w.cylinder(p + "_tibia", K, F, 0.02);
    });
    if (s.foot) {
      w.frames[p + "_foot"] = {Ws, F};
      w.joint(p + "_ankle", "fixed", p + "_tibia", p + "_foot", Ws, F, Vec3::Zero());
      w.link(p + "_foot", Ws, F, 0, Vec3::Zero(), 0);
    }
  }
  if (s.transmissions) {
    const double n = 50, Im = r.rotor_inertia / (n * n);
    for (const char* j : {"a_hip", "a_knee", "b_hip", "b_knee"})
      w.out << "  <transmission name=\"" << j << "_tr\"><type>transmission_interface/SimpleTransmission</type>"
            << "<joint name=\"" << j << "\"><hardwareInterface>EffortJointInterface</hardwareInterface></joint>"
            << "<actuator name=\"" << j << "_motor\"><mechanicalReduction>" << g(n) << "</mechanicalReduction>"
            << "<motorInertia>" << g(Im) << "</motorInertia></actuator></transmission>\n";
  }
  w.out << s.extra << "</robot>\n";
  return w.out.str();
}

void expect_robot_near(const Robot& got, const Robot& want, double tol, const std::string& where) {
  const json a = robot_to_json(got), b = robot_to_json(want);
  for (const char* link : {"torso", "femur", "tibia"})
    for (const char* f : {"length", "mass", "com", "inertia"})
      EXPECT_NEAR(a["links"][link][f].get<double>(), b["links"][link][f].get<double>(), tol)
          << where << ": " << link << "." << f;
  EXPECT_NEAR(got.rotor_inertia, want.rotor_inertia, tol) << where;
  EXPECT_NEAR(got.coulomb.hip, want.coulomb.hip, tol) << where;
  EXPECT_NEAR(got.coulomb.knee, want.coulomb.knee, tol) << where;
  EXPECT_NEAR(got.viscous.hip, want.viscous.hip, tol) << where;
  EXPECT_NEAR(got.viscous.knee, want.viscous.knee, tol) << where;
  EXPECT_NEAR(got.gravity, want.gravity, tol) << where;
}

void expect_stops_near(const Limits& got, const Limits& want, double tol, const std::string& where) {
  EXPECT_NEAR(got.joint_stops.hip_min, want.joint_stops.hip_min, tol) << where;
  EXPECT_NEAR(got.joint_stops.hip_max, want.joint_stops.hip_max, tol) << where;
  EXPECT_NEAR(got.joint_stops.knee_min, want.joint_stops.knee_min, tol) << where;
  EXPECT_NEAR(got.joint_stops.knee_max, want.joint_stops.knee_max, tol) << where;
  ASSERT_EQ(got.torque_template.size(), 2u) << where;
  EXPECT_NEAR(got.torque_template[0][1], want.torque_template[0][1], tol) << where;
  EXPECT_NEAR(got.torque_template[1][0], want.max_joint_rate, tol) << where;
  EXPECT_NEAR(got.max_joint_rate, want.max_joint_rate, tol) << where;
}

std::string report_text(const UrdfImport& u) { return u.report.dump(); }

// ---------------------------------------------------------------------------------------------
// shapes that import to RABBIT

struct NamedShape {
  const char* name;
  std::function<void(Shape&)> make;
  double torso_length;  // expected (the torso's geometry, or the default)
};

class Shapes : public ::testing::TestWithParam<NamedShape> {};

TEST_P(Shapes, ImportToRabbit) {
  Shape s;
  GetParam().make(s);
  const std::string xml = write_urdf(s);
  UrdfImportOptions options;
  if (!s.foot && !s.tibia_visual) options.tibia_length = 0.4;
  UrdfImport u;
  try {
    u = import_urdf(xml, options);
  } catch (const std::exception& e) {
    FAIL() << e.what() << "\n" << xml;
  }
  Robot want = rabbit();
  want.torso.length = GetParam().torso_length;
  if (!s.dynamics) want.coulomb = want.viscous = {0, 0};
  if (!s.transmissions) want.rotor_inertia = 0;
  expect_robot_near(u.robot, want, 1e-12, GetParam().name);
  expect_stops_near(u.limits, default_limits(), 1e-12, GetParam().name);
  EXPECT_EQ(u.robot.name, "rabbit");
  ASSERT_TRUE(u.limits_document.is_object());
  EXPECT_EQ(u.limits_document["schema"], kLimitsSchema);
  // the report says what it assumed
  EXPECT_THAT(report_text(u), HasSubstr("gravity 9.81"));
  if (!s.transmissions) {
    EXPECT_THAT(report_text(u), HasSubstr("no <transmission>: rotor inertia 0"));
  }
  if (!s.dynamics) {
    EXPECT_THAT(report_text(u), HasSubstr("no <dynamics>"));
  }
}

const Mat3 kAxisX = Eigen::AngleAxisd(kPi / 2, Vec3::UnitZ()).toRotationMatrix();   // −y → x
const Mat3 kAxisZ = Eigen::AngleAxisd(-kPi / 2, Vec3::UnitX()).toRotationMatrix();  // −y → z, z → y

INSTANTIATE_TEST_SUITE_P(
    Urdf, Shapes,
    ::testing::Values(
        NamedShape{"frames_down_axis_y", [](Shape&) {}, 0.625},
        NamedShape{"frames_up_the_chain", [](Shape& s) { s.beta_femur = s.beta_tibia = kPi; }, 0.625},
        NamedShape{"frames_along_x", [](Shape& s) { s.beta_femur = s.beta_tibia = s.beta_torso = kPi / 2; }, 0.625},
        NamedShape{"axis_x", [](Shape& s) { s.G = kAxisX; }, 0.625},
        NamedShape{"axis_z_frames_along_x",
                   [](Shape& s) {
                     s.G = kAxisZ;
                     s.beta_femur = -kPi / 2;
                   },
                   0.625},
        // a walker pitched by 0.3 rad in its root frame: the axis is (0, cos 0.3, sin 0.3)
        NamedShape{"oblique_axis",
                   [](Shape& s) { s.G = Eigen::AngleAxisd(0.3, Vec3::UnitX()).toRotationMatrix(); }, 0.625},
        NamedShape{"axes_of_both_signs", [](Shape& s) { s.axis_sign = {1, -1, -1, 1}; }, 0.625},
        NamedShape{"hips_offset_from_the_torso_frame",
                   [](Shape& s) {
                     s.torso_origin = Vec3(0, 0, 0.24);
                     s.beta_torso = 0.4;
                   },
                   0.625},
        NamedShape{"welded_children_lumped", [](Shape& s) { s.lump_femur = true; }, 0.625},
        NamedShape{"planar_floating_base", [](Shape& s) { s.floating_base = true; }, 0.625},
        NamedShape{"bent_knees_at_zero", [](Shape& s) { s.knee_zero_bend = -0.3; }, 0.625},
        NamedShape{"no_foot_tibia_length_option", [](Shape& s) { s.foot = false; }, 0.625},
        NamedShape{"no_foot_shin_geometry",
                   [](Shape& s) {
                     s.foot = false;
                     s.tibia_visual = true;
                     s.beta_tibia = 0.7;
                   },
                   0.625},
        NamedShape{"no_torso_geometry_no_transmission_no_dynamics",
                   [](Shape& s) {
                     s.torso_visual = false;
                     s.transmissions = false;
                     s.dynamics = false;
                   },
                   2 * 0.24}),
    [](const auto& info) { return std::string(info.param.name); });

TEST(UrdfImport, OptionsAndReport) {
  Shape s;
  s.torso_visual = false;
  UrdfImportOptions o;
  o.torso_length = 0.7;
  o.tibia_length = 0.5;  // ignored: the shins end in foot frames
  const UrdfImport u = import_urdf(write_urdf(s), o);
  EXPECT_NEAR(u.robot.torso.length, 0.7, 1e-15);
  EXPECT_NEAR(u.robot.tibia.length, 0.4, 1e-12);
  EXPECT_THAT(u.report["assumed"].dump(), HasSubstr("--torso-length"));
  EXPECT_THAT(u.report["ignored"].dump(), HasSubstr("--tibia-length"));
  EXPECT_THAT(u.report["read"].dump(), HasSubstr("foot frame 'a_foot'"));
  // the JSON the CLI and the server give
  const json doc = urdf_import_to_json(u);
  EXPECT_EQ(doc["robot"]["schema"], kRobotSchema);
  EXPECT_EQ(doc["limits"]["schema"], kLimitsSchema);
  EXPECT_TRUE(doc["report"]["read"].is_array());
  // the robot document is accepted as any job's robot
  EXPECT_NO_THROW(robot_from_json(doc["robot"], rabbit()));
  EXPECT_NO_THROW(limits_from_json(doc["limits"], default_limits()));
}

TEST(UrdfImport, FloatingBaseReportedAsSkipped) {
  Shape s;
  s.floating_base = true;
  const UrdfImport u = import_urdf(write_urdf(s));
  const std::string ignored = u.report["ignored"].dump();
  for (const char* j : {"base_x", "base_z", "base_pitch"}) EXPECT_THAT(ignored, HasSubstr(j));
  EXPECT_THAT(ignored, HasSubstr("slider_z"));  // its 1 g is not the torso's
}

TEST(UrdfImport, LimitsOnlyWhereGiven) {
  Shape s;
  s.extra = "";
  std::string xml = write_urdf(s);
  // continuous joints carry no stops, and no effort or velocity here
  for (const char* j : {"a_hip", "a_knee", "b_hip", "b_knee"}) {
    const size_t at = xml.find("name=\"" + std::string(j) + "\" type=\"revolute\"");
    ASSERT_NE(at, std::string::npos);
    xml.replace(xml.find("revolute", at), 8, "continuous");
    const size_t l = xml.find("<limit", at);
    xml.erase(l, xml.find("/>", l) + 2 - l);
  }
  const UrdfImport u = import_urdf(xml);
  EXPECT_TRUE(u.limits_document.is_null());
  expect_stops_near(u.limits, default_limits(), 0, "defaults");
}

// ---------------------------------------------------------------------------------------------
// refusals, each naming the link or joint

void expect_refused(const std::string& xml, const std::string& element, std::initializer_list<const char*> words) {
  try {
    import_urdf(xml);
    ADD_FAILURE() << "accepted:\n" << xml;
  } catch (const UrdfError& e) {
    EXPECT_EQ(e.element(), element) << e.what();
    EXPECT_EQ(e.path(), "urdf");
    if (!element.empty()) {
      EXPECT_THAT(e.what(), HasSubstr("'" + element + "'"));
    }
    for (const char* w : words) EXPECT_THAT(e.what(), HasSubstr(w));
  }
}

TEST(UrdfRefusal, LegsThatDifferNameBothValues) {
  Shape s;
  s.b_femur_mass = 7.1;
  expect_refused(write_urdf(s), "b_femur", {"legs differ", "'a_femur'", "6.8", "7.1"});
}

TEST(UrdfRefusal, SixthActuatedJoint) {
  Shape s;
  s.extra = "  <link name=\"arm\"><inertial><mass value=\"1\"/><inertia ixx=\"0.1\" ixy=\"0\" ixz=\"0\" "
            "iyy=\"0.1\" iyz=\"0\" izz=\"0.1\"/></inertial></link>\n"
            "  <joint name=\"shoulder\" type=\"continuous\"><parent link=\"torso\"/><child link=\"arm\"/>"
            "<axis xyz=\"0 1 0\"/></joint>\n";
  expect_refused(write_urdf(s), "shoulder", {"sixth actuated joint"});
  // and a third joint down one leg
  Shape t;
  t.extra = "  <link name=\"toe\"><inertial><mass value=\"0.1\"/><inertia ixx=\"0.01\" ixy=\"0\" ixz=\"0\" "
            "iyy=\"0.01\" iyz=\"0\" izz=\"0.01\"/></inertial></link>\n"
            "  <joint name=\"a_ankle_pitch\" type=\"continuous\"><parent link=\"a_tibia\"/><child link=\"toe\"/>"
            "<axis xyz=\"0 1 0\"/></joint>\n";
  expect_refused(write_urdf(t), "a_ankle_pitch", {"sixth actuated joint", "below the knee"});
}

TEST(UrdfRefusal, JointsAboutDifferentAxes) {
  Shape s;
  s.b_knee_axis = "1 0 0";
  expect_refused(write_urdf(s), "b_knee", {"must share one axis", "'a_hip'"});
}

TEST(UrdfRefusal, ClosedLoop) {
  Shape s;
  s.extra = "  <joint name=\"tie\" type=\"fixed\"><parent link=\"a_foot\"/><child link=\"b_tibia\"/></joint>\n";
  expect_refused(write_urdf(s), "b_tibia", {"closed loop", "'b_knee'", "'tie'"});
}

TEST(UrdfRefusal, LegOfOneLink) {
  Shape s;
  s.b_knee_missing = true;
  expect_refused(write_urdf(s), "b_femur", {"leg of one link", "'b_hip'"});
}

TEST(UrdfRefusal, NoTorso) {
  // one leg hanging from a base: no link carries two legs
  const std::string xml =
      "<robot name=\"x\"><link name=\"base\"/><link name=\"thigh\"><inertial><mass value=\"1\"/>"
      "<inertia ixx=\"1\" ixy=\"0\" ixz=\"0\" iyy=\"1\" iyz=\"0\" izz=\"1\"/></inertial></link>"
      "<joint name=\"hip\" type=\"continuous\"><parent link=\"base\"/><child link=\"thigh\"/><axis xyz=\"0 1 0\"/>"
      "</joint></robot>";
  expect_refused(xml, "base", {"no torso"});
  // two legs on a massless link
  Shape s;
  std::string two = write_urdf(s);
  const size_t at = two.find("<link name=\"torso\">");
  const size_t in = two.find("<inertial>", at), out = two.find("</inertial>", at) + 11;
  two.erase(in, out - in);
  expect_refused(two, "torso", {"no torso", "no mass"});
}

TEST(UrdfRefusal, CentreOfMassOffTheLink) {
  Shape s;
  s.femur_com_forward = 0.01;
  expect_refused(write_urdf(s), "a_femur", {"off the line", "0.01"});
}

TEST(UrdfRefusal, NotAUrdf) {
  expect_refused("<robot", "", {"not XML"});
  expect_refused("<html/>", "", {"not a URDF"});
  expect_refused("<robot name=\"x\"><joint name=\"j\" type=\"revolute\"><parent link=\"a\"/><child link=\"b\"/>"
                 "</joint></robot>",
                 "", {"not a valid URDF"});
  expect_refused(std::string(kMaxUrdfBytes + 1, ' '), "", {"bytes"});
}

// Bad input is a UrdfError, never a crash: the exported RABBIT cut short at 300 places, and a
// walker with a chain of 9000 welded links under its torso.
TEST(UrdfRefusal, TruncatedFilesAndLongChains) {
  const std::string xml = export_urdf(rabbit(), default_limits());
  int refused = 0;
  for (int i = 1; i <= 300; ++i) {
    const std::string cut = xml.substr(0, xml.size() * i / 301);
    try {
      import_urdf(cut);
    } catch (const UrdfError&) {
      ++refused;
    }
  }
  EXPECT_EQ(refused, 300);
  std::string chain;
  std::string parent = "torso";
  for (int i = 0; i < 9000; ++i) {
    const std::string name = "c" + std::to_string(i);
    chain += "<link name=\"" + name + "\"/><joint name=\"w" + std::to_string(i) + "\" type=\"fixed\"><parent link=\"" +
             parent + "\"/><child link=\"" + name + "\"/></joint>";
    parent = name;
  }
  std::string long_chain = xml;
  long_chain.insert(long_chain.rfind("</robot>"), chain);
  ASSERT_LT(long_chain.size(), kMaxUrdfBytes);
  const UrdfImport u = import_urdf(long_chain);
  EXPECT_EQ(u.robot.torso.mass, rabbit().torso.mass);
}

TEST(UrdfRefusal, PrismaticKnee) {
  Shape s;
  std::string xml = write_urdf(s);
  const size_t at = xml.find("name=\"a_knee\" type=\"revolute\"");
  xml.replace(xml.find("revolute", at), 8, "prismatic");
  expect_refused(xml, "a_knee", {"prismatic", "revolute or continuous"});
}

// ---------------------------------------------------------------------------------------------
// export

Robot random_robot(std::mt19937& rng) {
  std::uniform_real_distribution<double> u(0, 1);
  auto in = [&](double lo, double hi) { return lo + (hi - lo) * u(rng); };
  Robot r;
  r.name = "random";
  r.gravity = 9.81;
  for (LinkParameters* l : {&r.torso, &r.femur, &r.tibia}) {
    l->length = in(0.2, 0.8);
    l->mass = in(0.5, 15);
    l->com = in(0, 1) * l->length;
    l->inertia = in(0.01, 2);
  }
  r.rotor_inertia = in(0, 1);
  r.coulomb = {in(0, 5), in(0, 5)};
  r.viscous = {in(0, 5), in(0, 5)};
  return r;
}

Limits random_limits(std::mt19937& rng) {
  std::uniform_real_distribution<double> u(0, 1);
  Limits l = default_limits();
  const double effort = 50 + 200 * u(rng), rate = 5 + 20 * u(rng);
  l.torque_template = {{0, effort}, {rate, effort}};
  l.max_joint_rate = rate;
  l.joint_stops = {-kPi - 1.5 * u(rng), -kPi + 1.5 * u(rng), -kPi - 1.2 * u(rng), -kPi + 1.2 * u(rng)};
  return l;
}

void expect_round_trip(const Robot& robot, const Limits& limits, const std::string& where) {
  const std::string xml = export_urdf(robot, limits);
  const UrdfImport u = import_urdf(xml);
  EXPECT_EQ(u.robot.name, robot.name);
  // lengths, masses, CoMs and inertias come back bit for bit (printed with 17 digits, measured
  // along an axis of the frame); the stops through δ = −angle − π within rounding
  expect_robot_near(u.robot, robot, 0, where);
  expect_stops_near(u.limits, limits, 1e-12, where);
}

TEST(UrdfExport, RoundTripRabbit) { expect_round_trip(rabbit(), default_limits(), "rabbit"); }

TEST(UrdfExport, RoundTripRandomRobots) {
  std::mt19937 rng(20261216);
  for (int i = 0; i < 2; ++i) {
    const Robot r = random_robot(rng);
    const Limits l = random_limits(rng);
    expect_round_trip(r, l, "random " + std::to_string(i));
  }
}

TEST(UrdfExport, HasTheFieldsElements) {
  const std::string xml = export_urdf(rabbit(), default_limits());
  for (const char* s : {"<joint name=\"a_hip\" type=\"revolute\">", "<joint name=\"b_knee\" type=\"revolute\">",
                        "<axis xyz=\"0 -1 0\"", "<dynamics damping=\"2\" friction=\"3\"",
                        "effort=\"140\" velocity=\"12\"", "<mechanicalReduction>", "<motorInertia>0.82999999999999996</motorInertia>",
                        "<link name=\"a_foot\"", "type=\"fixed\"", "<mass value=\"6.7999999999999998\""})
    EXPECT_THAT(xml, HasSubstr(s));
  // the joint stops as joint angles: knee [−53°, 50°], hip [−70°, 80°]
  auto attr = [&](const std::string& joint, const std::string& name) {
    const size_t at = xml.find("<joint name=\"" + joint + "\"");
    const size_t l = xml.find("<limit", at);
    const size_t v = xml.find(name + "=\"", l) + name.size() + 2;
    return std::stod(xml.substr(v, xml.find('"', v) - v));
  };
  constexpr double deg = kPi / 180;
  EXPECT_NEAR(attr("a_knee", "lower"), -53 * deg, 1e-12);
  EXPECT_NEAR(attr("a_knee", "upper"), 50 * deg, 1e-12);
  EXPECT_NEAR(attr("b_hip", "lower"), -70 * deg, 1e-12);
  EXPECT_NEAR(attr("b_hip", "upper"), 80 * deg, 1e-12);
}

// RABBIT written as a URDF and read back walks like the built-in document at 0.3 m/s.
TEST(UrdfExport, ImportedRabbitGivesTheSameOptimum) {
  const UrdfImport u = import_urdf(export_urdf(rabbit(), default_limits()));
  OptimizeRequest built_in;
  built_in.speed = 0.3;
  built_in.robot = rabbit();
  built_in.limits = default_limits();
  OptimizeRequest imported = built_in;
  imported.robot = u.robot;
  imported.limits = u.limits;
  const OptimizeResult a = optimize(built_in), b = optimize(imported);
  ASSERT_TRUE(a.feasible);
  ASSERT_TRUE(b.feasible);
  EXPECT_NEAR(b.criterion, a.criterion, 1e-6 * a.criterion);
  for (int i = 0; i < kParameterCount; ++i) EXPECT_NEAR(b.parameters[i], a.parameters[i], 1e-6) << kParameterNames[i];
}

}  // namespace
}  // namespace gaitsynth::io
