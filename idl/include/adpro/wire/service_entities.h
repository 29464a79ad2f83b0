// What server and client agree on besides the types: topic names (ROS 2 style, DESIGN.md
// §3), the QoS of each topic (FASTDDS.md: what worked), and participant creation from the
// XML profiles in deploy/fastdds. Shared by server/ and client/ so the two cannot drift.
#pragma once
#include <chrono>
#include <string>

#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/publisher/qos/DataWriterQos.hpp>
#include <fastdds/dds/subscriber/qos/DataReaderQos.hpp>
#include <fastdds/rtps/common/Guid.h>

namespace adpro::wire {

struct ServiceTopics {
  std::string denoise_request;  // rq/<service>/denoiseRequest
  std::string denoise_reply;    // rr/<service>/denoiseReply
  std::string status;           // <service>/status
  std::string model_request;    // rq/<service>/modelControlRequest
  std::string model_reply;      // rr/<service>/modelControlReply
};

// `service` is a ROS 2 style name without leading slash, "adpro" by default; tests give
// each run its own so that concurrent runs never hear each other.
ServiceTopics TopicsFor(const std::string& service);

// Requests and replies: RELIABLE, VOLATILE (a late server must never replay old requests),
// KEEP_LAST 16, 1 s max blocking time.
eprosima::fastdds::dds::DataWriterQos RequestReplyWriterQos();
eprosima::fastdds::dds::DataReaderQos RequestReplyReaderQos();
// Status: RELIABLE, TRANSIENT_LOCAL, KEEP_LAST 1, so that a late reader gets the latest.
eprosima::fastdds::dds::DataWriterQos StatusWriterQos();
eprosima::fastdds::dds::DataReaderQos StatusReaderQos();

struct ParticipantOptions {
  int domain_id = 0;
  std::string profiles_file;        // Fast DDS XML; empty = built-in defaults
  std::string participant_profile;  // a participant profile in that file; empty = its default
  std::string name;                 // participant name, for tools like Fast DDS Monitor
};

// nullptr and `*error` set when the profile cannot be loaded or the participant not created.
eprosima::fastdds::dds::DomainParticipant* CreateParticipant(const ParticipantOptions& options, std::string* error);
// Deletes every entity of the participant, then the participant (no /dev/shm leftovers).
void DeleteParticipant(eprosima::fastdds::dds::DomainParticipant* participant);

std::string GuidToString(const eprosima::fastrtps::rtps::GUID_t& guid);

}  // namespace adpro::wire
