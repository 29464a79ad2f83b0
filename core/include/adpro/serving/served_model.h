// One loaded, checked model version: the predictor, the schedule it was trained with, and
// the name and version the replies report. Shared (shared_ptr<const>) by every request that
// runs on it, so a version stays alive until its last request ends, whatever is swapped in
// meanwhile.
#pragma once
#include <cstdint>
#include <memory>
#include <string>

#include "adpro/diffusion/noise_schedule.h"
#include "adpro/predictor/noise_predictor.h"
#include "adpro/status.h"

namespace adpro {

struct ServedModel {
  std::string name;
  std::uint64_t version = 0;
  std::string directory;
  std::shared_ptr<const NoisePredictor> predictor;
  NoiseSchedule schedule;
};

// Loads <directory>/{config.json, model.safetensors} with every check NoisePredictor::Load
// makes, then runs a canary inference (one encode and one step on a synthetic observation)
// that must give finite outputs. A failure names the file, tensor or field.
StatusOr<std::shared_ptr<const ServedModel>> LoadServedModel(const std::string& name, std::uint64_t version,
                                                             const std::string& directory);

// The canary alone, on an already loaded predictor.
Status RunCanaryInference(const NoisePredictor& predictor);

}  // namespace adpro
