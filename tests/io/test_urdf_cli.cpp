// `gaitsynth robot --urdf` and `gaitsynth robot --from-urdf` as a user runs them (docs/urdf.md):
// the written URDF reads back to the document, options reach the import, and a refused URDF is one
// line naming the link with exit code 2.
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "engine/io/urdf.hpp"

namespace gaitsynth::io {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;

struct CommandRun {
  int code = -1;
  std::string out, err;
};

class UrdfCli : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("gaitsynth_urdf_cli_" + std::to_string(::getpid()));
    fs::create_directories(dir_);
  }
  void TearDown() override {
    std::error_code ec;
    fs::remove_all(dir_, ec);
  }
  std::string path(const std::string& name) const { return (dir_ / name).string(); }
  void write(const std::string& name, const std::string& text) const { std::ofstream(dir_ / name) << text; }
  CommandRun run(const std::string& args) const {
    const std::string command = std::string(GAITSYNTH_BINARY) + " " + args + " 2>" + path("err.txt");
    CommandRun r;
    FILE* pipe = ::popen(command.c_str(), "r");
    if (!pipe) return r;
    char buf[4096];
    size_t n;
    while ((n = std::fread(buf, 1, sizeof buf, pipe)) > 0) r.out.append(buf, n);
    const int status = ::pclose(pipe);
    r.code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
    std::ifstream in(path("err.txt"));
    std::stringstream s;
    s << in.rdbuf();
    r.err = s.str();
    return r;
  }
  fs::path dir_;
};

TEST_F(UrdfCli, WritesRabbitAndReadsItBack) {
  const CommandRun w = run("robot --urdf --out " + path("rabbit.urdf"));
  ASSERT_EQ(w.code, 0) << w.err;
  std::ifstream in(path("rabbit.urdf"));
  std::stringstream text;
  text << in.rdbuf();
  EXPECT_EQ(text.str(), export_urdf(rabbit(), default_limits()));
  const CommandRun r = run("robot --from-urdf " + path("rabbit.urdf"));
  ASSERT_EQ(r.code, 0) << r.err;
  const json doc = json::parse(r.out);
  EXPECT_EQ(doc["robot"], robot_to_json(rabbit()));
  EXPECT_EQ(doc["limits"]["torque_template"], json::parse("[[0, 140], [12, 140]]"));
  EXPECT_TRUE(doc["report"]["read"].is_array());
}

TEST_F(UrdfCli, WritesAGivenRobotAndLimits) {
  Robot r = rabbit();
  r.name = "heavy";
  r.torso.mass = 20;
  Limits l = default_limits();
  l.max_joint_rate = 8;
  l.torque_template = {{0, 90}, {8, 90}};
  write("robot.json", robot_to_json(r).dump());
  write("limits.json", limits_to_json(l).dump());
  const CommandRun w = run("robot --urdf --robot " + path("robot.json") + " --limits " + path("limits.json"));
  ASSERT_EQ(w.code, 0) << w.err;
  const UrdfImport u = import_urdf(w.out);
  EXPECT_EQ(u.robot.name, "heavy");
  EXPECT_EQ(u.robot.torso.mass, 20);
  EXPECT_EQ(u.limits.max_joint_rate, 8);
  EXPECT_EQ(u.limits.torque_template[0][1], 90);
}

TEST_F(UrdfCli, LengthOptionsReachTheImport) {
  // no foot frames and no torso geometry: the lengths come from the options
  std::string xml = export_urdf(rabbit(), default_limits());
  for (const char* leg : {"a", "b"}) {
    const std::string j = std::string("<joint name=\"") + leg + "_foot_joint\"";
    const size_t at = xml.find(j);
    xml.erase(at, xml.find("</joint>", at) + 8 - at);
    const std::string l = std::string("<link name=\"") + leg + "_foot\" />";
    ASSERT_NE(xml.find(l), std::string::npos);
    xml.erase(xml.find(l), l.size());
  }
  const size_t v = xml.find("<visual>");
  xml.erase(v, xml.find("</visual>", v) + 9 - v);  // the torso's (first) visual
  write("bare.urdf", xml);
  const CommandRun r = run("robot --from-urdf " + path("bare.urdf") + " --tibia-length 0.45 --torso-length 0.7");
  ASSERT_EQ(r.code, 0) << r.err;
  const json doc = json::parse(r.out);
  EXPECT_EQ(doc["robot"]["links"]["tibia"]["length"], 0.45);
  EXPECT_EQ(doc["robot"]["links"]["torso"]["length"], 0.7);
  EXPECT_THAT(doc["report"]["assumed"].dump(), HasSubstr("--tibia-length"));
}

TEST_F(UrdfCli, RefusalIsOneLineNamingTheLink) {
  std::string xml = export_urdf(rabbit(), default_limits());
  const size_t at = xml.find("<link name=\"b_femur\">");
  const size_t m = xml.find("<mass value=\"", at);
  xml.replace(m, xml.find("/>", m) - m, "<mass value=\"7.5\" ");
  write("uneven.urdf", xml);
  const CommandRun r = run("robot --from-urdf " + path("uneven.urdf"));
  EXPECT_EQ(r.code, 2);
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
  EXPECT_THAT(r.err, HasSubstr("--from-urdf"));
  EXPECT_THAT(r.err, HasSubstr("'b_femur'"));
  EXPECT_THAT(r.err, HasSubstr("7.5"));
  EXPECT_TRUE(r.out.empty());
  EXPECT_EQ(run("robot --tibia-length 0.3").code, 2);
  EXPECT_EQ(run("robot --from-urdf " + path("missing.urdf")).code, 2);
}

}  // namespace
}  // namespace gaitsynth::io
