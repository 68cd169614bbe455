// `gaitsynth render` as a user runs it: files written and decodable, bad arguments refused with
// one line naming the argument and exit code 2 (docs/api.md §3).
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <sstream>

#include "tests/render/render_test_support.hpp"
#include "tests/render/synthetic_trajectory.hpp"
#include "tests/support/cli_runner.hpp"

namespace gaitsynth::render {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;

using test::CommandRun;

class Cli : public ::testing::Test {
 protected:
  void SetUp() override {
    if (!fs::exists(GAITSYNTH_BINARY)) GTEST_SKIP() << "no gaitsynth binary at " << GAITSYNTH_BINARY;
    write("traj.json", testing::synthetic_trajectory().dump());
    write("with.json", testing::synthetic_sweep(true).dump());
    write("without.json", testing::synthetic_sweep(false).dump());
    auto bad = testing::synthetic_trajectory();
    bad["samples"][3].erase("com");
    write("bad.json", bad.dump());
  }
  void write(const std::string& name, const std::string& text) const { sandbox_.write(name, text); }
  std::string path(const std::string& name) const { return sandbox_.path(name); }
  std::vector<std::uint8_t> read(const std::string& name) const { return sandbox_.read_bytes(name); }
  CommandRun run(const std::string& args) const { return sandbox_.run(GAITSYNTH_BINARY, "render " + args); }

  test::CliSandbox sandbox_{"render_cli"};
};

TEST_F(Cli, WritesAFramePng) {
  const CommandRun r =
      run("--trajectory " + path("traj.json") + " --frame 12 --png " + path("f.png") + " --width 320 --height 240");
  ASSERT_EQ(r.code, 0) << r.err;
  const Image image = testing::decode_png(read("f.png"));
  EXPECT_EQ(image.width, 320);
  EXPECT_EQ(image.height, 240);
}

TEST_F(Cli, WritesAGifAndPlots) {
  CommandRun r = run("--trajectory " + path("traj.json") + " --gif " + path("a.gif") + " --width 240 --height 180");
  ASSERT_EQ(r.code, 0) << r.err;
  const auto gif = read("a.gif");
  ASSERT_GT(gif.size(), 6u);
  EXPECT_EQ(std::string(gif.begin(), gif.begin() + 6), "GIF89a");
  r = run("--trajectory " + path("traj.json") + " --plot joints --png " + path("j.png"));
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(testing::decode_png(read("j.png")).width, 640);
  r = run("--plot criterion-speed --sweep " + path("with.json") + " " + path("without.json") + " --png " +
          path("c.png"));
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(testing::decode_png(read("c.png")).height, 480);
}

TEST_F(Cli, BadArgumentsGiveOneLineNamingTheArgumentAndExitCode2) {
  const std::string traj = " --trajectory " + path("traj.json");
  const std::string png = " --png " + path("x.png");
  const std::pair<std::string, std::string> cases[] = {
      {traj, "--gif/--frame/--plot"},
      {traj + " --frame 1 --gif " + path("a.gif") + png, "--gif/--frame/--plot"},
      {traj + " --frame 1", "--png"},
      {traj + " --frame 1" + png + " --width 10", "--width"},
      {traj + " --frame 1" + png + " --height 9000", "--height"},
      {traj + " --frame 1" + png + " --width 4096 --height 4096", "--width"},
      {traj + " --frame 100000" + png, "--frame"},
      {traj + " --plot energy" + png, "--plot"},
      {" --trajectory " + path("bad.json") + " --frame 1" + png, "samples[3].com"},
      {" --trajectory " + path("missing.json") + " --frame 1" + png, "--trajectory"},
      {traj + " --plot criterion-speed" + png, "--sweep"},
      {traj + " --plot criterion-speed --sweep " + path("with.json") + png, "--trajectory"},
      {" --plot alpha --sweep " + path("with.json") + png, "--sweep"},
      {" --plot criterion-speed --sweep " + path("with.json") + " " + path("with.json") + png, "--sweep"},
  };
  for (const auto& [args, named] : cases) {
    SCOPED_TRACE(args);
    const CommandRun r = run(args);
    EXPECT_EQ(r.code, 2);
    EXPECT_THAT(r.err, HasSubstr(named));
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
  }
}

}  // namespace
}  // namespace gaitsynth::render
