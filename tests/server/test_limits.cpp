// GET /v1/limits: the server's caps and every document field, the same numbers the request
// parsing enforces (a value just past a served maximum is refused, naming the field).
#include "engine/io/documents.hpp"
#include "server/limits_document.hpp"
#include "tests/server/server_process.hpp"

namespace gaitsynth::server::test {
namespace {

TEST(ServerLimits, ServesTheConfiguredCapsAndTheFieldTable) {
  ServerProcess server({"--max-multistart", "5"});
  auto c = server.client();
  auto res = c.Get("/v1/limits");
  ASSERT_TRUE(res);
  ASSERT_EQ(res->status, 200) << res->body;
  EXPECT_NE(res->get_header_value("Content-Type").find("application/json"), std::string::npos);
  const json doc = json::parse(res->body);
  EXPECT_EQ(doc["schema"], kServerLimitsSchema);
  EXPECT_EQ(doc["solver"]["multistart"]["max"], 5);
  const RequestLimits defaults;
  EXPECT_DOUBLE_EQ(doc["speed"]["max"].get<double>(), defaults.max_speed);
  EXPECT_DOUBLE_EQ(doc["speed"]["min"].get<double>(), defaults.min_speed);
  EXPECT_EQ(doc["sweep_speeds"]["max"], defaults.max_sweep_speeds);
  EXPECT_EQ(doc["images"]["size"]["max"], defaults.max_image_size);
  EXPECT_EQ(doc["torque_template"]["default"], json::parse("[[0, 140], [12, 140]]"));

  // the fields: every robot and limits field once, the defaults those of RABBIT and the paper
  const json& fields = doc["fields"];
  ASSERT_TRUE(fields.is_array());
  int robot = 0, limits = 0;
  for (const json& f : fields) {
    robot += f["document"] == "robot";
    limits += f["document"] == "limits";
    EXPECT_LE(f["min"].get<double>(), f["default"].get<double>()) << f.dump();
    EXPECT_GE(f["max"].get<double>(), f["default"].get<double>()) << f.dump();
  }
  EXPECT_EQ(robot, 18);
  EXPECT_EQ(limits, 10);
  const auto field = [&](const std::string& document, const std::string& path) {
    for (const json& f : fields)
      if (f["document"] == document && f["path"] == path) return f;
    return json();
  };
  EXPECT_DOUBLE_EQ(field("robot", "links.torso.mass")["default"].get<double>(), 12.0);
  EXPECT_EQ(field("robot", "links.torso.mass")["unit"], "kg");
  EXPECT_DOUBLE_EQ(field("limits", "friction_coefficient")["default"].get<double>(), 0.7);
  EXPECT_DOUBLE_EQ(field("limits", "swing_clearance")["default"].get<double>(), 0.05);

  // the served caps are the enforced ones
  json too_many = quick_job();
  too_many["solver"]["multistart"] = 6;
  expect_problem(post_json(c, "/v1/jobs", too_many), 400, "solver.multistart");
  expect_problem(post_json(c, "/v1/jobs", json{{"speed", doc["speed"]["max"].get<double>() + 0.01}}), 400, "speed");
  const double mass_max = field("robot", "links.torso.mass")["max"].get<double>();
  expect_problem(post_json(c, "/v1/jobs", json{{"speed", 0.3}, {"robot", {{"links", {{"torso", {{"mass", 2 * mass_max}}}}}}}}),
                 400, "robot.links.torso.mass");
}

TEST(ServerLimits, FieldTableMatchesTheMarkdownTable) {
  // the JSON and the README's Markdown come from one table: the same paths in the same order
  const json fields = io::field_table_json();
  const std::string md = io::field_table_markdown();
  std::size_t at = 0;
  for (const json& f : fields) {
    const std::string cell = "| " + f["document"].get<std::string>() + " | `" + f["path"].get<std::string>() + "` |";
    const std::size_t found = md.find(cell, at);
    ASSERT_NE(found, std::string::npos) << cell;
    at = found;
  }
}

}  // namespace
}  // namespace gaitsynth::server::test
