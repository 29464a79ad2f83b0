// Nearest-rank percentiles: one definition for the server's status, the load tool and the
// controller, so their numbers mean the same thing.
#pragma once
#include <vector>

namespace adpro {

// The nearest-rank `fraction` quantile of `values` (sorted in place); 0 for an empty vector.
double Percentile(std::vector<double>& values, double fraction);

}  // namespace adpro
