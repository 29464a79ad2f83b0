#include "denoise_service.h"

#include <pthread.h>
#include <unistd.h>

#include <chrono>

#include <fastdds/dds/publisher/DataWriterListener.hpp>
#include <fastdds/dds/publisher/Publisher.hpp>
#include <fastdds/dds/subscriber/DataReaderListener.hpp>
#include <fastdds/dds/subscriber/SampleInfo.hpp>
#include <fastdds/dds/subscriber/Subscriber.hpp>
#include <fastdds/dds/topic/Topic.hpp>
#include <fastdds/dds/topic/TypeSupport.hpp>
#include <fastdds/rtps/common/WriteParams.h>
#include <spdlog/spdlog.h>

#include "adpro/msg/adproPubSubTypes.h"
#include "adpro/wire/checked_type.h"
#include "adpro/wire/service_entities.h"
#include "wire_conversion.h"

namespace adpro::server {

namespace dds = eprosima::fastdds::dds;
using eprosima::fastrtps::rtps::GUID_t;
using eprosima::fastrtps::rtps::WriteParams;
using Clock = std::chrono::steady_clock;

namespace {

// The engine's key for a request's client: its reply reader when the request names one
// (Fast DDS's related_sample_identity), else its request writer (a client of another
// vendor). The key is what leaving cancels: the reader unmatching, or the writer.
std::string ReaderKey(const GUID_t& reader) { return "reader:" + wire::GuidToString(reader); }
std::string WriterKey(const GUID_t& writer) { return "writer:" + wire::GuidToString(writer); }

}  // namespace

void ServiceCounters::Count(msg::StatusCode code) {
  switch (code) {
    case msg::STATUS_OK: ++ok; break;
    case msg::STATUS_INVALID_ARGUMENT: ++invalid_argument; break;
    case msg::STATUS_OVERLOADED: ++overloaded; break;
    case msg::STATUS_DEADLINE_EXCEEDED: ++deadline_exceeded; break;
    case msg::STATUS_MODEL_UNAVAILABLE: ++model_unavailable; break;
    default: ++internal; break;
  }
}

class DenoiseService::RequestListener : public dds::DataReaderListener {
 public:
  explicit RequestListener(DenoiseService* service) : service_(service) {}
  void on_data_available(dds::DataReader* reader) override {
    msg::DenoiseRequest request;
    dds::SampleInfo info;
    while (reader->take_next_sample(&request, &info) == ReturnCode_t::RETCODE_OK) {
      if (info.valid_data) service_->OnRequest(std::move(request), info);
      request = msg::DenoiseRequest();
    }
  }
  void on_subscription_matched(dds::DataReader*, const dds::SubscriptionMatchedStatus& status) override {
    if (status.current_count_change < 0) {
      service_->OnRequestWriterUnmatched(eprosima::fastrtps::rtps::iHandle2GUID(status.last_publication_handle));
    }
  }

 private:
  DenoiseService* service_;
};

class DenoiseService::ReplyWriterListener : public dds::DataWriterListener {
 public:
  explicit ReplyWriterListener(DenoiseService* service) : service_(service) {}
  void on_publication_matched(dds::DataWriter*, const dds::PublicationMatchedStatus& status) override {
    if (const auto change = service_->matched_readers_.Update(status)) service_->OnReaderMatched(*change);
  }

