#include "adpro/client/client.h"

#include <unistd.h>

#include <atomic>
#include <condition_variable>
#include <deque>
#include <future>
#include <map>
#include <mutex>
#include <thread>

#include <fastdds/dds/publisher/DataWriter.hpp>
#include <fastdds/dds/publisher/DataWriterListener.hpp>
#include <fastdds/dds/publisher/Publisher.hpp>
#include <fastdds/dds/subscriber/DataReader.hpp>
#include <fastdds/dds/subscriber/DataReaderListener.hpp>
#include <fastdds/dds/subscriber/SampleInfo.hpp>
#include <fastdds/dds/subscriber/Subscriber.hpp>
#include <fastdds/dds/topic/Topic.hpp>
#include <fastdds/dds/topic/TypeSupport.hpp>
#include <fastdds/rtps/common/WriteParams.h>

#include "adpro/msg/adproPubSubTypes.h"
#include "adpro/wire/checked_type.h"
#include "adpro/wire/service_entities.h"

namespace adpro::client {

namespace dds = eprosima::fastdds::dds;
using Clock = std::chrono::steady_clock;

const char* CallCodeName(CallCode code) {
  switch (code) {
    case CallCode::kOk: return "ok";
    case CallCode::kNoServer: return "no_server";
    case CallCode::kTimeout: return "timeout";
    case CallCode::kTransport: return "transport";
    case CallCode::kClosed: return "closed";
    case CallCode::kNotPermitted: return "not_permitted";
  }
  return "unknown";
}

msg::DenoiseRequest DefaultRequest() {
  msg::DenoiseRequest request;
  request.instruction_tokens(1);
  request.gripper_pose().orientation_xyzw({0, 0, 0, 1});
  msg::DenoiseOptions& o = request.options();
  o.sampler(msg::SAMPLER_DDPM);
  o.use_inc(true);
  o.use_og(true);
  o.use_sgc(true);
  o.guidance(msg::GUIDANCE_DEFAULT);
  return request;
}

class Client::Impl : public dds::DataReaderListener, public dds::DataWriterListener {
 public:
  struct Pending {
    std::function<void(CallResult)> done;
    Clock::time_point sent, deadline;
  };
  // A call made before a server matched: sent by the timer thread once one does, or failed
  // with kNoServer at its deadline. The caller never waits for the match.
  struct Unsent {
    msg::DenoiseRequest request;
    std::function<void(CallResult)> done;
    Clock::time_point called, deadline;
  };

  ~Impl() override { Close(); }

