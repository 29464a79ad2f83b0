// The generated DDS types carry a full-size request (two 4096-point clouds and a 512-float
// embedding) and a reply through CDR serialization without loss.
#include <cmath>
#include <cstdint>
#include <random>

#include <gtest/gtest.h>

#include <fastdds/rtps/common/SerializedPayload.h>

#include "adpro/msg/adpro.h"
#include "adpro/msg/adproPubSubTypes.h"

namespace {

using eprosima::fastrtps::rtps::SerializedPayload_t;

std::vector<float> RandomFloats(std::size_t n, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::vector<float> v(n);
  for (auto& x : v) x = static_cast<float>(static_cast<double>(rng() >> 11) * 0x1.0p-53 - 0.5);
  return v;
}

adpro::msg::DenoiseRequest FullRequest() {
  adpro::msg::DenoiseRequest r;
  r.client_id("robot-7/arm-left");
  r.request_id(0xFEDCBA9876543210ull);
  r.gripper_cloud(RandomFloats(3 * 4096, 1));
  r.scene_cloud(RandomFloats(3 * 4096, 2));
  r.instruction_embedding(RandomFloats(512, 3));
  r.instruction_tokens(1);
  adpro::msg::Pose pose;
  pose.position({0.1, -0.2, 0.3});
  pose.orientation_xyzw({0.0, 0.0, std::sqrt(0.5), std::sqrt(0.5)});
  r.gripper_pose(pose);
  r.gripper_width(0.04f);
  adpro::msg::DenoiseOptions options;
  options.num_steps(10);
  options.sampler(adpro::msg::SAMPLER_DDIM);
  options.use_inc(true);
  options.use_og(false);
  options.use_sgc(true);
  options.guidance(adpro::msg::GUIDANCE_DSG);
  options.seed(12345);
  options.deadline_ms(250);
  options.model_name("place-twin");
  options.model_version(3);
  r.options(options);
  return r;
}

template <typename PubSubType, typename Message>
Message RoundTrip(const Message& in, std::uint32_t* size_out = nullptr) {
  PubSubType type;
  auto* data = const_cast<Message*>(&in);  // the 2.x serialize API takes void*
  const std::uint32_t size = type.getSerializedSizeProvider(data)();
  SerializedPayload_t payload(size);
  EXPECT_TRUE(type.serialize(data, &payload));
  EXPECT_LE(payload.length, size);
  Message out;
  EXPECT_TRUE(type.deserialize(&payload, &out));
  if (size_out != nullptr) *size_out = payload.length;
  return out;
}

TEST(IdlSerializationTest, FullRequestRoundTripsWithoutLoss) {
  const adpro::msg::DenoiseRequest in = FullRequest();
  std::uint32_t bytes = 0;
  const auto out = RoundTrip<adpro::msg::DenoiseRequestPubSubType>(in, &bytes);
  // Two 4096-point clouds + 512 floats: ~100 KB, the size FASTDDS.md measured.
  EXPECT_GT(bytes, (2u * 3u * 4096u + 512u) * 4u);
  EXPECT_EQ(out.client_id(), in.client_id());
  EXPECT_EQ(out.request_id(), in.request_id());
  EXPECT_EQ(out.gripper_cloud(), in.gripper_cloud());
  EXPECT_EQ(out.scene_cloud(), in.scene_cloud());
  EXPECT_EQ(out.instruction_embedding(), in.instruction_embedding());
  EXPECT_EQ(out.instruction_tokens(), 1u);
  EXPECT_EQ(out.gripper_pose().position(), in.gripper_pose().position());
  EXPECT_EQ(out.gripper_pose().orientation_xyzw(), in.gripper_pose().orientation_xyzw());
  EXPECT_EQ(out.gripper_width(), in.gripper_width());
  EXPECT_EQ(out.options().num_steps(), 10u);
  EXPECT_EQ(out.options().sampler(), adpro::msg::SAMPLER_DDIM);
  EXPECT_TRUE(out.options().use_inc());
  EXPECT_FALSE(out.options().use_og());
  EXPECT_TRUE(out.options().use_sgc());
  EXPECT_EQ(out.options().guidance(), adpro::msg::GUIDANCE_DSG);
  EXPECT_EQ(out.options().seed(), 12345u);
  EXPECT_EQ(out.options().deadline_ms(), 250u);
  EXPECT_EQ(out.options().model_name(), "place-twin");
  EXPECT_EQ(out.options().model_version(), 3u);
  EXPECT_TRUE(out == in);
}

TEST(IdlSerializationTest, ReplyWithTrajectoryRoundTrips) {
  adpro::msg::DenoiseReply in;
  in.client_id("robot-7/arm-left");
  in.request_id(42);
  in.status(adpro::msg::STATUS_INVALID_ARGUMENT);
  in.message("scene_cloud: length 10 is not a multiple of 3 (flat x y z triples)");
  for (int i = 0; i < 16; ++i) {
    adpro::msg::Action a;
    adpro::msg::Pose p;
    p.position({0.01 * i, 0.02 * i, 0.5});
    p.orientation_xyzw({0.0, 0.0, 0.0, 1.0});
    a.pose(p);
    a.gripper_width(0.001f * static_cast<float>(i));
    in.actions().push_back(a);
  }
  adpro::msg::RegistrationSummary reg;
  reg.fitness(0.93f);
  reg.inlier_rmse(0.0012f);
  reg.used(true);
  in.registration(reg);
  in.model_name("place-twin");
  in.model_version(2);
  adpro::msg::TimingMs t;
  t.queue(0.5f);
  t.registration(40.f);
  t.encode(2.f);
  t.denoise(11.f);
  t.total(54.f);
  in.timing_ms(t);
  in.steps_run(10);
  in.batch_size(8);
  const auto out = RoundTrip<adpro::msg::DenoiseReplyPubSubType>(in);
  EXPECT_TRUE(out == in);
  ASSERT_EQ(out.actions().size(), 16u);
  EXPECT_EQ(out.actions()[15].pose().position()[1], 0.3);
  EXPECT_EQ(out.message(), in.message());
}

TEST(IdlSerializationTest, StatusAndModelControlRoundTrip) {
  adpro::msg::ServerStatus status;
  status.server_id("adpro-1");
  status.ready(true);
  status.model_name("place-twin");
  status.model_version(5);
  status.queue_depth(3);
  adpro::msg::StatusCounters counters;
  counters.ok(1000);
  counters.overloaded(7);
  status.counters(counters);
  EXPECT_TRUE(RoundTrip<adpro::msg::ServerStatusPubSubType>(status) == status);

  adpro::msg::ModelControlReply reply;
  reply.status(adpro::msg::STATUS_OK);
  reply.serving_version(5);
  adpro::msg::ModelVersionInfo v;
  v.model_name("place-twin");
  v.version(6);
  v.state(adpro::msg::VERSION_REFUSED);
  v.message("model.safetensors: tensor 'head.w' has a NaN");
  reply.versions().push_back(v);
  const auto out = RoundTrip<adpro::msg::ModelControlReplyPubSubType>(reply);
  EXPECT_TRUE(out == reply);
  ASSERT_EQ(out.versions().size(), 1u);
  EXPECT_EQ(out.versions()[0].state(), adpro::msg::VERSION_REFUSED);
}

}  // namespace
