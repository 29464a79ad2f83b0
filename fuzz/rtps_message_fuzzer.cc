// CheckRtpsMessage: the guard in front of Fast DDS's UDPv4 / shared-memory receiver. Any
// bytes give ok or a reason, never a crash or a read outside the message.
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <vector>

#include "adpro/wire/rtps_message_check.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  // An exact-size heap copy: ASan sees a read one byte past the datagram.
  std::vector<std::uint8_t> message(data, data + size);
  const auto result = adpro::wire::CheckRtpsMessage(message.data(), message.size());
  if (result.ok != result.reason.empty()) std::abort();
  adpro::wire::RtpsCheckLimits small;
  small.max_sample_bytes = 1024;
  (void)adpro::wire::CheckRtpsMessage(message.data(), message.size(), small);
  return 0;
}