 private:
  DenoiseService* service_;
};

DenoiseService::DenoiseService(const ServerConfig& config, InferenceEngine* engine, ModelRegistry* registry,
                               ResultObserver on_result)
    : config_(config),
      engine_options_(config.engine.Resolved()),
      engine_(engine),
      registry_(registry),
      on_result_(std::move(on_result)) {}

StatusOr<std::unique_ptr<DenoiseService>> DenoiseService::Create(const ServerConfig& config, InferenceEngine* engine,
                                                                 ModelRegistry* registry, ResultObserver on_result) {
  std::unique_ptr<DenoiseService> service(new DenoiseService(config, engine, registry, std::move(on_result)));
  if (Status s = service->CreateEntities(); !s.ok()) return s;
  service->reply_thread_ = std::thread([s = service.get()] {
    pthread_setname_np(pthread_self(), "adpro-replies");
    s->ReplyLoop();
  });
  service->status_thread_ = std::thread([s = service.get()] {
    pthread_setname_np(pthread_self(), "adpro-status");
    s->StatusLoop();
  });
  return service;
}

DenoiseService::~DenoiseService() { Stop(std::chrono::milliseconds(0)); }

Status DenoiseService::CreateEntities() {
  std::string error;
  participant_ = wire::CreateParticipant({config_.dds.domain_id, config_.dds.profiles_file, config_.dds.participant_profile,
                                          "adpro-server " + config_.server_id, malformed_,
                                          wire::RtpsCheckLimits{config_.dds.max_sample_bytes}, config_.dds.security},
                                         &error);
  if (participant_ == nullptr) return Internal("dds: " + error);
  const wire::ServiceTopics names = wire::TopicsFor(config_.dds.service);
  const std::uint32_t max_bytes = config_.dds.max_sample_bytes;
  const std::string request_type =
      wire::RegisterCheckedType<msg::DenoiseRequestPubSubType>(participant_, malformed_, max_bytes);
  const std::string reply_type = wire::RegisterCheckedType<msg::DenoiseReplyPubSubType>(participant_, malformed_, max_bytes);
  const std::string status_type = wire::RegisterCheckedType<msg::ServerStatusPubSubType>(participant_, malformed_, max_bytes);
  if (request_type.empty() || reply_type.empty() || status_type.empty()) {
    return Internal("dds: cannot register the adpro types");
  }
  request_topic_ = participant_->create_topic(names.denoise_request, request_type, dds::TOPIC_QOS_DEFAULT);
  reply_topic_ = participant_->create_topic(names.denoise_reply, reply_type, dds::TOPIC_QOS_DEFAULT);
  status_topic_ = participant_->create_topic(names.status, status_type, dds::TOPIC_QOS_DEFAULT);
  // Requests and replies travel in the instance's partition (a fleet's clients address one
  // instance by it); status in the default partition, where every client sees every server.
  dds::PublisherQos instance_publisher = dds::PUBLISHER_QOS_DEFAULT;
  dds::SubscriberQos instance_subscriber = dds::SUBSCRIBER_QOS_DEFAULT;
  instance_publisher.partition().push_back(config_.server_id.c_str());
  instance_subscriber.partition().push_back(config_.server_id.c_str());
  if (config_.dds.serve_default_partition) {
    instance_publisher.partition().push_back("");
    instance_subscriber.partition().push_back("");
  }
  publisher_ = participant_->create_publisher(dds::PUBLISHER_QOS_DEFAULT);
  reply_publisher_ = participant_->create_publisher(instance_publisher);
  subscriber_ = participant_->create_subscriber(instance_subscriber);
  if (!request_topic_ || !reply_topic_ || !status_topic_ || !publisher_ || !reply_publisher_ || !subscriber_) {
    return Internal("dds: cannot create the topics, publisher or subscriber. " +
                    wire::PermissionHint(config_.dds.security, "publish or subscribe", names.denoise_request + ", " +
                                                                                        names.denoise_reply + ", " + names.status));
  }
  reply_listener_ = std::make_unique<ReplyWriterListener>(this);
  reply_writer_ = reply_publisher_->create_datawriter(reply_topic_, wire::ReplyWriterQos(publisher_), reply_listener_.get(),
                                                dds::StatusMask::publication_matched());
  status_writer_ = publisher_->create_datawriter(status_topic_, wire::StatusWriterQos(publisher_));
  const wire::SecurityFiles& security = config_.dds.security;
  if (!reply_writer_) {
    return Internal("dds: cannot create the reply writer. " + wire::PermissionHint(security, "publish", names.denoise_reply));
  }
  if (!status_writer_) {
    return Internal("dds: cannot create the status writer. " + wire::PermissionHint(security, "publish", names.status));
  }
  spdlog::info("dds: domain {}, topics {} / {} / {}, instance partition '{}'{}", config_.dds.domain_id,
               names.denoise_request, names.denoise_reply, names.status, config_.server_id,
               config_.dds.serve_default_partition ? " and the default partition" : "");
  return Status::Ok();
}

Status DenoiseService::Start() {
  request_listener_ = std::make_unique<RequestListener>(this);
  request_reader_ = subscriber_->create_datareader(request_topic_, wire::RequestReplyReaderQos(subscriber_),
                                                   request_listener_.get(),
                                                   dds::StatusMask::data_available() << dds::StatusMask::subscription_matched());
  if (request_reader_ == nullptr) {
    return Internal("dds: cannot create the request reader. " +
                    wire::PermissionHint(config_.dds.security, "subscribe", request_topic_->get_name()));
  }
  ready_ = true;
  PublishStatus(true);
  return Status::Ok();
}

void DenoiseService::OnRequest(msg::DenoiseRequest request, const dds::SampleInfo& info) {
  const auto received = Clock::now();
  ++counters_.received;
  OutgoingReply envelope;
  // rmw_fastrtps: the client names its reply reader in related_sample_identity.
  const GUID_t reader = info.related_sample_identity.writer_guid();
  envelope.addressed = reader != GUID_t::unknown();
  envelope.reader_guid = reader;
  envelope.request_identity = info.sample_identity;
  const std::string client_key =
      envelope.addressed ? ReaderKey(reader) : WriterKey(info.sample_identity.writer_guid());
  if (config_.dds.echo_only) {
    envelope.reply = ErrorReply(request.client_id(), request.request_id(), Status::Ok());
    envelope.reply.timing_ms().total(
        static_cast<float>(std::chrono::duration<double, std::milli>(Clock::now() - received).count()));
    return EnqueueReply(std::move(envelope));
  }

  auto serve = ServeRequestFromWire(request, config_.policy);
  if (!serve.ok()) {
    envelope.reply = ErrorReply(request.client_id(), request.request_id(), serve.status());
    return EnqueueReply(std::move(envelope));
  }
  serve->client_key = client_key;
  serve->received = received;
  // Only the ids travel with the work; the clouds are in the ServeRequest now.
  msg::DenoiseRequest ids;
  ids.client_id(request.client_id());
  ids.request_id(request.request_id());
  engine_->Submit(std::move(*serve), [this, ids = std::move(ids), envelope = std::move(envelope)](ServeResult result) mutable {
    if (result.status.code() == StatusCode::kCancelled) {
      ++counters_.dropped;
      return;
    }
    if (result.status.ok()) latency_.Add(result.timing.total_ms);
    if (on_result_) on_result_(result);
    envelope.reply = ReplyFromResult(ids, result);
    EnqueueReply(std::move(envelope));
  });
}

void DenoiseService::EnqueueReply(OutgoingReply reply) {
  reply.give_up = Clock::now() + std::chrono::duration_cast<Clock::duration>(
                                     std::chrono::duration<double, std::milli>(config_.dds.reply_match_timeout_ms));
  std::lock_guard<std::mutex> lock(reply_mutex_);
  replies_.push_back(std::move(reply));
  reply_cv_.notify_one();
}

void DenoiseService::OnReaderMatched(const ReaderMatchChange& change) {
  {
    std::lock_guard<std::mutex> lock(reply_mutex_);  // a parked reply may now be written
    reply_cv_.notify_one();
  }
  // A client whose reply reader went away (closed, crashed and its lease expired) will never
  // read an answer: its queued and running work is dropped.
  if (!change.matched) engine_->CancelClient(ReaderKey(change.reader));
}

void DenoiseService::OnRequestWriterUnmatched(const GUID_t& writer) {
  // The requests of a client that named no reply reader (another vendor) are keyed by their
  // writer: when it goes, nobody is left to read the answers.
  engine_->CancelClient(WriterKey(writer));
}

void DenoiseService::ReplyLoop() {
  std::deque<OutgoingReply> parked;  // waiting for their reader to match
  std::unique_lock<std::mutex> lock(reply_mutex_);
  for (;;) {
    if (replies_.empty()) {
      if (stop_replies_ && parked.empty()) return;
      reply_cv_.wait_for(lock, std::chrono::milliseconds(parked.empty() ? 100 : 5));
    }
    std::deque<OutgoingReply> batch;
    batch.swap(replies_);
    for (auto& p : parked) batch.push_back(std::move(p));
    parked.clear();
    const auto now = Clock::now();
    std::vector<OutgoingReply> to_write;
    for (auto& r : batch) {
      if (!r.addressed || matched_readers_.Contains(r.reader_guid)) {
        to_write.push_back(std::move(r));
      } else if (now >= r.give_up) {
        spdlog::warn("reply to {} request {} undelivered: its reply reader never matched within {} ms",
                     r.reply.client_id(), r.reply.request_id(), config_.dds.reply_match_timeout_ms);
        ++counters_.undelivered;
      } else {
        parked.push_back(std::move(r));
      }
    }
    lock.unlock();
    for (auto& r : to_write) {
      WriteParams params;
      if (r.addressed) params.related_sample_identity(r.request_identity);
      if (reply_writer_->write(&r.reply, params)) {
        counters_.Count(r.reply.status());
      } else {
        ++counters_.undelivered;
        spdlog::warn("reply to {} request {} undelivered: the write failed", r.reply.client_id(), r.reply.request_id());
      }
    }
    lock.lock();
  }
}

void DenoiseService::PublishStatus(bool ready) {
  msg::ServerStatus status;
  status.server_id(config_.server_id);
  status.ready(ready);
  if (auto model = registry_->Serving(config_.model.name)) {
    status.model_name(model->name);
    status.model_version(model->version);
  } else {
    status.model_name(config_.model.name);
  }
  const EngineLoad load = engine_->Load();
  status.queue_depth(static_cast<unsigned>(load.queue_depth));
  status.in_flight(static_cast<unsigned>(load.in_flight));
  msg::StatusCounters& c = status.counters();
  c.received(counters_.received);
  c.ok(counters_.ok);
  c.invalid_argument(counters_.invalid_argument);
  c.overloaded(counters_.overloaded);
  c.deadline_exceeded(counters_.deadline_exceeded);
  c.model_unavailable(counters_.model_unavailable);
  c.internal(counters_.internal);
  c.dropped(counters_.dropped);
  c.undelivered(counters_.undelivered);
  c.malformed_samples(malformed_->samples());
  c.malformed_datagrams(malformed_->datagrams());
  const LatencyPercentiles p = latency_.Percentiles();
  status.latency_ms().p50(static_cast<float>(p.p50));
  status.latency_ms().p90(static_cast<float>(p.p90));
  status.latency_ms().p95(static_cast<float>(p.p95));
  status.latency_ms().p99(static_cast<float>(p.p99));
  status.max_batch_size(static_cast<unsigned>(engine_options_.max_batch_size));
  status.max_queue_size(static_cast<unsigned>(engine_options_.max_queue_size));
  status.threads(static_cast<unsigned>(engine_options_.threads));
  status.draining(draining_);
  status.stamp_ns(static_cast<unsigned long long>(
      std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::system_clock::now().time_since_epoch()).count()));
  status_writer_->write(&status);
}

