// The shipped Fast DDS profiles parse and yield a working participant (a real one, on a
// dedicated domain id, deleted at the end).
#include <unistd.h>

#include <string>

#include <gtest/gtest.h>

#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <fastrtps/types/TypesBase.h>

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

}  // namespace
