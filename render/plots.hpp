// The paper's figures 4-8 as charts.
#pragma once

#include <vector>

#include "render/chart.hpp"
#include "render/render.hpp"

namespace gaitsynth::render {

// Fig. 4: each motor's torque versus its joint velocity, inside the motor template
// |Γ| ≤ Γmax(|ω|), |ω| ≤ max_joint_rate.
Chart torque_velocity_chart(const GaitScene& scene, const GaitLimits& limits);
// Fig. 5: the normal reaction of each foot while it is on the ground, and the minimum force.
Chart normal_forces_chart(const GaitScene& scene, const GaitLimits& limits);
// Fig. 6: δ1..δ4 (the paper's joint variables, leg 1 being the stance leg, in DS the front leg)
// versus time; the jumps at the phase boundaries are the relabelling of the legs.
Chart joints_chart(const GaitScene& scene);
// Fig. 7: α versus time.
Chart alpha_chart(const GaitScene& scene);
// Each motor's torque over time (the criterion C_Γ integrates its square), broken at the phase
// boundaries where it jumps, with the template's largest torque ±Γmax as reference lines.
Chart torque_time_chart(const GaitScene& scene, const GaitLimits& limits);
// Fig. 8: C_Γ versus speed, one series per sweep (with and without Coulomb friction).
Chart criterion_speed_chart(const std::vector<SweepSeries>& sweeps);

// The template's boundary, closed, in (ω, Γ): the corner (max_joint_rate, Γmax(max_joint_rate))
// and its three mirror images are vertices.
std::vector<Vec2> torque_template_boundary(const GaitLimits& limits);

}  // namespace gaitsynth::render
