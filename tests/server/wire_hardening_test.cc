// What arrives from the network cannot stop adpro-server or a client, and a client that
// dies costs no other client a reply (issue #14). adpro-server runs as a real process on a
// private domain; raw bytes are written by a real Fast DDS participant in this process with
// a type support that publishes bytes as they are under adpro's type names.
#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>

#include <atomic>
#include <fstream>
#include <future>
#include <iterator>

#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/publisher/DataWriter.hpp>
#include <fastdds/dds/publisher/Publisher.hpp>
#include <fastdds/dds/topic/Topic.hpp>
#include <fastdds/dds/topic/TypeSupport.hpp>
#include <gtest/gtest.h>

#include "adpro/msg/adproPubSubTypes.h"
#include "adpro/wire/service_entities.h"
#include "episode_request.h"
#include "server_process.h"
#include "test_requests.h"
#include "testing/wire_bytes.h"

namespace adpro::testing {
namespace {

namespace dds = eprosima::fastdds::dds;
using client::CallCode;
using client::CallResult;
using client::Client;
using Bytes = std::vector<std::uint8_t>;
using namespace std::chrono_literals;

// Waits (bounded) for `condition`, checking every 20 ms: for states another process
// reaches, never a fixed sleep standing in for one.
template <typename Condition>
bool WaitUntil(Condition condition, std::chrono::milliseconds bound = 30s) {
  const auto until = std::chrono::steady_clock::now() + bound;
  while (!condition()) {
    if (std::chrono::steady_clock::now() >= until) return false;
    std::this_thread::sleep_for(20ms);
  }
  return true;
}

// A participant that writes raw bytes on one of the service's topics under `type_name`.
class RawWriter {
 public:
  RawWriter(const std::string& topic, const std::string& type_name, const dds::DataWriterQos& qos,
            const std::string& profile = "adpro_test", const std::string& partition = "", bool keyed = false) {
    std::string error;
    participant_ = wire::CreateParticipant({TestDomain(), TestProfiles(), profile, "raw writer", nullptr, {}, {}}, &error);
    EXPECT_NE(participant_, nullptr) << error;
    if (participant_ == nullptr) return;
    dds::TypeSupport type(new RawBytesType(type_name, keyed));
    type.register_type(participant_);
    auto* t = participant_->create_topic(topic, type_name, dds::TOPIC_QOS_DEFAULT);
    dds::PublisherQos publisher_qos = dds::PUBLISHER_QOS_DEFAULT;
    if (!partition.empty()) publisher_qos.partition().push_back(partition.c_str());
    auto* publisher = participant_->create_publisher(publisher_qos);
    writer_ = publisher->create_datawriter(t, qos);
    EXPECT_NE(writer_, nullptr);
  }
  ~RawWriter() { Leave(); }
  void Leave() {
    wire::DeleteParticipant(participant_);
    participant_ = nullptr;
    writer_ = nullptr;
  }
  bool WaitForReader() {
    return writer_ != nullptr && WaitUntil([&] {
             dds::PublicationMatchedStatus s;
             writer_->get_publication_matched_status(s);
             return s.current_count > 0;
           });
  }
  bool Write(Bytes bytes) { return writer_ != nullptr && writer_->write(&bytes); }
  // Until every matched reader has acknowledged what was written.
  bool WaitForAcknowledgments() {
    return writer_ != nullptr &&
           writer_->wait_for_acknowledgments(eprosima::fastrtps::Duration_t(10, 0)) == ReturnCode_t::RETCODE_OK;
  }

 private:
  dds::DomainParticipant* participant_ = nullptr;
  dds::DataWriter* writer_ = nullptr;
};

class WireHardeningTest : public ::testing::Test {
 protected:
  static msg::DenoiseRequest Request(std::uint64_t seed, bool inc = false, unsigned steps = 0) {
    return TestRequest(seed, seed, inc, steps);
  }