void DenoiseService::StatusLoop() {
  const auto period = std::chrono::duration_cast<Clock::duration>(
      std::chrono::duration<double, std::milli>(config_.dds.status_period_ms));
  auto next_status = Clock::now() + period;
  std::unique_lock<std::mutex> lock(status_mutex_);
  for (;;) {
    const auto next_assertion = Clock::now() + wire::kStatusAnnouncement;
    if (status_cv_.wait_until(lock, std::min(next_status, next_assertion), [&] { return stop_status_; })) return;
    // The status writer's liveliness (MANUAL_BY_TOPIC): how clients learn within 1.5 s that
    // this server is gone.
    status_writer_->assert_liveliness();
    if (Clock::now() < next_status) continue;
    next_status += period;
    // Under the lock: Unready's ready = false must never be followed by a stale true.
    PublishStatus(ready_);
  }
}

void DenoiseService::Unready() {
  draining_ = true;
  ready_ = false;
  std::lock_guard<std::mutex> lock(status_mutex_);  // not while the status thread writes
  if (!stop_status_) PublishStatus(false);
}

void DenoiseService::Stop(std::chrono::milliseconds drain) {
  std::call_once(stopped_, [&] {
    draining_ = true;
    ready_ = false;
    // The engine stops admitting first: requests arriving during the drain still get a
    // reply (OVERLOADED, "shutting down"); every admitted one completes into the queue.
    engine_->Shutdown(drain);
    if (request_reader_ != nullptr) {
      subscriber_->delete_datareader(request_reader_);
      request_reader_ = nullptr;
    }
    {
      std::lock_guard<std::mutex> lock(reply_mutex_);
      stop_replies_ = true;
      reply_cv_.notify_one();
    }
    if (reply_thread_.joinable()) reply_thread_.join();
    // The last replies are written but maybe not yet delivered (a lost fragment is resent
    // on the reader's NACK): deleting the participant now would lose them. Bounded, so a
    // client that vanished cannot hold the shutdown.
    if (reply_writer_ != nullptr &&
        reply_writer_->wait_for_acknowledgments(eprosima::fastrtps::Duration_t(2, 0)) != ReturnCode_t::RETCODE_OK) {
      spdlog::warn("shutdown: some replies were not acknowledged within 2 s");
    }
    {
      std::lock_guard<std::mutex> lock(status_mutex_);
      stop_status_ = true;
      status_cv_.notify_one();
    }
    if (status_thread_.joinable()) status_thread_.join();
    if (status_writer_ != nullptr) PublishStatus(false);
    wire::DeleteParticipant(participant_);
    participant_ = nullptr;
  });
}

}  // namespace adpro::server
