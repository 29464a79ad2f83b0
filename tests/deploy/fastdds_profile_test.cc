// The shipped Fast DDS profiles parse and yield a working participant (a real one, on a
// dedicated domain id, deleted at the end).
#include <sched.h>
#include <sys/wait.h>
#include <unistd.h>

#include <string>

#include <gtest/gtest.h>

#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <fastrtps/types/TypesBase.h>

#include "adpro/wire/service_entities.h"

namespace {

using eprosima::fastdds::dds::DomainParticipant;
using eprosima::fastdds::dds::DomainParticipantFactory;
using eprosima::fastrtps::types::ReturnCode_t;

TEST(FastddsProfileTest, SameHostProfileLoadsAndCreatesAParticipant) {
  auto* factory = DomainParticipantFactory::get_instance();
  ASSERT_EQ(factory->load_XML_profiles_file(std::string(ADPRO_DEPLOY_DIR) + "/fastdds/same_host.xml"),
            ReturnCode_t::RETCODE_OK);
  // A domain id of this process's own, away from the default 0 (FASTDDS.md: avoid
  // cross-talk between concurrent test processes).
  const int domain = 100 + static_cast<int>(getpid() % 100);
  DomainParticipant* participant = factory->create_participant_with_profile(domain, "adpro_same_host");
  ASSERT_NE(participant, nullptr);
  EXPECT_EQ(factory->delete_participant(participant), ReturnCode_t::RETCODE_OK);
}

// The LAN profile uses every interface, so its participant announces itself by multicast
// beyond loopback: it is created in a child process inside a network namespace of its own
// (only a loopback there; as root, as CI runs), and only parsed where that is not allowed.
TEST(FastddsProfileTest, LanProfileLoadsAndCreatesAParticipant) {
  auto* factory = DomainParticipantFactory::get_instance();
  ASSERT_EQ(factory->load_XML_profiles_file(std::string(ADPRO_DEPLOY_DIR) + "/fastdds/lan.xml"),
            ReturnCode_t::RETCODE_OK);
  eprosima::fastdds::dds::DomainParticipantQos qos;
  ASSERT_EQ(factory->get_participant_qos_from_profile("adpro_lan", qos), ReturnCode_t::RETCODE_OK);
  EXPECT_FALSE(qos.transport().use_builtin_transports);
  ASSERT_EQ(qos.transport().user_transports.size(), 1u);
  const pid_t child = fork();
  ASSERT_GE(child, 0);
  if (child == 0) {
    if (unshare(CLONE_NEWNET) != 0) _exit(77);  // no privilege: nothing may be sent
    const int domain = 100 + static_cast<int>(getpid() % 100);
    DomainParticipant* participant = factory->create_participant_with_profile(domain, "adpro_lan");
    const bool created = participant != nullptr;
    if (created) factory->delete_participant(participant);
    _exit(created ? 0 : 1);
  }
  int status = 0;
  waitpid(child, &status, 0);
  ASSERT_TRUE(WIFEXITED(status));
  if (WEXITSTATUS(status) == 77) GTEST_SKIP() << "no network namespace (not root): the profile was parsed only";
  EXPECT_EQ(WEXITSTATUS(status), 0) << "no participant from the LAN profile";
}

// The secure variants name DDS Security's plugins; without this participant's files adpro
// refuses them (naming what is missing) instead of letting Fast DDS fail or run plain.
TEST(FastddsProfileTest, SecureProfilesNeedTheParticipantsFiles) {
  for (const auto& [file, profile] : {std::pair<std::string, std::string>{"same_host.xml", "adpro_same_host_secure"},
                                      {"lan.xml", "adpro_lan_secure"}}) {
    adpro::wire::ParticipantOptions options;
    options.domain_id = 100 + static_cast<int>(getpid() % 100);
    options.profiles_file = std::string(ADPRO_DEPLOY_DIR) + "/fastdds/" + file;
    options.participant_profile = profile;
    std::string error;
    DomainParticipant* participant = adpro::wire::CreateParticipant(options, &error);
    EXPECT_EQ(participant, nullptr) << profile;
    adpro::wire::DeleteParticipant(participant);
    EXPECT_NE(error.find("'" + profile + "' sets dds.sec.auth.plugin (DDS Security) but no security files"),
              std::string::npos)
        << error;
  }
}

// The topics' QoS come from the profiles, and equal what the code would set without them.
TEST(FastddsProfileTest, TopicQosComesFromTheProfiles) {
  namespace dds = eprosima::fastdds::dds;
  auto* factory = DomainParticipantFactory::get_instance();
  ASSERT_EQ(factory->load_XML_profiles_file(std::string(ADPRO_DEPLOY_DIR) + "/fastdds/same_host.xml"),
            ReturnCode_t::RETCODE_OK);
  DomainParticipant* participant = factory->create_participant_with_profile(100 + static_cast<int>(getpid() % 100),
                                                                            "adpro_same_host");
  ASSERT_NE(participant, nullptr);
  dds::Publisher* publisher = participant->create_publisher(dds::PUBLISHER_QOS_DEFAULT);
  dds::Subscriber* subscriber = participant->create_subscriber(dds::SUBSCRIBER_QOS_DEFAULT);
  dds::DataWriterQos from_xml;
  ASSERT_EQ(publisher->get_datawriter_qos_from_profile("adpro_request_reply_writer", from_xml), ReturnCode_t::RETCODE_OK);
  const dds::DataWriterQos used = adpro::wire::RequestReplyWriterQos(publisher);
  const dds::DataWriterQos coded = adpro::wire::RequestReplyWriterQos(nullptr);
  EXPECT_EQ(used.history().kind, dds::KEEP_ALL_HISTORY_QOS);
  EXPECT_EQ(used.resource_limits().max_samples, 256);
  EXPECT_EQ(used.reliability().kind, dds::RELIABLE_RELIABILITY_QOS);
  EXPECT_EQ(used.durability().kind, dds::VOLATILE_DURABILITY_QOS);
  EXPECT_EQ(used.reliable_writer_qos().times.heartbeatPeriod.nanosec, 100'000'000u);
  EXPECT_EQ(coded.history().kind, used.history().kind);
  EXPECT_EQ(coded.resource_limits().max_samples, used.resource_limits().max_samples);
  EXPECT_EQ(coded.reliable_writer_qos().times.heartbeatPeriod, used.reliable_writer_qos().times.heartbeatPeriod);
  const dds::DataReaderQos status = adpro::wire::StatusReaderQos(subscriber);
  EXPECT_EQ(status.durability().kind, dds::TRANSIENT_LOCAL_DURABILITY_QOS);
  EXPECT_EQ(status.history().depth, 1);
  participant->delete_contained_entities();
  EXPECT_EQ(factory->delete_participant(participant), ReturnCode_t::RETCODE_OK);
}

}  // namespace
