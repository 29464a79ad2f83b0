// Test helpers for the wire's raw bytes: a CDR payload of a typed message, the offset of a
// field found by serializing two messages that differ only in it, and a TopicDataType that
// publishes raw bytes under an adpro type's name (so a test can send what no well-typed
// writer would: a boolean byte of 209, a sequence length past the payload, a cut sample).
#pragma once
#include <cstdint>
#include <cstring>
#include <string>
#include <utility>
#include <vector>

#include <fastdds/dds/topic/TopicDataType.hpp>
#include <fastdds/rtps/common/SerializedPayload.h>

#include "adpro/msg/adpro.h"
#include "adpro/msg/adproPubSubTypes.h"

namespace adpro::testing {

template <typename PubSubType, typename Message>
std::vector<std::uint8_t> CdrBytes(const Message& message) {
  PubSubType type;
  auto* data = const_cast<Message*>(&message);  // the 2.x serialize API takes void*
  eprosima::fastrtps::rtps::SerializedPayload_t payload(type.getSerializedSizeProvider(data)());
  if (!type.serialize(data, &payload)) return {};
  return std::vector<std::uint8_t>(payload.data, payload.data + payload.length);
}

// The one byte where `a` and `b` differ (they must differ in exactly one byte), or -1.
inline long SingleDifference(const std::vector<std::uint8_t>& a, const std::vector<std::uint8_t>& b) {
  if (a.size() != b.size()) return -1;
  long at = -1;
  for (std::size_t i = 0; i < a.size(); ++i) {
    if (a[i] == b[i]) continue;
    if (at >= 0) return -1;
    at = static_cast<long>(i);
  }
  return at;
}

// The byte offset of one of a request's boolean options (use_inc, use_og, use_sgc) in its
// serialized form, found by flipping it; -1 if not found.
inline long BoolOptionOffset(const msg::DenoiseRequest& base, void (msg::DenoiseOptions::*set)(bool)) {
  msg::DenoiseRequest a = base, b = base;
  (a.options().*set)(false);
  (b.options().*set)(true);
  return SingleDifference(CdrBytes<msg::DenoiseRequestPubSubType>(a), CdrBytes<msg::DenoiseRequestPubSubType>(b));
}

// The request's boolean options, by name: the bytes issue #14's crashing samples set to 209.
using BoolOptionSetter = void (msg::DenoiseOptions::*)(bool);
inline const std::vector<std::pair<const char*, BoolOptionSetter>>& BoolOptions() {
  static const std::vector<std::pair<const char*, BoolOptionSetter>> options = {
      {"use_inc", &msg::DenoiseOptions::use_inc},
      {"use_og", &msg::DenoiseOptions::use_og},
      {"use_sgc", &msg::DenoiseOptions::use_sgc}};
  return options;
}

// Publishes std::vector<std::uint8_t> samples as they are, under `type_name`.
class RawBytesType : public eprosima::fastdds::dds::TopicDataType {
 public:
  // `keyed`: for a keyed type's topic (ServerStatus): every sample is one fixed instance.
  explicit RawBytesType(const std::string& type_name, bool keyed = false) {
    setName(type_name.c_str());
    m_typeSize = 1u << 16;
    m_isGetKeyDefined = keyed;
  }
  bool serialize(void* data, eprosima::fastrtps::rtps::SerializedPayload_t* payload) override {
    const auto& bytes = *static_cast<std::vector<std::uint8_t>*>(data);
    if (payload->max_size < bytes.size()) payload->reserve(static_cast<std::uint32_t>(bytes.size()));
    std::memcpy(payload->data, bytes.data(), bytes.size());
    payload->length = static_cast<std::uint32_t>(bytes.size());
    return true;
  }
  bool deserialize(eprosima::fastrtps::rtps::SerializedPayload_t* payload, void* data) override {
    static_cast<std::vector<std::uint8_t>*>(data)->assign(payload->data, payload->data + payload->length);
    return true;
  }
  std::function<std::uint32_t()> getSerializedSizeProvider(void* data) override {
    return [data] { return static_cast<std::uint32_t>(static_cast<std::vector<std::uint8_t>*>(data)->size()); };
  }
  void* createData() override { return new std::vector<std::uint8_t>(); }
  void deleteData(void* data) override { delete static_cast<std::vector<std::uint8_t>*>(data); }
  bool getKey(void*, eprosima::fastrtps::rtps::InstanceHandle_t* handle, bool) override {
    if (!m_isGetKeyDefined) return false;
    for (std::size_t i = 0; i < 16; ++i) handle->value[i] = static_cast<std::uint8_t>(i + 1);
    return true;
  }
};

}  // namespace adpro::testing
