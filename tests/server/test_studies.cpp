// Design studies against the real server on SQLite: submit, follow, page, CSV, the cells as jobs
// (with the neighbour each was warm-started from), cancel, delete, and what a bad study is told.
#include <sstream>

#include "tests/server/server_process.hpp"

namespace gaitsynth::server::test {
namespace {

// Cells of the default solver (each a fraction of a second, all feasible): 2 torso masses × 3 speeds.
json small_study() {
  return json::parse(R"({"name": "masses",
    "base": {"solver": {"time_limit_s": 60}},
    "axes": [{"field": "robot.links.torso.mass", "values": [11, 13]}],
    "speeds": {"from": 0.25, "to": 0.35, "steps": 3}})");
}

json get_study(httplib::Client& c, const std::string& id) { return parse(c.Get(("/v1/studies/" + id).c_str())); }

json wait_for_study(httplib::Client& c, const std::string& id, const std::set<std::string>& statuses,
                    std::chrono::milliseconds timeout = 120s) {
  const auto until = std::chrono::steady_clock::now() + timeout;
  json doc;
  while (std::chrono::steady_clock::now() < until) {
    doc = get_study(c, id);
    if (statuses.count(doc.value("status", ""))) return doc;
    std::this_thread::sleep_for(50ms);
  }
  throw std::runtime_error("study " + id + " did not finish; last: " + doc.dump());
}

// One worker, a queue of 2, a study of 12 slow cells (3 starts each): a gait submitted after it is
// accepted although 12 cells wait, and runs before the cells still waiting (it used to wait
// behind all of them, or be refused with 503 queue_full).
TEST(ServerStudies, AGaitSubmittedDuringALargeStudyGoesBeforeItsWaitingCells) {
  ServerProcess server({"--workers", "1", "--queue-length", "2"});
  auto c = server.client();
  const json spec = json::parse(R"({"base": {"solver": {"multistart": 2}},
    "axes": [{"field": "robot.links.torso.mass", "values": [11, 12, 13, 14]}],
    "speeds": {"from": 0.25, "to": 0.35, "steps": 3}})");
  auto res = post_json(c, "/v1/studies", spec);
  ASSERT_TRUE(res);
  ASSERT_EQ(res->status, 202) << res->body;
  const std::string study = json::parse(res->body)["id"];
  res = post_json(c, "/v1/jobs", quick_job());
  ASSERT_TRUE(res);
  ASSERT_EQ(res->status, 202) << res->body;
  const std::string gait = json::parse(res->body)["id"];
  const json health = parse(c.Get("/healthz"));
  EXPECT_LE(health["queue_length"].get<int>(), 1) << health;  // the gait, if no worker has it yet
  EXPECT_GE(health["study_cells_waiting"].get<int>(), 10) << health;
  EXPECT_EQ(wait_for(c, gait, {"succeeded", "failed"})["status"], "succeeded");
  const json counts = get_study(c, study)["counts"];
  EXPECT_GE(counts["queued"].get<int>(), 8) << counts;  // at most the cell running when it came, and the next
  EXPECT_EQ(parse(c.Post(("/v1/studies/" + study + "/cancel").c_str()))["id"], study);
  wait_for_study(c, study, {"cancelled", "succeeded"});
}

