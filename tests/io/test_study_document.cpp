// Study documents (engine/io/study_document.hpp): the spec's checks naming every bad field, the
// grid made by index, field paths into the robot and limits documents, the cell order, the
// neighbours a warm start prefers, the cells CSV, and a warm-started cell reaching the optimum of
// a cold one with fewer evaluations.
#include <gtest/gtest.h>

#include <set>
#include <sstream>

#include "engine/io/documents.hpp"
#include "engine/io/study_document.hpp"

namespace gaitsynth::io {
namespace {

json issue_example() {
  return json::parse(R"({"base": {"coulomb_friction": true},
    "axes": [{"field": "robot.links.torso.mass", "values": [8, 12, 16]},
             {"field": "robot.links.femur.length", "from": 0.35, "to": 0.45, "steps": 3}],
    "speeds": [0.2, 0.3, 0.4]})");
}

std::set<std::string> fields_of(const StudySpecError& e) {
  std::set<std::string> out;
  for (const FieldProblem& p : e.problems()) out.insert(p.field);
  return out;
}

std::vector<FieldProblem> problems_of(const json& doc, const StudyLimits& limits = {}) {
  try {
    study_spec_from_json(doc, limits);
  } catch (const StudySpecError& e) {
    return e.problems();
  }
  return {};
}

TEST(StudyGrid, ValuesAreMadeByIndexAndPrintAsTyped) {
  const std::vector<double> v = value_grid(0.1, 0.8, 15);
  ASSERT_EQ(v.size(), 15u);
  EXPECT_EQ(v[1], 0.15);  // exactly the double of the literal, not 0.15000000000000002
  EXPECT_EQ(number_text(v[1]), "0.15");
  EXPECT_EQ(v[14], 0.8);
  EXPECT_EQ(value_grid(0.35, 0.45, 3), (std::vector<double>{0.35, 0.4, 0.45}));
  EXPECT_EQ(value_grid(2, 2, 1), std::vector<double>{2});
  EXPECT_TRUE(value_grid(0, 1, 0).empty());
  // decreasing ranges keep their order
  EXPECT_EQ(value_grid(16, 8, 3), (std::vector<double>{16, 12, 8}));
}

TEST(StudySpec, TheIssueExampleIs27CellsInIndexOrder) {
  const StudySpec spec = study_spec_from_json(issue_example());
  EXPECT_EQ(spec.cell_count(), 27);
  EXPECT_EQ(spec.shape(), (std::vector<int>{3, 3, 3}));
  EXPECT_EQ(spec.axes[1].values, (std::vector<double>{0.35, 0.4, 0.45}));
  const std::vector<StudyCell> cells = study_cells(spec);
  ASSERT_EQ(cells.size(), 27u);
  // the speed fastest, then the last axis: cell 13 = (1, 1, 1)
  EXPECT_EQ(cells[13].grid, (std::vector<int>{1, 1, 1}));
  EXPECT_EQ(cells[13].values, (std::vector<double>{12, 0.4}));
  EXPECT_EQ(cells[13].speed, 0.3);
  EXPECT_EQ(cells[5].grid, (std::vector<int>{0, 1, 2}));
  EXPECT_EQ(cells[5].speed, 0.4);
  // the axis values reach the robot the optimization sees; the rest stays RABBIT
  const OptimizeRequest r = cell_request(spec, cells[26]);
  EXPECT_EQ(r.robot.torso.mass, 16);
  EXPECT_EQ(r.robot.femur.length, 0.45);
  EXPECT_EQ(r.robot.tibia.length, rabbit().tibia.length);
  EXPECT_EQ(r.speed, 0.4);
  EXPECT_TRUE(r.coulomb_friction);
  for (const StudyCell& c : cells) EXPECT_EQ(study_cell(spec, c.index).values, c.values);
}

TEST(StudySpec, FieldPathsReachEveryNumericFieldOfBothDocuments) {
  json docs = {{"robot", robot_to_json(rabbit())}, {"limits", limits_to_json(default_limits())}};
  apply_field_path(docs, "limits.torque_template[0][1]", 120, "axes[0]");
  apply_field_path(docs, "robot.friction.coulomb.knee", 1.5, "axes[1]");
  apply_field_path(docs, "limits.joint_stops.knee.min", -3.9, "axes[2]");
  const Limits l = limits_from_json(docs["limits"], default_limits());
  EXPECT_EQ(l.torque_template[0][1], 120);
  EXPECT_EQ(l.torque_template[1][1], default_limits().torque_template[1][1]);
  EXPECT_EQ(l.joint_stops.knee_min, -3.9);
  EXPECT_EQ(robot_from_json(docs["robot"], rabbit()).coulomb.knee, 1.5);

  const auto message = [&](const std::string& path) {
    json d = docs;
    try {
      apply_field_path(d, path, 1, "axes[0].field");
    } catch (const DocumentError& e) {
      EXPECT_EQ(e.path(), "axes[0].field");
      return e.text();
    }
    return std::string("accepted");
  };
  EXPECT_NE(message("robot.links.torso.nope").find("unknown field"), std::string::npos);
  EXPECT_NE(message("limits.torque_template[5][0]").find("has 2 entries"), std::string::npos);
  EXPECT_NE(message("robot.name").find("not a numeric field"), std::string::npos);
  EXPECT_NE(message("limits.torque_template").find("torque_template[0][1]"), std::string::npos);
  EXPECT_NE(message("links.torso.mass").find("not a field path"), std::string::npos);
  EXPECT_NE(message("robot.links..mass").find("not a field path"), std::string::npos);
  EXPECT_NE(message("robot.links.torso.mass[0]").find("not an array"), std::string::npos);
}

TEST(StudySpec, EveryBadFieldIsNamed) {
  const json doc = json::parse(R"({"axes": [
      {"field": "robot.links.torso.nope", "values": [1]},
      {"field": "robot.name", "values": [1]},
      {"field": "robot.links.tibia.mass", "from": 1, "to": 2, "steps": 0},
      {"field": "robot.links.femur.mass", "from": 1, "to": 2, "steps": 2.5},
      {"field": "robot.links.torso.length", "values": [0.6, "x", -1]}],
    "speeds": [0.3, 0.2, 9], "base": {"robot": {"links": {"torso": {"mass": -1}}}, "extra": 1}, "other": 2})");
  StudyLimits limits;
  limits.max_axes = 8;
  const std::vector<FieldProblem> p = problems_of(doc, limits);
  std::set<std::string> fields;
  for (const auto& x : p) fields.insert(x.field);
  for (const char* f : {"other", "base.extra", "base.robot.links.torso.mass", "axes[0].field", "axes[1].field", "axes[2].steps",
                        "axes[3].steps", "axes[4].values[1]", "speeds[1]", "speeds[2]"})
    EXPECT_TRUE(fields.count(f)) << f;
  // a value out of its field's range, with the field's own message
  const std::vector<FieldProblem> range =
      problems_of(json::parse(R"({"axes": [{"field": "robot.links.torso.length", "values": [0.6, -1]}], "speeds": [0.3]})"));
  ASSERT_EQ(range.size(), 1u);
  EXPECT_EQ(range[0].field, "axes[0].values[1]");
  EXPECT_NE(range[0].message.find("must be in [0.01, 10]"), std::string::npos) << range[0].message;
}

