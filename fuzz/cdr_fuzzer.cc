// One wire type's CDR deserialization, as every adpro reader runs it: CheckedType around
// fastddsgen's type support (ADPRO_FUZZ_TYPE names the type). It must return true or false
// for any bytes, never throw or crash; a sample it accepts must serialize again.
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <memory>

#include <fastdds/rtps/common/SerializedPayload.h>
#include <spdlog/spdlog.h>

#include "adpro/msg/adproPubSubTypes.h"
#include "adpro/wire/checked_type.h"

#define ADPRO_CONCAT2(a, b) a##b
#define ADPRO_CONCAT(a, b) ADPRO_CONCAT2(a, b)
using Generated = adpro::msg::ADPRO_CONCAT(ADPRO_FUZZ_TYPE, PubSubType);
using Message = Generated::type;

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  spdlog::set_level(spdlog::level::off);  // MalformedInput logs every drop
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static auto malformed = std::make_shared<adpro::wire::MalformedInput>();
  static adpro::wire::CheckedType<Generated> type(malformed, 32u << 20);
  eprosima::fastrtps::rtps::SerializedPayload_t payload(static_cast<std::uint32_t>(size));
  if (size > 0) std::memcpy(payload.data, data, size);
  payload.length = static_cast<std::uint32_t>(size);
  Message message;
  if (type.deserialize(&payload, &message)) {
    // What was accepted serializes again (the server echoes ids and names into replies).
    const std::uint32_t bound = type.getSerializedSizeProvider(&message)();
    eprosima::fastrtps::rtps::SerializedPayload_t out(bound);
    if (!type.serialize(&message, &out)) std::abort();
  }
  return 0;
}