  bool Init(const ClientOptions& options, std::string* error) {
    static std::atomic<int> counter{0};
    client_id_ = options.client_id;
    if (client_id_.empty()) {
      char host[256] = {0};
      gethostname(host, sizeof(host) - 1);
      client_id_ = std::string(host) + "-" + std::to_string(getpid()) + "-" + std::to_string(counter++);
    }
    if (std::string bad = wire::ServiceNameError(options.service); !bad.empty()) {
      *error = "service: " + bad;
      return false;
    }
    participant_ = wire::CreateParticipant({options.domain_id, options.profiles_file, options.participant_profile,
                                            "adpro-client " + client_id_, malformed_,
                                            wire::RtpsCheckLimits{options.max_sample_bytes}, options.security},
                                           error);
    if (participant_ == nullptr) return false;
    // Replies and status come from the network: a malformed one is dropped and counted,
    // never the end of the robot's controller.
    const std::uint32_t max_bytes = options.max_sample_bytes;
    const std::string request_type =
        wire::RegisterCheckedType<msg::DenoiseRequestPubSubType>(participant_, malformed_, max_bytes);
    const std::string reply_type = wire::RegisterCheckedType<msg::DenoiseReplyPubSubType>(participant_, malformed_, max_bytes);
    const std::string status_type =
        wire::RegisterCheckedType<msg::ServerStatusPubSubType>(participant_, malformed_, max_bytes);
    const std::string control_request_type =
        wire::RegisterCheckedType<msg::ModelControlRequestPubSubType>(participant_, malformed_, max_bytes);
    const std::string control_reply_type =
        wire::RegisterCheckedType<msg::ModelControlReplyPubSubType>(participant_, malformed_, max_bytes);
    if (request_type.empty() || reply_type.empty() || status_type.empty() || control_request_type.empty() ||
        control_reply_type.empty()) {
      *error = "dds: cannot register the adpro types";
      return false;
    }
    names_ = wire::TopicsFor(options.service);
    const wire::ServiceTopics& names = names_;
    auto* publisher = participant_->create_publisher(dds::PUBLISHER_QOS_DEFAULT);
    auto* subscriber = participant_->create_subscriber(dds::SUBSCRIBER_QOS_DEFAULT);
    if (!publisher || !subscriber) {
      *error = "dds: cannot create the client's publisher or subscriber";
      return false;
    }
    // Under DDS Security, access control refuses the topics, writers and readers that this
    // identity's permissions do not grant (a robot may not swap models, a monitor only
    // reads status). What it refuses is recorded, and those calls end with kNotPermitted
    // naming the grant. Without security every entity is required, as before.
    const auto writer = [&](const std::string& topic_name, const std::string& type, dds::DataWriterListener* listener,
                            std::string* refused) -> dds::DataWriter* {
      dds::Topic* topic = participant_->create_topic(topic_name, type, dds::TOPIC_QOS_DEFAULT);
      dds::DataWriter* w = topic == nullptr ? nullptr
                                            : publisher->create_datawriter(topic, wire::RequestReplyWriterQos(publisher),
                                                                           listener, dds::StatusMask::publication_matched());
      if (w == nullptr) Refuse(refused, wire::PermissionHint(options.security, "publish", topic_name));
      return w;
    };
    const auto reader = [&](const std::string& topic_name, const std::string& type, const dds::DataReaderQos& qos,
                            dds::DataReaderListener* listener, std::string* refused) -> dds::DataReader* {
      dds::Topic* topic = participant_->create_topic(topic_name, type, dds::TOPIC_QOS_DEFAULT);
      dds::DataReader* r =
          topic == nullptr
              ? nullptr
              : subscriber->create_datareader(topic, qos, listener,
                                              listener == nullptr ? dds::StatusMask::none()
                                                                  : dds::StatusMask::data_available()
                                                                        << dds::StatusMask::subscription_matched());
      if (r == nullptr) Refuse(refused, wire::PermissionHint(options.security, "subscribe", topic_name));
      return r;
    };
    // The reply reader first: its GUID goes into every request.
    const std::string not_asked = "not among the operations this client was created for (ClientOptions)";
    if (options.denoise) {
      reply_reader_ = reader(names.denoise_reply, reply_type, wire::RequestReplyReaderQos(subscriber), this, &refused_denoise_);
      request_writer_ = writer(names.denoise_request, request_type, this, &refused_denoise_);
    }
    if (options.status) {
      status_reader_ = reader(names.status, status_type, wire::StatusReaderQos(subscriber), nullptr, &refused_status_);
    }
    if (options.model_control) {
      control_reader_ = reader(names.model_reply, control_reply_type, wire::RequestReplyReaderQos(subscriber), this,
                               &refused_control_);
      control_writer_ = writer(names.model_request, control_request_type, this, &refused_control_);
    }
    if (!options.security.enabled() && ((options.denoise && (!reply_reader_ || !request_writer_)) ||
                                         (options.status && !status_reader_) ||
                                         (options.model_control && (!control_reader_ || !control_writer_)))) {
      *error = "dds: cannot create the client's readers and writers";
      return false;
    }
    if (!options.denoise) refused_denoise_ = not_asked;
    if (!options.status) refused_status_ = not_asked;
    if (!options.model_control) refused_control_ = not_asked;
    if (reply_reader_ != nullptr) reader_guid_ = reply_reader_->guid();
    timer_ = std::thread([this] { TimerLoop(); });
    return true;
  }

  static void Refuse(std::string* refused, const std::string& why) {
    if (why.empty()) return;
    *refused += (refused->empty() ? "" : "; ") + why;
  }

