#include "eval/configuration.h"

#include <cctype>
#include <sstream>
#include <stdexcept>
#include <vector>

namespace adpro::eval {
namespace {

// "key=value" of a configuration name, applied to its options.
Status ApplyKnob(const std::string& name, const std::string& knob, PolicyOptions* options) {
  const std::size_t eq = knob.find('=');
  const std::string key = knob.substr(0, eq);
  double value = 0;
  try {
    std::size_t used = 0;
    if (eq == std::string::npos) throw std::invalid_argument("no value");
    value = std::stod(knob.substr(eq + 1), &used);
    if (used != knob.size() - eq - 1) throw std::invalid_argument("trailing characters");
  } catch (const std::exception&) {
    return InvalidArgument("configuration '" + name + "': knob '" + knob + "' is not key=number");
  }
  if (key == "step_size") options->guidance.step_size = value;
  else if (key == "guidance_rate") options->guidance.guidance_rate = value;
  else if (key == "inc_start") options->inc_start_step = static_cast<int>(value);
  else if (key == "inc_min_fitness") options->inc_min_fitness = value;
  else {
    return InvalidArgument("configuration '" + name + "': unknown knob '" + key +
                           "' (step_size, guidance_rate, inc_start, inc_min_fitness)");
  }
  return Status::Ok();
}

}  // namespace

StatusOr<Configuration> ParseConfiguration(const std::string& full_name, const PolicyOptions& base) {
  Configuration c{full_name, base};
  std::vector<std::string> knobs;
  {
    std::stringstream stream(full_name);
    for (std::string part; std::getline(stream, part, ':');) knobs.push_back(part);
  }
  const std::string name = knobs.empty() ? "" : knobs.front();
  std::vector<std::string> parts;
  std::stringstream stream(name);
  for (std::string part; std::getline(stream, part, '-');) parts.push_back(part);
  const std::string head = parts.empty() ? "" : parts[0];
  const std::vector<std::string> suffixes(parts.size() > 1 ? parts.begin() + 1 : parts.end(), parts.end());
  std::size_t digits = 0;
  while (digits < head.size() && !std::isdigit(static_cast<unsigned char>(head[digits]))) ++digits;
  const std::string kind = head.substr(0, digits);
  if (digits == head.size() && kind != "registration") {
    return InvalidArgument("configuration '" + name + "': no step count");
  }
  if (digits < head.size()) {
    try {
      std::size_t used = 0;
      c.options.sampler.steps = std::stoi(head.substr(digits), &used);
      if (used != head.size() - digits) throw std::invalid_argument("trailing characters");
    } catch (const std::exception&) {
      return InvalidArgument("configuration '" + name + "': '" + head.substr(digits) + "' is not a step count");
    }
  }
  if (kind == "ddpm" || kind == "ddim") {
    c.options.sampler.sampler = kind == "ddpm" ? SamplerKind::kDdpm : SamplerKind::kDdim;
    c.options.use_inc = c.options.use_og = c.options.use_sgc = false;
  } else if (kind == "adp") {
    c.options.sampler.sampler = SamplerKind::kDdpm;
  } else if (kind == "registration") {
    // The registered pose itself as the action, no diffusion: what INC starts from.
    c.options.sampler.steps = 1;
    c.options.use_og = c.options.use_sgc = false;
    c.registration_only = true;
  } else {
    return InvalidArgument("configuration '" + name + "': unknown kind '" + kind + "' (ddpm, ddim, adp)");
  }
  for (const std::string& s : suffixes) {
    if (kind != "adp") return InvalidArgument("configuration '" + name + "': suffixes apply to adp only");
    if (s == "noinc") c.options.use_inc = false;
    else if (s == "noog") c.options.use_og = false;
    else if (s == "nosgc") c.options.use_sgc = false;
    else if (s == "paper") c.options.guidance.step = GuidanceStep::kPaper;
    else if (s == "dsg") c.options.guidance.step = GuidanceStep::kDsg;
    else return InvalidArgument("configuration '" + name + "': unknown suffix '" + s + "'");
  }
  for (std::size_t i = 1; i < knobs.size(); ++i) {
    if (Status s = ApplyKnob(full_name, knobs[i], &c.options); !s.ok()) return s;
  }
  return c;
}

}  // namespace adpro::eval