  static std::unique_ptr<Client> Connect(const ServerProcess& server, const std::string& id,
                                         const std::string& profiles = "", const std::string& profile = "") {
    client::ClientOptions o = TestClientOptions(server.service(), id);
    if (!profiles.empty()) {
      o.profiles_file = profiles;
      o.participant_profile = profile;
    }
    std::string error;
    auto c = Client::Create(o, &error);
    EXPECT_TRUE(c) << error;
    EXPECT_TRUE(c && c->WaitForServer(60s)) << server.Log();
    return c;
  }

  // The latest status once nothing is in flight.
  static msg::ServerStatus IdleStatus(Client& client) {
    msg::ServerStatus s;
    EXPECT_TRUE(WaitUntil([&] { return client.ReadStatus(&s, 1s) && s.in_flight() == 0 && s.queue_depth() == 0; }));
    return s;
  }

  static std::uint64_t Accounted(const msg::StatusCounters& c) {
    return c.ok() + c.invalid_argument() + c.overloaded() + c.deadline_exceeded() + c.model_unavailable() +
           c.internal() + c.dropped() + c.undelivered();
  }
};

TEST_F(WireHardeningTest, MalformedRequestBytesAreDroppedCountedAndNeverAnswered) {
  ServerProcess server(TestService("raw"));
  ASSERT_TRUE(server.Start());
  auto client = Connect(server, "well-behaved");
  ASSERT_TRUE(client);
  const wire::ServiceTopics topics = wire::TopicsFor(server.service());
  RawWriter raw(topics.denoise_request, msg::DenoiseRequestPubSubType().getName(), wire::RequestReplyWriterQos(nullptr));
  ASSERT_TRUE(raw.WaitForReader());

  msg::DenoiseRequest base = Request(1);
  base.client_id("raw");
  base.request_id(1);
  const Bytes good = CdrBytes<msg::DenoiseRequestPubSubType>(base);
  std::vector<std::pair<std::string, Bytes>> bad;
  for (const auto& [name, set] : BoolOptions()) {
    const long at = BoolOptionOffset(base, set);
    ASSERT_GT(at, 0) << name;
    Bytes b = good;
    b[static_cast<std::size_t>(at)] = 209;
    bad.emplace_back(std::string(name) + " = 209", b);
  }
  {
    Bytes b = good;
    b[static_cast<std::size_t>(BoolOptionOffset(base, &msg::DenoiseOptions::use_inc))] = 2;
    bad.emplace_back("use_inc = 2", b);
  }
  // gripper_cloud's length: after the encapsulation (4), client_id "raw" (8), request_id (8).
  ASSERT_EQ(std::uint32_t{good[20]} | std::uint32_t{good[21]} << 8 | std::uint32_t{good[22]} << 16,
            base.gripper_cloud().size());
  for (std::uint32_t length : {0xFFFFFFF0u, static_cast<std::uint32_t>(good.size())}) {
    Bytes b = good;
    std::memcpy(&b[20], &length, 4);
    bad.emplace_back("gripper_cloud length " + std::to_string(length), b);
  }
  bad.emplace_back("truncated mid-cloud", Bytes(good.begin(), good.begin() + static_cast<long>(good.size() / 2)));
  bad.emplace_back("truncated in the options", Bytes(good.begin(), good.end() - 12));
  bad.emplace_back("encapsulation only", Bytes(good.begin(), good.begin() + 4));

  // The first one until it is counted (the server's volatile reader ignores what the writer
  // sent before the reader matched it), then each of the others once.
  msg::ServerStatus s;
  std::uint64_t probes = 0;
  ASSERT_TRUE(WaitUntil([&] {
    probes += raw.Write(bad[0].second) ? 1 : 0;
    return client->ReadStatus(&s, 200ms) && s.counters().malformed_samples() >= 1;
  })) << server.Log();
  const std::uint64_t first = s.counters().malformed_samples();
  for (std::size_t i = 1; i < bad.size(); ++i) ASSERT_TRUE(raw.Write(bad[i].second)) << bad[i].first;
  const std::uint64_t expected = first + bad.size() - 1;
  ASSERT_TRUE(WaitUntil([&] { return client->ReadStatus(&s, 1s) && s.counters().malformed_samples() >= expected; }))
      << "malformed samples counted: " << s.counters().malformed_samples() << " of " << expected << "\n"
      << server.Log();
  EXPECT_TRUE(server.Running());

  // The server stays up and serves the next well-formed request; none of the malformed ones
  // was taken as a request (received counts only this client's).
  const CallResult after = client->Denoise(Request(2), 30s);
  ASSERT_EQ(after.code, CallCode::kOk) << after.message;
  EXPECT_EQ(after.reply.status(), msg::STATUS_OK) << after.reply.message();
  s = IdleStatus(*client);
  // Probes still on their way when the first was counted may be counted too.
  EXPECT_GE(s.counters().malformed_samples(), expected);
  EXPECT_LE(s.counters().malformed_samples(), probes + bad.size() - 1);
  EXPECT_EQ(s.counters().received(), 1u);
  EXPECT_EQ(s.counters().malformed_datagrams(), 0u) << "well-formed traffic was dropped by the RTPS guard";
  EXPECT_EQ(client->malformed_samples(), 0u);
  EXPECT_EQ(server.Kill(SIGTERM), 0) << server.Log();
  EXPECT_NE(server.Log().find("malformed sample adpro::msg::DenoiseRequest dropped"), std::string::npos) << server.Log();
}

TEST_F(WireHardeningTest, MalformedStatusRepliesAndControlRepliesDoNotStopAClient) {
  const std::string service = TestService("client_side");
  std::string error;
  auto client = Client::Create(TestClientOptions(service, "robot"), &error);
  ASSERT_TRUE(client) << error;
  const wire::ServiceTopics topics = wire::TopicsFor(service);
  msg::ServerStatus status;
  status.server_id("forged");
  status.ready(true);
  Bytes bad_status = CdrBytes<msg::ServerStatusPubSubType>(status);
  {
    msg::ServerStatus not_ready = status;
    not_ready.ready(false);
    const long at = SingleDifference(bad_status, CdrBytes<msg::ServerStatusPubSubType>(not_ready));
    ASSERT_GT(at, 0);
    bad_status[static_cast<std::size_t>(at)] = 209;
  }
  msg::DenoiseReply reply;
  reply.client_id("robot");
  reply.request_id(1);
  reply.registration().used(true);
  Bytes bad_reply = CdrBytes<msg::DenoiseReplyPubSubType>(reply);
  {
    msg::DenoiseReply unused = reply;
    unused.registration().used(false);
    const long at = SingleDifference(bad_reply, CdrBytes<msg::DenoiseReplyPubSubType>(unused));
    ASSERT_GT(at, 0);
    bad_reply[static_cast<std::size_t>(at)] = 209;
  }
  msg::ModelControlReply control;
  control.versions().resize(3);
  Bytes bad_control = CdrBytes<msg::ModelControlReplyPubSubType>(control);
  bad_control.resize(6);  // the encapsulation and half of client_id's length

  RawWriter status_writer(topics.status, msg::ServerStatusPubSubType().getName(), wire::StatusWriterQos(nullptr),
                          "adpro_test", "", /*keyed=*/true);
  RawWriter control_writer(topics.model_reply, msg::ModelControlReplyPubSubType().getName(),
                           wire::ReplyWriterQos(nullptr));
  ASSERT_TRUE(status_writer.WaitForReader() && control_writer.WaitForReader());
  // A volatile reader drops what a writer sent before the reader had matched it, so each
  // sample is written until the client counts it.
  // Status samples are deserialized as they arrive: ReadStatus finds none.
  msg::ServerStatus read;
  std::uint64_t before = client->malformed_samples();
  EXPECT_TRUE(WaitUntil([&] {
    const bool got = status_writer.Write(bad_status) && client->ReadStatus(&read, 100ms);
    EXPECT_FALSE(got) << "a malformed status reached the caller";
    return client->malformed_samples() > before;
  }));
  // A well-formed status of the forged instance: the client makes its reply reader, in the
  // instance's partition, where the forged reply writer is.
  EXPECT_TRUE(WaitUntil([&] {
    return status_writer.Write(CdrBytes<msg::ServerStatusPubSubType>(status)) && client->Instances().size() == 1;
  }));
  RawWriter reply_writer(topics.denoise_reply, msg::DenoiseReplyPubSubType().getName(), wire::ReplyWriterQos(nullptr),
                         "adpro_test", "forged");
  ASSERT_TRUE(reply_writer.WaitForReader());
  // Replies are deserialized by the client's listener as they arrive.
  for (auto [writer, bytes] : {std::pair{&reply_writer, &bad_reply}, std::pair{&control_writer, &bad_control}}) {
    before = client->malformed_samples();
    EXPECT_TRUE(WaitUntil([&, w = writer, b = bytes] { return w->Write(*b) && client->malformed_samples() > before; }))
        << "sample " << (writer == &reply_writer ? "reply" : "control");
  }
}

// The datagram of ../shared/repro (a malformed DATA_FRAG that makes an unguarded Fast DDS
// 2.9.1 participant free a pointer it does not own), sent to every participant port of the
// test's domain on loopback: discovery (metatraffic) and user unicast, participants 0-5.
int SendDatagramToDomain(const Bytes& datagram) {
  const int sock = socket(AF_INET, SOCK_DGRAM, 0);
  if (sock < 0) return 0;
  int sent = 0;
  for (int participant = 0; participant < 6; ++participant) {
    for (int offset : {10, 11}) {  // RTPS port mapping: PB 7400, DG 250, PG 2, d1 10, d3 11
      sockaddr_in to{};
      to.sin_family = AF_INET;
      to.sin_port = htons(static_cast<std::uint16_t>(7400 + 250 * TestDomain() + offset + 2 * participant));
      to.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
      if (sendto(sock, datagram.data(), datagram.size(), 0, reinterpret_cast<sockaddr*>(&to), sizeof(to)) > 0) ++sent;
    }
  }
  close(sock);
  return sent;
}

class DatagramTest : public WireHardeningTest, public ::testing::WithParamInterface<const char*> {};

TEST_P(DatagramTest, TheDatagramThatAbortsFastDdsIsDroppedCountedAndTheServerServes) {
  const std::string profile_name = GetParam();
  const bool same_host = profile_name == std::string("same_host");
  const std::string profiles = same_host ? std::string(ADPRO_DEPLOY_DIR) + "/fastdds/same_host.xml" : TestProfiles();
  ServerProcess server(TestService(std::string("datagram_") + profile_name), "", "", same_host ? profiles : "");
  ASSERT_TRUE(server.Start());
  auto client = same_host ? Connect(server, "robot", profiles, "adpro_same_host") : Connect(server, "robot");
  ASSERT_TRUE(client);
  ASSERT_EQ(client->Denoise(Request(1), 30s).code, CallCode::kOk);

  std::ifstream in(std::string(ADPRO_TEST_DATA_DIR) + "/rtps/datafrag_bad_free.bin", std::ios::binary);
  ASSERT_TRUE(in);
  const Bytes datagram((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  ASSERT_GT(SendDatagramToDomain(datagram), 0);
  msg::ServerStatus s;
  ASSERT_TRUE(WaitUntil([&] { return client->ReadStatus(&s, 1s) && s.counters().malformed_datagrams() >= 1; }))
      << server.Log();
  EXPECT_TRUE(server.Running());
  // The client's participant is guarded the same way; whether it got a copy depends on the
  // port Fast DDS gave it (participants of two processes may share one with SO_REUSEADDR,
  // and then only one of them receives), so it is not asserted here. It is still alive.

  const CallResult after = client->Denoise(Request(2), 30s);
  ASSERT_EQ(after.code, CallCode::kOk) << after.message;
  EXPECT_EQ(after.reply.status(), msg::STATUS_OK);
  EXPECT_EQ(server.Kill(SIGTERM), 0) << server.Log();
  EXPECT_NE(server.Log().find("malformed datagram from"), std::string::npos) << server.Log();
}

INSTANTIATE_TEST_SUITE_P(Profiles, DatagramTest, ::testing::Values("udp_loopback", "same_host"));

TEST_F(WireHardeningTest, AClientKilledMidRunCostsTheNextClientNothing) {
  ServerProcess server(TestService("dead_client"));
  ASSERT_TRUE(server.Start());
  auto survivor = Connect(server, "survivor");
  ASSERT_TRUE(survivor);
  const std::string log = ::testing::TempDir() + "/adpro_dead_client_" + std::to_string(getpid()) + ".log";
  const pid_t doomed =
      Spawn({ADPRO_CRASH_CLIENT_EXE, std::to_string(TestDomain()), server.service(), TestProfiles(), "load"}, log);
  ASSERT_GT(doomed, 0);
  int status = 0;
  waitpid(doomed, &status, 0);
  ASSERT_TRUE(WIFSIGNALED(status) && WTERMSIG(status) == SIGKILL) << "the load client did not die as planned";

  // Its participant's 20 s lease keeps its reply reader matched, unacknowledging, for all of
  // this: 400 calls, one at a time, 2 s each.
  int ok = 0;
  std::string failures;
  for (int i = 0; i < 400; ++i) {
    const CallResult r = survivor->Denoise(Request(static_cast<std::uint64_t>(100 + i)), 2s);
    if (r.code == CallCode::kOk && r.reply.status() == msg::STATUS_OK) {
      ++ok;
    } else if (failures.size() < 2000) {
      failures += std::to_string(i) + ": " + client::CallCodeName(r.code) + " " + r.message + "\n";
    }
  }
  EXPECT_EQ(ok, 400) << failures << server.Log();

  // Every request the server took is accounted for: answered, dropped or undelivered. The
  // status is a snapshot taken once a period, so a request counted received just before it
  // may be counted dropped just after, and a snapshot between two of the survivor's calls is
  // idle and balanced too, a period before its last calls (seen in CI: 435 of 440): wait for
  // an idle status that balances and holds all of them (a request lost for good never
  // does, and the wait fails). They are the dead client's 40 answered requests and the
  // survivor's 400; of the 8 it had in flight when it died, those still inside its process
  // when SIGKILL came never left it.
  msg::ServerStatus s;
  std::ifstream doomed_log(log);
  EXPECT_TRUE(WaitUntil([&] {
    return survivor->ReadStatus(&s, 1s) && s.in_flight() == 0 && s.queue_depth() == 0 &&
           Accounted(s.counters()) == s.counters().received() && s.counters().received() >= 440u;
  })) << "ok " << s.counters().ok() << ", dropped " << s.counters().dropped() << ", undelivered "
      << s.counters().undelivered() << ", received " << s.counters().received() << "; the dead client said:\n"
      << std::string(std::istreambuf_iterator<char>(doomed_log), {});
  EXPECT_EQ(server.Kill(SIGTERM), 0);
  EXPECT_NE(server.Log().find(" received: "), std::string::npos) << server.Log();
}

TEST_F(WireHardeningTest, AClientOfAnotherVendorThatLeavesHasItsQueuedWorkDropped) {
  ServerProcess server(TestService("vendor"), "  max_batch_size: 2\n");
  ASSERT_TRUE(server.Start());
  auto observer = Connect(server, "observer");
  ASSERT_TRUE(observer);
  const wire::ServiceTopics topics = wire::TopicsFor(server.service());
  // Requests as another vendor writes them: the payload's ids, no related_sample_identity.
  RawWriter other_vendor(topics.denoise_request, msg::DenoiseRequestPubSubType().getName(),
                         wire::RequestReplyWriterQos(nullptr));
  ASSERT_TRUE(other_vendor.WaitForReader());
  // Until the server's reader has matched this writer (it ignores what came before).
  msg::DenoiseRequest probe = Request(500);
  probe.client_id("cyclone-robot");
  msg::ServerStatus s;
  ASSERT_TRUE(WaitUntil([&] {
    return other_vendor.Write(CdrBytes<msg::DenoiseRequestPubSubType>(probe)) && observer->ReadStatus(&s, 200ms) &&
           s.counters().received() >= 1;
  }));
  ASSERT_TRUE(other_vendor.WaitForAcknowledgments());
  s = IdleStatus(*observer);
  const std::uint64_t probes = s.counters().received();
  // Enough INC requests that many are still queued when the last has arrived (the server's
  // queue holds 64), however fast the engine answers them.
  constexpr int kQueued = 60;
  for (int i = 0; i < kQueued; ++i) {
    msg::DenoiseRequest r = Request(static_cast<std::uint64_t>(i + 1), /*inc=*/true, 3);
    r.client_id("cyclone-robot");
    r.request_id(static_cast<unsigned long long>(i + 1));
    ASSERT_TRUE(other_vendor.Write(CdrBytes<msg::DenoiseRequestPubSubType>(r)));
  }
  ASSERT_TRUE(WaitUntil([&] { return observer->ReadStatus(&s, 1s) && s.counters().received() >= probes + kQueued; }));
  ASSERT_GE(s.in_flight(), 10u) << "the work finished before the client left: nothing to test";
  other_vendor.Leave();
  s = IdleStatus(*observer);
  EXPECT_EQ(s.counters().received(), probes + kQueued);
  EXPECT_GT(s.counters().dropped(), 0u) << "ok " << s.counters().ok();
  EXPECT_EQ(Accounted(s.counters()), s.counters().received());
  const CallResult after = observer->Denoise(Request(77), 30s);
  EXPECT_EQ(after.code, CallCode::kOk) << after.message;
}

TEST_F(WireHardeningTest, DenoiseAsyncReturnsBeforeAServerMatchesAndSendsOnceOneDoes) {
  const std::string service = TestService("late_server");
  std::string error;
  auto client = Client::Create(TestClientOptions(service, "early"), &error);
  ASSERT_TRUE(client) << error;
  std::promise<CallResult> early, lonely;
  client->DenoiseAsync(Request(1), 300ms, [&](CallResult r) { lonely.set_value(std::move(r)); });
  auto lonely_result = lonely.get_future();
  // Returned at once: the call is parked, not waiting in DenoiseAsync.
  EXPECT_EQ(client->pending_calls(), 1u);
  const CallResult no_server = lonely_result.get();
  EXPECT_EQ(no_server.code, CallCode::kNoServer) << no_server.message;

  std::atomic<bool> returned{false};
  client->DenoiseAsync(Request(2), 90s, [&](CallResult r) {
    EXPECT_TRUE(returned.load()) << "the callback ran before DenoiseAsync returned";
    early.set_value(std::move(r));
  });
  returned = true;
  auto early_result = early.get_future();
  ServerProcess server(service);
  ASSERT_TRUE(server.Start());
  const CallResult served = early_result.get();
  ASSERT_EQ(served.code, CallCode::kOk) << served.message << "\n" << server.Log();
  EXPECT_EQ(served.reply.status(), msg::STATUS_OK);
}

}  // namespace
}  // namespace adpro::testing