TEST(ServerStudies, AStudyRunsEveryCellAsAJobAndReportsThemAsATable) {
  ServerProcess server({"--workers", "2"});
  auto c = server.client();
  auto res = post_json(c, "/v1/studies", small_study());
  ASSERT_TRUE(res);
  ASSERT_EQ(res->status, 202) << res->body;
  const json created = json::parse(res->body);
  const std::string id = created["id"];
  EXPECT_EQ(res->get_header_value("Location"), "/v1/studies/" + id);
  EXPECT_EQ(created["cells"], 6);
  EXPECT_EQ(created["speeds"], json::parse("[0.25, 0.3, 0.35]"));
  EXPECT_EQ(created["name"], "masses");
  const json& counts = created["counts"];
  EXPECT_EQ(counts["queued"].get<int>() + counts["running"].get<int>() + counts["done"].get<int>(), 6) << counts;

  const json done = wait_for_study(c, id, {"succeeded", "cancelled"});
  EXPECT_EQ(done["status"], "succeeded");
  EXPECT_EQ(done["counts"], json::parse(R"({"queued":0,"running":0,"done":6,"feasible":6,"failed":0,"cancelled":0})"));
  EXPECT_EQ(done["progress"], 1.0);
  EXPECT_EQ(done["eta_s"], 0.0);
  EXPECT_FALSE(done["links"].contains("cancel"));

  // pages of 4 then 2, in index order, each cell a job of kind study_cell
  json page = parse(c.Get(("/v1/studies/" + id + "/cells?page_size=4").c_str()));
  ASSERT_EQ(page["cells"].size(), 4u);
  ASSERT_TRUE(page.contains("next_page_token"));
  json second = parse(c.Get(("/v1/studies/" + id + "/cells?page_size=4&page_token=" + page["next_page_token"].get<std::string>()).c_str()));
  ASSERT_EQ(second["cells"].size(), 2u);
  EXPECT_FALSE(second.contains("next_page_token"));
  std::vector<json> cells(page["cells"].begin(), page["cells"].end());
  cells.insert(cells.end(), second["cells"].begin(), second["cells"].end());
  int warm = 0;
  for (int i = 0; i < 6; ++i) {
    const json& cell = cells[static_cast<std::size_t>(i)];
    SCOPED_TRACE(cell.dump());
    EXPECT_EQ(cell["index"], i);
    EXPECT_EQ(cell["values"]["robot.links.torso.mass"], i < 3 ? 11 : 13);
    EXPECT_EQ(cell["speed"], (std::vector<double>{0.25, 0.3, 0.35})[static_cast<std::size_t>(i % 3)]);
    EXPECT_EQ(cell["feasible"], true);
    const json job = get_job(c, cell["job"]);
    EXPECT_EQ(job["kind"], "study_cell");
    EXPECT_EQ(job["status"], "succeeded");
    EXPECT_EQ(job["attempts"], 1);
    // the result is a gait of its own, with the robot of its cell and its warm start recorded
    const json result = parse(c.Get(("/v1/jobs/" + cell["job"].get<std::string>() + "/result").c_str()));
    EXPECT_EQ(result["robot"]["links"]["torso"]["mass"], cell["values"]["robot.links.torso.mass"]);
    EXPECT_EQ(result["speed"], cell["speed"]);
    EXPECT_EQ(result["criterion"], cell["criterion"]);
    EXPECT_EQ(result["study"]["id"], id);
    EXPECT_EQ(result["study"]["index"], i);
    const json& ws = result["study"]["warm_start"];
    EXPECT_EQ(cell["warm_start_from"], ws.is_object() ? ws["cell"] : json(nullptr));
    if (ws.is_object()) {
      ++warm;
      const int from = ws["cell"];
      // a neighbour: the same variant at another speed, or the other mass at the same speed
      EXPECT_TRUE(from / 3 == i / 3 || from % 3 == i % 3) << from;
      EXPECT_EQ(ws["parameters"], parse(c.Get(("/v1/jobs/" + cells[static_cast<std::size_t>(from)]["job"].get<std::string>() + "/result").c_str()))["parameters"]);
    }
    EXPECT_TRUE(c.Get(("/v1/jobs/" + cell["job"].get<std::string>() + "/trajectory?half_steps=1").c_str())->status == 200);
  }
  EXPECT_GE(warm, 3);  // two workers on six cells: most start from a finished neighbour
  // C_Γ grows with the torso's mass at every speed (more weight, more torque)
  for (int s = 0; s < 3; ++s) EXPECT_GT(cells[static_cast<std::size_t>(3 + s)]["criterion"].get<double>(), cells[static_cast<std::size_t>(s)]["criterion"].get<double>());

  // the CSV: comment, header, one row per cell with the same criteria
  res = c.Get(("/v1/studies/" + id + "/cells?format=csv").c_str());
  ASSERT_EQ(res->status, 200);
  EXPECT_EQ(res->get_header_value("Content-Type").rfind("text/csv", 0), 0u);
  std::istringstream in(res->body);
  std::string line;
  std::getline(in, line);
  EXPECT_EQ(line.rfind("# gaitsynth.study_cells/1 csv", 0), 0u);
  std::getline(in, line);
  EXPECT_EQ(line.substr(0, 45), "index,robot.links.torso.mass,speed,status,fea");
  int rows = 0;
  while (std::getline(in, line)) {
    std::vector<std::string> f;
    std::stringstream row(line);
    for (std::string x; std::getline(row, x, ',');) f.push_back(x);
    ASSERT_GE(f.size(), 6u) << line;
    EXPECT_EQ(f[0], std::to_string(rows));
    EXPECT_EQ(f[3], "succeeded");
    EXPECT_NEAR(std::stod(f[5]), cells[static_cast<std::size_t>(rows)]["criterion"].get<double>(), 1e-9 * std::stod(f[5]));
    ++rows;
  }
  EXPECT_EQ(rows, 6);

  // plots: curves and frontier over the one axis; a heatmap needs two
  if (parse(c.Get("/healthz"))["images"].get<bool>()) {
    for (const char* name : {"curves", "frontier"}) {
      res = c.Get(("/v1/studies/" + id + "/plots/" + name + ".png?width=320&height=240").c_str());
      ASSERT_TRUE(res);
      EXPECT_EQ(res->status, 200) << res->body;
      EXPECT_EQ(res->get_header_value("Content-Type"), "image/png");
      EXPECT_EQ(res->body.substr(1, 3), "PNG");
    }
    expect_problem(c.Get(("/v1/studies/" + id + "/plots/heatmap.png").c_str()), 400, "y");
    expect_problem(c.Get(("/v1/studies/" + id + "/plots/curves.png?axis=robot.gravity").c_str()), 400, "axis");
    expect_problem(c.Get(("/v1/studies/" + id + "/plots/pie.png").c_str()), 404);
    expect_problem(c.Get(("/v1/studies/" + id + "/plots/curves.png?width=10").c_str()), 400, "width");
  }

  // the event stream of a finished study: its end at once
  res = server.client().Get(("/v1/studies/" + id + "/events").c_str());
  ASSERT_TRUE(res);
  EXPECT_NE(res->body.find("event: end"), std::string::npos) << res->body;

  // delete: the study and its cells go
  res = c.Delete(("/v1/studies/" + id).c_str());
  EXPECT_EQ(res->status, 204);
  expect_problem(c.Get(("/v1/studies/" + id).c_str()), 404);
  EXPECT_EQ(c.Get(("/v1/jobs/" + cells[0]["job"].get<std::string>()).c_str())->status, 404);
  expect_problem(c.Delete(("/v1/studies/" + id).c_str()), 404);
}