  void Close() {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      if (closed_) return;
      closed_ = true;
      cv_.notify_all();
    }
    if (timer_.joinable()) timer_.join();
    // Participant first: no listener runs after this, then the pending calls end.
    wire::DeleteParticipant(participant_);
    participant_ = nullptr;
    std::map<unsigned long long, Pending> left;
    std::deque<Unsent> unsent;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      left.swap(pending_);
      unsent.swap(unsent_);
    }
    for (auto& [id, p] : left) {
      CallResult r;
      r.code = CallCode::kClosed;
      r.message = "the client closed before the reply";
      p.done(std::move(r));
    }
    for (auto& u : unsent) {
      CallResult r;
      r.code = CallCode::kClosed;
      r.message = "the client closed before a server matched";
      u.done(std::move(r));
    }
  }

  // DataReaderListener (replies).
  void on_data_available(dds::DataReader* reader) override {
    if (IsControl(reader)) return OnControlReply(reader);
    msg::DenoiseReply reply;
    dds::SampleInfo info;
    while (reader->take_next_sample(&reply, &info) == ReturnCode_t::RETCODE_OK) {
      if (!info.valid_data || reply.client_id() != client_id_) continue;
      Pending pending;
      {
        std::lock_guard<std::mutex> lock(mutex_);
        auto it = pending_.find(reply.request_id());
        if (it == pending_.end()) continue;  // timed out already, or a duplicate
        pending = std::move(it->second);
        pending_.erase(it);
      }
      CallResult r;
      r.latency_ms = std::chrono::duration<double, std::milli>(Clock::now() - pending.sent).count();
      r.reply = std::move(reply);
      pending.done(std::move(r));
      reply = msg::DenoiseReply();
    }
  }
  // By topic name: a listener can fire before create_datareader has returned the pointer.
  bool IsControl(dds::DataReader* reader) const {
    return reader->get_topicdescription()->get_name() == names_.model_reply;
  }
  bool IsControl(dds::DataWriter* writer) const { return writer->get_topic()->get_name() == names_.model_request; }

  void OnControlReply(dds::DataReader* reader) {
    msg::ModelControlReply reply;
    dds::SampleInfo info;
    while (reader->take_next_sample(&reply, &info) == ReturnCode_t::RETCODE_OK) {
      if (!info.valid_data || reply.client_id() != client_id_) continue;
      std::lock_guard<std::mutex> lock(mutex_);
      auto it = control_pending_.find(reply.request_id());
      if (it == control_pending_.end()) continue;
      it->second->set_value(reply);
      control_pending_.erase(it);
    }
  }
  void on_subscription_matched(dds::DataReader* reader, const dds::SubscriptionMatchedStatus& status) override {
    std::lock_guard<std::mutex> lock(mutex_);
    if (IsControl(reader)) {
      control_reader_matches_ = status.current_count;
      cv_.notify_all();
      return;
    }
    reader_matches_ = status.current_count;
    cv_.notify_all();
  }
  // DataWriterListener (requests).
  void on_publication_matched(dds::DataWriter* writer, const dds::PublicationMatchedStatus& status) override {
    std::lock_guard<std::mutex> lock(mutex_);
    if (IsControl(writer)) {
      control_writer_matches_ = status.current_count;
      cv_.notify_all();
      return;
    }
    writer_matches_ = status.current_count;
    cv_.notify_all();
  }

  bool WaitForServer(Clock::time_point until) {
    if (!refused_denoise_.empty()) return false;  // no writer to match: Refused() says why
    std::unique_lock<std::mutex> lock(mutex_);
    return cv_.wait_until(lock, until, [&] { return closed_ || (writer_matches_ > 0 && reader_matches_ > 0); }) &&
           !closed_;
  }
  bool Matched() const {
    std::lock_guard<std::mutex> lock(mutex_);
    return writer_matches_ > 0 && reader_matches_ > 0;
  }

  // Never waits for a server: before one matched, the call is parked in unsent_.
  void Send(msg::DenoiseRequest request, std::chrono::milliseconds timeout, std::function<void(CallResult)> done) {
    const auto now = Clock::now();
    const auto deadline = now + timeout;
    std::unique_lock<std::mutex> lock(mutex_);
    if (closed_) {
      lock.unlock();
      CallResult r;
      r.code = CallCode::kClosed;
      r.message = "the client is closed";
      done(std::move(r));
      return;
    }
    if (!refused_denoise_.empty()) {
      lock.unlock();
      CallResult r;
      r.code = CallCode::kNotPermitted;
      r.message = refused_denoise_;
      done(std::move(r));
      return;
    }
    const unsigned long long id = ++next_request_id_;
    request.client_id(client_id_);
    request.request_id(id);
    // Behind calls still waiting for the match, so that calls leave in the order made.
    if (!MatchedLocked() || !unsent_.empty()) {
      unsent_.push_back(Unsent{std::move(request), std::move(done), now, deadline});
      cv_.notify_all();
      return;
    }
    pending_[id] = Pending{std::move(done), now, deadline};
    lock.unlock();
    Write(request);
  }

  // Writes a request whose call is in pending_; a failed write ends the call.
  void Write(msg::DenoiseRequest& request) {
    eprosima::fastrtps::rtps::WriteParams params;  // fresh per write: write() fills it
    params.related_sample_identity().writer_guid(reader_guid_);
    if (request_writer_->write(&request, params)) return;
    Pending p;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      auto it = pending_.find(request.request_id());
      if (it == pending_.end()) return;  // already timed out or closed
      p = std::move(it->second);
      pending_.erase(it);
    }
    CallResult r;
    r.code = CallCode::kTransport;
    r.message = "the DDS write of the request failed";
    p.done(std::move(r));
  }

  bool MatchedLocked() const { return writer_matches_ > 0 && reader_matches_ > 0; }

  void TimerLoop() {
    std::unique_lock<std::mutex> lock(mutex_);
    while (!closed_) {
      cv_.wait_for(lock, std::chrono::milliseconds(5));
      if (closed_) break;
      const auto now = Clock::now();
      std::vector<Pending> expired;
      for (auto it = pending_.begin(); it != pending_.end();) {
        if (now >= it->second.deadline) {
          expired.push_back(std::move(it->second));
          it = pending_.erase(it);
        } else {
          ++it;
        }
      }
      // In call order: past its deadline fails, otherwise sent once a server matched.
      std::vector<Unsent> no_server;
      std::vector<msg::DenoiseRequest> to_send;
      const bool matched = MatchedLocked();
      for (auto it = unsent_.begin(); it != unsent_.end();) {
        if (now >= it->deadline) {
          no_server.push_back(std::move(*it));
        } else if (matched) {
          pending_[it->request.request_id()] = Pending{std::move(it->done), now, it->deadline};
          to_send.push_back(std::move(it->request));
        } else {
          ++it;
          continue;
        }
        it = unsent_.erase(it);
      }
      if (expired.empty() && no_server.empty() && to_send.empty()) continue;
      lock.unlock();
      for (auto& request : to_send) Write(request);
      for (auto& u : no_server) {
        CallResult r;
        r.code = CallCode::kNoServer;
        r.message = "no adpro server matched within " +
                    std::to_string(std::chrono::duration_cast<std::chrono::milliseconds>(u.deadline - u.called).count()) +
                    " ms";
        u.done(std::move(r));
      }
      for (auto& p : expired) {
        CallResult r;
        r.code = CallCode::kTimeout;
        r.message = "no reply within " +
                    std::to_string(std::chrono::duration_cast<std::chrono::milliseconds>(p.deadline - p.sent).count()) +
                    " ms";
        r.latency_ms = std::chrono::duration<double, std::milli>(now - p.sent).count();
        p.done(std::move(r));
      }
      lock.lock();
    }
  }

  bool ReadStatus(msg::ServerStatus* status, std::chrono::milliseconds timeout) {
    if (status_reader_ == nullptr) return false;  // refused_status_ says why
    const auto until = Clock::now() + timeout;
    dds::SampleInfo info;
    bool got = false;
    while (!got) {
      while (status_reader_->take_next_sample(status, &info) == ReturnCode_t::RETCODE_OK) {
        if (info.valid_data) got = true;
      }
      if (got) break;
      const auto left = until - Clock::now();
      if (left <= Clock::duration::zero()) break;
      status_reader_->wait_for_unread_message(
          eprosima::fastrtps::Duration_t(std::chrono::duration<double>(left).count()));
    }
    return got;
  }

  ControlResult Control(msg::ModelCommand command, const std::string& model, std::uint64_t version,
                        std::chrono::milliseconds timeout) {
    ControlResult out;
    if (!refused_control_.empty()) {
      out.code = CallCode::kNotPermitted;
      out.message = refused_control_;
      return out;
    }
    const auto until = Clock::now() + timeout;
    auto promise = std::make_shared<std::promise<msg::ModelControlReply>>();
    auto future = promise->get_future();
    const unsigned long long id = ++next_request_id_;
    {
      std::unique_lock<std::mutex> lock(mutex_);
      if (!cv_.wait_until(lock, until, [&] {
            return closed_ || (control_writer_matches_ > 0 && control_reader_matches_ > 0);
          }) || closed_) {
        out.code = closed_ ? CallCode::kClosed : CallCode::kNoServer;
        out.message = "no adpro server's model control matched within " + std::to_string(timeout.count()) + " ms";
        return out;
      }
      control_pending_[id] = promise;
    }
    msg::ModelControlRequest request;
    request.client_id(client_id_);
    request.request_id(id);
    request.command(command);
    request.model_name(model);
    request.version(version);
    eprosima::fastrtps::rtps::WriteParams params;
    params.related_sample_identity().writer_guid(control_reader_->guid());
    if (!control_writer_->write(&request, params)) {
      std::lock_guard<std::mutex> lock(mutex_);
      control_pending_.erase(id);
      out.code = CallCode::kTransport;
      out.message = "the DDS write of the model-control request failed";
      return out;
    }
    if (future.wait_until(until) != std::future_status::ready) {
      std::lock_guard<std::mutex> lock(mutex_);
      control_pending_.erase(id);
      out.code = CallCode::kTimeout;
      out.message = "no model-control reply within " + std::to_string(timeout.count()) + " ms";
      return out;
    }
    out.reply = future.get();
    return out;
  }

  std::size_t PendingCalls() const {
    std::lock_guard<std::mutex> lock(mutex_);
    return pending_.size() + unsent_.size();
  }

  std::string client_id_;
  // Under DDS Security: why each operation was refused (empty: allowed); set in Init only.
  std::string refused_denoise_, refused_status_, refused_control_;
  std::shared_ptr<wire::MalformedInput> malformed_ = std::make_shared<wire::MalformedInput>();
  wire::ServiceTopics names_;
  dds::DomainParticipant* participant_ = nullptr;
  dds::DataWriter* request_writer_ = nullptr;
  dds::DataReader* reply_reader_ = nullptr;
  dds::DataReader* status_reader_ = nullptr;
  dds::DataReader* control_reader_ = nullptr;
  dds::DataWriter* control_writer_ = nullptr;
  eprosima::fastrtps::rtps::GUID_t reader_guid_;
  std::atomic<unsigned long long> next_request_id_{0};

  mutable std::mutex mutex_;  // guards below
  std::condition_variable cv_;
  std::map<unsigned long long, Pending> pending_;
  std::deque<Unsent> unsent_;
  int writer_matches_ = 0, reader_matches_ = 0;
  int control_writer_matches_ = 0, control_reader_matches_ = 0;
  std::map<unsigned long long, std::shared_ptr<std::promise<msg::ModelControlReply>>> control_pending_;
  bool closed_ = false;
  std::thread timer_;
};

