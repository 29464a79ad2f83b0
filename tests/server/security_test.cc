// DDS Security end to end (docs/security.md): a lab made by deploy/security/adpro-pki, a
// real adpro-server process with the server identity, and clients in this process and the
// `adpro` CLI as robot, operator, monitor, without credentials and from another lab.
#include <arpa/inet.h>
#include <linux/if_packet.h>
#include <net/ethernet.h>
#include <net/if.h>
#include <sys/socket.h>

#include <algorithm>
#include <atomic>
#include <cstring>
#include <functional>
#include <optional>
#include <filesystem>
#include <fstream>
#include <thread>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <fastdds/dds/publisher/DataWriter.hpp>
#include <fastdds/dds/publisher/Publisher.hpp>
#include <fastdds/dds/topic/TypeSupport.hpp>

#include "adpro/msg/adproPubSubTypes.h"
#include "adpro/wire/dds_security.h"
#include "adpro/wire/service_entities.h"
#include "server_process.h"
#include "test_requests.h"
#include "testing/model_versions.h"
#include "testing/wire_bytes.h"

namespace adpro::testing {
namespace {

namespace fs = std::filesystem;
using client::CallCode;
using client::Client;
using client::Operation;
using namespace std::chrono_literals;

// One lab per test process: the server, a robot, an operator, a monitor; and a robot of
// another lab (another identity CA) that must be refused.
class Lab {
 public:
  explicit Lab(const std::string& tag)
      : dir_(fs::temp_directory_path() / ("adpro_lab_" + tag + "_" + std::to_string(getpid()))) {
    fs::remove_all(dir_);
    const std::string pki = std::string(ADPRO_DEPLOY_DIR) + "/security/adpro-pki";
    ok_ = Make(pki, "lab", {{"server", "server"}, {"robot1", "robot"}, {"op", "operator"}, {"mon", "monitor"}}) &&
          Make(pki, "other", {{"robot9", "robot"}});
  }
  ~Lab() {
    if (std::getenv("ADPRO_KEEP_TEST_LOGS") == nullptr) fs::remove_all(dir_);
  }
  bool ok() const { return ok_; }
  const std::string& log() const { return log_; }
  std::string Participant(const std::string& lab, const std::string& name) const {
    return (dir_ / lab / "participants" / name).string();
  }
  const fs::path& dir() const { return dir_; }

 private:
  bool Make(const std::string& pki, const std::string& lab, const std::vector<std::pair<std::string, std::string>>& who) {
    const std::string path = (dir_ / lab).string();
    fs::create_directories(dir_);
    ToolRun r = RunTool({"/bin/bash", pki, "init", path});
    log_ += r.output;
    if (r.exit_code != 0) return false;
    for (const auto& [name, role] : who) {
      r = RunTool({"/bin/bash", pki, "enroll", path, name, role});
      log_ += r.output;
      if (r.exit_code != 0) return false;
    }
    return true;
  }
  fs::path dir_;
  bool ok_ = false;
  std::string log_;
};

class SecurityTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    lab_ = new Lab("suite");
    ASSERT_TRUE(lab_->ok()) << lab_->log();
    // Two versions of the default model, so that a swap is visible in the status.
    repo_ = new fs::path(lab_->dir() / "models");
    for (std::uint64_t v : {1, 2}) {
      PublishModelVersion(fs::path(ADPRO_MODELS_DIR) / "adp-reference/1", *repo_ / "adp-reference", v,
                          [](const fs::path&) {});
    }
    server_ = new ServerProcess(TestService("security"), "  max_batch_size: 8\n");
    ASSERT_TRUE(server_->Start({"--security", lab_->Participant("lab", "server"), "--model-repository", repo_->string()}));
  }
  void SetUp() override { ASSERT_TRUE(lab_ != nullptr && lab_->ok() && server_ != nullptr); }
  static void TearDownTestSuite() {
    delete server_;
    delete repo_;
    delete lab_;
  }