TEST(StudySpec, TheCellLimitAndTheCombinationsAreChecked) {
  StudyLimits limits;
  limits.max_cells = 26;
  const std::vector<FieldProblem> p = problems_of(issue_example(), limits);
  ASSERT_EQ(p.size(), 1u);
  EXPECT_EQ(p[0].field, "axes");
  EXPECT_NE(p[0].message.find("27 cells; at most 26"), std::string::npos) << p[0].message;
  limits.max_cells = 27;
  EXPECT_TRUE(problems_of(issue_example(), limits).empty());
  // each value alone is a valid femur, but a CoM of 0.3 m does not fit a femur of 0.25 m
  const json clash = json::parse(R"({"axes": [{"field": "robot.links.femur.com", "values": [0.1, 0.3]},
      {"field": "robot.links.femur.length", "values": [0.25, 0.4]}], "speeds": [0.3]})");
  const std::vector<FieldProblem> c = problems_of(clash);
  ASSERT_EQ(c.size(), 1u);
  EXPECT_NE(c[0].message.find("robot.links.femur.com"), std::string::npos) << c[0].message;
  // duplicated axes, missing parts
  EXPECT_EQ(fields_of(StudySpecError(problems_of(json::parse(
                R"({"axes": [{"field": "robot.gravity", "values": [9]}, {"field": "robot.gravity", "values": [10]}]})")))),
            (std::set<std::string>{"axes[1].field", "speeds"}));
  EXPECT_EQ(fields_of(StudySpecError(problems_of(json::parse(R"({"speeds": {"from": 0.2, "to": 0.3}})")))),
            (std::set<std::string>{"axes", "speeds.steps"}));
}

