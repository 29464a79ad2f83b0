// The engine in-process, on the real default model: every request completes exactly once,
// with the status its situation calls for, and batching never changes a request's answer.
#include "adpro/serving/inference_engine.h"

#include <future>

#include <gtest/gtest.h>

#include "adpro/task/place_twin.h"

namespace adpro {
namespace {

class InferenceEngineTest : public ::testing::Test {
 protected:
  void SetUp() override {
    auto model = LoadServedModel("adp-reference", 1, ADPRO_DEFAULT_MODEL_DIR);
    ASSERT_TRUE(model.ok()) << model.status().ToString();
    registry_.Serve(*model);
    auto episode = task::GeneratePlaceTwin({}, 1'000'003);
    ASSERT_TRUE(episode.ok());
    episode_ = *episode;
  }

  ServeRequest Request(std::uint64_t seed, int steps = 10) const {
    ServeRequest r;
    r.client_key = "test";
    r.input = {episode_.gripper, episode_.scene, episode_.instruction, episode_.world_T_gripper_current,
               episode_.gripper_width_current_m};
    r.options.use_inc = false;  // fast: the engine, not the registration, is under test
    r.options.sampler.steps = steps;
    r.options.seed = seed;
    return r;
  }

  std::unique_ptr<InferenceEngine> Engine(EngineOptions options) {
    auto engine = InferenceEngine::Create(options, &registry_);
    EXPECT_TRUE(engine.ok()) << engine.status().ToString();
    return std::move(*engine);
  }

  // Submits and returns a future of the result; counts completions per request.
  std::future<ServeResult> Submit(InferenceEngine& engine, ServeRequest request) {
    auto promise = std::make_shared<std::promise<ServeResult>>();
    auto calls = std::make_shared<std::atomic<int>>(0);
    engine.Submit(std::move(request), [promise, calls](ServeResult r) {
      if (calls->fetch_add(1) == 0) promise->set_value(std::move(r));
      else ADD_FAILURE() << "a request completed twice";
    });
    return promise->get_future();
  }

