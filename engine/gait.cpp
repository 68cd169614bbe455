#include "engine/gait.hpp"

#include <cmath>
#include <optional>
#include <stdexcept>
#include <vector>

#include "engine/root_finding.hpp"
#include "engine/support_phases.hpp"

namespace gaitsynth {

using detail::AD;
using detail::val;

template <class S>
struct NodeBuffers {
  std::vector<detail::SsGeometry<S>> geo;
  std::vector<S> f, f_prime, mass_xg;
  // exact Coulomb law: the sign term 2 Γs τ_smooth per node and joint (in the phase's x), sign(ω)
  std::array<std::vector<S>, 4> ss_cross, ds_cross;
  std::array<std::vector<signed char>, 4> ss_sign, ds_sign;
  std::vector<S> coefficients, antiderivative;
  void resize(int nss, int nds) {
    geo.resize(nss);
    f.assign(nss, S(0));
    f_prime.assign(nss, S(0));
    mass_xg.assign(nss, S(0));
    for (int j = 0; j < 4; ++j) {
      ss_cross[j].assign(nss, S(0));
      ds_cross[j].assign(nds, S(0));
      ss_sign[j].assign(nss, 0);
      ds_sign[j].assign(nds, 0);
    }
    coefficients.assign(std::max(nss, nds), S(0));
    antiderivative.assign(std::max(nss, nds) + 1, S(0));
  }
};

struct EvaluationScratch {
  NodeBuffers<double> values;
  NodeBuffers<AD> duals;
};

namespace {

constexpr double kAlphaOrderMargin = 0.01;  // rad: each phase sweeps at least this much α
constexpr double kFMinFraction = 0.05;      // f ≥ 5 % of M·L² (19)
constexpr double kMinDsDuration = 1e-3;     // s: a double support, however short, lasts


}  // namespace

// The evaluation proper, for S = double (values) and S = AD (values and gradients).
template <class S>
struct GaitEvaluator::Work {
  const GaitEvaluator& ev;
  NodeBuffers<S>& buf;
  Evaluation& out;
  bool gauss_newton = false;  // also the residuals of C_Γ and their 2 JᵀJ (S = AD only)
  int residual = 0;

  // The node's four squared torques enter C_Γ with the factor c (weight · dt/dx / d). Called only
  // when `gauss_newton` is asked for: c is a dual number, not free on the gradient's hot path.
  void add_residuals(const Vec4<S>& tau_motor, const S& c) {
    if constexpr (!std::is_same_v<S, double>) {
      using std::sqrt;
      const S root = sqrt(c);
      for (int j = 0; j < 4; ++j) {
        const S r = root * tau_motor[j];
        out.residuals[residual++] = r.value();
        out.gauss_newton.noalias() += 2.0 * r.derivatives() * r.derivatives().transpose();
      }
    }
  }

  static Parameters values_of(const Eigen::Matrix<S, kParameterCount, 1>& p) {
    Parameters v;
    for (int i = 0; i < kParameterCount; ++i) v[i] = val(p[i]);
    return v;
  }

  void put(int row, const S& v) {
    if constexpr (std::is_same_v<S, double>) {
      out.g[row] = v;
    } else {
      out.g[row] = v.value();
      out.jacobian.row(row) = v.derivatives().transpose();
    }
  }

  void joint_stops(Group first_group, int node, const Vec5<S>& q) {
    const JointStops& js = ev.limits_.joint_stops;
    const S angle[4] = {q[1], q[2], S(q[2] - q[3]), q[4]};
    const double lo[4] = {js.knee_min, js.hip_min, js.hip_min, js.knee_min};
    const double hi[4] = {js.knee_max, js.hip_max, js.hip_max, js.knee_max};
    for (int j = 0; j < 4; ++j) {
      const int row = ev.first_row(Group(first_group + j)) + 2 * node;
      put(row, angle[j] - hi[j]);
      put(row + 1, lo[j] - angle[j]);
    }
  }

