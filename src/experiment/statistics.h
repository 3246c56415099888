#pragma once
/// Statistics for paired harvest experiments: the paired difference of two success rates
/// with Newcombe's hybrid score interval, the exact McNemar test, a logistic regression of
/// success on one covariate, and the tolerance it implies. Plain functions on counts and
/// vectors, checked against hand-computed values in tests/experiment/statistics_test.cpp.
#include <cstdint>
#include <string>
#include <vector>

namespace cropsim::experiment {

/// One pair of matched trials (same plants, same random draws): success at the level under
/// test and at the baseline level.
struct PairedOutcome {
  bool level = false;
  bool baseline = false;
};

struct PairedComparison {
  int pairs = 0;
  int both = 0;              // a: success at both
  int only_level = 0;        // b: success at the level only
  int only_baseline = 0;     // c: success at the baseline only
  int neither = 0;           // d
  double level_rate = 0;     // (a + b) / n
  double baseline_rate = 0;  // (a + c) / n
  double difference = 0;     // level − baseline = (b − c) / n
  double lo = 0, hi = 0;     // 95 % interval of the difference (Newcombe 1998, method 10)
  double mcnemar_p = 1;      // exact two-sided McNemar p-value (binomial on b + c discordant)
};
PairedComparison ComparePaired(const std::vector<PairedOutcome>& pairs);

/// Exact two-sided McNemar p-value for b and c discordant pairs: 2·P(X ≤ min(b, c)),
/// X ~ Binomial(b + c, ½), capped at 1; 1 when there are no discordant pairs.
double McNemarExactP(int b, int c);

/// Logistic regression P(y = 1 | x) = 1 / (1 + exp(−(b0 + b1 x))) by iteratively reweighted
/// least squares (Newton on the log-likelihood).
struct LogisticFit {
  int n = 0;
  double b0 = 0, b1 = 0;
  double se_b0 = 0, se_b1 = 0;  // from the inverse Fisher information
  double cov_b0_b1 = 0;
  double log_likelihood = 0;
  int iterations = 0;
  bool converged = false;
  std::string note;  // why it did not converge (separation, no variation), if so
  double Predict(double x) const;
};
LogisticFit FitLogistic(const std::vector<double>& x, const std::vector<int>& y);

/// The largest covariate value at which the fitted success stays within `drop` (0.05: five
/// points) of its value at zero, searched up to x_max; with a 95 % interval from a seeded
/// parametric bootstrap of the coefficients. `reached` is false when the success never drops
/// that far below x_max (then value = x_max and the interval's upper end is x_max too).
struct Tolerance {
  double value = 0;
  double lo = 0, hi = 0;
  bool reached = false;
};
Tolerance ToleranceFromFit(const LogisticFit& fit, double drop, double x_max, uint64_t seed = 2026,
                           int draws = 2000);

}  // namespace cropsim::experiment