  static client::ClientOptions Options(const std::string& folder) {
    client::ClientOptions o = TestClientOptions(server_->service());
    if (!folder.empty()) o.security = wire::SecurityFilesInFolder(folder);
    return o;
  }
  static std::unique_ptr<Client> Connect(const std::string& folder) {
    std::string error;
    auto c = Client::Create(Options(folder), &error);
    EXPECT_TRUE(c) << error;
    return c;
  }
  static std::vector<std::string> Cli(const std::vector<std::string>& command, const std::string& folder) {
    std::vector<std::string> argv = {ADPRO_CLI_EXE};
    argv.insert(argv.end(), command.begin(), command.end());
    for (const std::string& a : {std::string("--domain"), std::to_string(TestDomain()), std::string("--service"),
                                 server_->service(), std::string("--profiles"), TestProfiles(), std::string("--profile"),
                                 std::string("adpro_test"), std::string("--wait-ms"), std::string("20000")}) {
      argv.push_back(a);
    }
    if (!folder.empty()) {
      argv.push_back("--security");
      argv.push_back(folder);
    }
    return argv;
  }
  std::string Robot() const { return lab_->Participant("lab", "robot1"); }
  std::string Operator() const { return lab_->Participant("lab", "op"); }
  std::string Monitor() const { return lab_->Participant("lab", "mon"); }

  static std::uint64_t ServedVersion() {
    auto c = Connect(lab_->Participant("lab", "mon"));
    msg::ServerStatus status;
    // The status is published every 200 ms: a fresh sample after whatever came before.
    std::this_thread::sleep_for(400ms);
    return c && c->ReadStatus(&status, 20s) ? status.model_version() : 0;
  }

  static Lab* lab_;
  static fs::path* repo_;
  static ServerProcess* server_;
};
Lab* SecurityTest::lab_ = nullptr;
fs::path* SecurityTest::repo_ = nullptr;
ServerProcess* SecurityTest::server_ = nullptr;

TEST_F(SecurityTest, AnEnrolledRobotGetsOkReplies) {
  auto robot = Connect(Robot());
  ASSERT_TRUE(robot);
  EXPECT_EQ(robot->Refused(Operation::kDenoise), "");
  ASSERT_TRUE(robot->WaitForServer(60s)) << server_->Log();
  for (std::uint64_t i = 0; i < 3; ++i) {
    const auto r = robot->Denoise(TestRequest(i, i + 1), 30s);
    ASSERT_EQ(r.code, CallCode::kOk) << r.message;
    EXPECT_EQ(r.reply.status(), msg::STATUS_OK) << r.reply.message();
  }
  EXPECT_NE(server_->Log().find("DDS Security on, identity CN=server,OU=server"), std::string::npos) << server_->Log();
}

TEST_F(SecurityTest, TheShippedSecureProfileConnects) {
  client::ClientOptions o = Options(Robot());
  o.profiles_file = std::string(ADPRO_DEPLOY_DIR) + "/fastdds/same_host.xml";
  o.participant_profile = "adpro_same_host_secure";
  std::string error;
  auto robot = Client::Create(o, &error);
  ASSERT_TRUE(robot) << error;
  ASSERT_TRUE(robot->WaitForServer(60s)) << server_->Log();
  const auto r = robot->Denoise(TestRequest(2, 3), 30s);
  ASSERT_EQ(r.code, CallCode::kOk) << r.message;
  EXPECT_EQ(r.reply.status(), msg::STATUS_OK);
}

TEST_F(SecurityTest, AMonitorReadsTheStatusAndNothingElse) {
  auto monitor = Connect(Monitor());
  ASSERT_TRUE(monitor);
  msg::ServerStatus status;
  ASSERT_TRUE(monitor->ReadStatus(&status, 60s)) << server_->Log();
  EXPECT_EQ(status.server_id(), "test-server");
  // Its permissions grant no request topic: the writers were refused, and a call says which.
  EXPECT_NE(monitor->Refused(Operation::kDenoise).find("rq/" + server_->service() + "/denoiseRequest"), std::string::npos)
      << monitor->Refused(Operation::kDenoise);
  const auto r = monitor->Denoise(TestRequest(0, 1), 2s);
  EXPECT_EQ(r.code, CallCode::kNotPermitted);

  const ToolRun cli = RunTool(Cli({"status"}, Monitor()));
  ASSERT_EQ(cli.exit_code, 0) << cli.output;
  const auto json = nlohmann::json::parse(cli.output.substr(cli.output.find('{')));
  EXPECT_EQ(json["server_id"], "test-server");
  const ToolRun denied =
      RunTool(Cli({"load", "--episodes", "1", "--concurrency", "1", "--duration", "1", "--warmup", "0"}, Monitor()));
  EXPECT_EQ(denied.exit_code, 1) << denied.output;
  EXPECT_NE(denied.output.find("not permitted: DDS Security"), std::string::npos) << denied.output;
  EXPECT_NE(denied.output.find("rq/" + server_->service() + "/denoiseRequest"), std::string::npos) << denied.output;
}

