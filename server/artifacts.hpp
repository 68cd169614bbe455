// What a finished job offers besides its document: the stored result, trajectories (JSON, CSV)
// re-sampled from it, and, with the render layer, the animation, frames and plots. Everything is
// derived from the stored result only, computed on demand, cached (cache.hpp) and served with a
// strong ETag. Images are drawn on a small pool of render threads, each owning a GL context.
#pragma once

#include <condition_variable>
#include <deque>
#include <functional>
#include <future>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "server/cache.hpp"
#include "server/config.hpp"
#include "server/job.hpp"
#include "server/requests.hpp"
#include "server/storage.hpp"

// The render layer is a separate CMake target; use it when its header is there (it is linked
// into gaitsynth_server whenever render/ has sources).
#if !defined(GAITSYNTH_HAS_RENDER) && __has_include("render/render.hpp")
#define GAITSYNTH_HAS_RENDER 1
#endif

namespace gaitsynth::server {

class RenderPool {
 public:
  // `metrics`, when given, counts the CPU time of each drawing.
  RenderPool(int threads, int max_waiting, Metrics* metrics = nullptr);
  ~RenderPool();
  // Runs `task` on a render thread and waits for it. Throws ApiError 503 when too many wait.
  std::string run(std::function<std::string()> task);

 private:
  std::mutex mutex_;
  std::condition_variable cv_;
  std::deque<std::packaged_task<std::string()>> tasks_;
  std::vector<std::thread> threads_;
  int max_waiting_;
  Metrics* metrics_;
  bool stop_ = false;
};

// A simulation job's images draw every sample: half_steps, dt and point are refused (400 naming it).
void reject_gait_image_parameters(const QueryParams& params);

class Artifacts {
 public:
  // `metrics`, when given, counts the CPU time of sampling trajectories and drawing images.
  Artifacts(Storage& storage, const ServerConfig& config, ArtifactCache& cache, Metrics* metrics = nullptr);

  static bool images_available();

  // Each throws ApiError: 409 when the job has no (defined) result, 400 for bad options,
  // 404 for a frame or plot that does not exist.
  std::shared_ptr<const CachedBody> result(const JobRecord& job);
  // Up to about kStreamedSamples samples the text is made whole and cached; beyond, it is streamed
  // (never held whole, never cached: docs/api.md §2).
  ArtifactBody trajectory(const JobRecord& job, const TrajectoryQuery& query);
  static constexpr long kStreamedSamples = 2000;
  std::shared_ptr<const CachedBody> animation(const JobRecord& job, const ImageQuery& query);
  std::shared_ptr<const CachedBody> frame(const JobRecord& job, int index, const ImageQuery& query);
  std::shared_ptr<const CachedBody> plot(const JobRecord& job, const std::string& name, const ImageQuery& query);
  // Runs a drawing on the render threads (the study plots, server/study_routes.cpp).
  std::string draw(std::function<std::string()> task) { return renders_.run(std::move(task)); }

  // Simulation jobs, MuJoCo models and virtual constraints (server/simulation_artifacts.cpp). A
  // simulation's animation and plots are 404 for other jobs; its model.xml is the plant it ran on.
  std::shared_ptr<const CachedBody> simulation_animation(const JobRecord& job, const ImageQuery& query);
  std::shared_ptr<const CachedBody> simulation_plot(const JobRecord& job, const std::string& name, const ImageQuery& query);
  std::shared_ptr<const CachedBody> virtual_constraints(const JobRecord& job);
  std::shared_ptr<const CachedBody> model_xml(const JobRecord& job, const RequestLimits& limits);
  static std::shared_ptr<const CachedBody> rabbit_model_xml();

 private:
  Storage& storage_;
  const ServerConfig& config_;
  ArtifactCache& cache_;
  Metrics* metrics_;
  RenderPool renders_;
};

}  // namespace gaitsynth::server
