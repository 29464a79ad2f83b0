// What server and client agree on besides the types: topic names (ROS 2 style, DESIGN.md
// §3), the QoS of each topic (FASTDDS.md: what worked), and participant creation from the
// XML profiles in deploy/fastdds. Shared by server/ and client/ so the two cannot drift.
#pragma once
#include <chrono>
#include <string>

#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/publisher/Publisher.hpp>
#include <fastdds/dds/publisher/qos/DataWriterQos.hpp>
#include <fastdds/dds/subscriber/Subscriber.hpp>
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

// Each QoS comes from the loaded XML profiles when they define it (data_writer / data_reader
// profiles named below, as deploy/fastdds/*.xml do), else from these coded values:
// Requests and replies ("adpro_request_reply_writer" / "adpro_request_reply_reader"):
// RELIABLE, VOLATILE (a late server must never replay old requests), KEEP_ALL bounded to
// 256 samples (never a silent drop of an unacknowledged one), 1 s max blocking time, 100 ms
// heartbeat.
eprosima::fastdds::dds::DataWriterQos RequestReplyWriterQos(const eprosima::fastdds::dds::Publisher* publisher);
eprosima::fastdds::dds::DataReaderQos RequestReplyReaderQos(const eprosima::fastdds::dds::Subscriber* subscriber);
// Status ("adpro_status_writer" / "adpro_status_reader"): RELIABLE, TRANSIENT_LOCAL,
// KEEP_LAST 1, so that a late reader gets the latest.
eprosima::fastdds::dds::DataWriterQos StatusWriterQos(const eprosima::fastdds::dds::Publisher* publisher);
eprosima::fastdds::dds::DataReaderQos StatusReaderQos(const eprosima::fastdds::dds::Subscriber* subscriber);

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