TEST_F(SecurityTest, AParticipantWithoutCredentialsMatchesNothing) {
  {
    // Ready first, so that a failure below is the refusal, not a slow start.
    auto robot = Connect(Robot());
    ASSERT_TRUE(robot && robot->WaitForServer(60s)) << server_->Log();
  }
  auto plain = Connect("");
  ASSERT_TRUE(plain);
  EXPECT_FALSE(plain->WaitForServer(5s));
  const auto r = plain->Denoise(TestRequest(0, 1), 2s);
  EXPECT_EQ(r.code, CallCode::kNoServer) << r.message;
  msg::ServerStatus status;
  EXPECT_FALSE(plain->ReadStatus(&status, 2s));
}

TEST_F(SecurityTest, AnIdentityOfAnotherCaIsRefused) {
  {
    auto robot = Connect(Robot());
    ASSERT_TRUE(robot && robot->WaitForServer(60s)) << server_->Log();
  }
  // Its own files verify (against its own lab's CAs), so the participant is created; the
  // server's authentication refuses it.
  auto stranger = Connect(lab_->Participant("other", "robot9"));
  ASSERT_TRUE(stranger);
  EXPECT_EQ(stranger->Refused(Operation::kDenoise), "");
  EXPECT_FALSE(stranger->WaitForServer(5s));
  const auto r = stranger->Denoise(TestRequest(0, 1), 2s);
  EXPECT_EQ(r.code, CallCode::kNoServer) << r.message;
  msg::ServerStatus status;
  EXPECT_FALSE(stranger->ReadStatus(&status, 2s));
  // Mixing the stranger's certificate with this lab's CAs is refused before Fast DDS.
  wire::SecurityFiles mixed = wire::SecurityFilesInFolder(Robot());
  mixed.identity_certificate = lab_->Participant("other", "robot9") + "/cert.pem";
  mixed.private_key = lab_->Participant("other", "robot9") + "/key.pem";
  EXPECT_NE(wire::CheckSecurityFiles(mixed).find("does not verify against the identity CA"), std::string::npos)
      << wire::CheckSecurityFiles(mixed);
}

TEST_F(SecurityTest, ARobotCannotSwapModelsAndAnOperatorCan) {
  auto robot = Connect(Robot());
  ASSERT_TRUE(robot && robot->WaitForServer(60s)) << server_->Log();
  ASSERT_EQ(ServedVersion(), 2u);
  const std::string permission = "rq/" + server_->service() + "/modelControlRequest";
  for (msg::ModelCommand command : {msg::MODEL_LOAD, msg::MODEL_ROLLBACK}) {
    const auto r = robot->ModelControl(command, "adp-reference", 1, 5s);
    EXPECT_EQ(r.code, CallCode::kNotPermitted);
    EXPECT_NE(r.message.find(permission), std::string::npos) << r.message;
    EXPECT_NE(r.message.find("permissions.p7s"), std::string::npos) << r.message;
  }
  for (const auto& command : std::vector<std::vector<std::string>>{{"models", "load", "adp-reference", "1"},
                                                                   {"models", "rollback", "adp-reference"}}) {
    const ToolRun cli = RunTool(Cli(command, Robot()));
    EXPECT_EQ(cli.exit_code, 1) << cli.output;
    EXPECT_NE(cli.output.find("not permitted"), std::string::npos) << cli.output;
    EXPECT_NE(cli.output.find(permission), std::string::npos) << cli.output;
  }
  EXPECT_EQ(ServedVersion(), 2u) << "a robot's request changed the served model";

  const ToolRun load = RunTool(Cli({"models", "load", "adp-reference", "1"}, Operator()));
  ASSERT_EQ(load.exit_code, 0) << load.output << server_->Log();
  EXPECT_EQ(ServedVersion(), 1u);
  const ToolRun back = RunTool(Cli({"models", "rollback", "adp-reference"}, Operator()));
  ASSERT_EQ(back.exit_code, 0) << back.output;
  EXPECT_EQ(ServedVersion(), 2u);
}

