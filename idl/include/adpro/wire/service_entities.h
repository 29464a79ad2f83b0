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

#include "adpro/wire/dds_security.h"
#include "adpro/wire/malformed_input.h"
#include "adpro/wire/rtps_message_check.h"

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
// Empty when `service` is a valid service name, else why not: one or more names of letters,
// digits and '_' (not starting with a digit) joined by '/', at most 128 characters. Other DDS
// vendors refuse topic names with '-' and others (Cyclone DDS does).
std::string ServiceNameError(const std::string& service);

// Empty when `instance` is a valid instance name (a server's name in a fleet, and the DDS
// partition its requests and replies travel in), else why not: 1-64 letters, digits, '_',
// '-' and '.' (no partition wildcards).
std::string InstanceNameError(const std::string& instance);

// Each QoS comes from the loaded XML profiles when they define it (data_writer / data_reader
// profiles named below, as deploy/fastdds/*.xml do), else from these coded values:
// Requests and replies ("adpro_request_reply_writer" / "adpro_request_reply_reader"):
// RELIABLE, VOLATILE (a late server must never replay old requests), KEEP_ALL bounded to
// 256 samples (never a silent drop of an unacknowledged one), 1 s max blocking time, 100 ms
// heartbeat.
eprosima::fastdds::dds::DataWriterQos RequestReplyWriterQos(const eprosima::fastdds::dds::Publisher* publisher);
eprosima::fastdds::dds::DataReaderQos RequestReplyReaderQos(const eprosima::fastdds::dds::Subscriber* subscriber);
// The servers' reply writers ("adpro_reply_writer"): as above but KEEP_LAST 1024. One reply
// writer serves every client, and a reader that is gone but not yet unmatched (its
// participant's lease, 10-120 s for other vendors) never acknowledges: under KEEP_ALL it
// fills the shared history until writes to live clients block and fail. KEEP_LAST lets the
// oldest reply go instead; a live reader only loses a reply if it falls more than 1024
// replies behind (over 3 s at the server's full rate), while a dead one costs nothing.
// A client's per-instance request writers use it too (a killed instance's reader stays
// matched after the instance restarted).
eprosima::fastdds::dds::DataWriterQos ReplyWriterQos(const eprosima::fastdds::dds::Publisher* publisher);
constexpr int kReplyWriterDepth = 1024;
// Status ("adpro_status_writer" / "adpro_status_reader"): RELIABLE, TRANSIENT_LOCAL,
// KEEP_LAST 1 per instance (server), so that a late reader gets each server's latest.
// MANUAL_BY_TOPIC liveliness: the writer offers a lease of kStatusLeaseOffered and the
// server asserts it every kStatusAnnouncement (DataWriter::assert_liveliness); a reader
// declares a writer lost kStatusLeaseRequested after its last assertion (Fast DDS tracks a
// remote writer with the reader's lease). A client learns that a server died from this,
// within 1.5 s, instead of the participant's lease (seconds to minutes). Not AUTOMATIC: in
// Fast DDS 2.9.1 any live AUTOMATIC writer keeps every other writer of that kind alive in
// the reader's participant (fixed upstream in 2.10+, PR #4501), so with two servers a
// killed one was only noticed at its participant's lease (measured: 3 s, the tests' lease).
constexpr std::chrono::milliseconds kStatusLeaseOffered{1000};
constexpr std::chrono::milliseconds kStatusAnnouncement{250};
constexpr std::chrono::milliseconds kStatusLeaseRequested{1500};
constexpr int kMaxFleetInstances = 1024;  // status instances a reader keeps
eprosima::fastdds::dds::DataWriterQos StatusWriterQos(const eprosima::fastdds::dds::Publisher* publisher);
eprosima::fastdds::dds::DataReaderQos StatusReaderQos(const eprosima::fastdds::dds::Subscriber* subscriber);

struct ParticipantOptions {
  int domain_id = 0;
  std::string profiles_file;        // Fast DDS XML; empty = built-in defaults
  std::string participant_profile;  // a participant profile in that file; empty = its default
  std::string name;                 // participant name, for tools like Fast DDS Monitor
  // Where malformed datagrams are counted. Every UDPv4 transport of the participant (the
  // profile's, or the built-in one) gets a GuardTransport in front of it that drops them;
  // never null (a default-constructed counter is made when none is given).
  std::shared_ptr<MalformedInput> malformed;
  RtpsCheckLimits rtps_limits;
  // DDS Security (dds_security.h): when any file is set, all are checked first and the
  // participant is secure or not created; never plain.
  SecurityFiles security;
};

// nullptr and `*error` set when the profile cannot be loaded or the participant not created.
eprosima::fastdds::dds::DomainParticipant* CreateParticipant(const ParticipantOptions& options, std::string* error);
// Deletes every entity of the participant, then the participant (no /dev/shm leftovers).
void DeleteParticipant(eprosima::fastdds::dds::DomainParticipant* participant);

std::string GuidToString(const eprosima::fastrtps::rtps::GUID_t& guid);

}  // namespace adpro::wire
