// internal: the milliseconds since a steady-clock instant, for the step timings that
// registration, INC and the policy report (RegistrationResult::time_ms, TwinChoiceReport).
#pragma once

#include <chrono>

namespace adpro::internal {

inline double MsSince(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
}

}  // namespace adpro::internal