// An enrolled robot is trusted to join, not to send well-formed samples: raw bytes it writes
// (bad bools, a huge length, truncation) go through the same checked type support as on a
// plain domain, dropped and counted, and the server keeps serving.
TEST_F(SecurityTest, MalformedBytesFromAnEnrolledRobotAreDroppedAndCounted) {
  namespace dds = eprosima::fastdds::dds;
  auto robot = Connect(Robot());
  ASSERT_TRUE(robot && robot->WaitForServer(60s)) << server_->Log();
  wire::ParticipantOptions options;
  options.domain_id = TestDomain();
  options.profiles_file = TestProfiles();
  options.participant_profile = "adpro_test";
  options.name = "raw robot";
  options.security = wire::SecurityFilesInFolder(Robot());
  std::string error;
  dds::DomainParticipant* participant = wire::CreateParticipant(options, &error);
  ASSERT_NE(participant, nullptr) << error;
  const std::string type_name = msg::DenoiseRequestPubSubType().getName();
  dds::TypeSupport type(new RawBytesType(type_name));
  type.register_type(participant);
  auto* topic =
      participant->create_topic(wire::TopicsFor(server_->service()).denoise_request, type_name, dds::TOPIC_QOS_DEFAULT);
  auto* writer = participant->create_publisher(dds::PUBLISHER_QOS_DEFAULT)
                     ->create_datawriter(topic, wire::RequestReplyWriterQos(nullptr));
  ASSERT_NE(writer, nullptr);

  msg::DenoiseRequest base = TestRequest(0, 1);
  base.client_id("raw");
  base.request_id(1);
  const std::vector<std::uint8_t> good = CdrBytes<msg::DenoiseRequestPubSubType>(base);
  std::vector<std::vector<std::uint8_t>> bad;
  for (const auto& [name, set] : BoolOptions()) {
    std::vector<std::uint8_t> b = good;
    b[static_cast<std::size_t>(BoolOptionOffset(base, set))] = 209;
    bad.push_back(b);
  }
  {
    std::vector<std::uint8_t> b = good;
    const std::uint32_t huge = 0xFFFFFFF0u;
    std::memcpy(&b[20], &huge, 4);  // gripper_cloud's length, after encapsulation, client_id, request_id
    bad.push_back(b);
  }
  bad.emplace_back(good.begin(), good.begin() + static_cast<long>(good.size() / 2));
  msg::ServerStatus s;
  // Until the first is counted (the writer may not have matched the server's reader yet).
  const auto until = std::chrono::steady_clock::now() + 60s;
  while (!(robot->ReadStatus(&s, 200ms) && s.counters().malformed_samples() >= 1)) {
    ASSERT_LT(std::chrono::steady_clock::now(), until) << server_->Log();
    writer->write(&bad[0]);
  }
  const std::uint64_t expected = s.counters().malformed_samples() + bad.size() - 1;
  for (std::size_t i = 1; i < bad.size(); ++i) ASSERT_TRUE(writer->write(&bad[i]));
  while (!(robot->ReadStatus(&s, 200ms) && s.counters().malformed_samples() >= expected)) {
    ASSERT_LT(std::chrono::steady_clock::now(), until) << "counted " << s.counters().malformed_samples() << " of "
                                                       << expected;
  }
  wire::DeleteParticipant(participant);
  EXPECT_TRUE(server_->Running());
  const auto r = robot->Denoise(TestRequest(1, 2), 30s);
  ASSERT_EQ(r.code, CallCode::kOk) << r.message;
  EXPECT_EQ(r.reply.status(), msg::STATUS_OK);
}

