// The URDF routes against the real server (docs/urdf.md): RABBIT's URDF reads back to RABBIT, an
// imported robot is usable in a job, a job's model.urdf carries the robot it was submitted with,
// and refusals are problem+json naming the link or the media type.
#include "engine/io/urdf.hpp"
#include "tests/server/server_process.hpp"

namespace gaitsynth::server::test {
namespace {

TEST(ServerUrdf, ExportImportAndJobModel) {
  ServerProcess server;
  auto c = server.client();

  // the default robot as URDF, with an ETag and 304
  auto res = c.Get("/v1/robots/rabbit/model.urdf");
  ASSERT_TRUE(res);
  ASSERT_EQ(res->status, 200) << res->body;
  EXPECT_EQ(res->get_header_value("Content-Type").rfind("application/xml", 0), 0u);
  EXPECT_EQ(res->body, io::export_urdf(rabbit(), default_limits()));
  const std::string etag = res->get_header_value("ETag");
  EXPECT_EQ(c.Get("/v1/robots/rabbit/model.urdf", {{"If-None-Match", etag}})->status, 304);

  // POSTed back: the built-in robot document, the limits, a report
  res = c.Post("/v1/robots/import", res->body, "application/xml");
  ASSERT_TRUE(res);
  ASSERT_EQ(res->status, 200) << res->body;
  const json imported = json::parse(res->body);
  EXPECT_EQ(imported["robot"], io::robot_to_json(rabbit()));
  EXPECT_EQ(imported["limits"]["max_joint_rate"], 12.0);
  EXPECT_TRUE(imported["report"]["assumed"].is_array());

  // usable in a job: submitted with the imported robot (heavier torso) and limits
  Robot heavy = rabbit();
  heavy.torso.mass = 14;
  res = c.Post("/v1/robots/import", io::export_urdf(heavy, default_limits()), "text/xml; charset=utf-8");
  ASSERT_EQ(res->status, 200) << res->body;
  const json heavy_doc = json::parse(res->body);
  json job = quick_job();
  job["robot"] = heavy_doc["robot"];
  job["limits"] = heavy_doc["limits"];
  const std::string id = submit(c, job)["id"];
  res = c.Get(("/v1/jobs/" + id + "/model.urdf").c_str());
  ASSERT_EQ(res->status, 200) << res->body;
  const io::UrdfImport back = io::import_urdf(res->body);
  EXPECT_EQ(back.robot.torso.mass, 14);
  EXPECT_EQ(io::robot_to_json(back.robot), heavy_doc["robot"]);
  EXPECT_EQ(c.Get("/v1/jobs/0123456789abcdef0123456789abcdef/model.urdf")->status, 404);
  wait_for(c, id, {"succeeded", "failed"});
}

TEST(ServerUrdf, RefusalsAreProblemsNamingTheLink) {
  ServerProcess server;
  auto c = server.client();
  std::string xml = io::export_urdf(rabbit(), default_limits());
  const size_t at = xml.find("<link name=\"b_tibia\">");
  const size_t m = xml.find("<mass value=\"", at);
  xml.replace(m, xml.find("/>", m) - m, "<mass value=\"3.5\" ");
  auto res = c.Post("/v1/robots/import", xml, "application/xml");
  ASSERT_TRUE(res);
  EXPECT_EQ(res->status, 422);
  EXPECT_EQ(res->get_header_value("Content-Type"), "application/problem+json");
  json problem = json::parse(res->body);
  EXPECT_EQ(problem["code"], "urdf_refused");
  EXPECT_EQ(problem["field"], "b_tibia");
  EXPECT_NE(problem["detail"].get<std::string>().find("3.5"), std::string::npos) << problem.dump();

  res = c.Post("/v1/robots/import", "<robot", "application/xml");
  EXPECT_EQ(res->status, 400);
  EXPECT_EQ(json::parse(res->body)["code"], "invalid_urdf");
  res = c.Post("/v1/robots/import", "", "application/xml");
  EXPECT_EQ(res->status, 400);
  res = c.Post("/v1/robots/import", "{\"robot\": 1}", "application/json");
  EXPECT_EQ(res->status, 415);
  EXPECT_EQ(res->get_header_value("Content-Type"), "application/problem+json");
  res = c.Post("/v1/robots/import", std::string(2 << 20, ' '), "application/xml");  // over --max-body or the import's limit
  EXPECT_EQ(res->status, 413);
  EXPECT_EQ(c.Get("/v1/robots/import")->status, 405);
  // the server is still well
  EXPECT_EQ(c.Get("/healthz")->status, 200);
}

}  // namespace
}  // namespace gaitsynth::server::test