  // template (20) and joint rate rows for one node (SS nodes first, then DS nodes)
  void motor_rows(int node, const detail::NodeState<S>& st) {
    const Limits& lim = ev.limits_;
    const double torque_scale = std::max(lim.max_torque(0.0), 1e-9);
    for (int j = 0; j < 4; ++j) {
      const S abs_rate = val(st.omega[j]) >= 0 ? st.omega[j] : S(-st.omega[j]);
      const S cap = template_torque(ev.limits_.torque_template, abs_rate, val(abs_rate));
      const int row = ev.first_row(Group(kTorqueLeg1Knee + j)) + 2 * node;
      put(row, (st.tau_motor[j] - cap) / torque_scale);
      put(row + 1, (-st.tau_motor[j] - cap) / torque_scale);
      const int rate_row = ev.first_row(Group(kRateLeg1Knee + j)) + 2 * node;
      put(rate_row, (st.omega[j] - lim.max_joint_rate) / lim.max_joint_rate);
      put(rate_row + 1, (-st.omega[j] - lim.max_joint_rate) / lim.max_joint_rate);
    }
  }

  // Stores the sign term of node k (scaled by `jac`, the dt/dx of the phase) and returns the
  // smooth rest of τ_mᵀτ_m·jac.
  S split_node(std::array<std::vector<S>, 4>& cross, std::array<std::vector<signed char>, 4>& sign, int k,
               const detail::NodeState<S>& st, const S& jac) const {
    const ModelConstants& m = ev.model_;
    S smooth = S(0);
    for (int j = 0; j < 4; ++j) {
      const double w = val(st.omega[j]);
      const signed char sg = w > 0 ? 1 : (w < 0 ? -1 : 0);
      const double gs = m.coulomb[j];
      const S tau_smooth = st.tau_motor[j] - gs * sg;
      cross[j][k] = 2.0 * gs * tau_smooth * jac;
      sign[j][k] = sg;
      smooth += (tau_smooth * tau_smooth + gs * gs) * jac;
    }
    return smooth;
  }

  // ∫_{-1}^{1} a(x) sign(ω(x)) dx: the Chebyshev interpolant of a integrated piece by piece between
  // the zero crossings of ω, located on `rate` (values, find_root) between nodes whose signs
  // differ. `root(x)` returns the crossing as a function of p (a Newton step of ω = 0 in S), so the
  // gradient includes the crossings' motion.
  template <class Rate, class Root>
  S split_integral(const ChebyshevRule& rule, const std::vector<S>& a, const std::vector<signed char>& sign,
                   Rate&& rate, Root&& root) {
    const int n = rule.nodes();
    S* c = buf.coefficients.data();
    S* anti = buf.antiderivative.data();
    for (int i = 0; i < n; ++i) {
      S v = S(0);
      for (int k = 0; k < n; ++k) v += rule.to_coefficients()(i, k) * a[k];
      c[i] = v;
    }
    chebyshev_integral(c, n, anti);
    auto A = [&](const auto& x) { return chebyshev_series(anti, n + 1, x); };
    const Eigen::VectorXd& x = rule.x();
    int k0 = 0;
    while (k0 < n - 1 && sign[k0] == 0) ++k0;
    double s = sign[k0] >= 0 ? 1.0 : -1.0;
    S start = S(1.0), total = S(0);
    for (int k = k0; k + 1 < n; ++k) {
      if (sign[k + 1] == 0 || (sign[k + 1] > 0) == (s > 0)) continue;
      const double at = find_root(rate, x[k], rate(x[k]), x[k + 1], rate(x[k + 1]), 1e-15);
      const S crossing = root(at);
      total += s * (A(start) - A(crossing));
      start = crossing;
      s = -s;
    }
    return total + s * (A(start) - A(-1.0));
  }