// Captures every packet on loopback while `traffic` runs; true when `needle` was in one.
// Skips (returns nullopt) without the privilege for a packet socket.
std::optional<bool> LoopbackCarries(const std::string& needle, const std::function<void()>& traffic) {
  const int fd = socket(AF_PACKET, SOCK_DGRAM, htons(ETH_P_ALL));
  if (fd < 0) return std::nullopt;
  sockaddr_ll where{};
  where.sll_family = AF_PACKET;
  where.sll_protocol = htons(ETH_P_ALL);
  where.sll_ifindex = static_cast<int>(if_nametoindex("lo"));
  if (bind(fd, reinterpret_cast<sockaddr*>(&where), sizeof(where)) != 0) {
    close(fd);
    return std::nullopt;
  }
  timeval tv{0, 100'000};
  setsockopt(fd, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof(tv));
  const int buffer_bytes = 16 << 20;  // a burst of ~100 KB requests must not overflow it
  setsockopt(fd, SOL_SOCKET, SO_RCVBUFFORCE, &buffer_bytes, sizeof(buffer_bytes));
  std::atomic<bool> stop{false}, found{false};
  std::thread capture([&] {
    std::vector<char> buffer(1 << 16);
    while (!stop) {
      const ssize_t n = recv(fd, buffer.data(), buffer.size(), 0);
      if (n <= 0) continue;
      if (std::search(buffer.begin(), buffer.begin() + n, needle.begin(), needle.end()) != buffer.begin() + n) {
        found = true;
      }
    }
  });
  traffic();
  stop = true;
  capture.join();
  close(fd);
  return found.load();
}

// The 12 bytes of one scene point as they travel (little-endian floats, CDR).
std::string PointBytes(const msg::DenoiseRequest& request, std::size_t point) {
  const auto& scene = request.scene_cloud();
  std::string bytes(12, '\0');
  std::memcpy(bytes.data(), scene.data() + 3 * point, 12);
  return bytes;
}

TEST_F(SecurityTest, NoPointOfARequestTravelsInTheClear) {
  auto robot = Connect(Robot());
  ASSERT_TRUE(robot && robot->WaitForServer(60s)) << server_->Log();
  msg::DenoiseRequest request = TestRequest(1, 7);
  // One point of this process's own, so that other tests' plain traffic on loopback (the
  // same episodes) can never carry it.
  const std::size_t point = request.scene_cloud().size() / 6;
  const float tag = 0.5f + static_cast<float>(getpid() % 100000) * 1e-6f;
  for (std::size_t k = 0; k < 3; ++k) request.scene_cloud()[point * 3 + k] = tag + 0.01f * static_cast<float>(k);
  const std::string needle = PointBytes(request, point);
  const auto secure = LoopbackCarries(needle, [&] {
    for (int i = 0; i < 3; ++i) EXPECT_EQ(robot->Denoise(request, 30s).code, CallCode::kOk);
  });
  if (!secure) GTEST_SKIP() << "no privilege for a packet socket on loopback (run as root)";
  EXPECT_FALSE(*secure) << "a scene point of the request was seen in clear on loopback";

  // The same capture sees the point between a plain server and client: it can see it.
  ServerProcess plain(TestService("security_plain"), "  max_batch_size: 8\n");
  ASSERT_TRUE(plain.Start());
  std::string error;
  auto c = Client::Create(TestClientOptions(plain.service()), &error);
  ASSERT_TRUE(c && c->WaitForServer(60s)) << error << plain.Log();
  const auto clear = LoopbackCarries(needle, [&] {
    for (int i = 0; i < 3; ++i) EXPECT_EQ(c->Denoise(request, 30s).code, CallCode::kOk);
  });
  ASSERT_TRUE(clear);
  EXPECT_TRUE(*clear) << "the capture did not see a plain request: it proves nothing";
}

// A server whose files are broken or incomplete does not start, and says which file.
class SecurityConfigTest : public ::testing::Test {
 protected:
  void SetUp() override { ASSERT_TRUE(lab_.ok()) << lab_.log(); }
  // A copy of the server's folder to break.
  fs::path Copy(const std::string& name) {
    const fs::path to = lab_.dir() / ("broken_" + name);
    fs::remove_all(to);
    fs::copy(lab_.Participant("lab", "server"), to);
    return to;
  }
  // Starts a server on `folder`; returns its exit code and log (it must not be running).
  std::pair<int, std::string> StartOn(const fs::path& folder, const std::string& name) {
    ServerProcess server(TestService("security_" + name));
    EXPECT_TRUE(server.Start({"--security", folder.string()}));
    for (int i = 0; i < 600 && server.Running(); ++i) std::this_thread::sleep_for(100ms);
    const bool still_running = server.Running();
    EXPECT_FALSE(still_running) << "the server runs on broken credentials: " << server.Log();
    return {still_running ? 0 : server.Wait(), server.Log()};
  }
  static void Tamper(const fs::path& file) {
    std::ifstream in(file);
    std::string text((std::istreambuf_iterator<char>(in)), {});
    // Inside the signed text: the signature no longer covers it.
    const std::size_t at = text.find("<default>DENY</default>") != std::string::npos
                               ? text.find("<default>DENY</default>")
                               : text.find("<rtps_protection_kind>ENCRYPT");
    ASSERT_NE(at, std::string::npos);
    text.replace(at, 1, "<!-- x -->"
                        "<");
    std::ofstream(file) << text;
  }
  Lab lab_{"config"};
};

TEST_F(SecurityConfigTest, ABrokenPermissionsSignatureStopsTheServer) {
  const fs::path folder = Copy("permissions");
  Tamper(folder / "permissions.p7s");
  const auto [code, log] = StartOn(folder, "permissions");
  EXPECT_NE(code, 0);
  EXPECT_NE(log.find("permissions " + (folder / "permissions.p7s").string() + ": its signature does not verify"),
            std::string::npos)
      << log;
  EXPECT_EQ(log.find("ready"), std::string::npos) << log;
}

TEST_F(SecurityConfigTest, ABrokenGovernanceSignatureStopsTheServer) {
  const fs::path folder = Copy("governance");
  Tamper(folder / "governance.p7s");
  const auto [code, log] = StartOn(folder, "governance");
  EXPECT_NE(code, 0);
  EXPECT_NE(log.find("governance " + (folder / "governance.p7s").string() + ": its signature does not verify"),
            std::string::npos)
      << log;
}

TEST_F(SecurityConfigTest, AnIncompleteConfigStopsTheServer) {
  const fs::path folder = Copy("incomplete");
  fs::remove(folder / "key.pem");
  const auto [code, log] = StartOn(folder, "incomplete");
  EXPECT_NE(code, 0);
  EXPECT_NE(log.find("private_key: " + (folder / "key.pem").string() + " is not a file"), std::string::npos) << log;
}

TEST_F(SecurityConfigTest, AnotherParticipantsPermissionsStopTheServer) {
  const fs::path folder = Copy("foreign");
  fs::copy_file(lab_.Participant("lab", "robot1") + "/permissions.p7s", folder / "permissions.p7s",
                fs::copy_options::overwrite_existing);
  const auto [code, log] = StartOn(folder, "foreign");
  EXPECT_NE(code, 0);
  EXPECT_NE(log.find("has no grant for 'CN=server,OU=server,O=adpro lab'"), std::string::npos) << log;
}

TEST_F(SecurityConfigTest, ARevokedRobotIsRefusedByAServerStartedAfterTheRevocation) {
  const std::string pki = std::string(ADPRO_DEPLOY_DIR) + "/security/adpro-pki";
  const std::string lab = (lab_.dir() / "lab").string();
  ToolRun r = RunTool({"/bin/bash", pki, "enroll", lab, "robot7", "robot"});
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_EQ(wire::CheckSecurityFiles(wire::SecurityFilesInFolder(lab_.Participant("lab", "robot7"))), "");
  // The robot keeps its folder (a stolen robot would); the lab revokes it.
  const fs::path kept = lab_.dir() / "robot7_kept";
  fs::copy(lab_.Participant("lab", "robot7"), kept);
  r = RunTool({"/bin/bash", pki, "revoke", lab, "robot7"});
  ASSERT_EQ(r.exit_code, 0) << r.output;
  wire::SecurityFiles checked = wire::SecurityFilesInFolder(kept.string());
  checked.identity_crl = lab_.Participant("lab", "server") + "/identity_crl.pem";
  EXPECT_NE(wire::CheckSecurityFiles(checked).find("certificate revoked"), std::string::npos)
      << wire::CheckSecurityFiles(checked);

  ServerProcess server(TestService("security_revoked"), "  max_batch_size: 8\n");
  ASSERT_TRUE(server.Start({"--security", lab_.Participant("lab", "server")}));
  const auto options = [&](const std::string& folder) {
    client::ClientOptions o = TestClientOptions(server.service());
    o.security = wire::SecurityFilesInFolder(folder);
    return o;
  };
  std::string error;
  auto robot = Client::Create(options(lab_.Participant("lab", "robot1")), &error);
  ASSERT_TRUE(robot && robot->WaitForServer(60s)) << error << server.Log();
  auto revoked = Client::Create(options(kept.string()), &error);
  ASSERT_TRUE(revoked) << error;  // its own, older list does not name it
  EXPECT_FALSE(revoked->WaitForServer(5s));
  EXPECT_EQ(revoked->Denoise(TestRequest(0, 1), 2s).code, CallCode::kNoServer);
  EXPECT_EQ(robot->Denoise(TestRequest(0, 1), 30s).code, CallCode::kOk);
}

}  // namespace
}  // namespace adpro::testing