TEST(ServerStudies, CancelStopsTheCellsAndARunningStudyCannotBeDeleted) {
  ServerProcess server({"--workers", "1", "--max-multistart", "64"});
  auto c = server.client();
  json study = json::parse(R"({"axes": [{"field": "limits.max_joint_rate", "values": [10, 11, 12]}],
      "speeds": [0.3, 0.4], "base": {"solver": {"time_limit_s": 120, "multistart": 24, "ss_intervals": 96}}})");
  const json created = parse(post_json(c, "/v1/studies", study));
  const std::string id = created["id"];
  expect_problem(c.Delete(("/v1/studies/" + id).c_str()), 409);
  auto res = c.Post(("/v1/studies/" + id + "/cancel").c_str());
  ASSERT_EQ(res->status, 202) << res->body;
  EXPECT_EQ(json::parse(res->body)["cancel_requested"], true);
  const json done = wait_for_study(c, id, {"cancelled", "succeeded"}, 60s);
  EXPECT_EQ(done["status"], "cancelled");
  EXPECT_GE(done["counts"]["cancelled"].get<int>(), 5) << done["counts"];
  EXPECT_EQ(done["counts"]["queued"], 0);
  EXPECT_EQ(c.Delete(("/v1/studies/" + id).c_str())->status, 204);
}

TEST(ServerStudies, ABadStudyIsRefusedNamingEveryField) {
  ServerProcess server({"--workers", "1", "--max-study-cells", "8"});
  auto c = server.client();
  auto res = post_json(c, "/v1/studies", json::parse(R"({"axes": [
      {"field": "robot.links.torso.nope", "values": [1]}, {"field": "robot.links", "values": [1]},
      {"field": "robot.links.tibia.mass", "from": 1, "to": 2, "steps": 0}], "speeds": [0.3, 0.2],
      "base": {"solver": {"time_limit_s": 100000}}})"));
  expect_problem(res, 400, "base.solver.time_limit_s");
  const json doc = json::parse(res->body);
  std::set<std::string> fields;
  for (const json& e : doc["errors"]) fields.insert(e["field"].get<std::string>());
  EXPECT_EQ(fields, (std::set<std::string>{"base.solver.time_limit_s", "axes[0].field", "axes[1].field", "axes[2].steps", "speeds[1]"})) << res->body;
  // the server's own caps name the base field; the cell limit the axes
  expect_problem(post_json(c, "/v1/studies", json::parse(R"({"axes": [], "speeds": [0.3], "base": {"solver": {"time_limit_s": 1000}}})")),
                 400, "base.solver.time_limit_s");
  res = post_json(c, "/v1/studies", json::parse(R"({"axes": [{"field": "robot.gravity", "from": 9, "to": 10, "steps": 3}], "speeds": [0.2, 0.3, 0.4]})"));
  expect_problem(res, 400, "axes");
  EXPECT_NE(json::parse(res->body)["detail"].get<std::string>().find("9 cells; at most 8"), std::string::npos) << res->body;
  expect_problem(c.Post("/v1/studies", "{\"axes\": [", "application/json"), 400);
  expect_problem(c.Get("/v1/studies/nothex"), 404);
  expect_problem(c.Get(("/v1/studies/" + std::string(32, 'a')).c_str()), 404);
  const std::string id = parse(post_json(c, "/v1/studies", json::parse(R"({"axes": [], "speeds": [0.3], "base": {"solver": {"time_limit_s": 0.2}}})")))["id"];
  expect_problem(c.Get(("/v1/studies/" + id + "/cells?page_size=0").c_str()), 400, "page_size");
  expect_problem(c.Get(("/v1/studies/" + id + "/cells?format=xml").c_str()), 400, "format");
  expect_problem(c.Get(("/v1/studies/" + id + "/cells?colour=red").c_str()), 400, "colour");
  expect_problem(c.Get(("/v1/studies/" + id + "/cells?page_token=zzz").c_str()), 400, "page_token");
}

}  // namespace
}  // namespace gaitsynth::server::test
