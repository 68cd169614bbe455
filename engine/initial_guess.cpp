#include "engine/initial_guess.hpp"

#include <cmath>
#include <numbers>

#include "engine/root_finding.hpp"
#include "engine/support_phases.hpp"

namespace gaitsynth {

namespace {

// Stance-leg angles (α, δ1) of a leg with its foot at the origin and its hip at `hip`.
void stance_leg_for_hip(const ModelConstants& m, const Vec2<double>& hip, double& alpha, double& delta1) {
  // The leg from hip to foot by inverse geometry, then read as foot→knee, knee→hip directions.
  const detail::LegAngles<double> leg = detail::solve_leg(hip, Vec2<double>(0, 0), m.femur, m.tibia, 0.0);
  const double pi = std::numbers::pi;
  alpha = detail::wrap(leg.tibia + pi);
  const double theta2 = leg.femur + pi;
  delta1 = detail::wrap(theta2 - alpha - pi + pi) - pi;  // δ1 = θ2 − θ1 − π, near −π
}

}  // namespace

Parameters initial_guess(const GaitEvaluator& ev, double speed) {
  const ModelConstants& m = ev.model();
  const double pi = std::numbers::pi;
  const double leg = m.femur + m.tibia;
  const double v = std::clamp(speed, 0.02, 2.0);
  // step length growing with the Froude speed v/√(gL), as walking bipeds' do
  const double froude = v / std::sqrt(ev.model().gravity * leg);
  const double d = leg * (0.14 + 2.2 * froude);
  const double t_ds = 0.1;
  const double reach = 0.985 * leg;  // nearly straight legs: α then tracks the leg's angle
  const double shift = 0.5 * v * t_ds;

  Parameters p = Parameters::Zero();
  p[kDoubleSupportDuration] = t_ds;
  p[kStepLength] = d;
  // DS start: hip behind mid-step; DS end: ahead of it (the hip moves forward during DS).
  const double hip_x_ids = -0.5 * d - shift, hip_x_fds = -0.5 * d + shift;
  const double far = 0.5 * d + shift;
  const double h = std::sqrt(std::max(reach * reach - far * far, 0.25 * leg * leg));
  stance_leg_for_hip(m, {hip_x_ids, h}, p[kAlphaIds], p[kDelta1Ids]);
  stance_leg_for_hip(m, {hip_x_fds, h}, p[kAlphaFds], p[kDelta1Fds]);
  p[kTorsoIds] = p[kTorsoFds] = p[kTorsoInt] = 0.5 * pi - 0.05;
  // mid-stance: the stance leg a little straighter, the swing foot beside it and lifted
  // mid-stance: the stance knee bent 20° (straighter and f(α) nears 0 as the swing leg's
  // momentum cancels the stance leg's); the swing foot at mid-step, lifted above the clearance
  p[kDelta1Int] = -pi + 20.0 * pi / 180.0;
  p[kSwingFootXInt] = 0.0;
  p[kSwingFootYInt] = 1.2 * std::max(ev.limits().swing_clearance, 0.02);
  // velocities: knee still, torso angle constant (θ3 = α + δ1 + δ2 ⇒ δ2* = −1 − δ1*)
  const double alpha_dot = -v / h;
  p[kAlphaDotIss] = alpha_dot;
  p[kAlphaDotFss] = alpha_dot;
  p[kDelta1SlopeIss] = p[kDelta1SlopeFss] = 0.0;
  p[kDelta2SlopeIss] = p[kDelta2SlopeFss] = -1.0;
  make_consistent(ev, p, true);
  return p;
}

bool make_consistent(const GaitEvaluator& ev, Parameters& p, bool fix_speed) {
  Evaluation e = ev.make_evaluation();
  const int row_end = ev.first_row(GaitEvaluator::kSsEndVelocity);
  const int row_speed = ev.first_row(GaitEvaluator::kSpeed);
  const int row_mono = ev.first_row(GaitEvaluator::kMonotonicSs);
  const int n_mono = ev.layout().groups[GaitEvaluator::kMonotonicSs].rows;
  // residual of (22) as a function of α̇_iss; "too slow" (negative) where α̇ would reverse in SS
  auto residual = [&](double alpha_dot_iss) {
    p[kAlphaDotIss] = alpha_dot_iss;
    ev.evaluate(p, e);
    if (e.g.segment(row_mono, n_mono).maxCoeff() > 0) return -1.0;
    return e.g[row_speed];
  };
  if (fix_speed) {
    // Faster starts (more negative α̇_iss) shorten T_ss: bracket the root, then find it.
    double fast = std::min(p[kAlphaDotIss], -1e-3), r_fast = residual(fast);
    for (int i = 0; i < 40 && r_fast < 0; ++i) r_fast = residual(fast *= 1.3);
    double slow = fast, r_slow = r_fast;
    for (int i = 0; i < 60 && r_slow > 0; ++i) r_slow = residual(slow *= 0.85);
    if (r_fast > 0 && r_slow < 0) p[kAlphaDotIss] = find_root(residual, fast, r_fast, slow, r_slow, 1e-14, 1e-12, 80);
  }
  ev.evaluate(p, e);
  if (!e.defined) return false;  // the integrated end velocity means nothing then
  p[kAlphaDotFss] += e.g[row_end];  // α̇_fss := the integrated end velocity (SS ignores α̇_fss)
  ev.evaluate(p, e);
  return e.defined;
}

Parameters perturbed_guess(const GaitEvaluator& ev, const Parameters& p, double size, std::mt19937_64& rng) {
  std::normal_distribution<double> n(0.0, 1.0);
  const Parameters scale = parameter_scales();
  // A random start is only useful where the half step can be computed: draw again (a bounded
  // number of times, then smaller) until it is.
  Parameters q = p;
  for (int attempt = 0; attempt < 20; ++attempt) {
    const double s = size * std::pow(0.7, attempt / 4);
    q = p;
    for (int i = 0; i < kParameterCount; ++i) q[i] += s * scale[i] * n(rng);
    q[kDoubleSupportDuration] = std::max(q[kDoubleSupportDuration], 0.01);
    q[kStepLength] = std::max(q[kStepLength], 0.05);
    if (make_consistent(ev, q, true)) return q;
  }
  return q;
}

}  // namespace gaitsynth
