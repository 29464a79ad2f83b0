#include "model_control_service.h"

#include <pthread.h>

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

namespace {

msg::ModelVersionState WireState(VersionState state) {
  switch (state) {
    case VersionState::kAvailable:
    case VersionState::kLoaded: return msg::VERSION_AVAILABLE;
    case VersionState::kLoading: return msg::VERSION_LOADING;
    case VersionState::kServing: return msg::VERSION_SERVING;
    case VersionState::kRefused: return msg::VERSION_REFUSED;
  }
  return msg::VERSION_AVAILABLE;
}

}  // namespace

msg::ModelControlReply HandleModelControl(const msg::ModelControlRequest& request, ModelManager& manager,
                                          const std::string& model_name) {
  msg::ModelControlReply reply;
  reply.client_id(request.client_id());
  reply.request_id(request.request_id());
  reply.model_name(model_name);
  Status status;
  if (!request.model_name().empty() && request.model_name() != model_name) {
    status = Status(StatusCode::kModelUnavailable,
                    "model_name: '" + Abbreviate(request.model_name()) + "' is not served here (this server serves '" + model_name + "')");
  } else {
    switch (request.command()) {
      case msg::MODEL_LIST: break;
      case msg::MODEL_LOAD: {
        auto loaded = manager.LoadAndServe(request.version());
        if (!loaded.ok()) status = loaded.status();
        else status = Status(StatusCode::kOk, "version " + std::to_string(*loaded) + " checked and serving");
        break;
      }
      case msg::MODEL_ROLLBACK: {
        auto back = manager.Rollback();
        if (!back.ok()) status = back.status();
        else status = Status(StatusCode::kOk, "rolled back to version " + std::to_string(*back));
        break;
      }
      default:
        status = InvalidArgument("command: " + std::to_string(static_cast<unsigned>(request.command())) +
                                 " is not MODEL_LIST (0), MODEL_LOAD (1) or MODEL_ROLLBACK (2)");
    }
  }
  reply.status(WireStatusCode(status.code()));
  reply.message(status.message());
  reply.serving_version(manager.serving_version());
  for (const VersionStatus& v : manager.List()) {
    msg::ModelVersionInfo info;
    info.model_name(model_name);
    info.version(v.version);
    info.state(WireState(v.state));
    info.message(v.message);
    reply.versions().push_back(info);
  }
  return reply;
}

class ModelControlService::Listener : public dds::DataReaderListener, public dds::DataWriterListener {
 public:
  explicit Listener(ModelControlService* s) : s_(s) {}
  void on_data_available(dds::DataReader* reader) override {
    msg::ModelControlRequest request;
    dds::SampleInfo info;
    while (reader->take_next_sample(&request, &info) == ReturnCode_t::RETCODE_OK) {
      if (!info.valid_data) continue;
      std::lock_guard<std::mutex> lock(s_->mutex_);
      s_->queue_.push_back({request, info.related_sample_identity.writer_guid(), info.sample_identity});
      s_->cv_.notify_all();
    }
  }
  void on_publication_matched(dds::DataWriter*, const dds::PublicationMatchedStatus& status) override {
    s_->matched_.Update(status);
  }

 private:
  ModelControlService* s_;
};

ModelControlService::ModelControlService(const ServerConfig& config, dds::DomainParticipant* participant,
                                         ModelManager* manager, std::shared_ptr<wire::MalformedInput> malformed)
    : config_(config), participant_(participant), manager_(manager), malformed_(std::move(malformed)) {}

StatusOr<std::unique_ptr<ModelControlService>> ModelControlService::Create(
    const ServerConfig& config, dds::DomainParticipant* participant, ModelManager* manager,
    std::shared_ptr<wire::MalformedInput> malformed) {
  std::unique_ptr<ModelControlService> s(new ModelControlService(config, participant, manager, std::move(malformed)));
  if (Status st = s->CreateEntities(); !st.ok()) return st;
  s->thread_ = std::thread([p = s.get()] {
    pthread_setname_np(pthread_self(), "adpro-control");
    p->Loop();
  });
  return s;
}

