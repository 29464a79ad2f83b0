// The type support every adpro reader and writer registers: fastddsgen's generated one with
// a deserialization that never throws. fastddsgen 2.3.0's `deserialize` catches only
// NotEnoughMemoryException; any other fastcdr exception (a boolean byte that is neither 0
// nor 1: BadParamException) or std::bad_alloc escapes into Fast DDS's listener thread and
// terminates the process (FASTDDS.md, "Malformed samples"). Here every failure returns false,
// which makes Fast DDS drop the sample (it is removed from the reader's history and never
// handed to take()), and is counted in MalformedInput. Samples larger than `max_sample_bytes`
// are dropped before they are parsed.
#pragma once
#include <cstdint>
#include <exception>
#include <memory>
#include <string>

#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/topic/TypeSupport.hpp>

#include "adpro/wire/malformed_input.h"

namespace adpro::wire {

template <typename Generated>
class CheckedType final : public Generated {
 public:
  using Message = typename Generated::type;

  CheckedType(std::shared_ptr<MalformedInput> malformed, std::uint32_t max_sample_bytes)
      : malformed_(std::move(malformed)), max_sample_bytes_(max_sample_bytes) {}

  bool deserialize(eprosima::fastrtps::rtps::SerializedPayload_t* payload, void* data) override {
    std::string reason;
    if (payload->length > max_sample_bytes_) {
      reason = std::to_string(payload->length) + " bytes exceed the limit of " + std::to_string(max_sample_bytes_);
    } else {
      try {
        if (Generated::deserialize(payload, data)) return true;
        reason = "truncated: a length or field runs past the end of the " + std::to_string(payload->length) +
                 "-byte payload";
      } catch (const std::exception& e) {
        reason = e.what();
      } catch (...) {
        reason = "unknown exception while deserializing";
      }
    }
    // Whatever was read before the failure must not linger in the reader's sample.
    *static_cast<Message*>(data) = Message();
    malformed_->CountSample(std::string("sample ") + this->getName(), reason);
    return false;
  }

 private:
  std::shared_ptr<MalformedInput> malformed_;
  std::uint32_t max_sample_bytes_;
};

// Registers CheckedType<Generated> with `participant` under the generated type name, and
// returns that name (for create_topic); empty when the registration failed.
template <typename Generated>
std::string RegisterCheckedType(eprosima::fastdds::dds::DomainParticipant* participant,
                                std::shared_ptr<MalformedInput> malformed, std::uint32_t max_sample_bytes) {
  eprosima::fastdds::dds::TypeSupport type(new CheckedType<Generated>(std::move(malformed), max_sample_bytes));
  if (type.register_type(participant) != eprosima::fastrtps::types::ReturnCode_t::RETCODE_OK) return "";
  return type.get_type_name();
}

}  // namespace adpro::wire
