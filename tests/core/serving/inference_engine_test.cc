// The engine in-process, on the real default model: every request completes exactly once,
// with the status its situation calls for, and batching never changes a request's answer.
// The batching policy itself is tested in step_batcher_test.cc; here a FakeClock (which
// moves only when a test moves it) makes the engine's batching deterministic: with a long
// batching delay, an idle engine starts only when max_batch_size requests are ready, or
// when Shutdown begins. No sleeps, no wall-clock thresholds.
#include "adpro/serving/inference_engine.h"

#include <atomic>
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

  // An engine on the fake clock that starts a batch only when `batch` requests are ready
  // (or Shutdown begins): the clock never reaches the end of the batching delay by itself.
  std::unique_ptr<InferenceEngine> HeldEngine(std::size_t batch) {
    EngineOptions options;
    options.clock = clock_;
    options.max_batch_size = batch;
    options.max_queue_delay_ms = 1000;
    options.wait_for_arrivals = true;  // hold for the burst's later items
    return Engine(options);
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

  std::shared_ptr<FakeClock> clock_ = std::make_shared<FakeClock>();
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
  std::vector<ServeResult> alone;
  {
    auto engine = Engine({});
    for (std::uint64_t seed : {11, 12, 13}) {
      alone.push_back(Submit(*engine, Request(seed, 10 + static_cast<int>(seed))).get());
      ASSERT_TRUE(alone.back().status.ok()) << alone.back().status.ToString();
      EXPECT_EQ(alone.back().batch_size, 1);
    }
  }
  auto expect_as_alone = [&](const ServeResult& r, std::size_t i) {
    ASSERT_TRUE(r.status.ok()) << r.status.ToString();
    const ServeResult& a = alone[i % 3];
    EXPECT_EQ(r.steps_run, a.steps_run);
    EXPECT_EQ(r.actions[0].world_T_gripper.position, a.actions[0].world_T_gripper.position);
    EXPECT_EQ(r.actions[0].world_T_gripper.orientation.coeffs(), a.actions[0].world_T_gripper.orientation.coeffs());
    EXPECT_EQ(r.actions[0].gripper_width_m, a.actions[0].gripper_width_m);
  };
  // Twelve requests with different step counts in one batch (split over the two step
  // threads): they start together and leave at different steps.
  {
    auto engine = HeldEngine(12);
    std::vector<std::future<ServeResult>> together;
    for (int copy = 0; copy < 4; ++copy) {
      for (std::uint64_t seed : {11, 12, 13}) together.push_back(Submit(*engine, Request(seed, 10 + static_cast<int>(seed))));
    }
    for (std::size_t i = 0; i < together.size(); ++i) {
      const ServeResult r = together[i].get();
      expect_as_alone(r, i);
      EXPECT_EQ(r.batch_size, 12);
    }
  }
  // On the steady clock, with a 1 ms batching delay, the same burst batches however the
  // threads interleave (late ones join at step boundaries): the answers stay the same.
  {
    auto engine = Engine({});
    std::vector<std::future<ServeResult>> burst;
    for (int copy = 0; copy < 4; ++copy) {
      for (std::uint64_t seed : {11, 12, 13}) burst.push_back(Submit(*engine, Request(seed, 10 + static_cast<int>(seed))));
    }
    for (std::size_t i = 0; i < burst.size(); ++i) expect_as_alone(burst[i].get(), i);
  }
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
  options.clock = clock_;
  options.max_batch_size = 16;  // never reached: the admitted requests stay queued
  options.max_queue_delay_ms = 1000;
  options.wait_for_arrivals = true;  // hold for the burst's later items
  options.max_queue_size = 2;
  auto engine = Engine(options);
  std::vector<std::future<ServeResult>> results;
  for (int i = 0; i < 12; ++i) results.push_back(Submit(*engine, Request(static_cast<std::uint64_t>(i + 1))));
  // The bound counts requests waiting for the worker or for a slot; the one the worker is
  // preparing at a submission does not count then.
  const std::size_t admitted = engine->Load().in_flight;
  EXPECT_GE(admitted, 2u);
  EXPECT_LE(admitted, 2u + static_cast<std::size_t>(options.Resolved().registration_workers));
  engine->Shutdown(std::chrono::hours(1));  // drains the admitted ones
  std::size_t ok = 0;
  for (auto& f : results) {
    const ServeResult r = f.get();
    if (r.status.ok()) {
      ++ok;
    } else {
      EXPECT_EQ(r.status.code(), StatusCode::kOverloaded) << r.status.ToString();
      EXPECT_NE(r.status.message().find("queue full"), std::string::npos) << r.status.message();
    }
  }
  EXPECT_EQ(ok, admitted);
}

