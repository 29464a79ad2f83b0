#include "adpro/wire/guard_transport.h"

#include <sstream>

#include <fastdds/rtps/transport/TransportReceiverInterface.h>
#include <fastdds/rtps/network/SenderResource.h>

namespace adpro::wire {

namespace rtps = eprosima::fastdds::rtps;
using eprosima::fastrtps::rtps::Locator_t;
using eprosima::fastrtps::rtps::octet;

GuardTransportDescriptor::GuardTransportDescriptor(std::shared_ptr<rtps::TransportDescriptorInterface> low_level,
                                                   std::shared_ptr<MalformedInput> malformed_input,
                                                   RtpsCheckLimits check_limits)
    : ChainingTransportDescriptor(std::move(low_level)),
      malformed(std::move(malformed_input)),
      limits(check_limits) {}

rtps::TransportInterface* GuardTransportDescriptor::create_transport() const { return new GuardTransport(*this); }

GuardTransport::GuardTransport(const GuardTransportDescriptor& descriptor)
    : ChainingTransport(descriptor), descriptor_(descriptor) {}

bool GuardTransport::send(eprosima::fastrtps::rtps::SenderResource* low_sender_resource, const octet* data,
                          uint32_t size, eprosima::fastrtps::rtps::LocatorsIterator* destinations_begin,
                          eprosima::fastrtps::rtps::LocatorsIterator* destinations_end,
                          const std::chrono::steady_clock::time_point& timeout) {
  return low_sender_resource->send(data, size, destinations_begin, destinations_end, timeout);
}

void GuardTransport::receive(rtps::TransportReceiverInterface* next_receiver, const octet* data, uint32_t size,
                             const Locator_t& local_locator, const Locator_t& remote_locator) {
  const RtpsCheckResult check = CheckRtpsMessage(data, size, descriptor_.limits);
  if (!check.ok) {
    std::ostringstream from;
    from << remote_locator;
    descriptor_.malformed->CountDatagram("datagram from " + from.str(), check.reason);
    return;
  }
  next_receiver->OnDataReceived(data, size, local_locator, remote_locator);
}

}  // namespace adpro::wire
