// GET /openapi.json stays true: every route the server registers (server/routes.hpp, from which
// the handlers are registered) is in the document with its method, every operation of the
// document is a route, every $ref resolves, and each route, exercised against the running server,
// answers with a status the document lists for it.
#include <regex>

#include "engine/io/urdf.hpp"
#include "server/routes.hpp"
#include "tests/server/server_process.hpp"

namespace gaitsynth::server::test {
namespace {

std::string lower(std::string s) {
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

void collect_refs(const json& node, std::vector<std::string>& refs) {
  if (node.is_object()) {
    for (auto it = node.begin(); it != node.end(); ++it) {
      if (it.key() == "$ref" && it.value().is_string()) refs.push_back(it.value());
      collect_refs(it.value(), refs);
    }
  } else if (node.is_array()) {
    for (const json& v : node) collect_refs(v, refs);
  }
}

class OpenApi : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    server_ = new ServerProcess({"--workers", "2"});
    auto c = server_->client();
    doc_ = parse(c.Get("/openapi.json"));
  }
  static void TearDownTestSuite() {
    if (server_) {
      EXPECT_EQ(server_->stop(), 0);
    }
    delete server_;
    server_ = nullptr;
  }
  static ServerProcess* server_;
  static json doc_;
};
ServerProcess* OpenApi::server_ = nullptr;
json OpenApi::doc_;

TEST_F(OpenApi, IsAnOpenApi31DocumentWhoseReferencesResolve) {
  EXPECT_EQ(doc_["openapi"].get<std::string>().rfind("3.1", 0), 0u);
  EXPECT_TRUE(doc_["info"].contains("title"));
  EXPECT_TRUE(doc_["info"].contains("version"));
  std::vector<std::string> refs;
  collect_refs(doc_, refs);
  EXPECT_FALSE(refs.empty());
  for (const std::string& ref : refs) {
    ASSERT_EQ(ref.rfind("#/components/schemas/", 0), 0u) << ref;
    EXPECT_TRUE(doc_["components"]["schemas"].contains(ref.substr(21))) << ref;
  }
  std::set<std::string> operation_ids;
  for (auto& [path, item] : doc_["paths"].items())
    for (auto& [method, op] : item.items()) {
      EXPECT_TRUE(operation_ids.insert(op["operationId"].get<std::string>()).second) << "duplicate operationId";
      EXPECT_TRUE(op["responses"].contains("500")) << method << " " << path;
      // every {parameter} of the path template is described
      std::smatch m;
      std::string rest = path;
      while (std::regex_search(rest, m, std::regex(R"(\{([a-z_]+)\})"))) {
        bool described = false;
        for (const json& p : op.value("parameters", json::array()))
          described = described || (p["in"] == "path" && p["name"] == m[1].str());
        EXPECT_TRUE(described) << path << " {" << m[1] << "}";
        rest = m.suffix();
      }
    }
}

TEST_F(OpenApi, EveryRouteIsDocumentedAndEveryOperationIsARoute) {
  std::set<std::pair<std::string, std::string>> from_routes, from_doc;
  for (const Route& r : routes()) {
    from_routes.insert({r.path, lower(r.method)});
    ASSERT_TRUE(doc_["paths"].contains(r.path)) << r.path;
    const json& op = doc_["paths"][r.path][lower(r.method)];
    ASSERT_TRUE(op.is_object()) << r.method << " " << r.path;
    EXPECT_EQ(op["operationId"], r.operation_id);
    for (int status : r.statuses) EXPECT_TRUE(op["responses"].contains(std::to_string(status))) << r.path << " " << status;
    for (const QueryParameter& q : r.query) {
      bool found = false;
      for (const json& p : op["parameters"]) found = found || (p["in"] == "query" && p["name"] == q.name);
      EXPECT_TRUE(found) << r.path << "?" << q.name;
    }
    if (*r.request_schema) {
      EXPECT_TRUE(op.contains("requestBody")) << r.path;
    }
  }
  for (auto& [path, item] : doc_["paths"].items())
    for (auto& [method, op] : item.items()) from_doc.insert({path, method});
  EXPECT_EQ(from_routes, from_doc);
}

TEST_F(OpenApi, TheRunningServerAnswersEveryRouteAsDocumented) {
  auto c = server_->client();
  const std::string job = submit(c, quick_job())["id"];
  const std::string sweep = submit(c, {{"speeds", {0.3}}, {"solver", {{"time_limit_s", 0.1}}}}, "/v1/sweeps")["id"];
  wait_for(c, job, {"succeeded", "failed"});
  wait_for(c, sweep, {"succeeded", "failed"});
  const bool images = parse(c.Get("/healthz"))["images"].get<bool>();
  const std::string long_id = submit(c, long_job())["id"];
  // a study of one quick cell, finished before its routes are asked
  const json study_body = {{"axes", {{{"field", "robot.gravity"}, {"values", {9.81}}}}}, {"speeds", {0.3}},
                           {"base", {{"solver", {{"time_limit_s", 0.1}}}}}};
  const std::string study = submit(c, study_body, "/v1/studies")["id"];
  for (int i = 0; i < 400 && parse(c.Get(("/v1/studies/" + study).c_str()))["status"] != "succeeded"; ++i)
    std::this_thread::sleep_for(50ms);
  const auto is_study_route = [](RouteId id) {
    return id == RouteId::kGetStudy || id == RouteId::kDeleteStudy || id == RouteId::kCancelStudy ||
           id == RouteId::kStudyCells || id == RouteId::kStudyEvents || id == RouteId::kStudyPlot;
  };

  // the concrete request of each route (the path template filled in)
  const auto fill = [&](const Route& r) {
    std::string p = r.path;
    const auto replace = [&](const std::string& from, const std::string& to) {
      const auto at = p.find(from);
      if (at != std::string::npos) p.replace(at, from.size(), to);
    };
    replace("{id}", is_study_route(r.id) ? study : r.id == RouteId::kCancelJob || r.id == RouteId::kDeleteJob ? long_id : job);
    replace("{k}", "0");
    replace("{name}", r.id == RouteId::kStudyPlot ? "frontier" : "alpha");
    if (r.id == RouteId::kFrame || r.id == RouteId::kPlot || r.id == RouteId::kAnimation) p += "?width=64&height=48&half_steps=1";
    return p;
  };
  std::set<RouteId> exercised;
  const auto check = [&](const Route& r, const httplib::Result& res) {
    ASSERT_TRUE(res) << r.path;
    const json& responses = doc_["paths"][r.path][lower(r.method)]["responses"];
    EXPECT_TRUE(responses.contains(std::to_string(res->status))) << r.method << " " << r.path << " answered " << res->status;
    EXPECT_NE(res->status, 404) << r.path;
    EXPECT_NE(res->status, 405) << r.path;
    if (res->status >= 400) {
      EXPECT_EQ(res->get_header_value("Content-Type"), "application/problem+json");
    }
    if (res->status == 200 && *r.media_type) {
      EXPECT_EQ(res->get_header_value("Content-Type").rfind(r.media_type, 0), 0u) << r.path;
    }
    exercised.insert(r.id);
  };
  for (const Route& r : routes()) {
    SCOPED_TRACE(r.path);
    const std::string path = fill(r);
    if (r.id == RouteId::kDeleteJob || r.id == RouteId::kDeleteStudy) continue;  // last, below
    if (!images && (r.id == RouteId::kFrame || r.id == RouteId::kPlot || r.id == RouteId::kAnimation || r.id == RouteId::kStudyPlot)) {
      check(r, c.Get(path.c_str()));  // 501 is documented
      continue;
    }
    if (r.id == RouteId::kCreateJob) check(r, post_json(c, path, quick_job()));
    else if (r.id == RouteId::kCreateSweep) check(r, post_json(c, path, {{"speeds", {0.3}}, {"solver", {{"time_limit_s", 0.1}}}}));
    else if (r.id == RouteId::kCancelJob || r.id == RouteId::kCancelStudy) check(r, c.Post(path.c_str()));
    else if (r.id == RouteId::kCreateSimulation) check(r, post_json(c, path, {{"half_steps", 1}}));
    else if (r.id == RouteId::kCreateStudy) check(r, post_json(c, path, study_body));
    else if (r.id == RouteId::kImportRobot) check(r, c.Post(path.c_str(), io::export_urdf(rabbit(), default_limits()), "application/xml"));
    else if (r.id == RouteId::kEvents) {
      httplib::Client sc = server_->client();
      check(r, sc.Get(("/v1/jobs/" + job + "/events").c_str()));  // a finished job: one event, then the end
    } else {
      check(r, c.Get(path.c_str()));
    }
  }
  wait_for(c, long_id, {"cancelled", "succeeded", "failed"}, 10s);
  for (const Route& r : routes())
    if (r.id == RouteId::kDeleteJob || r.id == RouteId::kDeleteStudy) check(r, c.Delete(fill(r).c_str()));
  EXPECT_EQ(exercised.size(), routes().size());
}

}  // namespace
}  // namespace gaitsynth::server::test
