#include "adpro/pipeline/policy_keys.h"

namespace adpro {

std::vector<std::string> DifferingPolicyKeys(const PolicyOptions& a, const PolicyOptions& b) {
  std::vector<std::string> differing;
  const auto compare = [&differing](const char* key, const auto& x, const auto& y) {
    if (!(x == y)) differing.push_back(key);
  };
  VisitPolicyKeys(compare, a, b);
  compare("sampler", a.sampler.sampler, b.sampler.sampler);
  compare("use_inc", a.use_inc, b.use_inc);
  compare("use_og", a.use_og, b.use_og);
  compare("use_sgc", a.use_sgc, b.use_sgc);
  compare("guidance_step", a.guidance.step, b.guidance.step);
  compare("step_size", a.guidance.step_size, b.guidance.step_size);
  compare("chamfer", a.chamfer.variant, b.chamfer.variant);
  return differing;
}

}  // namespace adpro
