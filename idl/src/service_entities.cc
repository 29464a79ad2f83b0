#include "adpro/wire/service_entities.h"

#include <sstream>

#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <fastdds/dds/domain/qos/DomainParticipantQos.hpp>
#include <fastdds/rtps/transport/UDPv4TransportDescriptor.h>
#include <fastdds/rtps/transport/shared_mem/SharedMemTransportDescriptor.h>

#include "adpro/wire/dds_security.h"
#include "adpro/wire/guard_transport.h"

namespace adpro::wire {

namespace dds = eprosima::fastdds::dds;
using eprosima::fastrtps::types::ReturnCode_t;

ServiceTopics TopicsFor(const std::string& service) {
  return {"rq/" + service + "/denoiseRequest", "rr/" + service + "/denoiseReply", service + "/status",
          "rq/" + service + "/modelControlRequest", "rr/" + service + "/modelControlReply"};
}

std::string ServiceNameError(const std::string& service) {
  if (service.empty()) return "must not be empty";
  if (service.size() > 128) return std::to_string(service.size()) + " characters exceed the limit of 128";
  std::size_t token_start = 0;
  for (std::size_t i = 0; i <= service.size(); ++i) {
    const char c = i < service.size() ? service[i] : '/';
    if (c == '/') {
      if (i == token_start) return "'" + service + "': empty name between '/' (or a leading or trailing '/')";
      token_start = i + 1;
      continue;
    }
    const bool letter = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || c == '_';
    const bool digit = c >= '0' && c <= '9';
    if (!letter && !digit) {
      return "'" + service + "': character '" + std::string(1, c) + "' at " + std::to_string(i) +
             " is not a letter, digit, '_' or '/'";
    }
    if (digit && i == token_start) return "'" + service + "': a name starts with a digit at " + std::to_string(i);
  }
  return "";
}

std::string InstanceNameError(const std::string& instance) {
  if (instance.empty()) return "must not be empty";
  if (instance.size() > 64) return std::to_string(instance.size()) + " characters exceed the limit of 64";
  for (std::size_t i = 0; i < instance.size(); ++i) {
    const char c = instance[i];
    const bool ok = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '_' ||
                    c == '-' || c == '.';
    if (!ok) {
      return "'" + instance + "': character '" + std::string(1, c) + "' at " + std::to_string(i) +
             " is not a letter, digit, '_', '-' or '.'";
    }
  }
  return "";
}

namespace {

eprosima::fastrtps::Duration_t ToDuration(std::chrono::milliseconds ms) {
  return {static_cast<std::int32_t>(ms.count() / 1000), static_cast<std::uint32_t>((ms.count() % 1000) * 1'000'000)};
}

// KEEP_ALL within bounds, never KEEP_LAST: with KEEP_LAST a burst of more requests (or
// replies) than the depth replaces samples not yet acknowledged, and one whose fragment was
// lost on UDP is then gone for good (a call that times out). KEEP_ALL keeps each sample
// until acknowledged; a writer whose kRequestReplyMaxSamples are all unacknowledged blocks
// for max_blocking_time and then fails the write, which the caller sees.
constexpr int kRequestReplyMaxSamples = 256;

template <typename Qos>
void RequestReplyCommon(Qos& qos) {
  qos.reliability().kind = dds::RELIABLE_RELIABILITY_QOS;
  qos.reliability().max_blocking_time = {1, 0};
  qos.durability().kind = dds::VOLATILE_DURABILITY_QOS;
  qos.history().kind = dds::KEEP_ALL_HISTORY_QOS;
  qos.resource_limits().max_samples = kRequestReplyMaxSamples;
  qos.resource_limits().max_instances = 1;
  qos.resource_limits().max_samples_per_instance = kRequestReplyMaxSamples;
  qos.resource_limits().allocated_samples = 16;
}

template <typename Qos>
void StatusCommon(Qos& qos) {
  qos.reliability().kind = dds::RELIABLE_RELIABILITY_QOS;
  qos.durability().kind = dds::TRANSIENT_LOCAL_DURABILITY_QOS;
  qos.history().kind = dds::KEEP_LAST_HISTORY_QOS;
  qos.history().depth = 1;
  qos.resource_limits().max_instances = kMaxFleetInstances;
  qos.resource_limits().max_samples = kMaxFleetInstances;
  qos.resource_limits().max_samples_per_instance = 1;
  qos.resource_limits().allocated_samples = 4;
  qos.liveliness().kind = dds::MANUAL_BY_TOPIC_LIVELINESS_QOS;
}

// Puts a GuardTransport in front of every UDPv4 transport: UDP is where anyone on the network
// can reach the participant. Shared memory stays as it is: only processes on this host with
// access to its segments can write there, and Fast DDS recognizes its shared-memory transport
// by its descriptor's type (a wrapped one would turn off shared-memory locators).
void GuardUdpTransports(dds::DomainParticipantQos& qos, const std::shared_ptr<MalformedInput>& malformed,
                        const RtpsCheckLimits& limits) {
  namespace rtps = eprosima::fastdds::rtps;
  auto& transport = qos.transport();
  std::vector<std::shared_ptr<rtps::TransportDescriptorInterface>> transports;
  if (transport.use_builtin_transports) {
    // Fast DDS 2.9's built-in set, UDPv4 and shared memory, spelled out so that UDP can be
    // guarded.
    auto udp = std::make_shared<rtps::UDPv4TransportDescriptor>();
    auto shm = std::make_shared<rtps::SharedMemTransportDescriptor>();
    shm->max_message_size(udp->max_message_size());
    transports.push_back(shm);
    transports.push_back(udp);
    transport.use_builtin_transports = false;
  }
  for (auto& descriptor : transport.user_transports) transports.push_back(descriptor);
  for (auto& descriptor : transports) {
    if (std::dynamic_pointer_cast<rtps::UDPv4TransportDescriptor>(descriptor)) {
      descriptor = std::make_shared<GuardTransportDescriptor>(descriptor, malformed, limits);
    }
  }
  transport.user_transports = std::move(transports);
}

}  // namespace

dds::DataWriterQos RequestReplyWriterQos(const dds::Publisher* publisher) {
  dds::DataWriterQos qos = dds::DATAWRITER_QOS_DEFAULT;
  if (publisher != nullptr &&
      publisher->get_datawriter_qos_from_profile("adpro_request_reply_writer", qos) == ReturnCode_t::RETCODE_OK) {
    return qos;
  }
  RequestReplyCommon(qos);
  // A lost fragment of a ~100 KB sample is repaired after the next heartbeat: 3 s by
  // default, far beyond any request's deadline.
  qos.reliable_writer_qos().times.heartbeatPeriod = {0, 100'000'000};
  return qos;
}

dds::DataWriterQos ReplyWriterQos(const dds::Publisher* publisher) {
  dds::DataWriterQos qos = dds::DATAWRITER_QOS_DEFAULT;
  if (publisher != nullptr &&
      publisher->get_datawriter_qos_from_profile("adpro_reply_writer", qos) == ReturnCode_t::RETCODE_OK) {
    return qos;
  }
  qos = RequestReplyWriterQos(nullptr);
  qos.history().kind = dds::KEEP_LAST_HISTORY_QOS;
  qos.history().depth = kReplyWriterDepth;
  qos.resource_limits().max_samples = kReplyWriterDepth;
  qos.resource_limits().max_samples_per_instance = kReplyWriterDepth;
  return qos;
}

dds::DataReaderQos RequestReplyReaderQos(const dds::Subscriber* subscriber) {
  dds::DataReaderQos qos = dds::DATAREADER_QOS_DEFAULT;
  if (subscriber != nullptr &&
      subscriber->get_datareader_qos_from_profile("adpro_request_reply_reader", qos) == ReturnCode_t::RETCODE_OK) {
    return qos;
  }
  RequestReplyCommon(qos);
  return qos;
}

dds::DataWriterQos StatusWriterQos(const dds::Publisher* publisher) {
  dds::DataWriterQos qos = dds::DATAWRITER_QOS_DEFAULT;
  if (publisher != nullptr &&
      publisher->get_datawriter_qos_from_profile("adpro_status_writer", qos) == ReturnCode_t::RETCODE_OK) {
    return qos;
  }
  StatusCommon(qos);
  qos.liveliness().lease_duration = ToDuration(kStatusLeaseOffered);
  qos.liveliness().announcement_period = ToDuration(kStatusAnnouncement);
  return qos;
}

dds::DataReaderQos StatusReaderQos(const dds::Subscriber* subscriber) {
  dds::DataReaderQos qos = dds::DATAREADER_QOS_DEFAULT;
  if (subscriber != nullptr &&
      subscriber->get_datareader_qos_from_profile("adpro_status_reader", qos) == ReturnCode_t::RETCODE_OK) {
    return qos;
  }
  StatusCommon(qos);
  qos.liveliness().lease_duration = ToDuration(kStatusLeaseRequested);
  return qos;
}

dds::DomainParticipant* CreateParticipant(const ParticipantOptions& options, std::string* error) {
  auto* factory = dds::DomainParticipantFactory::get_instance();
  if (!options.profiles_file.empty() &&
      factory->load_XML_profiles_file(options.profiles_file) != ReturnCode_t::RETCODE_OK) {
    *error = "cannot load the Fast DDS profiles file " + options.profiles_file;
    return nullptr;
  }
  if (options.domain_id < 0 || options.domain_id > 232) {
    *error = "domain_id " + std::to_string(options.domain_id) + " is outside [0, 232]";
    return nullptr;
  }
  dds::DomainParticipantQos qos;
  if (!options.participant_profile.empty()) {
    if (factory->get_participant_qos_from_profile(options.participant_profile, qos) != ReturnCode_t::RETCODE_OK) {
      *error = "no participant profile '" + options.participant_profile + "' in " +
               (options.profiles_file.empty() ? std::string("the loaded profiles") : options.profiles_file);
      return nullptr;
    }
  } else {
    factory->get_default_participant_qos(qos);
  }
  if (!options.name.empty()) qos.name(options.name);
  if (options.security.enabled()) {
    if (std::string bad = CheckSecurityFiles(options.security); !bad.empty()) {
      *error = bad;
      return nullptr;
    }
    AddSecurityProperties(options.security, &qos);
  } else if (std::string property = FirstSecurityProperty(qos); !property.empty()) {
    // A secure profile without this participant's files: refuse rather than let Fast DDS
    // fail on missing properties, or run plain.
    *error = "the participant profile '" + options.participant_profile + "' sets " + property +
             " (DDS Security) but no security files were given (dds.security in the server's YAML, --security DIR "
             "on the tools)";
    return nullptr;
  }
  GuardUdpTransports(qos, options.malformed ? options.malformed : std::make_shared<MalformedInput>(),
                     options.rtps_limits);
  dds::DomainParticipant* participant = factory->create_participant(options.domain_id, qos);
  if (participant == nullptr) {
    *error = "Fast DDS could not create a participant on domain " + std::to_string(options.domain_id) +
             (options.security.enabled() ? " with DDS Security (Fast DDS's log above says why)" : "");
  }
  return participant;
}

void DeleteParticipant(dds::DomainParticipant* participant) {
  if (participant == nullptr) return;
  participant->delete_contained_entities();
  dds::DomainParticipantFactory::get_instance()->delete_participant(participant);
}

std::string GuidToString(const eprosima::fastrtps::rtps::GUID_t& guid) {
  std::ostringstream out;
  out << guid;
  return out.str();
}

}  // namespace adpro::wire