Client::Client(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
Client::~Client() = default;

std::unique_ptr<Client> Client::Create(const ClientOptions& options, std::string* error) {
  auto impl = std::make_unique<Impl>();
  if (!impl->Init(options, error)) return nullptr;
  return std::unique_ptr<Client>(new Client(std::move(impl)));
}

const std::string& Client::client_id() const { return impl_->client_id_; }
const std::string& Client::Refused(Operation op) const {
  switch (op) {
    case Operation::kDenoise: return impl_->refused_denoise_;
    case Operation::kStatus: return impl_->refused_status_;
    case Operation::kModelControl: return impl_->refused_control_;
  }
  return impl_->refused_denoise_;
}
bool Client::WaitForServer(std::chrono::milliseconds timeout) { return impl_->WaitForServer(Clock::now() + timeout); }
bool Client::ServerMatched() const { return impl_->Matched(); }

CallResult Client::Denoise(msg::DenoiseRequest request, std::chrono::milliseconds timeout) {
  return DenoiseFuture(std::move(request), timeout).get();
}

void Client::DenoiseAsync(msg::DenoiseRequest request, std::chrono::milliseconds timeout,
                          std::function<void(CallResult)> done) {
  impl_->Send(std::move(request), timeout, std::move(done));
}

std::future<CallResult> Client::DenoiseFuture(msg::DenoiseRequest request, std::chrono::milliseconds timeout) {
  auto promise = std::make_shared<std::promise<CallResult>>();
  auto future = promise->get_future();
  impl_->Send(std::move(request), timeout, [promise](CallResult r) { promise->set_value(std::move(r)); });
  return future;
}

bool Client::ReadStatus(msg::ServerStatus* status, std::chrono::milliseconds timeout) {
  return impl_->ReadStatus(status, timeout);
}

std::size_t Client::pending_calls() const { return impl_->PendingCalls(); }

std::uint64_t Client::malformed_samples() const { return impl_->malformed_->samples(); }
std::uint64_t Client::malformed_datagrams() const { return impl_->malformed_->datagrams(); }

ControlResult Client::ModelControl(msg::ModelCommand command, const std::string& model_name, std::uint64_t version,
                                   std::chrono::milliseconds timeout) {
  return impl_->Control(command, model_name, version, timeout);
}

}  // namespace adpro::client
