// ReadPcd (PCL's reader underneath, which reads files only): the input is written to a file
// in /dev/shm and read as the tools read it, and again with non-finite
// points dropped when that is what it refused.
#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>

#include <pcl/console/print.h>

#include "adpro/cloud/pcd_io.h"

namespace {
std::string& Path() {
  static std::string path = "/dev/shm/adpro-fuzz-pcd-" + std::to_string(::getpid()) + ".pcd";
  return path;
}
void RemoveFile() { std::remove(Path().c_str()); }
}  // namespace

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  std::atexit(RemoveFile);
  pcl::console::setVerbosityLevel(pcl::console::L_ALWAYS);  // PCL prints every refusal
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  std::FILE* f = std::fopen(Path().c_str(), "wb");
  if (f == nullptr) std::abort();
  if (size > 0 && std::fwrite(data, 1, size, f) != size) std::abort();
  std::fclose(f);
  adpro::PcdReadOptions options;
  options.max_points = 1'000'000;  // the fuzzer's memory limit; ReadPcd's check is the same code
  auto strict = adpro::ReadPcd(Path(), options);
  if (!strict.ok() && strict.status().message().find("not finite") != std::string::npos) {
    options.non_finite = adpro::NonFinitePolicy::kDrop;
    (void)adpro::ReadPcd(Path(), options);
  }
  return 0;
}