  ModelRegistry registry_{{"adp-reference"}};
  task::Episode episode_;
};

TEST_F(InferenceEngineTest, ServesARequestWithTheModelVersionAndTiming) {
  auto engine = Engine({});
  ServeResult r = Submit(*engine, Request(5)).get();
  ASSERT_TRUE(r.status.ok()) << r.status.ToString();
  ASSERT_EQ(r.actions.size(), 1u);
  EXPECT_EQ(r.model_name, "adp-reference");
  EXPECT_EQ(r.model_version, 1u);
  EXPECT_EQ(r.steps_run, 10);
  EXPECT_GE(r.batch_size, 1);
  EXPECT_GT(r.timing.total_ms, 0.0);
  EXPECT_GE(r.timing.total_ms, r.timing.denoise_ms);
}

TEST_F(InferenceEngineTest, BatchedRequestsEqualTheSameRequestsAlone) {
  auto engine = Engine({});
  std::vector<ServeResult> alone;
  for (std::uint64_t seed : {11, 12, 13}) alone.push_back(Submit(*engine, Request(seed, 10 + static_cast<int>(seed))).get());
  // Different step counts in one burst: they join together and leave at different steps.
  std::vector<std::future<ServeResult>> together;
  for (int copy = 0; copy < 4; ++copy) {
    for (std::uint64_t seed : {11, 12, 13}) together.push_back(Submit(*engine, Request(seed, 10 + static_cast<int>(seed))));
  }
  int max_batch = 0;
  for (std::size_t i = 0; i < together.size(); ++i) {
    ServeResult r = together[i].get();
    ASSERT_TRUE(r.status.ok()) << r.status.ToString();
    const ServeResult& a = alone[i % 3];
    EXPECT_EQ(r.steps_run, a.steps_run);
    EXPECT_EQ(r.actions[0].world_T_gripper.position, a.actions[0].world_T_gripper.position);
    EXPECT_EQ(r.actions[0].gripper_width_m, a.actions[0].gripper_width_m);
    max_batch = std::max(max_batch, r.batch_size);
  }
  EXPECT_GT(max_batch, 1) << "the burst never shared a predictor step";
}

TEST_F(InferenceEngineTest, BadInputIsRefusedAtAdmissionNamingTheField) {
  auto engine = Engine({});
  ServeRequest bad = Request(1);
  bad.input.instruction.resize(3);
  ServeResult r = Submit(*engine, bad).get();
  EXPECT_EQ(r.status.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(r.status.message().find("instruction"), std::string::npos) << r.status.message();
  bad = Request(1);
  bad.model_name = "nope";
  EXPECT_EQ(Submit(*engine, bad).get().status.code(), StatusCode::kModelUnavailable);
  bad = Request(1);
  bad.model_version = 9;
  EXPECT_EQ(Submit(*engine, bad).get().status.code(), StatusCode::kModelUnavailable);
  bad = Request(1);
  bad.deadline_ms = 1e9;
  r = Submit(*engine, bad).get();
  EXPECT_NE(r.status.message().find("deadline_ms"), std::string::npos) << r.status.message();
  EXPECT_EQ(engine->Load().in_flight, 0u);
}

TEST_F(InferenceEngineTest, AFullQueueAnswersOverloaded) {
  EngineOptions options;
  options.max_queue_size = 2;
  auto engine = Engine(options);
  std::vector<std::future<ServeResult>> results;
  for (int i = 0; i < 12; ++i) results.push_back(Submit(*engine, Request(static_cast<std::uint64_t>(i + 1), 40)));
  int ok = 0, overloaded = 0;
  for (auto& f : results) {
    const ServeResult r = f.get();
    if (r.status.ok()) ++ok;
    else if (r.status.code() == StatusCode::kOverloaded) ++overloaded;
    else ADD_FAILURE() << r.status.ToString();
  }
  EXPECT_GT(overloaded, 0);
  EXPECT_GT(ok, 0);
}

TEST_F(InferenceEngineTest, DeadlinesEndQueuedAndRunningWork) {
  auto engine = Engine({});
  ServeRequest slow = Request(3, 10);
  slow.options.use_inc = true;  // registration alone takes longer than the deadline
  slow.deadline_ms = 1;
  ServeResult r = Submit(*engine, slow).get();
  EXPECT_EQ(r.status.code(), StatusCode::kDeadlineExceeded) << r.status.ToString();
  ServeRequest long_chain = Request(3, 100);  // 100 steps take longer than 4 ms
  long_chain.deadline_ms = 4;
  r = Submit(*engine, long_chain).get();
  EXPECT_EQ(r.status.code(), StatusCode::kDeadlineExceeded) << r.status.ToString();
  EXPECT_LT(r.steps_run, 100);
  EXPECT_TRUE(Submit(*engine, Request(3)).get().status.ok());
}

TEST_F(InferenceEngineTest, CancelledClientsWorkIsDropped) {
  EngineOptions options;
  auto engine = Engine(options);
  std::vector<std::future<ServeResult>> results;
  for (int i = 0; i < 6; ++i) {
    ServeRequest r = Request(static_cast<std::uint64_t>(i + 1), 100);
    r.client_key = "gone";
    results.push_back(Submit(*engine, r));
  }
  engine->CancelClient("gone");
  for (auto& f : results) EXPECT_EQ(f.get().status.code(), StatusCode::kCancelled);
  ServeRequest other = Request(2);
  other.client_key = "still-here";
  EXPECT_TRUE(Submit(*engine, other).get().status.ok());
}

TEST_F(InferenceEngineTest, ShutdownDrainsThenRefuses) {
  auto engine = Engine({});
  std::vector<std::future<ServeResult>> results;
  for (int i = 0; i < 4; ++i) results.push_back(Submit(*engine, Request(static_cast<std::uint64_t>(i + 1), 20)));
  engine->Shutdown(std::chrono::seconds(30));
  for (auto& f : results) EXPECT_TRUE(f.get().status.ok());
  EXPECT_EQ(Submit(*engine, Request(1)).get().status.code(), StatusCode::kOverloaded);
}

TEST_F(InferenceEngineTest, ShutdownPastTheDrainBoundEndsWorkWithAnError) {
  auto engine = Engine({});
  std::vector<std::future<ServeResult>> results;
  for (int i = 0; i < 8; ++i) results.push_back(Submit(*engine, Request(static_cast<std::uint64_t>(i + 1), 100)));
  engine->Shutdown(std::chrono::milliseconds(0));
  int internal = 0;
  for (auto& f : results) {
    const ServeResult r = f.get();
    if (r.status.code() == StatusCode::kInternal) ++internal;
    else EXPECT_TRUE(r.status.ok()) << r.status.ToString();
  }
  EXPECT_GT(internal, 0);
}

}  // namespace
}  // namespace adpro
