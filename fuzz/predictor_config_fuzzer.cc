// ParsePredictorConfig (a model's config.json) and the tensor shapes that follow from an
// accepted config.
#include <cstddef>
#include <cstdint>
#include <string>

#include "adpro/predictor/predictor_config.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  auto config = adpro::ParsePredictorConfig(text, "config.json");
  if (config.ok()) (void)config->ExpectedTensors();
  return 0;
}
