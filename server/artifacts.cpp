#include "server/artifacts.hpp"

#include <malloc.h>

#include <cmath>
#include <cstdio>
#include <ctime>
#include <set>

#include "engine/io/documents.hpp"
#include "engine/io/trajectory_text.hpp"
#include "server/artifact_bodies.hpp"
#include "server/http_util.hpp"
#include "server/log.hpp"

#ifdef GAITSYNTH_HAS_RENDER
#include "render/render.hpp"
#endif

namespace gaitsynth::server {

using json = nlohmann::json;

namespace {

std::string key_number(double v) { return io::exact_number_text(v); }

// The job's stored result document, or why there is none.
StoredResult require_result(Storage& storage, const JobRecord& job) {
  switch (job.status) {
    case JobStatus::kQueued:
    case JobStatus::kRunning:
      throw ApiError(409, "not_ready", "job " + job.id + " is " + to_string(job.status) + "; its result is not ready yet");
    case JobStatus::kFailed:
    case JobStatus::kCancelled:
      throw ApiError(409, "no_result", "job " + job.id + " " + to_string(job.status) + " (" + job.error + "); it has no result");
    case JobStatus::kSucceeded: break;
  }
  auto stored = storage.result(job.id);
  if (!stored) throw not_found("job " + job.id + " has no stored result");
  return *stored;
}

// The gait a trajectory or image is drawn from: the job's, or point k of a sweep.
io::StoredGait gait_of(const json& doc, const JobRecord& job, const std::optional<int>& point) {
  json gait_doc;
  if (job.kind == JobKind::kSweep) {
    const json& points = doc.at("points");
    if (!point)
      throw bad_field("point", "required for a sweep: the index of a speed, 0 to " + std::to_string(points.size() - 1));
    if (*point >= static_cast<int>(points.size()))
      throw not_found("point " + std::to_string(*point) + " does not exist; the sweep has " +
                      std::to_string(points.size()) + " points");
    gait_doc = points[*point];
  } else {
    if (point) throw bad_field("point", "only for sweeps; job " + job.id + " optimized a single speed");
    gait_doc = doc;
  }
  io::StoredGait gait;
  try {
    gait = io::result_from_json(gait_doc);
  } catch (const io::DocumentError& e) {
    throw ApiError(500, "stored_result_invalid", std::string("the stored result cannot be read: ") + e.what());
  }
  if (!gait.result.defined)
    throw ApiError(409, "undefined_gait", "the gait of job " + job.id + (point ? " at point " + std::to_string(*point) : "") +
                                              " is undefined (no half step exists there); it has no trajectory");
  return gait;
}

double thread_cpu_s() {
  timespec ts{};
  ::clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

std::string point_key(const std::optional<int>& point) { return point ? std::to_string(*point) : "-"; }

// The pieces a streamed trajectory is sent in: large enough that a piece is many TCP segments,
// small enough that a slow reader holds little.
constexpr std::size_t kStreamedPieceBytes = 64 * 1024;

Trajectory sample(const io::StoredGait& gait, int half_steps, double dt, const RequestLimits& limits) {
  check_sample_count(half_steps, dt, gait.result.ss_duration + gait.result.ds_duration, limits);
  return io::trajectory_of(gait, half_steps, dt);
}

#ifdef GAITSYNTH_HAS_RENDER
// what a gait's images may be refused for
const std::set<std::string> kGaitImageFields = {"width", "height", "frame", "frames", "plot", "half_steps", "dt"};
#endif

[[maybe_unused]] [[noreturn]] void no_render() {
  throw ApiError(501, "render_unavailable", "this gaitsynth was built without the render layer; images are not available");
}

}  // namespace

// --- render threads --------------------------------------------------------------------------

RenderPool::RenderPool(int threads, int max_waiting, Metrics* metrics) : max_waiting_(max_waiting), metrics_(metrics) {
  for (int i = 0; i < threads; ++i)
    threads_.emplace_back([this] {
      while (true) {
        std::packaged_task<std::string()> task;
        {
          std::unique_lock lock(mutex_);
          cv_.wait(lock, [&] { return stop_ || !tasks_.empty(); });
          if (stop_ && tasks_.empty()) return;
          task = std::move(tasks_.front());
          tasks_.pop_front();
        }
        task();
      }
    });
}

RenderPool::~RenderPool() {
  {
    std::lock_guard lock(mutex_);
    stop_ = true;
  }
  cv_.notify_all();
  for (std::thread& t : threads_) t.join();
}

std::string RenderPool::run(std::function<std::string()> task) {
  std::future<std::string> future;
  {
    std::lock_guard lock(mutex_);
    if (static_cast<int>(tasks_.size()) >= max_waiting_) {
      ApiError e(503, "render_busy", "too many images are being drawn; try again shortly");
      e.retry_after_s = 2;
      throw e;
    }
    std::packaged_task<std::string()> packaged([this, task = std::move(task)] {
      const double cpu = thread_cpu_s();
      std::string out = task();
      if (metrics_) metrics_->artifact_cpu("render", thread_cpu_s() - cpu);
      return out;
    });
    future = packaged.get_future();
    tasks_.push_back(std::move(packaged));
  }
  cv_.notify_one();
  return future.get();
}

// --- artefacts -------------------------------------------------------------------------------

Artifacts::Artifacts(Storage& storage, const ServerConfig& config, ArtifactCache& cache, Metrics* metrics)
    : storage_(storage), config_(config), cache_(cache), metrics_(metrics),
      renders_(config.render_threads, 4 * config.render_threads + 4, metrics) {}

bool Artifacts::images_available() {
#ifdef GAITSYNTH_HAS_RENDER
  return true;
#else
  return false;
#endif
}

std::shared_ptr<const CachedBody> Artifacts::result(const JobRecord& job) {
  const std::string key = job.id + "/result";
  if (auto hit = cache_.get(key)) return hit;
  StoredResult stored = require_result(storage_, job);
  auto body = std::make_shared<const CachedBody>(CachedBody{std::move(stored.document), "application/json", stored.etag});
  cache_.put(key, body);
  return body;
}

ArtifactBody Artifacts::trajectory(const JobRecord& job, const TrajectoryQuery& q) {
  const std::string key = job.id + "/trajectory/" + point_key(q.point) + "/" + std::to_string(q.half_steps) + "/" +
                          key_number(q.dt) + (q.csv ? "/csv" : "/json");
  if (auto hit = cache_.get(key)) return hit;
  const StoredResult stored = require_result(storage_, job);
  const json doc = parse_stored(stored.document);
  const io::StoredGait gait = gait_of(doc, job, q.point);
  const double samples = expected_samples(q.half_steps, q.dt, gait.result.ss_duration + gait.result.ds_duration);
  const char* content_type = q.csv ? "text/csv; charset=utf-8" : "application/json";
  if (samples > kStreamedSamples) {
    check_sample_count(q.half_steps, q.dt, gait.result.ss_duration + gait.result.ds_duration, config_.limits);
    // The samples are made on the first piece, so a revalidation (304) samples nothing, and cached
    // in their compact form, shared by every response sending them: concurrent readers sample once.
    auto body = std::make_shared<StreamedBody>();
    body->content_type = content_type;
    body->etag = strong_etag(stored.etag + "|" + key);
    // one set of samples for the JSON and the CSV
    const std::string samples_key = job.id + "/trajectory/" + point_key(q.point) + "/" + std::to_string(q.half_steps) +
                                    "/" + key_number(q.dt) + "/samples";
    body->next_piece = [this, gait, q, samples_key, writer = std::shared_ptr<io::TrajectoryTextWriter>()](std::string& piece) mutable {
      const double cpu = thread_cpu_s();
      if (!writer) {
        const auto held = cache_.get_or_compute(samples_key, [&] {
          Trajectory sampled = sample(gait, q.half_steps, q.dt, config_.limits);
          sampled.samples.shrink_to_fit();
          auto trajectory = std::make_shared<const Trajectory>(std::move(sampled));
          CachedBody b;
          b.held_bytes = trajectory->samples.capacity() * sizeof(TrajectorySample);
          b.held = trajectory;
          return b;
        });
        writer = std::make_shared<io::TrajectoryTextWriter>(std::static_pointer_cast<const Trajectory>(held->held),
                                                            gait.request.robot,
                                                            q.csv ? io::TrajectoryFormat::kCsv : io::TrajectoryFormat::kJson);
      }
      const bool more = writer->next(piece, kStreamedPieceBytes);
      if (!more) writer.reset();
      if (metrics_) metrics_->artifact_cpu("trajectory", thread_cpu_s() - cpu);
      return more;
    };
    return body;
  }
  auto body = cache_.get_or_compute(key, [&] {
    const double cpu = thread_cpu_s();
    const Trajectory traj = sample(gait, q.half_steps, q.dt, config_.limits);
    CachedBody out = q.csv ? body_of(io::trajectory_to_csv(traj), content_type)
                           : body_of(io::trajectory_to_json(traj, gait.request.robot)
                                         .dump(-1, ' ', false, json::error_handler_t::replace),
                                     content_type);
    if (metrics_) metrics_->artifact_cpu("trajectory", thread_cpu_s() - cpu);
    return out;
  });
  // a body near the streaming threshold leaves its larger temporaries (the JSON tree) freed but
  // kept by the allocator; hand them back
  if (body->body.size() > (2u << 20)) ::malloc_trim(0);
  return body;
}

std::shared_ptr<const CachedBody> Artifacts::animation(const JobRecord& job, const ImageQuery& q) {
#ifdef GAITSYNTH_HAS_RENDER
  const std::string key = job.id + "/animation/" + point_key(q.point) + "/" + std::to_string(q.width) + "x" +
                          std::to_string(q.height) + "/" + std::to_string(q.half_steps) + "/" + key_number(q.dt);
  if (auto hit = cache_.get(key)) return hit;
  const json doc = parse_stored(require_result(storage_, job).document);
  const io::StoredGait gait = gait_of(doc, job, q.point);
  const render::RenderOptions options = image_options(q);
  return cache_.get_or_compute(key, [&] {
    const json traj = io::trajectory_to_json(sample(gait, q.half_steps, q.dt, config_.limits), gait.request.robot);
    return body_of(renders_.run([&] { return rendered([&] { return render::render_gif(traj, options); }, kGaitImageFields); }),
                   "image/gif");
  });
#else
  (void)job, (void)q;
  no_render();
#endif
}

std::shared_ptr<const CachedBody> Artifacts::frame(const JobRecord& job, int index, const ImageQuery& q) {
#ifdef GAITSYNTH_HAS_RENDER
  const std::string key = job.id + "/frame/" + std::to_string(index) + "/" + point_key(q.point) + "/" +
                          std::to_string(q.width) + "x" + std::to_string(q.height) + "/" + std::to_string(q.half_steps) +
                          "/" + key_number(q.dt);
  if (auto hit = cache_.get(key)) return hit;
  const json doc = parse_stored(require_result(storage_, job).document);
  const io::StoredGait gait = gait_of(doc, job, q.point);
  const render::RenderOptions options = image_options(q);
  const Trajectory sampled = sample(gait, q.half_steps, q.dt, config_.limits);
  if (index < 0 || static_cast<std::size_t>(index) >= sampled.samples.size())
    throw not_found("frame " + std::to_string(index) + " does not exist; this trajectory has " +
                    std::to_string(sampled.samples.size()) + " frames (0 to " +
                    std::to_string(sampled.samples.size() - 1) + ")");
  return cache_.get_or_compute(key, [&] {
    const json traj = io::trajectory_to_json(sampled, gait.request.robot);
    return body_of(renders_.run([&] {
                     return rendered([&] { return render::render_frame_png(traj, static_cast<std::size_t>(index), options); }, kGaitImageFields);
                   }),
                   "image/png");
  });
#else
  (void)job, (void)index, (void)q;
  no_render();
#endif
}

std::shared_ptr<const CachedBody> Artifacts::plot(const JobRecord& job, const std::string& name, const ImageQuery& q) {
#ifdef GAITSYNTH_HAS_RENDER
  bool known = false;
  for (const std::string& n : render::plot_names()) known = known || n == name;
  std::string names;
  for (const std::string& n : render::plot_names()) names += (names.empty() ? "" : ", ") + n;
  if (!known) throw not_found("there is no plot \"" + name + "\"; the plots are " + names);
  const bool sweep_plot = render::plot_takes_sweep(name);
  if (sweep_plot && job.kind != JobKind::kSweep)
    throw not_found("plot " + name + " is drawn for sweeps only; job " + job.id + " optimized a single speed");
  if (sweep_plot && q.point) throw bad_field("point", "not used by plot " + name + " (it shows every speed)");
  const std::string key = job.id + "/plot/" + name + "/" + point_key(q.point) + "/" + std::to_string(q.width) + "x" +
                          std::to_string(q.height) + "/" + std::to_string(q.half_steps) + "/" + key_number(q.dt);
  if (auto hit = cache_.get(key)) return hit;
  const json doc = parse_stored(require_result(storage_, job).document);
  if (sweep_plot) {
    render::RenderOptions options;
    options.width = q.width;
    options.height = q.height;
    try {
      render::validate(options);
    } catch (const render::FieldError& e) {
      throw bad_field(e.field(), e.what());
    }
    return cache_.get_or_compute(key, [&] {
      return body_of(renders_.run([&] { return rendered([&] { return render::render_plot_png(name, doc, options); }, kGaitImageFields); }),
                     "image/png");
    });
  }
  const io::StoredGait gait = gait_of(doc, job, q.point);
  const render::RenderOptions options = image_options(q);
  return cache_.get_or_compute(key, [&] {
    const json traj = io::trajectory_to_json(sample(gait, q.half_steps, q.dt, config_.limits), gait.request.robot);
    return body_of(renders_.run([&] { return rendered([&] { return render::render_plot_png(name, traj, options); }, kGaitImageFields); }),
                   "image/png");
  });
#else
  (void)job, (void)name, (void)q;
  no_render();
#endif
}

}  // namespace gaitsynth::server