ModelControlService::~ModelControlService() { Stop(); }

Status ModelControlService::CreateEntities() {
  const std::string request_type = wire::RegisterCheckedType<msg::ModelControlRequestPubSubType>(
      participant_, malformed_, config_.dds.max_sample_bytes);
  const std::string reply_type = wire::RegisterCheckedType<msg::ModelControlReplyPubSubType>(
      participant_, malformed_, config_.dds.max_sample_bytes);
  if (request_type.empty() || reply_type.empty()) return Internal("dds: cannot register the model-control types");
  const wire::ServiceTopics names = wire::TopicsFor(config_.dds.service);
  request_topic_ = participant_->create_topic(names.model_request, request_type, dds::TOPIC_QOS_DEFAULT);
  reply_topic_ = participant_->create_topic(names.model_reply, reply_type, dds::TOPIC_QOS_DEFAULT);
  publisher_ = participant_->create_publisher(dds::PUBLISHER_QOS_DEFAULT);
  subscriber_ = participant_->create_subscriber(dds::SUBSCRIBER_QOS_DEFAULT);
  const wire::SecurityFiles& security = config_.dds.security;
  if (!request_topic_ || !reply_topic_ || !publisher_ || !subscriber_) {
    return Internal("dds: cannot create the model-control topics. " +
                    wire::PermissionHint(security, "publish or subscribe", names.model_request + ", " + names.model_reply));
  }
  listener_ = std::make_unique<Listener>(this);
  writer_ = publisher_->create_datawriter(reply_topic_, wire::ReplyWriterQos(publisher_), listener_.get(),
                                          dds::StatusMask::publication_matched());
  reader_ = subscriber_->create_datareader(request_topic_, wire::RequestReplyReaderQos(subscriber_), listener_.get(),
                                           dds::StatusMask::data_available());
  if (!writer_) {
    return Internal("dds: cannot create the model-control reply writer. " +
                    wire::PermissionHint(security, "publish", names.model_reply));
  }
  if (!reader_) {
    return Internal("dds: cannot create the model-control request reader. " +
                    wire::PermissionHint(security, "subscribe", names.model_request));
  }
  return Status::Ok();
}

void ModelControlService::Loop() {
  std::unique_lock<std::mutex> lock(mutex_);
  for (;;) {
    cv_.wait(lock, [&] { return stop_ || !queue_.empty(); });
    if (stop_) return;
    Pending p = std::move(queue_.front());
    queue_.pop_front();
    lock.unlock();
    spdlog::info("model control from {}: command {} version {}", p.request.client_id(),
                 static_cast<unsigned>(p.request.command()), p.request.version());
    msg::ModelControlReply reply = HandleModelControl(p.request, *manager_, config_.model.name);
    const bool addressed = p.reader != GUID_t::unknown();
    const auto until = std::chrono::steady_clock::now() +
                       std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                           std::chrono::duration<double, std::milli>(config_.dds.reply_match_timeout_ms));
    if (addressed && !matched_.WaitFor(p.reader, until)) {
      spdlog::warn("model-control reply to {} dropped: its reader never matched", p.request.client_id());
    } else {
      eprosima::fastrtps::rtps::WriteParams params;
      if (addressed) params.related_sample_identity(p.identity);
      writer_->write(&reply, params);
    }
    lock.lock();
  }
}

void ModelControlService::Stop() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (stop_ && !thread_.joinable()) return;
    stop_ = true;
  }
  cv_.notify_all();
  matched_.Close();  // a reply waiting for its reader gives up now
  if (thread_.joinable()) thread_.join();
  if (reader_ != nullptr) subscriber_->delete_datareader(reader_);
  if (writer_ != nullptr) publisher_->delete_datawriter(writer_);
  reader_ = nullptr;
  writer_ = nullptr;
}

}  // namespace adpro::server
