// The DDS face of the engine: takes DenoiseRequests, hands them to the InferenceEngine, and
// writes exactly one DenoiseReply per request, addressed the way rmw_fastrtps does it
// (FASTDDS.md): the reply's related_sample_identity is the request's own identity, and a
// reply waits (bounded) until the writer has matched the client's reply reader, named by
// the request's related_sample_identity. Publishes ServerStatus periodically.
//
// Threads: Fast DDS's listener threads take requests and submit them (admission is cheap);
// the engine's threads complete them into a queue; one reply thread writes replies, so a
// slow match never stalls the batcher; one status thread publishes.
#pragma once
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <deque>
#include <functional>
#include <memory>
#include <mutex>
#include <string>
#include <thread>

#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/publisher/DataWriter.hpp>
#include <fastdds/dds/subscriber/DataReader.hpp>

#include "adpro/msg/adpro.h"
#include "adpro/serving/inference_engine.h"
#include "matched_readers.h"
#include "adpro/serving/latency_window.h"
#include "adpro/wire/malformed_input.h"
#include "server_config.h"

namespace adpro::server {

struct ServiceCounters {
  std::atomic<std::uint64_t> received{0};  // requests taken from the network (well-formed samples)
  std::atomic<std::uint64_t> ok{0}, invalid_argument{0}, overloaded{0}, deadline_exceeded{0}, model_unavailable{0},
      internal{0};
  // Every request taken from the network ends in exactly one of the counters above (its
  // reply was written) or one of these two:
  std::atomic<std::uint64_t> dropped{0};      // admitted, then cancelled: the client left
  std::atomic<std::uint64_t> undelivered{0};  // answered, but its reader never matched or the write failed
  void Count(msg::StatusCode code);
};

class DenoiseService {
 public:
  // Creates the participant and every entity except the request reader (Start adds it, so
  // that no request arrives before the server can serve it). `engine` and `registry` must
  // outlive the service.
  // `on_result`, when given, sees every engine result before its reply is queued (metrics).
  using ResultObserver = std::function<void(const ServeResult&)>;
  static StatusOr<std::unique_ptr<DenoiseService>> Create(const ServerConfig& config, InferenceEngine* engine,
                                                          ModelRegistry* registry, ResultObserver on_result = nullptr);
  ~DenoiseService();

  // Opens the request topic and starts publishing ready = true.
  Status Start();
  // Publishes ready = false (draining) at once and keeps serving: clients send their next
  // calls to other instances, while what reaches this one is still answered.
  void Unready();
  // Stops admitting (deletes the request reader), drains the engine for up to `drain`,
  // flushes the replies, publishes ready = false and deletes the participant.
  void Stop(std::chrono::milliseconds drain);

  const ServiceCounters& counters() const { return counters_; }
  // Malformed samples and datagrams of the whole participant (both services count here).
  const std::shared_ptr<wire::MalformedInput>& malformed() const { return malformed_; }
  eprosima::fastdds::dds::DomainParticipant* participant() const { return participant_; }
  bool ready() const { return ready_; }
  std::size_t matched_clients() const { return matched_readers_.size(); }  // reply readers matched now

 private:
  class RequestListener;
  class ReplyWriterListener;
  struct OutgoingReply {
    msg::DenoiseReply reply;
    bool addressed = false;  // false: the request carried no related identity (another vendor)
    eprosima::fastrtps::rtps::GUID_t reader_guid;
    eprosima::fastrtps::rtps::SampleIdentity request_identity;
    std::chrono::steady_clock::time_point give_up;
  };

  DenoiseService(const ServerConfig& config, InferenceEngine* engine, ModelRegistry* registry,
                 ResultObserver on_result);
  Status CreateEntities();
  void OnRequest(msg::DenoiseRequest request, const eprosima::fastdds::dds::SampleInfo& info);
  void EnqueueReply(OutgoingReply reply);
  void OnReaderMatched(const ReaderMatchChange& change);
  void OnRequestWriterUnmatched(const eprosima::fastrtps::rtps::GUID_t& writer);
  void ReplyLoop();
  void StatusLoop();
  void PublishStatus(bool ready);

  const ServerConfig config_;
  const EngineOptions engine_options_;  // resolved (threads counted): the status's capacity hints
  InferenceEngine* engine_;
  ModelRegistry* registry_;
  const ResultObserver on_result_;
  ServiceCounters counters_;
  LatencyWindow latency_;
  std::shared_ptr<wire::MalformedInput> malformed_ = std::make_shared<wire::MalformedInput>();

  eprosima::fastdds::dds::DomainParticipant* participant_ = nullptr;
  eprosima::fastdds::dds::Topic* request_topic_ = nullptr;
  eprosima::fastdds::dds::Topic* reply_topic_ = nullptr;
  eprosima::fastdds::dds::Topic* status_topic_ = nullptr;
  eprosima::fastdds::dds::Subscriber* subscriber_ = nullptr;  // requests: the instance's partition
  eprosima::fastdds::dds::Publisher* publisher_ = nullptr;        // status: default partition
  eprosima::fastdds::dds::Publisher* reply_publisher_ = nullptr;  // replies: the instance's partition
  eprosima::fastdds::dds::DataReader* request_reader_ = nullptr;
  eprosima::fastdds::dds::DataWriter* reply_writer_ = nullptr;
  eprosima::fastdds::dds::DataWriter* status_writer_ = nullptr;
  std::unique_ptr<RequestListener> request_listener_;
  std::unique_ptr<ReplyWriterListener> reply_listener_;

  MatchedReaders matched_readers_;
  std::mutex reply_mutex_;  // guards the reply queue and stop flags
  std::condition_variable reply_cv_;
  std::deque<OutgoingReply> replies_;
  bool stop_replies_ = false;
  std::thread reply_thread_;

  std::mutex status_mutex_;
  std::condition_variable status_cv_;
  bool stop_status_ = false;
  std::atomic<bool> ready_{false};
  std::atomic<bool> draining_{false};
  std::thread status_thread_;
  std::once_flag stopped_;
};

}  // namespace adpro::server
