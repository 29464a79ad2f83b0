// libadpro_client: the thin client of adpro-server. One DDS participant per Client; many
// calls in flight at once from any threads. Depends on the wire types only.
//
//   auto client = adpro::client::Client::Create({.domain_id = 0}, &error);
//   client->WaitForServer(5s);
//   CallResult r = client->Denoise(request, 2s);          // synchronous
//   client->DenoiseAsync(request, 2s, [](CallResult r) {}); // callback
//   std::future<CallResult> f = client->DenoiseFuture(request, 2s);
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
  bool denoise = true;
  bool status = true;
  bool model_control = true;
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
};
const char* CallCodeName(CallCode code);

struct CallResult {
  CallCode code = CallCode::kOk;
  std::string message;
  msg::DenoiseReply reply;  // valid when code == kOk
  double latency_ms = 0;    // send to reply, measured here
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

  // True once both the request writer and the reply reader have matched a server.
  bool WaitForServer(std::chrono::milliseconds timeout);
  bool ServerMatched() const;

  // Sets client_id and a fresh request_id on `request`. A call made before a server matched
  // is sent as soon as one does, or ends with kNoServer at its timeout.
  CallResult Denoise(msg::DenoiseRequest request, std::chrono::milliseconds timeout);
  // Never blocks on matching. `done` runs exactly once, on a DDS listener thread or the
  // client's timer thread (inline on the caller's only when the client is closed).
  void DenoiseAsync(msg::DenoiseRequest request, std::chrono::milliseconds timeout,
                    std::function<void(CallResult)> done);
  std::future<CallResult> DenoiseFuture(msg::DenoiseRequest request, std::chrono::milliseconds timeout);

  // The latest ServerStatus of any server on the service (TRANSIENT_LOCAL: a fresh client
  // gets the last one published), waiting up to `timeout` for one to arrive.
  bool ReadStatus(msg::ServerStatus* status, std::chrono::milliseconds timeout);

  std::size_t pending_calls() const;  // sent and not answered, or waiting for a server to match
  // Replies, status or model-control samples that did not deserialize, and datagrams that
  // failed the RTPS check: dropped, counted here (wire/malformed_input.h).
  std::uint64_t malformed_samples() const;
  std::uint64_t malformed_datagrams() const;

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
