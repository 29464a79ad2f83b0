// libadpro_client: the thin client of adpro-server. One DDS participant per Client; many
// calls in flight at once from any threads. Depends on the wire types only.
//
//   auto client = adpro::client::Client::Create({.domain_id = 0}, &error);
//   client->WaitForServer(5s);
//   CallResult r = client->Denoise(request, 2s);          // synchronous
//   client->DenoiseAsync(request, 2s, [](CallResult r) {}); // callback
//   std::future<CallResult> f = client->DenoiseFuture(request, 2s);
//
// A fleet (docs/fleet.md): the client learns the servers of the service from their status
// (one DDS instance per server), and sends each call to one ready instance, in that
// instance's DDS partition: the one with less outstanding work of two drawn at random.
// When an instance is lost (its status writer's liveliness lapses, or it leaves), every
// call pending on it ends within 1.5 s with kServerLost, or, with
// CallOptions::retry_on_server_lost, is sent once more to another instance.
//
// Correlation: the request carries the client's reply reader GUID in related_sample_identity
// (rmw_fastrtps's pattern) and client_id + request_id in the payload; a reply is matched by
// the payload's ids, so replies addressed to other clients never reach this one's calls.
#pragma once
#include <chrono>
#include <cstdint>
#include <functional>
#include <future>
#include <memory>
#include <string>
#include <vector>

#include "adpro/msg/adpro.h"
#include "adpro/wire/dds_security.h"

namespace adpro::client {

struct ClientOptions {
  int domain_id = 0;
  std::string service = "adpro";
  std::string client_id;            // empty: <hostname>-<pid>-<n>
  std::string profiles_file;        // Fast DDS XML profiles; empty = built-in defaults
  std::string participant_profile;
  // Replies and status larger than this are dropped as malformed (and so are datagrams
  // announcing larger samples).
  std::uint32_t max_sample_bytes = 32u << 20;
  // DDS Security (docs/security.md): this participant's files, e.g.
  // wire::SecurityFilesInFolder(<folder made by deploy/security/adpro-pki enroll>). Empty:
  // plain DDS. Set: the participant is secure or Create fails; never plain.
  wire::SecurityFiles security;
  // The operations this client will call; the DDS writers and readers of the others are not
  // created (a robot's controller needs no model control, and under DDS Security asking for
  // what the permissions do not grant makes Fast DDS log an error per refused entity).
  bool denoise = true;   // needs the status reader too: the fleet is learned from status
  bool status = true;
  bool model_control = true;
  // Send every call to this instance only (a server's server_id); empty: any of the fleet.
  std::string instance;
};

struct CallOptions {
  std::chrono::milliseconds timeout{10'000};
  // When the instance a call went to is lost before it answered, send the call once more to
  // another ready instance (a new request id: a late reply of the first can never be taken
  // for the second's). The caller still gets exactly one result.
  bool retry_on_server_lost = false;
};

// What a client may do; under DDS Security its permissions may refuse some (Client::Refused).
enum class Operation { kDenoise, kStatus, kModelControl };

enum class CallCode {
  kOk,          // a reply arrived (its own status may still be an error)
  kNoServer,    // no server matched in time: nothing was sent
  kTimeout,     // sent, but no reply within the timeout
  kTransport,   // the DDS write failed
  kClosed,      // the client is shutting down
  kNotPermitted,  // DDS Security: this identity's permissions do not grant the topics
  kServerLost,   // the instance it was sent to was lost before it answered (message names it)
};
const char* CallCodeName(CallCode code);

struct CallResult {
  CallCode code = CallCode::kOk;
  std::string message;
  msg::DenoiseReply reply;  // valid when code == kOk
  double latency_ms = 0;    // from the call to its result, measured here (a retry included)
  std::string instance;     // the instance that answered (or was lost); empty if none was chosen
  int attempts = 0;         // instances the call was sent to (2 after a retry)
};

// One server of the fleet as this client sees it.
struct InstanceView {
  std::string name;
  bool alive = false;       // its status writer is alive
  bool ready = false;       // it said ready in its last status
  bool matched = false;     // calls may go to it now: alive, ready, and this client's request
                            // writer and reply reader matched the endpoints of its live process
  std::size_t outstanding = 0;  // this client's calls on it
  msg::ServerStatus status;     // its last status
};

struct ControlResult {
  CallCode code = CallCode::kOk;
  std::string message;
  msg::ModelControlReply reply;  // valid when code == kOk
};

// A request with the server's defaults: INC, OG and SGC on, DDPM, the model's step count.
msg::DenoiseRequest DefaultRequest();

class Client {
 public:
  static std::unique_ptr<Client> Create(const ClientOptions& options, std::string* error);
  ~Client();  // ends pending calls with kClosed, deletes the participant
  Client(const Client&) = delete;
  Client& operator=(const Client&) = delete;

  const std::string& client_id() const;
  // Empty when this client may do `op`; else why not (under DDS Security, the grant its
  // permissions lack, naming the topic and the file). Such calls end with kNotPermitted.
  const std::string& Refused(Operation op) const;

  // True once an instance is ready and this client's request writer and reply reader for it
  // have matched.
  bool WaitForServer(std::chrono::milliseconds timeout);
  bool ServerMatched() const;
  // Every instance this client has heard of, by name.
  std::vector<InstanceView> Instances() const;

  // Sets client_id and a fresh request_id on `request`. A call made before a server matched
  // is sent as soon as one does, or ends with kNoServer at its timeout.
  CallResult Denoise(msg::DenoiseRequest request, std::chrono::milliseconds timeout);
  // Never blocks on matching. `done` runs exactly once, on a DDS listener thread or the
  // client's timer thread (inline on the caller's only when the client is closed).
  void DenoiseAsync(msg::DenoiseRequest request, std::chrono::milliseconds timeout,
                    std::function<void(CallResult)> done);
  std::future<CallResult> DenoiseFuture(msg::DenoiseRequest request, std::chrono::milliseconds timeout);
  CallResult Denoise(msg::DenoiseRequest request, const CallOptions& options);
  void DenoiseAsync(msg::DenoiseRequest request, const CallOptions& options, std::function<void(CallResult)> done);
  std::future<CallResult> DenoiseFuture(msg::DenoiseRequest request, const CallOptions& options);

  // The latest ServerStatus of any server on the service (TRANSIENT_LOCAL: a fresh client
  // gets the last one published), waiting up to `timeout` for one to arrive.
  bool ReadStatus(msg::ServerStatus* status, std::chrono::milliseconds timeout);

  std::size_t pending_calls() const;  // sent and not answered, or waiting for a server to match
  // Replies, status or model-control samples that did not deserialize, and datagrams that
  // failed the RTPS check: dropped, counted here (wire/malformed_input.h).
  std::uint64_t malformed_samples() const;
  std::uint64_t malformed_datagrams() const;
  // Replies taken from the network, and those of them addressed to other clients (every
  // client of an instance receives all its replies: docs/fleet.md, "Reply traffic").
  std::uint64_t replies_received() const;
  std::uint64_t foreign_replies() const;

  // Model control (hot swap): list versions, load and serve one (0 = the newest), roll back.
  // Waits for a server's model-control topics to match within the timeout.
  ControlResult ModelControl(msg::ModelCommand command, const std::string& model_name, std::uint64_t version,
                             std::chrono::milliseconds timeout);

  class Impl;

 private:
  explicit Client(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace adpro::client
