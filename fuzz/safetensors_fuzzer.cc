// SafetensorsFile::Parse (a model's model.safetensors) and the typed reads of every tensor
// it accepts.
#include <cstddef>
#include <cstdint>
#include <vector>

#include "adpro/tensor/safetensors.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  auto file = adpro::SafetensorsFile::Parse(std::vector<unsigned char>(data, data + size), "fuzz.safetensors");
  if (!file.ok()) return 0;
  for (const auto& [name, info] : file->tensors()) {
    (void)info.ElementCount();
    (void)file->Floats(name);
    (void)file->Integers(name);
  }
  return 0;
}
