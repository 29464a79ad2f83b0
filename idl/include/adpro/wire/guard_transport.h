// A Fast DDS chaining transport in front of UDPv4 or shared memory that runs
// CheckRtpsMessage on every received message before Fast DDS's receiver parses it: a
// malformed message is dropped and counted in MalformedInput, never handed on. Sending is
// passed through untouched. Every participant that adpro creates puts one in front of each
// of its transports (CreateParticipant, service_entities.h).
#pragma once
#include <memory>

#include <fastdds/rtps/transport/ChainingTransport.h>
#include <fastdds/rtps/transport/ChainingTransportDescriptor.h>

#include "adpro/wire/malformed_input.h"
#include "adpro/wire/rtps_message_check.h"

namespace adpro::wire {

struct GuardTransportDescriptor : public eprosima::fastdds::rtps::ChainingTransportDescriptor {
  GuardTransportDescriptor(std::shared_ptr<eprosima::fastdds::rtps::TransportDescriptorInterface> low_level,
                           std::shared_ptr<MalformedInput> malformed, RtpsCheckLimits limits);
  eprosima::fastdds::rtps::TransportInterface* create_transport() const override;

  std::shared_ptr<MalformedInput> malformed;
  RtpsCheckLimits limits;
};

class GuardTransport : public eprosima::fastdds::rtps::ChainingTransport {
 public:
  explicit GuardTransport(const GuardTransportDescriptor& descriptor);

  eprosima::fastdds::rtps::TransportDescriptorInterface* get_configuration() override { return &descriptor_; }

  bool send(eprosima::fastrtps::rtps::SenderResource* low_sender_resource, const eprosima::fastrtps::rtps::octet* data,
            uint32_t size, eprosima::fastrtps::rtps::LocatorsIterator* destinations_begin,
            eprosima::fastrtps::rtps::LocatorsIterator* destinations_end,
            const std::chrono::steady_clock::time_point& timeout) override;

  void receive(eprosima::fastdds::rtps::TransportReceiverInterface* next_receiver,
               const eprosima::fastrtps::rtps::octet* data, uint32_t size,
               const eprosima::fastrtps::rtps::Locator_t& local_locator,
               const eprosima::fastrtps::rtps::Locator_t& remote_locator) override;

 private:
  GuardTransportDescriptor descriptor_;
};

}  // namespace adpro::wire
