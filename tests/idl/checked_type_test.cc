// CheckedType: every malformed payload of every wire type is refused (false), counted,
// and leaves a default message behind; a well-formed one deserializes as the generated type
// does. The samples of issue #14 (a boolean byte of 209) are among them.
#include "adpro/wire/checked_type.h"

#include <gtest/gtest.h>

#include "adpro/msg/adpro.h"
#include "adpro/msg/adproPubSubTypes.h"
#include "testing/wire_bytes.h"

namespace adpro::wire {
namespace {

using eprosima::fastrtps::rtps::SerializedPayload_t;
using testing::CdrBytes;
using Bytes = std::vector<std::uint8_t>;

msg::DenoiseRequest SmallRequest() {
  msg::DenoiseRequest r;
  r.client_id("raw");
  r.request_id(42);
  r.gripper_cloud(std::vector<float>(30, 0.25f));
  r.scene_cloud(std::vector<float>(60, 0.5f));
  r.instruction_embedding(std::vector<float>(8, 0.1f));
  r.instruction_tokens(1);
  r.gripper_pose().orientation_xyzw({0, 0, 0, 1});
  r.options().model_name("adp-reference");
  return r;
}

template <typename Generated>
bool Deserialize(CheckedType<Generated>& type, const Bytes& bytes, typename Generated::type* out) {
  SerializedPayload_t payload(static_cast<std::uint32_t>(bytes.size()));
  std::copy(bytes.begin(), bytes.end(), payload.data);
  payload.length = static_cast<std::uint32_t>(bytes.size());
  return type.deserialize(&payload, out);
}


TEST(CheckedTypeTest, AWellFormedRequestDeserializesAsGenerated) {
  auto malformed = std::make_shared<MalformedInput>();
  CheckedType<msg::DenoiseRequestPubSubType> type(malformed, 1u << 20);
  msg::DenoiseRequest out;
  const msg::DenoiseRequest in = SmallRequest();
  ASSERT_TRUE(Deserialize(type, CdrBytes<msg::DenoiseRequestPubSubType>(in), &out));
  EXPECT_TRUE(out == in);
  EXPECT_EQ(malformed->samples(), 0u);
}

TEST(CheckedTypeTest, BadBooleansLengthsTruncationAndOversizeAreRefusedAndCounted) {
  auto malformed = std::make_shared<MalformedInput>();
  CheckedType<msg::DenoiseRequestPubSubType> type(malformed, 1u << 20);
  const Bytes good = CdrBytes<msg::DenoiseRequestPubSubType>(SmallRequest());
  std::vector<std::pair<std::string, Bytes>> bad;
  for (const auto& [name, set] : testing::BoolOptions()) {
    const long at = testing::BoolOptionOffset(SmallRequest(), set);
    ASSERT_GT(at, 0) << name;
    for (std::uint8_t value : {std::uint8_t{209}, std::uint8_t{2}}) {
      Bytes b = good;
      b[static_cast<std::size_t>(at)] = value;
      bad.emplace_back(std::string(name) + "=" + std::to_string(value), b);
    }
  }
  // gripper_cloud's length follows client_id ("raw": 4 + 4 bytes) and request_id (8), after
  // the 4-byte encapsulation: byte 20.
  ASSERT_EQ(good[20], 30);
  for (std::uint32_t length : {0xFFFFFFF0u, 0x40000000u, 1000u}) {
    Bytes b = good;
    std::memcpy(&b[20], &length, 4);
    bad.emplace_back("gripper_cloud length " + std::to_string(length), b);
  }
  bad.emplace_back("truncated", Bytes(good.begin(), good.begin() + static_cast<long>(good.size() / 2)));
  bad.emplace_back("encapsulation only", Bytes(good.begin(), good.begin() + 4));
  bad.emplace_back("empty", Bytes());

  std::uint64_t expected = 0;
  for (const auto& [name, bytes] : bad) {
    msg::DenoiseRequest out = SmallRequest();
    EXPECT_FALSE(Deserialize(type, bytes, &out)) << name;
    EXPECT_TRUE(out == msg::DenoiseRequest()) << name << ": a partial sample was left behind";
    EXPECT_EQ(malformed->samples(), ++expected) << name;
  }

  CheckedType<msg::DenoiseRequestPubSubType> small(malformed, 64);
  msg::DenoiseRequest out;
  EXPECT_FALSE(Deserialize(small, good, &out)) << "larger than max_sample_bytes";
  EXPECT_EQ(malformed->samples(), expected + 1);
}

TEST(CheckedTypeTest, EveryWireTypeSurvivesEveryTruncationAndByteFlip) {
  // Each type's well-formed sample, cut at every length and with every byte set to 209:
  // never an exception, and the counter moves exactly when false is returned.
  auto malformed = std::make_shared<MalformedInput>();
  auto sweep = [&](auto generated_tag, const auto& message) {
    using Generated = decltype(generated_tag);
    using Message = typename Generated::type;
    CheckedType<Generated> type(malformed, 1u << 20);
    const Bytes good = CdrBytes<Generated>(message);
    ASSERT_FALSE(good.empty());
    for (std::size_t cut = 0; cut < good.size(); ++cut) {
      Message out;
      const std::uint64_t before = malformed->samples();
      const bool ok = Deserialize(type, Bytes(good.begin(), good.begin() + static_cast<long>(cut)), &out);
      EXPECT_EQ(malformed->samples(), before + (ok ? 0 : 1));
    }
    for (std::size_t i = 0; i < good.size(); ++i) {
      Bytes b = good;
      b[i] = 209;
      Message out;
      const std::uint64_t before = malformed->samples();
      const bool ok = Deserialize(type, b, &out);
      EXPECT_EQ(malformed->samples(), before + (ok ? 0 : 1));
    }
  };
  sweep(msg::DenoiseRequestPubSubType(), SmallRequest());
  msg::DenoiseReply reply;
  reply.client_id("raw");
  reply.message("ok");
  reply.actions().resize(2);
  reply.registration().used(true);
  sweep(msg::DenoiseReplyPubSubType(), reply);
  msg::ServerStatus status;
  status.server_id("s");
  status.ready(true);
  sweep(msg::ServerStatusPubSubType(), status);
  msg::ModelControlRequest control;
  control.client_id("c");
  control.model_name("m");
  sweep(msg::ModelControlRequestPubSubType(), control);
  msg::ModelControlReply control_reply;
  control_reply.versions().resize(2);
  control_reply.versions()[0].message("refused");
  sweep(msg::ModelControlReplyPubSubType(), control_reply);
  EXPECT_GT(malformed->samples(), 0u);
}

}  // namespace
}  // namespace adpro::wire
