// The trajectory document as text written a piece at a time (docs/api.md §2 and the Trajectory
// CSV), so that a server can send a long trajectory without ever holding its whole text or its
// JSON tree: the samples stay in their compact binary form and each is printed when the previous
// piece has gone out. The pieces joined are byte for byte `trajectory_to_json(...).dump()` (JSON) or
// `trajectory_to_csv(...)` (CSV).
#pragma once

#include <cstddef>
#include <memory>
#include <string>

#include "engine/robot.hpp"
#include "engine/trajectory.hpp"

namespace gaitsynth::io {

enum class TrajectoryFormat { kJson, kCsv };

class TrajectoryTextWriter {
 public:
  TrajectoryTextWriter(std::shared_ptr<const Trajectory> trajectory, const Robot& robot, TrajectoryFormat format);

  // Appends the next piece to `out`: whole samples until at least `min_bytes` were appended or
  // the document ends. Returns false once the document is complete (nothing more to append).
  bool next(std::string& out, std::size_t min_bytes);
  bool finished() const { return stage_ == Stage::kDone; }

 private:
  enum class Stage { kHead, kSamples, kTail, kDone };
  void append_sample(std::string& out, const TrajectorySample& sample) const;

  std::shared_ptr<const Trajectory> trajectory_;
  TrajectoryFormat format_;
  std::string head_, tail_;  // the text before the first and after the last sample
  std::size_t next_sample_ = 0;
  Stage stage_ = Stage::kHead;
};

}  // namespace gaitsynth::io
