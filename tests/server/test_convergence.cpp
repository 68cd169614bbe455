// The convergence history kept with a job: bounded, in order, counting evaluations across the
// restarts of a sweep, ending at the latest report.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "server/convergence.hpp"

namespace gaitsynth::server {
namespace {

Progress report(long evaluations, double criterion, double violation = 0, int level = 5) {
  Progress p;
  p.evaluations = evaluations;
  p.criterion = criterion;
  p.max_violation = violation;
  p.level = level;
  return p;
}

TEST(ConvergenceHistory, KeepsEveryReportWhileFew) {
  ConvergenceHistory h;
  for (long e = 1; e <= 50; ++e) h.add(report(e, 1000.0 / e));
  h.add(report(50, 1.0));  // the same evaluation again adds nothing
  const auto j = h.to_json();
  ASSERT_EQ(j.size(), 50u);
  EXPECT_EQ(j[0][0], 1);
  EXPECT_DOUBLE_EQ(j[9][1].get<double>(), 100.0);
  EXPECT_EQ(j[49][0], 50);
  EXPECT_EQ(j[49][3], 5);
}

TEST(ConvergenceHistory, StaysBoundedAndSpansTheWholeRun) {
  ConvergenceHistory h;
  const long n = 10000;
  for (long e = 1; e <= n; ++e) h.add(report(e, static_cast<double>(n - e)));
  const auto j = h.to_json();
  EXPECT_LE(j.size(), ConvergenceHistory::kMaxPoints + 1);
  EXPECT_GE(j.size(), ConvergenceHistory::kMaxPoints / 2);
  EXPECT_EQ(j.front()[0], 1);
  EXPECT_EQ(j.back()[0], n);  // the latest report is always kept
  EXPECT_DOUBLE_EQ(j.back()[1].get<double>(), 0.0);
  // evenly thinned: increasing, no gap wider than twice the typical one
  long widest = 0;
  for (std::size_t i = 1; i < j.size(); ++i) {
    const long gap = j[i][0].get<long>() - j[i - 1][0].get<long>();
    EXPECT_GT(gap, 0);
    widest = std::max(widest, gap);
  }
  EXPECT_LE(widest, 2 * n / static_cast<long>(ConvergenceHistory::kMaxPoints / 2));
}

TEST(ConvergenceHistory, CountsOnAcrossRestartsAndWritesUndefinedAsNull) {
  ConvergenceHistory h;
  h.add(report(10, 5.0));
  h.add(report(20, 4.0));
  h.add(report(3, std::numeric_limits<double>::quiet_NaN(), 0.5, 0));  // the next speed of a sweep
  const auto j = h.to_json();
  ASSERT_EQ(j.size(), 3u);
  EXPECT_EQ(j[2][0], 23);
  EXPECT_TRUE(j[2][1].is_null());
  EXPECT_DOUBLE_EQ(j[2][2].get<double>(), 0.5);
  EXPECT_EQ(j[2][3], 0);
}

}  // namespace
}  // namespace gaitsynth::server