  // Joint j's SS rate has the sign of −dδ/ds (ω = −(dδ/ds)·α̇/Δα with α̇/Δα > 0), δ the paper's
  // joint variable (δ1, δ2, δ2 − δ3, δ4); returns −dδ/ds and its s-derivative.
  template <class T>
  static T ss_rate_sign(const detail::GaitShape<T>& g, int j, double s, double* ds = nullptr) {
    T v, d1, d2;
    g.ss_delta[j == 2 ? 1 : j].eval_at(s, v, d1, d2);
    if (j == 2) {
      T v3, d13, d23;
      g.ss_delta[2].eval_at(s, v3, d13, d23);
      d1 -= d13;
      d2 -= d23;
    }
    if (ds) *ds = -val(d2);
    return -d1;
  }

  void run(const Eigen::Matrix<S, kParameterCount, 1>& p) {
    const ModelConstants& m = ev.model_;
    const Limits& lim = ev.limits_;
    const EvaluationSettings& set = ev.settings_;
    const double weight = m.mass * m.gravity;
    const double leg = m.femur + m.tibia;
    const double f_ref = m.mass * leg * leg;

    const detail::GaitShape<S> g = detail::build_shape(m, lim, p, set.transitions == Transitions::kSmooth);

    // level 0: the three configurations exist, α decreases over both phases
    put(ev.first_row(kReachConfigurations) + 0, g.reach_ids);
    put(ev.first_row(kReachConfigurations) + 1, g.reach_fds);
    put(ev.first_row(kReachConfigurations) + 2, g.reach_int);
    put(ev.first_row(kAlphaOrder) + 0, g.alpha_fss - g.alpha_iss + kAlphaOrderMargin);
    put(ev.first_row(kAlphaOrder) + 1, g.alpha_fds - g.alpha_ids + kAlphaOrderMargin);
    put(ev.first_row(kDsDuration), (kMinDsDuration - p[kDoubleSupportDuration]) / 0.1);

    // ---- single support: geometry at the Chebyshev nodes in α --------------------------------
    const ChebyshevRule& rs = *ev.ss_rule_;
    const int nss = rs.nodes();
    for (int k = 0; k < nss; ++k) {
      const double s = 0.5 * (1.0 - rs.x()[k]);
      detail::ss_geometry(m, g, s, buf.geo[k]);
      detail::ss_momentum_terms(m, buf.geo[k], buf.f[k], buf.f_prime[k], buf.mass_xg[k]);
      joint_stops(kStopsSsDelta1, k, buf.geo[k].q);
      put(ev.first_row(kFPositiveSs) + k, (kFMinFraction * f_ref - buf.f[k]) / f_ref);
    }
    const S half = -0.5 * g.ss_dalpha;  // dα/dx
    const S sigma_iss = buf.f[0] * g.alpha_dot_iss;
    const S sigma_iss2 = sigma_iss * sigma_iss;
    S ss_time = S(0), ss_cost = S(0), alpha_dot_end = S(0);
    // Exact Coulomb law (values only): τ_m² = τ_s² + 2Γs τ_s sign(ω) + Γs², with τ_s smooth; the
    // sign term is integrated piecewise between the zero crossings of ω (spectral accuracy instead
    // of the first order of a quadrature across the jumps).
    const bool split = set.coulomb_friction && set.friction_smoothing == 0;
    S smooth_cost = S(0);
    detail::NodeState<S> st;
    for (int k = 0; k < nss; ++k) {
      // Φ(α_k) = −2 g ∫_{α_iss}^{α_k} M x_G f dα  (12), spectral cumulative quadrature
      S integral = S(0);
      for (int j = 0; j < nss; ++j) integral += rs.cumulative()(k, j) * (buf.mass_xg[j] * buf.f[j]);
      const S sigma2 = sigma_iss2 - 2.0 * m.gravity * half * integral;
      const S f = buf.f[k];
      const double min_rate = lim.min_alpha_rate;
      put(ev.first_row(kMonotonicSs) + k, (f * f * (min_rate * min_rate) - sigma2) / (f_ref * f_ref));  // (18)
      const S f_safe = val(f) > 1e-3 * f_ref ? f : S(1e-3 * f_ref);
      const S sigma2_safe = val(sigma2) > 1e-12 * f_ref * f_ref ? sigma2 : S(1e-12 * f_ref * f_ref);
      using std::sqrt;
      const S alpha_dot = -sqrt(sigma2_safe) / f_safe;  // (13)
      const S alpha_ddot = -(m.gravity * buf.mass_xg[k] + buf.f_prime[k] * alpha_dot * alpha_dot) / f_safe;  // (14)
      detail::ss_dynamics(m, set, buf.geo[k], alpha_dot, alpha_ddot, st);
      const double w = rs.weights()[k];
      ss_time += w * half / (-alpha_dot);
      ss_cost += w * half * st.tau_motor.squaredNorm() / (-alpha_dot);
      if (gauss_newton) add_residuals(st.tau_motor, w * half / (-alpha_dot) / g.d);
      if (k == nss - 1) alpha_dot_end = alpha_dot;
      if (split) smooth_cost += w * split_node(buf.ss_cross, buf.ss_sign, k, st, S(half / (-alpha_dot)));

      motor_rows(k, st);
      put(ev.first_row(kNormalForceSs) + k, (lim.min_normal_force - st.R1[1]) / weight);
      const double mu = lim.friction_coefficient;
      put(ev.first_row(kFrictionConeSs) + 2 * k, (st.R1[0] - mu * st.R1[1]) / weight);
      put(ev.first_row(kFrictionConeSs) + 2 * k + 1, (-st.R1[0] - mu * st.R1[1]) / weight);
      if (k > 0 && k < nss - 1) {
        // clearance: the swing foot stays above y_max (1 − x²/d²)
        const S x = buf.geo[k].swing_foot[0], y = buf.geo[k].swing_foot[1];
        const double ymax = lim.swing_clearance;
        const double scale = ymax > 0 ? ymax : 0.01;
        put(ev.first_row(kSwingClearance) + k - 1, (ymax * (1.0 - x * x / (g.d * g.d)) - y) / scale);
      }
    }

    if (split) {
      // crossings located on the values, moved with p by one Newton step on ω = 0
      const detail::GaitShape<double> gv = detail::build_shape<double>(m, lim, values_of(p), set.transitions == Transitions::kSmooth);
      ss_cost = smooth_cost;
      for (int j = 0; j < 4; ++j) {
        ss_cost += split_integral(
            rs, buf.ss_cross[j], buf.ss_sign[j], [&](double x) { return ss_rate_sign(gv, j, 0.5 * (1.0 - x)); },
            [&](double x) {
              const double s = 0.5 * (1.0 - x);
              double slope;
              const S rate = ss_rate_sign(g, j, s, &slope);
              return S(1.0 - 2.0 * (s - rate / slope));
            });
      }
      smooth_cost = S(0);
    }

    // ---- double support: Chebyshev nodes in time -----------------------------------------------
    const ChebyshevRule& rd = *ev.ds_rule_;
    const int nds = rd.nodes();
    S ds_cost = S(0);
    Vec5<S> q;
    for (int k = 0; k < nds; ++k) {
      const S t = g.T_ds * (0.5 * (1.0 - rd.x()[k]));
      S reach;
      detail::ds_kinematics(m, lim, g, t, st, q, reach);
      put(ev.first_row(kReachDoubleSupport) + k, reach);
      joint_stops(kStopsDsDelta1, k, q);
      put(ev.first_row(kMonotonicDs) + k, st.alpha_dot + lim.min_alpha_rate);  // (17)
      detail::ds_dynamics(m, lim, set, g.d, st);
      ds_cost += (0.5 * rd.weights()[k]) * g.T_ds * st.tau_motor.squaredNorm();
      if (gauss_newton) add_residuals(st.tau_motor, (0.5 * rd.weights()[k]) * g.T_ds / g.d);
      if (split) smooth_cost += rd.weights()[k] * split_node(buf.ds_cross, buf.ds_sign, k, st, S(0.5 * g.T_ds));
      motor_rows(nss + k, st);
      const int nf = ev.first_row(kNormalForceDs) + 2 * k;
      bool ends_by_construction = true;
      if (g.smooth) {
        // the landing foot's least force rises from zero, the lifting foot's falls to zero
        // (docs/method.md §14): both vanish at their phase change by construction
        const double tau = 0.5 * (1.0 - rd.x()[k]);
        put(nf, (lim.min_normal_force * tau - st.R1[1]) / weight);
        put(nf + 1, (lim.min_normal_force * (1.0 - tau) - st.R2[1]) / weight);
      } else {
        ends_by_construction = false;
        put(nf, (lim.min_normal_force - st.R1[1]) / weight);
        put(nf + 1, (lim.min_normal_force - st.R2[1]) / weight);
      }
      const double mu = lim.friction_coefficient;
      const int fc = ev.first_row(kFrictionConeDs) + 4 * k;
      put(fc + 0, (st.R1[0] - mu * st.R1[1]) / weight);
      put(fc + 1, (-st.R1[0] - mu * st.R1[1]) / weight);
      put(fc + 2, (st.R2[0] - mu * st.R2[1]) / weight);
      put(fc + 3, (-st.R2[0] - mu * st.R2[1]) / weight);
      if (ends_by_construction && (k == 0 || k == nds - 1)) {
        // Smooth transitions: at touch-down (the first node, τ = 0) the front foot's reaction and
        // at lift-off (the last node, τ = 1) the rear foot's are zero by construction
        // (docs/method.md §14). Their rows would be 0 up to rounding, always active with gradients
        // of rounding: they hold, and say so as inactive rows.
        const int foot_rows = k == 0 ? 0 : 1;  // R1 at τ = 0, R2 at τ = 1
        put(nf + foot_rows, S(-1.0));
        put(fc + 2 * foot_rows, S(-1.0));
        put(fc + 2 * foot_rows + 1, S(-1.0));
      }
    }

    if (split) {
      const detail::GaitShape<double> gv = detail::build_shape<double>(m, lim, values_of(p), set.transitions == Transitions::kSmooth);
      auto rate_value = [&](int j, double x) {
        detail::NodeState<double> s2;
        Vec5<double> q2;
        double reach2;
        detail::ds_kinematics(m, lim, gv, gv.T_ds * 0.5 * (1.0 - x), s2, q2, reach2);
        return (m.B.row(j) * s2.thd)(0);
      };
      ds_cost = smooth_cost;
      for (int j = 0; j < 4; ++j) {
        ds_cost += split_integral(
            rd, buf.ds_cross[j], buf.ds_sign[j], [&](double x) { return rate_value(j, x); },
            [&](double x) {
              detail::NodeState<S> s2;
              Vec5<S> q2;
              S reach2;
              detail::ds_kinematics(m, lim, g, S(g.T_ds * (0.5 * (1.0 - x))), s2, q2, reach2);
              S rate = S(0);
              for (int i = 0; i < 5; ++i) rate += m.B(j, i) * s2.thd[i];
              const double h = 1e-6;
              const double slope = (rate_value(j, x + h) - rate_value(j, x - h)) / (2 * h);
              return S(x - rate / slope);
            });
      }
    }

    // ---- equalities, durations, criterion (22), (24) --------------------------------------------
    put(ev.first_row(kSpeed), (g.d - set.speed * (ss_time + g.T_ds)) / leg);
    put(ev.first_row(kSsEndVelocity), alpha_dot_end - g.alpha_dot_fss);
    const S criterion = (ss_cost + ds_cost) / g.d;
    out.criterion = val(criterion);
    out.ss_duration = val(ss_time);
    out.ds_duration = val(g.T_ds);
    if constexpr (!std::is_same_v<S, double>) out.criterion_gradient = criterion.derivatives().transpose();
  }
};

GaitEvaluator::GaitEvaluator(const Robot& robot, const Limits& limits, const EvaluationSettings& settings)
    : robot_(robot),
      limits_(limits),
      settings_(settings),
      model_(robot),
      ss_rule_(ChebyshevRule::shared(settings.ss_intervals)),
      ds_rule_(ChebyshevRule::shared(settings.ds_intervals)) {
  if (settings.ss_intervals % 2 != 0)
    throw std::invalid_argument("ss_intervals must be even (the intermediate configuration is a node)");
  if (limits.torque_template.empty()) throw std::invalid_argument("limits.torque_template is empty");
  const int nss = ss_rule_->nodes(), nds = ds_rule_->nodes();
#define GAITSYNTH_GROUP_ROW(id, name, level, required, kind, constant, per_ss, per_ds, slack)        \
  layout_.groups.push_back({name, level, required, ConstraintKind::kind, layout_.rows,             \
                            (constant) + (per_ss) * nss + (per_ds) * nds, slack, constant, per_ss, per_ds}); \
  layout_.rows += layout_.groups.back().rows;
  GAITSYNTH_CONSTRAINT_GROUPS(GAITSYNTH_GROUP_ROW)
#undef GAITSYNTH_GROUP_ROW
}

Evaluation GaitEvaluator::make_evaluation() const {
  Evaluation e;
  e.g = Eigen::VectorXd::Zero(layout_.rows);
  e.jacobian.setZero(layout_.rows, kParameterCount);
  e.criterion_gradient.setZero();
  e.residuals = Eigen::VectorXd::Zero(4 * (ss_rule_->nodes() + ds_rule_->nodes()));
  e.gauss_newton.setZero();
  e.scratch = std::make_shared<EvaluationScratch>();
  e.scratch->values.resize(ss_rule_->nodes(), ds_rule_->nodes());
  e.scratch->duals.resize(ss_rule_->nodes(), ds_rule_->nodes());
  return e;
}

namespace {
void classify(const ConstraintLayout& layout, Evaluation& e) {
  e.defined = e.computable = true;
  for (const ConstraintGroup& group : layout.groups) {
    if (!group.required_for_evaluation) continue;
    const double worst = e.g.segment(group.first_row, group.rows).maxCoeff();
    if (!(worst <= 0)) e.defined = false;
    if (!(worst <= group.computable_slack)) e.computable = false;
  }
}
}  // namespace

void GaitEvaluator::evaluate(const Parameters& p, Evaluation& out) const {
  Work<double>{*this, out.scratch->values, out}.run(p);
  classify(layout_, out);
}

void GaitEvaluator::evaluate_with_gradient(const Parameters& p, Evaluation& out) const {
  evaluate_dual(p, out, false);
}

void GaitEvaluator::evaluate_with_gauss_newton(const Parameters& p, Evaluation& out) const {
  out.gauss_newton.setZero();
  evaluate_dual(p, out, true);
}

// Forward-mode differentiation: each parameter seeds its own derivative direction.
void GaitEvaluator::evaluate_dual(const Parameters& p, Evaluation& out, bool gauss_newton) const {
  Eigen::Matrix<AD, kParameterCount, 1> pd;
  for (int i = 0; i < kParameterCount; ++i) {
    pd[i].value() = p[i];
    pd[i].derivatives() = Eigen::Matrix<double, kParameterCount, 1>::Unit(i);
  }
  Work<AD> work{*this, out.scratch->duals, out};
  work.gauss_newton = gauss_newton;
  work.run(pd);
  classify(layout_, out);
}

double GaitEvaluator::group_value(const ConstraintGroup& group, const Eigen::VectorXd& g) const {
  const auto seg = g.segment(group.first_row, group.rows);
  return group.kind == ConstraintKind::kEquality ? seg.cwiseAbs().maxCoeff() : seg.maxCoeff();
}

bool GaitEvaluator::feasible(const Evaluation& e) const {
  if (!e.defined || !std::isfinite(e.criterion)) return false;
  for (const ConstraintGroup& g : layout_.groups)
    if (!(group_value(g, e.g) <= kConstraintTolerance)) return false;
  return true;
}

}  // namespace gaitsynth
