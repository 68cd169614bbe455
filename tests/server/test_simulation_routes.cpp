// The simulation routes against the real server (docs/api.md §8): a simulation job of the
// 0.3 m/s optimum walks as the plan says (and exactly as sim::simulate does in-process), its GIF
// and plots are images of the size asked; the MJCF loads with MuJoCo's mj_loadXML; the virtual
// constraints rebuild the trajectory's joint angles; bad bodies are 400 naming the field, a source
// that is not a succeeded optimize job 404 / 409; a running simulation is cancelled.
#include <mujoco/mujoco.h>

#include <cmath>
#include <fstream>
#include <numbers>

#include "sim/mjcf.hpp"
#include "sim/simulate.hpp"
#include "sim/simulation_io.hpp"
#include "tests/server/server_process.hpp"

namespace gaitsynth::server::test {
namespace {

constexpr double kPi = std::numbers::pi;

std::string path_of(const std::string& id, const std::string& rest) { return "/v1/jobs/" + id + rest; }

// A succeeded optimization of the 0.3 m/s gait (feasible), and its result document.
struct Gait {
  std::string id;
  json result;
};

Gait optimized(httplib::Client& c) {
  const std::string id = submit(c, normal_job(0.3))["id"];
  const json job = wait_for(c, id, {"succeeded", "failed"}, 120s);
  EXPECT_EQ(job["status"], "succeeded") << job.dump();
  auto res = c.Get(path_of(id, "/result").c_str());
  EXPECT_EQ(res->status, 200);
  return {id, json::parse(res->body)};
}

std::uint32_t little16(const std::string& b, std::size_t at) {
  return static_cast<unsigned char>(b[at]) | static_cast<unsigned char>(b[at + 1]) << 8;
}
std::uint32_t big32(const std::string& b, std::size_t at) {
  std::uint32_t v = 0;
  for (int i = 0; i < 4; ++i) v = v << 8 | static_cast<unsigned char>(b[at + i]);
  return v;
}

// GIF89a with the logical screen size, PNG with the IHDR size.
void expect_gif(const httplib::Result& res, int width, int height) {
  ASSERT_TRUE(res);
  ASSERT_EQ(res->status, 200) << res->body.substr(0, 300);
  EXPECT_EQ(res->get_header_value("Content-Type"), "image/gif");
  ASSERT_GT(res->body.size(), 1000u);
  EXPECT_EQ(res->body.substr(0, 6), "GIF89a");
  EXPECT_EQ(little16(res->body, 6), static_cast<std::uint32_t>(width));
  EXPECT_EQ(little16(res->body, 8), static_cast<std::uint32_t>(height));
}
void expect_png(const httplib::Result& res, int width, int height) {
  ASSERT_TRUE(res);
  ASSERT_EQ(res->status, 200) << res->body.substr(0, 300);
  EXPECT_EQ(res->get_header_value("Content-Type"), "image/png");
  ASSERT_GT(res->body.size(), 1000u);
  EXPECT_EQ(res->body.substr(0, 8), std::string("\x89PNG\r\n\x1a\n", 8));
  EXPECT_EQ(res->body.substr(12, 4), "IHDR");
  EXPECT_EQ(big32(res->body, 16), static_cast<std::uint32_t>(width));
  EXPECT_EQ(big32(res->body, 20), static_cast<std::uint32_t>(height));
}

// MuJoCo's own loader on the served text (from a file, as a user would load it).
struct LoadedModel {
  mjModel* model = nullptr;
  std::string error;
  ~LoadedModel() {
    if (model) mj_deleteModel(model);
  }
};
void load_xml(const std::string& xml, LoadedModel& out) {
  TempDir dir;
  const std::string file = (dir.path() / "model.xml").string();
  std::ofstream(file) << xml;
  char error[1000] = "";
  out.model = mj_loadXML(file.c_str(), nullptr, error, sizeof error);
  out.error = error;
}

TEST(ServerSimulation, TheOptimumWalksAsPlannedAndIsDrawn) {
  ServerProcess server;
  auto c = server.client(120s);
  const Gait gait = optimized(c);
  ASSERT_TRUE(gait.result["feasible"].get<bool>());
  EXPECT_EQ(get_job(c, gait.id)["links"]["simulations"], path_of(gait.id, "/simulations"));

  const json body = {{"half_steps", 20}};
  auto res = post_json(c, path_of(gait.id, "/simulations"), body);
  ASSERT_EQ(res->status, 202) << res->body;
  const json created = json::parse(res->body);
  const std::string sim_id = created["id"];
  EXPECT_EQ(res->get_header_value("Location"), "/v1/jobs/" + sim_id);
  EXPECT_EQ(created["kind"], "simulation");
  EXPECT_EQ(created["request"]["source_job"], gait.id);
  EXPECT_EQ(created["request"]["half_steps"], 20);
  EXPECT_EQ(created["links"]["source"], "/v1/jobs/" + gait.id);
  // the simulated time the server allowed is stored with the request: four times the plan's 20 half
  // steps, at least 60 s
  const double half_step = gait.result["single_support_duration"].get<double>() +
                           gait.result["double_support_duration"].get<double>();
  EXPECT_NEAR(created["request"]["max_time"].get<double>(), std::max(60.0, 4 * 20 * half_step), 1e-9);

  const json done = wait_for(c, sim_id, {"succeeded", "failed"}, 180s);
  ASSERT_EQ(done["status"], "succeeded") << done.dump();
  const json& summary = done["result_summary"];
  EXPECT_EQ(summary["walked"], true);
  EXPECT_EQ(summary["half_steps_completed"], 20);
  EXPECT_EQ(summary["verdict"].get<std::string>().rfind("walks 20 half steps at ", 0), 0u) << summary.dump();
  EXPECT_EQ(done["links"]["result"], path_of(sim_id, "/result"));
  EXPECT_EQ(done["links"]["plots"]["tracking"], path_of(sim_id, "/plots/tracking.png"));

  res = c.Get(path_of(sim_id, "/result").c_str());
  ASSERT_EQ(res->status, 200);
  const json sim = json::parse(res->body);
  EXPECT_EQ(sim["schema"], sim::kSimulationSchema);
  EXPECT_EQ(sim["source_job"], gait.id);
  EXPECT_EQ(sim["gait"], gait.result);
  EXPECT_EQ(sim["walked"], true);
  EXPECT_EQ(sim["fell"], false);
  EXPECT_EQ(sim["half_steps_completed"], 20);
  // the plan's numbers are the source job's
  // (the planned speed is the step over the half step's duration: the requested 0.3 m/s within the
  // solver's tolerance on the speed constraint)
  const double planned_step = gait.result["step_length"];
  const double planned_speed = planned_step / (gait.result["single_support_duration"].get<double>() +
                                               gait.result["double_support_duration"].get<double>());
  EXPECT_NEAR(planned_speed, 0.3, 1e-6);
  EXPECT_NEAR(sim["speed"]["planned"].get<double>(), planned_speed, 1e-9);
  EXPECT_NEAR(sim["step_length"]["planned"].get<double>(), planned_step, 1e-9);
  // the walk against the plan, within the simulation's own tolerances (tests/sim/test_simulate.cpp,
  // docs/simulation.md: the step is the plan's to 2 %, the speed 17 % above it, bounded by 30 %)
  const double speed = sim["speed"]["measured"], step = sim["step_length"]["measured"];
  EXPECT_NEAR(step, planned_step, 0.02 * planned_step);
  EXPECT_GT(speed, 0.9 * planned_speed);
  EXPECT_LT(speed, 1.3 * planned_speed);
  // 20 half steps at the measured speed cover 20 steps
  EXPECT_NEAR(sim["simulated_time"].get<double>() * speed, 20 * step, 0.1 * 20 * step);
  EXPECT_TRUE(sim["poincare"]["settled"].get<bool>());
  EXPECT_GT(sim["samples"].size(), 500u);

  // exactly what the simulation layer gives in-process for the same gait and settings
  const sim::SimulationSettings settings = sim::settings_from_json(sim["settings"], sim::SimulationSettings{});
  const sim::SimulationReport local = sim::simulate(io::result_from_json(gait.result), settings);
  EXPECT_EQ(local.half_steps_completed, 20);
  EXPECT_NEAR(local.average_speed, speed, 1e-9 * speed);
  EXPECT_NEAR(local.step_length, step, 1e-9 * step);
  EXPECT_EQ(local.steps, sim["physics_steps"].get<long>());

  // the drawings, at the size asked, with ETags
  res = c.Get(path_of(sim_id, "/animation.gif?width=320&height=240").c_str());
  expect_gif(res, 320, 240);
  EXPECT_EQ(c.Get(path_of(sim_id, "/animation.gif?width=320&height=240").c_str(),
                  {{"If-None-Match", res->get_header_value("ETag")}})
                ->status,
            304);
  expect_png(c.Get(path_of(sim_id, "/plots/tracking.png?width=480&height=360").c_str()), 480, 360);
  expect_png(c.Get(path_of(sim_id, "/plots/limit-cycle.png").c_str()), 640, 480);

  // what belongs to the other kind of job is 404; gait-only image parameters are 400
  expect_problem(c.Get(path_of(sim_id, "/plots/joints.png").c_str()), 404);
  expect_problem(c.Get(path_of(gait.id, "/plots/tracking.png").c_str()), 404);
  expect_problem(c.Get(path_of(sim_id, "/trajectory").c_str()), 404);
  expect_problem(c.Get(path_of(sim_id, "/frames/0.png").c_str()), 404);
  expect_problem(c.Get(path_of(sim_id, "/animation.gif?half_steps=2").c_str()), 400, "half_steps");
  expect_problem(c.Get(path_of(sim_id, "/plots/tracking.png?width=8").c_str()), 400, "width");
  // a simulation is not a gait to simulate again
  expect_problem(post_json(c, path_of(sim_id, "/simulations"), json::object()), 409);

  // its model.urdf is the source's robot; its virtual constraints the source gait's
  res = c.Get(path_of(sim_id, "/model.urdf").c_str());
  EXPECT_EQ(res->status, 200);
  EXPECT_EQ(c.Get(path_of(sim_id, "/virtual-constraints").c_str())->body,
            c.Get(path_of(gait.id, "/virtual-constraints").c_str())->body);
}

TEST(ServerSimulation, ModelXmlLoadsInMuJoCoWithTheJobsRobot) {
  ServerProcess server;
  auto c = server.client();
  auto res = c.Get("/v1/robots/rabbit/model.xml");
  ASSERT_EQ(res->status, 200) << res->body;
  EXPECT_EQ(res->get_header_value("Content-Type").rfind("application/xml", 0), 0u);
  EXPECT_EQ(res->body, sim::robot_mjcf(rabbit(), default_limits()));
  EXPECT_EQ(c.Get("/v1/robots/rabbit/model.xml", {{"If-None-Match", res->get_header_value("ETag")}})->status, 304);
  {
    LoadedModel m;
    load_xml(res->body, m);
    ASSERT_NE(m.model, nullptr) << m.error;
    // slide x, slide z, torso pitch and four joint hinges; four motors; torso, 2 femurs, 2 tibias
    EXPECT_EQ(m.model->njnt, 7);
    EXPECT_EQ(m.model->nq, 7);
    EXPECT_EQ(m.model->nu, 4);
    EXPECT_EQ(m.model->nbody, 6);  // with the world body
    const int torso = mj_name2id(m.model, mjOBJ_BODY, "torso");
    ASSERT_GE(torso, 0);
    EXPECT_NEAR(m.model->body_mass[torso], rabbit().torso.mass, 1e-12);
    double total = 0;
    for (int b = 0; b < m.model->nbody; ++b) total += m.model->body_mass[b];
    EXPECT_NEAR(total, rabbit().torso.mass + 2 * rabbit().femur.mass + 2 * rabbit().tibia.mass, 1e-9);
  }

  // a job's model carries the robot it was submitted with (a heavier torso); a simulation's model
  // is the plant it ran on (2.5 kg more at the torso, every mass 10 % more)
  json request = quick_job();
  request["robot"] = {{"links", {{"torso", {{"mass", 14}}}}}};
  const std::string id = submit(c, request)["id"];
  res = c.Get(path_of(id, "/model.xml").c_str());
  ASSERT_EQ(res->status, 200) << res->body;
  Robot heavy = rabbit();
  heavy.torso.mass = 14;
  EXPECT_EQ(res->body, sim::robot_mjcf(heavy, default_limits()));
  const json job = wait_for(c, id, {"succeeded", "failed"});
  ASSERT_EQ(job["status"], "succeeded");
  if (!job["result_summary"]["defined"].get<bool>()) GTEST_SKIP() << "the quick job's gait is undefined";
  res = post_json(c, path_of(id, "/simulations"), {{"half_steps", 1}, {"torso_mass_add", 2.5}, {"mass_scale", 1.1}});
  ASSERT_EQ(res->status, 202) << res->body;
  const std::string sim_id = json::parse(res->body)["id"];
  res = c.Get(path_of(sim_id, "/model.xml").c_str());
  ASSERT_EQ(res->status, 200) << res->body;
  LoadedModel m;
  load_xml(res->body, m);
  ASSERT_NE(m.model, nullptr) << m.error;
  double total = 0;
  for (int b = 0; b < m.model->nbody; ++b) total += m.model->body_mass[b];
  EXPECT_NEAR(total, 1.1 * (14 + 2 * heavy.femur.mass + 2 * heavy.tibia.mass) + 2.5, 1e-9);
  wait_for(c, sim_id, {"succeeded", "failed"}, 60s);
  expect_problem(c.Get("/v1/jobs/0123456789abcdef0123456789abcdef/model.xml"), 404);
}

// de Casteljau on Bernstein coefficients, and a power series: the rebuild of
// docs/virtual-constraints.md from the served JSON only.
double bezier(const json& b, double s) {
  std::vector<double> c = b.get<std::vector<double>>();
  for (size_t n = c.size(); n > 1; --n)
    for (size_t i = 0; i + 1 < n; ++i) c[i] = (1 - s) * c[i] + s * c[i + 1];
  return c[0];
}
double power_series(const json& a, double x) {
  double y = 0, xk = 1;
  for (const auto& c : a) y += c.get<double>() * xk, xk *= x;
  return y;
}
double wrap(double a) { return std::remainder(a, 2 * kPi); }

TEST(ServerSimulation, VirtualConstraintsRebuildTheServedTrajectory) {
  ServerProcess server;
  auto c = server.client();
  const Gait gait = optimized(c);
  auto res = c.Get(path_of(gait.id, "/virtual-constraints").c_str());
  ASSERT_EQ(res->status, 200) << res->body;
  const json vc = json::parse(res->body);
  EXPECT_EQ(vc["schema"], "gaitsynth.virtual_constraints/1");
  res = c.Get(path_of(gait.id, "/trajectory?half_steps=2&dt=0.005").c_str());
  ASSERT_EQ(res->status, 200);
  const json traj = json::parse(res->body);
  const json& ss = vc["single_support"];
  const json& ds = vc["double_support"];
  const double d = vc["step_length"], t_ss = traj["single_support_duration"], t_ds = traj["double_support_duration"];
  EXPECT_NEAR(d, gait.result["step_length"].get<double>(), 1e-12);
  double worst = 0;
  int ss_checked = 0, ds_checked = 0;
  std::string last_stance = "a";
  for (const json& s : traj["samples"]) {
    const std::string support = s["support"];
    // leg 1: the single-support stance leg, in double support the front one (last stance's other leg)
    const std::string leg1 = support == "double" ? (last_stance == "a" ? "b" : "a") : support;
    const std::string leg2 = leg1 == "a" ? "b" : "a";
    if (support != "double") last_stance = support;
    const json& q = s["joint_angles"];
    const double alpha = wrap(s["angles"][leg1 + "_tibia"].get<double>() + kPi);
    if (support != "double") {
      const double a0 = ss["alpha_range"][0], a1 = ss["alpha_range"][1];
      const double u = (alpha - a0) / (a1 - a0);
      const std::pair<const char*, std::string> joints[4] = {
          {"stance_knee", leg1 + "_knee"}, {"stance_hip", leg1 + "_hip"}, {"swing_hip", leg2 + "_hip"}, {"swing_knee", leg2 + "_knee"}};
      for (const auto& [name, slot] : joints) {
        const double y = bezier(ss["joints"][name]["bezier"], u);
        worst = std::max(worst, std::abs(wrap(y - q[slot].get<double>())));
      }
      ++ss_checked;
    } else {
      const double a0 = ds["alpha_range"][0], a1 = ds["alpha_range"][1];
      const double u = (alpha - a0) / (a1 - a0);
      const double knee = bezier(ds["joints"]["front_knee"]["bezier"], u);
      const double hip = bezier(ds["joints"]["front_hip"]["bezier"], u);
      // the rear leg closes the chain to (−d, 0): two-link inverse geometry, knee forward
      const double lf = ds["rear_leg"]["femur_length"], lt = ds["rear_leg"]["tibia_length"];
      const double th2 = alpha - knee, th3 = th2 - hip;
      const double hx = lt * std::cos(alpha) + lf * std::cos(th2), hy = lt * std::sin(alpha) + lf * std::sin(th2);
      const double vx = -d - hx, vy = -hy, D = std::hypot(vx, vy);
      const double femur = std::atan2(vy, vx) + std::acos((lf * lf + D * D - lt * lt) / (2 * lf * D));
      const double kx = hx + lf * std::cos(femur), ky = hy + lf * std::sin(femur);
      const double tibia = std::atan2(-ky, -d - kx);
      worst = std::max({worst, std::abs(wrap(knee - q[leg1 + "_knee"].get<double>())),
                        std::abs(wrap(hip - q[leg1 + "_hip"].get<double>())),
                        std::abs(wrap(femur - th3 + kPi - q[leg2 + "_hip"].get<double>())),
                        std::abs(wrap(tibia - femur - q[leg2 + "_knee"].get<double>()))});
      // α against time: the cubic in τ = t / T_ds from the start of this double support
      const double t = s["t"], period = t_ss + t_ds;
      double since = t - std::floor(t / period) * period - t_ss;
      if (since < -1e-9) since += period;
      EXPECT_NEAR(power_series(ds["alpha_of_time"]["coefficients"], since / t_ds), alpha, 1e-8) << "t = " << t;
      ++ds_checked;
    }
  }
  EXPECT_LT(worst, 1e-9);
  EXPECT_GT(ss_checked, 300);
  EXPECT_GT(ds_checked, 20);
  // not one gait: a sweep, an unknown job
  const std::string sweep = submit(c, {{"speeds", {0.3}}, {"solver", {{"time_limit_s", 10}}}}, "/v1/sweeps")["id"];
  ASSERT_EQ(wait_for(c, sweep, {"succeeded", "failed"}, 60s)["status"], "succeeded");
  expect_problem(c.Get(path_of(sweep, "/virtual-constraints").c_str()), 409);
  expect_problem(c.Get("/v1/jobs/0123456789abcdef0123456789abcdef/virtual-constraints"), 404);
  // a sweep's gait is simulated by the index of its speed
  expect_problem(post_json(c, path_of(sweep, "/simulations"), json::object()), 400, "point");
  expect_problem(post_json(c, path_of(sweep, "/simulations"), {{"point", 1}}), 400, "point");
  expect_problem(post_json(c, path_of(sweep, "/simulations"), {{"point", -1}}), 400, "point");
  auto created = post_json(c, path_of(sweep, "/simulations"), {{"point", 0}, {"half_steps", 2}});
  ASSERT_EQ(created->status, 202) << created->body;
  const std::string sim_id = json::parse(created->body)["id"];
  const json done = wait_for(c, sim_id, {"succeeded", "failed"}, 60s);
  ASSERT_EQ(done["status"], "succeeded") << done.dump();
  EXPECT_EQ(done["request"]["point"], 0);
  EXPECT_EQ(done["result_summary"]["half_steps_completed"], 2);
  const json sweep_result = parse(c.Get(path_of(sweep, "/result").c_str()));
  EXPECT_EQ(parse(c.Get(path_of(sim_id, "/result").c_str()))["gait"], sweep_result["points"][0]);
}

TEST(ServerSimulation, BadBodiesAndSourcesAreNamed) {
  ServerProcess server({"--max-simulation-half-steps", "30", "--max-simulated-time", "100"});
  auto c = server.client();
  const Gait gait = optimized(c);
  const std::string url = path_of(gait.id, "/simulations");
  const std::vector<std::pair<json, std::string>> bad = {
      {{{"half_steps", 0}}, "half_steps"},
      {{{"half_steps", 31}}, "half_steps"},  // over this server's limit
      {{{"half_steps", 2.5}}, "half_steps"},
      {{{"speeed", 1}}, "speeed"},
      {{{"push", {{"impulse", 10}}}}, "push.time"},
      {{{"push", {{"impulse", 10}, {"time", 200}}}}, "push.time"},
      {{{"pushes", {{{"impulse", 10}, {"time", 1}}, {{"impulse", 1e6}, {"time", 2}}}}}, "pushes[1].impulse"},
      {{{"mass_scale", {{"torso", 0}}}}, "mass_scale.torso"},
      {{{"mass_scale", "heavy"}}, "mass_scale"},
      {{{"friction", -1}}, "friction"},
      {{{"max_time", 101}}, "max_time"},  // over this server's limit
      {{{"max_time", 100}, {"timestep", 1e-5}}, "timestep"},  // 10 million physics steps
      {{{"sample_dt", 0.001}, {"max_time", 100}}, "sample_dt"},  // more samples than the server stores
      {{{"gains", {{"single_support", {{"kp", -1}}}}}}, "gains.single_support.kp"},
      {{{"source_job", gait.id}}, "source_job"},
      {{{"point", 0}}, "point"},  // only for sweeps
  };
  for (const auto& [body, field] : bad) {
    SCOPED_TRACE(body.dump());
    expect_problem(post_json(c, url, body), 400, field);
  }
  expect_problem(c.Post(url.c_str(), "{\"half_steps\": NaN}", "application/json"), 400);
  expect_problem(c.Post(url.c_str(), "[1]", "application/json"), 400);
  expect_problem(c.Post(url.c_str(), "{\"half_steps\": 2}", "text/plain"), 415);
  // the limits document says what is accepted
  const json limits = parse(c.Get("/v1/limits"));
  EXPECT_EQ(limits["simulation"]["half_steps"]["max"], 30);
  EXPECT_EQ(limits["simulation"]["max_time"]["max"], 100);
  // sources: unknown, not finished, not an optimization
  expect_problem(post_json(c, "/v1/jobs/0123456789abcdef0123456789abcdef/simulations", json::object()), 404);
  expect_problem(post_json(c, "/v1/jobs/nope/simulations", json::object()), 404);
  const std::string running = submit(c, long_job())["id"];
  auto res = post_json(c, path_of(running, "/simulations"), json::object());
  expect_problem(res, 409);
  EXPECT_EQ(json::parse(res->body)["code"], "not_ready");
  c.Post(path_of(running, "/cancel").c_str());
  wait_for(c, running, {"cancelled"});
  res = post_json(c, path_of(running, "/simulations"), json::object());
  expect_problem(res, 409);
  EXPECT_EQ(json::parse(res->body)["code"], "no_result");
  // nothing was queued by any of these
  EXPECT_EQ(parse(c.Get("/v1/jobs?status=queued,running"))["jobs"].size(), 0u);
  EXPECT_EQ(c.Get("/healthz")->status, 200);
}

TEST(ServerSimulation, AnExtremePlantFallsAndIsStillDrawn) {
  ServerProcess server;
  auto c = server.client(60s);
  const Gait gait = optimized(c);
  // ten times the mass, 100 kg on the torso and a 500 N s kick at once: a fall with its reason,
  // never a crash, a hang or a failed job
  const json body = {{"half_steps", 4}, {"mass_scale", 10}, {"torso_mass_add", 100}, {"push", {{"impulse", 500}, {"time", 0}}}};
  const std::string id = submit(c, body, path_of(gait.id, "/simulations"))["id"];
  const json done = wait_for(c, id, {"succeeded", "failed"}, 60s);
  ASSERT_EQ(done["status"], "succeeded") << done.dump();
  const json& s = done["result_summary"];
  EXPECT_EQ(s["walked"], false);
  EXPECT_EQ(s["fell"], true);
  EXPECT_TRUE(s["fall_reason"].is_string()) << s.dump();
  EXPECT_EQ(s["verdict"].get<std::string>().rfind("falls at ", 0), 0u) << s.dump();
  EXPECT_LT(s["half_steps_completed"].get<int>(), 4);
  expect_gif(c.Get(path_of(id, "/animation.gif?width=160&height=120").c_str()), 160, 120);
  expect_png(c.Get(path_of(id, "/plots/tracking.png?width=320&height=240").c_str()), 320, 240);
  expect_png(c.Get(path_of(id, "/plots/limit-cycle.png?width=320&height=240").c_str()), 320, 240);
}

TEST(ServerSimulation, KilledWhileSimulatingTheJobRunsAgainAfterTheRestart) {
  ServerProcess server;
  std::string gait_id, id;
  {
    auto c = server.client();
    gait_id = optimized(c).id;
    // 20 half steps at a 0.1 ms step: about 190 000 physics steps, a second or more of CPU, so that
    // the kill lands while it runs (10 half steps at 0.2 ms once finished between the two)
    id = submit(c, {{"half_steps", 20}, {"timestep", 1e-4}}, path_of(gait_id, "/simulations"))["id"];
    ASSERT_EQ(wait_for(c, id, {"running", "succeeded", "failed"}, 30s)["status"], "running");
  }
  server.kill9();
  server.restart();
  auto c = server.client();
  const json done = wait_for(c, id, {"succeeded", "failed", "cancelled"}, 60s);
  ASSERT_EQ(done["status"], "succeeded") << done.dump();
  EXPECT_EQ(done["attempts"], 2);
  EXPECT_EQ(done["kind"], "simulation");
  EXPECT_EQ(done["result_summary"]["half_steps_completed"], 20);
  EXPECT_EQ(done["result_summary"]["source_job"], gait_id);
}

TEST(ServerSimulation, ARunningSimulationIsCancelled) {
  ServerProcess server;
  auto c = server.client();
  const Gait gait = optimized(c);
  // 60 s of walk at a 0.1 ms step: 600 000 physics steps, several seconds of CPU
  const json body = {{"half_steps", 40}, {"timestep", 1e-4}, {"max_time", 60}};
  const std::string id = submit(c, body, path_of(gait.id, "/simulations"))["id"];
  // running, with the simulation's own progress: simulated time and half steps
  json seen;
  const auto until = std::chrono::steady_clock::now() + 60s;
  while (std::chrono::steady_clock::now() < until) {
    seen = get_job(c, id);
    if (seen["status"] != "queued" && seen["status"] != "running") break;
    if (seen["progress"].is_object() && seen["progress"].value("simulated_time", 0.0) > 0) break;
    std::this_thread::sleep_for(20ms);
  }
  ASSERT_EQ(seen["status"], "running") << seen.dump();
  EXPECT_EQ(seen["progress"]["half_steps_requested"], 40);
  EXPECT_GE(seen["progress"]["half_steps_completed"].get<int>(), 0);
  EXPECT_LT(seen["progress"]["simulated_time"].get<double>(), 60.0);
  auto res = c.Post(path_of(id, "/cancel").c_str());
  ASSERT_TRUE(res);
  EXPECT_EQ(res->status, 202) << res->body;
  const json end = wait_for(c, id, {"cancelled", "succeeded", "failed"}, 30s);
  EXPECT_EQ(end["status"], "cancelled") << end.dump();
  EXPECT_EQ(end["error"], "cancelled by request");
  expect_problem(c.Get(path_of(id, "/result").c_str()), 409);
  expect_problem(c.Get(path_of(id, "/animation.gif").c_str()), 409);
  // the server goes on: a short simulation afterwards succeeds
  const std::string next = submit(c, {{"half_steps", 2}}, path_of(gait.id, "/simulations"))["id"];
  EXPECT_EQ(wait_for(c, next, {"succeeded", "failed"}, 60s)["result_summary"]["half_steps_completed"], 2);
}

}  // namespace
}  // namespace gaitsynth::server::test