TEST_F(InferenceEngineTest, DeadlinesEndQueuedAndRunningWork) {
  // Queued: the request waits for a batch that never fills; its deadline passes.
  {
    auto engine = HeldEngine(8);
    ServeRequest queued = Request(3);
    queued.deadline_ms = 5;
    auto result = Submit(*engine, queued);
    clock_->AwaitWaiter(clock_->Now() + std::chrono::milliseconds(5));
    clock_->Advance(std::chrono::milliseconds(5));
    const ServeResult r = result.get();
    EXPECT_EQ(r.status.code(), StatusCode::kDeadlineExceeded) << r.status.ToString();
    EXPECT_EQ(r.steps_run, 0);
  }
  // Running: a 10-step and a 100-step request start together; when the short one ends (after
  // step 10), its callback moves the clock past the long one's deadline, which then ends
  // after the next step.
  {
    auto engine = HeldEngine(2);
    auto short_result = std::make_shared<std::promise<ServeResult>>();
    engine->Submit(Request(4, 10), [this, short_result](ServeResult r) {
      clock_->Advance(std::chrono::seconds(1));
      short_result->set_value(std::move(r));
    });
    ServeRequest long_chain = Request(3, 100);
    long_chain.deadline_ms = 500;
    const ServeResult r = Submit(*engine, long_chain).get();
    EXPECT_EQ(r.status.code(), StatusCode::kDeadlineExceeded) << r.status.ToString();
    EXPECT_EQ(r.steps_run, 11);
    EXPECT_TRUE(short_result->get_future().get().status.ok());
  }
}

TEST_F(InferenceEngineTest, CancelledClientsWorkIsDropped) {
  auto engine = HeldEngine(8);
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
  auto still_here = Submit(*engine, other);
  engine->Shutdown(std::chrono::hours(1));  // the drain starts it without the batching delay
  EXPECT_TRUE(still_here.get().status.ok());
}

TEST_F(InferenceEngineTest, ShutdownDrainsThenRefuses) {
  EngineOptions options;
  options.clock = clock_;  // the drain bound is never reached: everything drains
  auto engine = Engine(options);
  std::vector<std::future<ServeResult>> results;
  for (int i = 0; i < 4; ++i) results.push_back(Submit(*engine, Request(static_cast<std::uint64_t>(i + 1), 20)));
  engine->Shutdown(std::chrono::milliseconds::max());  // "forever" must not overflow the clock
  for (auto& f : results) EXPECT_TRUE(f.get().status.ok());
  const ServeResult refused = Submit(*engine, Request(1)).get();
  EXPECT_EQ(refused.status.code(), StatusCode::kOverloaded);
  EXPECT_EQ(engine->Load().in_flight, 0u);
}

TEST_F(InferenceEngineTest, ShutdownPastTheDrainBoundEndsWorkWithAnError) {
  auto engine = HeldEngine(9);  // the eight never start
  std::vector<std::future<ServeResult>> results;
  for (int i = 0; i < 8; ++i) results.push_back(Submit(*engine, Request(static_cast<std::uint64_t>(i + 1), 100)));
  engine->Shutdown(std::chrono::milliseconds(0));
  for (auto& f : results) {
    const ServeResult r = f.get();
    EXPECT_EQ(r.status.code(), StatusCode::kInternal) << r.status.ToString();
  }
  EXPECT_EQ(engine->Load().in_flight, 0u);
}

}  // namespace
}  // namespace adpro
