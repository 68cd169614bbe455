#include "engine/io/trajectory_text.hpp"

#include <stdexcept>
#include <utility>

#include "engine/io/documents.hpp"

namespace gaitsynth::io {

namespace {

std::string dumped(const json& doc) { return doc.dump(-1, ' ', false, json::error_handler_t::replace); }

}  // namespace

TrajectoryTextWriter::TrajectoryTextWriter(std::shared_ptr<const Trajectory> trajectory, const Robot& robot,
                                           TrajectoryFormat format)
    : trajectory_(std::move(trajectory)), format_(format) {
  if (format_ == TrajectoryFormat::kCsv) {
    head_ = trajectory_csv_header();
    return;
  }
  // The header document with an empty sample array, cut where the samples go: its other fields
  // (robot, limits) hold no key "samples", so the marker occurs exactly once.
  const std::string text = dumped(trajectory_header_to_json(*trajectory_, robot));
  static constexpr std::string_view kMarker = "\"samples\":[]";
  const std::size_t at = text.find(kMarker);
  if (at == std::string::npos || text.find(kMarker, at + 1) != std::string::npos)
    throw std::logic_error("trajectory header: the samples marker is not there exactly once");
  head_ = text.substr(0, at + kMarker.size() - 1);
  tail_ = text.substr(at + kMarker.size() - 1);
}

void TrajectoryTextWriter::append_sample(std::string& out, const TrajectorySample& sample) const {
  if (format_ == TrajectoryFormat::kCsv) return append_trajectory_csv_row(out, sample);
  if (next_sample_ > 0) out += ',';
  out += dumped(trajectory_sample_to_json(sample));
}

bool TrajectoryTextWriter::next(std::string& out, std::size_t min_bytes) {
  const std::size_t start = out.size();
  const auto& samples = trajectory_->samples;
  while (out.size() - start < min_bytes || out.size() == start) {
    switch (stage_) {
      case Stage::kHead:
        out += head_;
        stage_ = Stage::kSamples;
        break;
      case Stage::kSamples:
        if (next_sample_ < samples.size()) {
          append_sample(out, samples[next_sample_]);
          ++next_sample_;
        } else {
          stage_ = Stage::kTail;
        }
        break;
      case Stage::kTail:
        out += tail_;
        stage_ = Stage::kDone;
        break;
      case Stage::kDone: return out.size() > start;
    }
  }
  return true;
}

}  // namespace gaitsynth::io
