// `gaitsynth study` as a user runs it: a spec in, the cells CSV out (exit 0 when every cell is
// feasible), each cell's result kept and replayed to the same criterion, bad specs named (exit 2).
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "tests/support/cli_runner.hpp"

namespace gaitsynth::test {
namespace {

TEST(StudyCli, RunsTheCellsOnThreadsAndReplaysOne) {
  CliSandbox box("study_cli");
  box.write("spec.json", R"({"base": {"solver": {"time_limit_s": 60}},
    "axes": [{"field": "robot.links.tibia.mass", "values": [3, 3.4]}], "speeds": [0.28, 0.32]})");
  const CommandRun r = box.run(GAITSYNTH_BINARY, "study --spec " + box.path("spec.json") + " --out " + box.path("cells.csv") +
                                                     " --threads 2 --results " + box.path("cells"));
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.err.find("4 cells, 4 feasible"), std::string::npos) << r.err;
  std::istringstream csv(box.read_text("cells.csv"));
  std::string line;
  std::vector<std::string> rows;
  while (std::getline(csv, line)) rows.push_back(line);
  ASSERT_EQ(rows.size(), 6u);
  EXPECT_EQ(rows[1].substr(0, 35), "index,robot.links.tibia.mass,speed,");
  EXPECT_EQ(rows[2].rfind("0,3,0.28,succeeded,true,", 0), 0u) << rows[2];
  EXPECT_EQ(rows[5].rfind("3,3.4,0.32,succeeded,true,", 0), 0u) << rows[5];

  // every cell's result, with the cell and its warm start; a replay gives its criterion again
  int warm = 0;
  for (int i = 0; i < 4; ++i) {
    const nlohmann::json doc = nlohmann::json::parse(box.read_text("cells/cell-" + std::to_string(i) + ".json"));
    EXPECT_EQ(doc["study"]["index"], i);
    EXPECT_EQ(doc["robot"]["links"]["tibia"]["mass"], i < 2 ? 3 : 3.4);
    warm += doc["study"]["warm_start"].is_object() ? 1 : 0;
    const CommandRun replay = box.run(GAITSYNTH_BINARY, "study --replay " + box.path("cells/cell-" + std::to_string(i) + ".json"));
    ASSERT_EQ(replay.code, 0) << replay.err;
    const std::string text = replay.out.substr(replay.out.find("criterion ") + 10);
    EXPECT_NEAR(std::stod(text), doc["criterion"].get<double>(), 1e-9 * doc["criterion"].get<double>()) << replay.out;
  }
  // two threads, four cells: 0 and 1 start cold; of 2 and 3, started when 0 or 1 has finished, at
  // least the one whose neighbour has finished starts from it
  EXPECT_GE(warm, 1);
}

TEST(StudyCli, BadSpecsAndArgumentsExitTwoNamingTheField) {
  CliSandbox box("study_cli_bad");
  box.write("bad.json", R"({"axes": [{"field": "robot.links.torso.nope", "values": [1]}], "speeds": [0.3, "x"]})");
  CommandRun r = box.run(GAITSYNTH_BINARY, "study --spec " + box.path("bad.json"));
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("axes[0].field: unknown field robot.links.torso.nope"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("speeds[1]: must be a number"), std::string::npos) << r.err;
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;  // one line
  r = box.run(GAITSYNTH_BINARY, "study");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("--spec or --replay"), std::string::npos) << r.err;
  r = box.run(GAITSYNTH_BINARY, "study --spec " + box.path("none.json"));
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("--spec: cannot open"), std::string::npos) << r.err;
  box.write("notresult.json", R"({"schema": "gaitsynth.robot/1"})");
  r = box.run(GAITSYNTH_BINARY, "study --replay " + box.path("notresult.json"));
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("--replay"), std::string::npos) << r.err;
}

}  // namespace
}  // namespace gaitsynth::test
