// URDF in and out (docs/urdf.md): a five-link planar walker written as a URDF becomes a
// `gaitsynth.robot/1` document (plus the limits the URDF gives), and a robot document becomes a URDF
// that imports back to the same numbers. The XML is read by urdfdom (its <transmission> elements,
// which urdfdom does not model, through TinyXML, urdfdom's own XML library); nothing here is seen
// by engine/.
#pragma once

#include <optional>
#include <string>

#include "engine/io/documents.hpp"

namespace gaitsynth::io {

// A URDF that is not one planar five-link chain with identical legs. `path()` is "urdf";
// `element()` names the link or joint at fault (empty when the file itself is not a URDF).
class UrdfError : public DocumentError {
 public:
  UrdfError(std::string element, const std::string& message)
      : DocumentError("urdf", message), element_(std::move(element)) {}
  const std::string& element() const { return element_; }

 private:
  std::string element_;
};

struct UrdfImportOptions {
  std::optional<double> tibia_length;  // m, when the shin ends in no foot frame
  std::optional<double> torso_length;  // m, when the torso has no visual or collision geometry
};

struct UrdfImport {
  Robot robot;
  Limits limits;        // default_limits() with what the URDF gives applied
  json limits_document; // only the limits the URDF gives (`gaitsynth.limits/1`), or null
  json report;          // {"read": [...], "assumed": [...], "ignored": [...]}, one sentence each
};

// Largest URDF accepted (bytes): a five-link walker with meshes named is a few kB.
inline constexpr size_t kMaxUrdfBytes = 1 << 20;

// Throws UrdfError (a DocumentError) naming the link or joint when the URDF cannot be read as the
// model; never crashes on malformed XML.
UrdfImport import_urdf(const std::string& xml, const UrdfImportOptions& options = {});

// {"robot", "limits"? , "report"}: what `gaitsynth robot --from-urdf` prints and the server returns.
json urdf_import_to_json(const UrdfImport& imported);

// The robot and its limits as a URDF: torso, femurs, tibias with inertials and visuals, four
// revolute joints (axis -y, so each joint's position is the joint angle of docs/urdf.md) with limits
// and dynamics, transmissions carrying the reflected rotor inertia, and a fixed foot frame per shin.
std::string export_urdf(const Robot& robot, const Limits& limits);

}  // namespace gaitsynth::io
