// `gaitsynth.virtual_constraints/1` (docs/virtual-constraints.md): the gait's joint references as
// functions of the phase variable, for controllers written without this code.
#pragma once

#include "engine/io/documents.hpp"
#include "engine/virtual_constraints.hpp"

namespace gaitsynth::io {

inline constexpr const char* kVirtualConstraintsSchema = "gaitsynth.virtual_constraints/1";

json virtual_constraints_to_json(const VirtualConstraints& vc);
// The references of a stored gait (the verification evaluator, exact friction law).
VirtualConstraints virtual_constraints_of(const StoredGait& gait, double table_dt = 0.002);

}  // namespace gaitsynth::io