TEST(StudyNeighbours, TheSameVariantFirstThenOneAxisAtATime) {
  // shape 3 × 4 speeds; the cell (1, 2): the speeds 1 and 3, then the axis values 0 and 2
  const std::vector<int> shape = {3, 4};
  const std::vector<int> n = neighbour_cells({1, 2}, shape);
  ASSERT_GE(n.size(), 4u);
  EXPECT_EQ(std::vector<int>(n.begin(), n.begin() + 4), (std::vector<int>{5, 7, 2, 10}));
  // distance 2: speed 0 (index 4), then nothing beyond the axis's ends; distance 3: none
  EXPECT_EQ(std::vector<int>(n.begin() + 4, n.end()), (std::vector<int>{4}));
  for (int i : neighbour_cells({0, 0}, shape)) EXPECT_TRUE(i >= 0 && i < 12);
  EXPECT_TRUE(neighbour_cells({0}, {1}).empty());
}

TEST(StudyCsv, OneRowPerCellWithEmptyFieldsWithoutAResult) {
  StudyCellRow done;
  done.index = 0;
  done.values = {12, 0.4};
  done.speed = 0.15;
  done.status = "succeeded";
  done.has_result = true;
  done.feasible = false;
  done.criterion = 4728.5;
  done.step_length = 0.25;
  done.ss_duration = 0.8;
  done.ds_duration = 0.07;
  done.limiting_constraint = "torque_template.leg2_knee";
  done.elapsed_s = 1.5;
  StudyCellRow queued;
  queued.index = 1;
  queued.values = {12, 0.45};
  queued.speed = 0.2;
  queued.status = "queued";
  const std::string csv = study_cells_csv({"robot.links.torso.mass", "robot.links.femur.length"}, {done, queued});
  EXPECT_EQ(csv.substr(0, csv.find('\n')), kStudyCsvComment);
  std::istringstream in(csv);
  std::string comment, header, row0, row1;
  std::getline(in, comment);
  std::getline(in, header);
  std::getline(in, row0);
  std::getline(in, row1);
  EXPECT_EQ(header,
            "index,robot.links.torso.mass,robot.links.femur.length,speed,status,feasible,criterion,step_length,"
            "single_support_duration,double_support_duration,limiting_constraint,elapsed_s");
  EXPECT_EQ(row0, "0,12,0.4,0.15,succeeded,false,4728.5,0.25,0.8,0.07,torque_template.leg2_knee,1.5");
  EXPECT_EQ(row1, "1,12,0.45,0.2,queued,,,,,,,");
}

TEST(StudyCell, AWarmStartFromANeighbourReachesTheColdOptimumWithFewerEvaluations) {
  const StudySpec spec = study_spec_from_json(json::parse(R"({"axes": [{"field": "robot.links.torso.mass", "values": [12, 12.5]}],
      "speeds": [0.3], "base": {"solver": {"time_limit_s": 60}}})"));
  const OptimizeResult neighbour = optimize_cell(cell_request(spec, study_cell(spec, 0)), std::nullopt);
  ASSERT_TRUE(neighbour.feasible);
  const OptimizeRequest heavier = cell_request(spec, study_cell(spec, 1));
  const OptimizeResult cold = optimize_cell(heavier, std::nullopt);
  const OptimizeResult warm = optimize_cell(heavier, neighbour.parameters);
  ASSERT_TRUE(cold.feasible);
  ASSERT_TRUE(warm.feasible);
  // the same optimum (a heavier torso costs more torque), reached with fewer evaluations
  EXPECT_NEAR(warm.criterion, cold.criterion, 1e-3 * cold.criterion);
  EXPECT_GT(cold.criterion, neighbour.criterion);
  EXPECT_LT(warm.evaluations, cold.evaluations);
  // and the same inputs give the same result: what a replay relies on
  const OptimizeResult again = optimize_cell(heavier, neighbour.parameters);
  EXPECT_EQ(again.criterion, warm.criterion);
}

}  // namespace
}  // namespace gaitsynth::io
