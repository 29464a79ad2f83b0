#include "adpro/client/client.h"

#include <unistd.h>

#include <atomic>
#include <condition_variable>
#include <deque>
#include <future>
#include <map>
#include <mutex>
#include <random>
#include <set>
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
#include "instance_choice.h"

namespace adpro::client {

namespace dds = eprosima::fastdds::dds;
using eprosima::fastrtps::rtps::GUID_t;
using Clock = std::chrono::steady_clock;

const char* CallCodeName(CallCode code) {
  switch (code) {
    case CallCode::kOk: return "ok";
    case CallCode::kNoServer: return "no_server";
    case CallCode::kTimeout: return "timeout";
    case CallCode::kTransport: return "transport";
    case CallCode::kClosed: return "closed";
    case CallCode::kNotPermitted: return "not_permitted";
    case CallCode::kServerLost: return "server_lost";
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
  // One server of the fleet. Its DDS entities (a publisher and a subscriber in its partition,
  // the request writer and the reply reader) are made by the timer thread once its status
  // arrived, never in a listener; kept for the client's life, so that an instance restarted
  // under the same name is matched again.
  struct Instance {
    std::string name;
    dds::Publisher* publisher = nullptr;
    dds::Subscriber* subscriber = nullptr;
    dds::DataWriter* writer = nullptr;
    dds::DataReader* reader = nullptr;
    GUID_t reader_guid;
    bool entities_asked = false;
    std::string entities_error;    // why its writer and reader could not be made
    // The remote endpoints matched now. After a kill -9 and a restart under the same name the
    // dead server's endpoints stay matched until its participant's lease ends: a call may only
    // go to the instance once the endpoints of the participant that sent its status matched.
    std::set<GUID_t> matched_readers, matched_writers;
    bool alive = false;            // its status writer is alive
    GUID_t status_writer;          // the writer of its last status
    msg::ServerStatus status;
    std::size_t outstanding = 0;   // this client's calls on it
  };
  struct Pending {
    std::function<void(CallResult)> done;
    Clock::time_point called, deadline;
    Instance* instance = nullptr;
    bool retry = false;
    int attempts = 1;
    std::shared_ptr<msg::DenoiseRequest> request;  // kept only for a retry
  };
  // A call no instance could take yet: sent by the timer thread once one can, or failed with
  // kNoServer at its deadline. The caller never waits for a match.
  struct Unsent {
    std::shared_ptr<msg::DenoiseRequest> request;
    std::function<void(CallResult)> done;
    Clock::time_point called, deadline;
    bool retry = false;
    int attempts = 0;
    std::string lost;  // the instance a retried call was lost on
  };
  struct Outgoing {
    Instance* instance;
    unsigned long long request_id;
    std::shared_ptr<msg::DenoiseRequest> request;  // not changed once out: a retry copies it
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
    if (!options.instance.empty()) {
      if (std::string bad = wire::InstanceNameError(options.instance); !bad.empty()) {
        *error = "instance: " + bad;
        return false;
      }
    }
    pinned_instance_ = options.instance;
    rng_.seed(std::hash<std::string>()(client_id_) ^ static_cast<std::uint64_t>(Clock::now().time_since_epoch().count()));
    participant_ = wire::CreateParticipant({options.domain_id, options.profiles_file, options.participant_profile,
                                            "adpro-client " + client_id_, malformed_,
                                            wire::RtpsCheckLimits{options.max_sample_bytes}, options.security},
                                           error);
    if (participant_ == nullptr) return false;
    security_ = options.security;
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
    default_subscriber_ = subscriber;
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
                            dds::DataReaderListener* listener, dds::StatusMask mask,
                            std::string* refused) -> dds::DataReader* {
      dds::Topic* topic = participant_->create_topic(topic_name, type, dds::TOPIC_QOS_DEFAULT);
      dds::DataReader* r = topic == nullptr ? nullptr : subscriber->create_datareader(topic, qos, listener, mask);
      if (r == nullptr) Refuse(refused, wire::PermissionHint(options.security, "subscribe", topic_name));
      return r;
    };
    const std::string not_asked = "not among the operations this client was created for (ClientOptions)";
    dds::StatusMask reader_mask = dds::StatusMask::data_available() << dds::StatusMask::subscription_matched();
    if (options.denoise) {
      // The per-instance topics; their writers and readers come with each instance.
      request_topic_ = participant_->create_topic(names.denoise_request, request_type, dds::TOPIC_QOS_DEFAULT);
      reply_topic_ = participant_->create_topic(names.denoise_reply, reply_type, dds::TOPIC_QOS_DEFAULT);
      if (request_topic_ == nullptr) {
        Refuse(&refused_denoise_, wire::PermissionHint(options.security, "publish", names.denoise_request));
      }
      if (reply_topic_ == nullptr) {
        Refuse(&refused_denoise_, wire::PermissionHint(options.security, "subscribe", names.denoise_reply));
      }
      if (options.security.enabled() && request_topic_ && reply_topic_) ProbeDenoisePermissions();
    }
    if (options.status || options.denoise) {
      // Status is how the fleet is learned: the denoise calls need it too.
      status_reader_ = reader(names.status, status_type, wire::StatusReaderQos(subscriber), this,
                              dds::StatusMask(reader_mask) << dds::StatusMask::liveliness_changed(),
                              options.denoise ? &refused_denoise_ : &refused_status_);
      if (status_reader_ == nullptr && options.denoise && options.status) refused_status_ = refused_denoise_;
    }
    if (options.model_control) {
      control_reader_ = reader(names.model_reply, control_reply_type, wire::RequestReplyReaderQos(subscriber), this,
                               reader_mask, &refused_control_);
      control_writer_ = writer(names.model_request, control_request_type, this, &refused_control_);
    }
    if (!options.security.enabled() &&
        ((options.denoise && (!request_topic_ || !reply_topic_ || !status_reader_)) ||
         (options.status && !status_reader_) || (options.model_control && (!control_reader_ || !control_writer_)))) {
      *error = "dds: cannot create the client's readers and writers";
      return false;
    }
    if (!options.denoise) refused_denoise_ = not_asked;
    if (!options.status) refused_status_ = not_asked;
    if (!options.model_control) refused_control_ = not_asked;
    if (refused_denoise_.empty() && !pinned_instance_.empty()) {
      std::lock_guard<std::mutex> lock(mutex_);
      FindOrAddLocked(pinned_instance_);
    }
    timer_ = std::thread([this] { TimerLoop(); });
    return true;
  }

  // Under DDS Security, whether access control lets this identity make the request writer
  // and the reply reader that each instance needs: made once in a partition no instance can
  // have ('#' is not in instance names), then deleted, so that a refusal is known at once
  // rather than when the first server appears.
  void ProbeDenoisePermissions() {
    dds::PublisherQos pub_qos = dds::PUBLISHER_QOS_DEFAULT;
    pub_qos.partition().push_back("#adpro-permission-probe");
    dds::SubscriberQos sub_qos = dds::SUBSCRIBER_QOS_DEFAULT;
    sub_qos.partition().push_back("#adpro-permission-probe");
    dds::Publisher* publisher = participant_->create_publisher(pub_qos);
    dds::Subscriber* subscriber = participant_->create_subscriber(sub_qos);
    dds::DataWriter* writer =
        publisher ? publisher->create_datawriter(request_topic_, wire::RequestReplyWriterQos(publisher)) : nullptr;
    dds::DataReader* reader =
        subscriber ? subscriber->create_datareader(reply_topic_, wire::RequestReplyReaderQos(subscriber)) : nullptr;
    if (writer == nullptr) Refuse(&refused_denoise_, wire::PermissionHint(security_, "publish", names_.denoise_request));
    if (reader == nullptr) Refuse(&refused_denoise_, wire::PermissionHint(security_, "subscribe", names_.denoise_reply));
    if (writer) publisher->delete_datawriter(writer);
    if (reader) subscriber->delete_datareader(reader);
    if (publisher) participant_->delete_publisher(publisher);
    if (subscriber) participant_->delete_subscriber(subscriber);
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
      r.instance = p.instance->name;
      r.attempts = p.attempts;
      p.done(std::move(r));
    }
    for (auto& u : unsent) {
      CallResult r;
      r.code = CallCode::kClosed;
      r.message = "the client closed before a server matched";
      r.attempts = u.attempts;
      u.done(std::move(r));
    }
  }

  Instance* FindOrAddLocked(const std::string& name) {
    auto& slot = instances_[name];
    if (!slot) {
      slot = std::make_unique<Instance>();
      slot->name = name;
    }
    return slot.get();
  }
  Instance* ByStatusWriterLocked(const GUID_t& writer) {
    for (auto& [name, instance] : instances_) {
      if (instance->status_writer == writer) return instance.get();
    }
    return nullptr;
  }
  bool EligibleLocked(const Instance& i) const {
    // The matches can be counted (in the listener) before MakeEntities stored the entities.
    if (!(i.alive && i.status.ready() && i.writer != nullptr && i.reader != nullptr)) return false;
    const auto same_participant = [&](const std::set<GUID_t>& endpoints) {
      for (const GUID_t& g : endpoints) {
        if (g.guidPrefix == i.status_writer.guidPrefix) return true;
      }
      return false;
    };
    return same_participant(i.matched_readers) && same_participant(i.matched_writers);
  }

  // DataReaderListener: replies, status, model-control replies.
  void on_data_available(dds::DataReader* reader) override {
    if (IsStatus(reader)) return OnStatus(reader);
    if (IsControl(reader)) return OnControlReply(reader);
    msg::DenoiseReply reply;
    dds::SampleInfo info;
    while (reader->take_next_sample(&reply, &info) == ReturnCode_t::RETCODE_OK) {
      if (!info.valid_data) continue;
      ++replies_received_;
      if (reply.client_id() != client_id_) {
        ++foreign_replies_;
        continue;
      }
      Pending pending;
      {
        std::lock_guard<std::mutex> lock(mutex_);
        auto it = pending_.find(reply.request_id());
        if (it == pending_.end()) continue;  // timed out already, lost and retried, or a duplicate
        pending = std::move(it->second);
        pending_.erase(it);
        --pending.instance->outstanding;
      }
      CallResult r;
      r.latency_ms = std::chrono::duration<double, std::milli>(Clock::now() - pending.called).count();
      r.reply = std::move(reply);
      r.instance = pending.instance->name;
      r.attempts = pending.attempts;
      pending.done(std::move(r));
      reply = msg::DenoiseReply();
    }
  }
  // By topic name: a listener can fire before create_datareader has returned the pointer.
  bool IsControl(dds::DataReader* reader) const {
    return reader->get_topicdescription()->get_name() == names_.model_reply;
  }
  bool IsStatus(dds::DataReader* reader) const { return reader->get_topicdescription()->get_name() == names_.status; }
  bool IsControl(dds::DataWriter* writer) const { return writer->get_topic()->get_name() == names_.model_request; }

  void OnStatus(dds::DataReader* reader) {
    msg::ServerStatus status;
    dds::SampleInfo info;
    while (reader->take_next_sample(&status, &info) == ReturnCode_t::RETCODE_OK) {
      if (!info.valid_data) continue;  // unregistered or disposed: liveliness and unmatching say more
      std::lock_guard<std::mutex> lock(mutex_);
      // Any participant may publish a status: an instance name that is not one, or one more
      // than a fleet may have, makes no entities here (each instance costs a writer and a
      // reader).
      const bool known = instances_.count(status.server_id()) > 0;
      if (wire::InstanceNameError(status.server_id()).empty() &&
          (known || instances_.size() < static_cast<std::size_t>(wire::kMaxFleetInstances))) {
        Instance* instance = FindOrAddLocked(status.server_id());
        instance->status = status;
        instance->status_writer = eprosima::fastrtps::rtps::iHandle2GUID(info.publication_handle);
        instance->alive = true;
      }
      latest_status_ = std::move(status);
      ++status_seq_;
      cv_.notify_all();  // ReadStatus, and the timer thread makes a new instance's entities
      status = msg::ServerStatus();
    }
  }

  void on_liveliness_changed(dds::DataReader*, const dds::LivelinessChangedStatus& status) override {
    const GUID_t writer = eprosima::fastrtps::rtps::iHandle2GUID(status.last_publication_handle);
    if (status.not_alive_count_change > 0) {
      Lose(writer, "its status writer's liveliness lapsed (no sign of life for " +
                       std::to_string(wire::kStatusLeaseRequested.count()) + " ms)");
    } else if (status.alive_count_change > 0) {
      std::lock_guard<std::mutex> lock(mutex_);
      if (Instance* instance = ByStatusWriterLocked(writer)) instance->alive = true;
    }
  }

  // Ends or retries every call pending on the instance whose status writer is `writer`.
  void Lose(const GUID_t& writer, const std::string& why) {
    std::vector<Pending> lost;
    std::vector<Outgoing> resend;
    std::string name;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      Instance* instance = ByStatusWriterLocked(writer);
      if (instance == nullptr || !instance->alive) return;
      instance->alive = false;
      name = instance->name;
      for (auto it = pending_.begin(); it != pending_.end();) {
        if (it->second.instance != instance) {
          ++it;
          continue;
        }
        Pending p = std::move(it->second);
        it = pending_.erase(it);
        --instance->outstanding;
        if (p.retry && p.attempts == 1) {
          // A copy: the first attempt's Write may still be reading the request, and the retry
          // gets a new request id.
          unsent_.push_front(Unsent{std::make_shared<msg::DenoiseRequest>(*p.request), std::move(p.done), p.called,
                                    p.deadline, true, 1, name});
        } else {
          lost.push_back(std::move(p));
        }
      }
      resend = TakeSendableLocked();
    }
    for (auto& o : resend) Write(o);
    for (auto& p : lost) {
      CallResult r;
      r.code = CallCode::kServerLost;
      r.message = "instance '" + name + "' was lost before it answered: " + why;
      r.instance = name;
      r.attempts = p.attempts;
      r.latency_ms = std::chrono::duration<double, std::milli>(Clock::now() - p.called).count();
      p.done(std::move(r));
    }
  }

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
    if (IsStatus(reader)) {
      // A server that stopped (or whose participant's lease ran out) is gone at once.
      if (status.current_count_change < 0) {
        Lose(eprosima::fastrtps::rtps::iHandle2GUID(status.last_publication_handle), "its status writer left");
      }
      return;
    }
    std::lock_guard<std::mutex> lock(mutex_);
    if (IsControl(reader)) {
      control_reader_matches_ = status.current_count;
      cv_.notify_all();
      return;
    }
    for (auto& [name, instance] : instances_) {
      if (instance->subscriber == reader->get_subscriber()) {
        TrackMatch(&instance->matched_writers, status.current_count_change, status.last_publication_handle);
      }
    }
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
    for (auto& [name, instance] : instances_) {
      if (instance->publisher == writer->get_publisher()) {
        TrackMatch(&instance->matched_readers, status.current_count_change, status.last_subscription_handle);
      }
    }
    cv_.notify_all();
  }
  static void TrackMatch(std::set<GUID_t>* matched, int change, const dds::InstanceHandle_t& remote) {
    const GUID_t guid = eprosima::fastrtps::rtps::iHandle2GUID(remote);
    if (change > 0) matched->insert(guid);
    if (change < 0) matched->erase(guid);
  }

  bool AnyEligibleLocked() const {
    for (const auto& [name, instance] : instances_) {
      if (EligibleLocked(*instance)) return true;
    }
    return false;
  }
  bool WaitForServer(Clock::time_point until) {
    if (!refused_denoise_.empty()) return false;  // no writer to match: Refused() says why
    std::unique_lock<std::mutex> lock(mutex_);
    return cv_.wait_until(lock, until, [&] { return closed_ || AnyEligibleLocked(); }) && !closed_;
  }
  bool Matched() const {
    std::lock_guard<std::mutex> lock(mutex_);
    return AnyEligibleLocked();
  }

  std::vector<InstanceView> Instances() const {
    std::lock_guard<std::mutex> lock(mutex_);
    std::vector<InstanceView> out;
    for (const auto& [name, i] : instances_) {
      out.push_back({name, i->alive, i->status.ready(), EligibleLocked(*i), i->outstanding, i->status});
    }
    return out;
  }

  // The instance for a new call (power of two choices), or nullptr.
  Instance* ChooseLocked(const std::string& exclude) {
    std::vector<InstanceLoad> loads;
    std::vector<Instance*> by_index;
    for (auto& [name, i] : instances_) {
      const bool eligible = EligibleLocked(*i) && (pinned_instance_.empty() || pinned_instance_ == name);
      loads.push_back({name, eligible, i->outstanding, i->status.threads()});
      by_index.push_back(i.get());
    }
    const int chosen = ChooseInstance(loads, exclude, &rng_);
    return chosen < 0 ? nullptr : by_index[chosen];
  }

  // Never waits for a server: while no instance can take it, the call is parked in unsent_.
  void Send(msg::DenoiseRequest request, const CallOptions& options, std::function<void(CallResult)> done) {
    const auto now = Clock::now();
    const auto deadline = now + options.timeout;
    std::vector<Outgoing> out;
    {
      std::unique_lock<std::mutex> lock(mutex_);
      if (closed_ || !refused_denoise_.empty()) {
        const bool closed = closed_;
        lock.unlock();
        CallResult r;
        r.code = closed ? CallCode::kClosed : CallCode::kNotPermitted;
        r.message = closed ? "the client is closed" : refused_denoise_;
        done(std::move(r));
        return;
      }
      request.client_id(client_id_);
      // Behind calls still waiting, so that calls leave in the order made.
      unsent_.push_back(Unsent{std::make_shared<msg::DenoiseRequest>(std::move(request)), std::move(done), now, deadline,
                               options.retry_on_server_lost, 0, ""});
      out = TakeSendableLocked();
      if (out.empty()) cv_.notify_all();
    }
    for (auto& o : out) Write(o);
  }

  // Moves the calls at the front of unsent_ that an instance can take now into pending_, in
  // call order, each with a fresh request id; the caller writes them after unlocking.
  std::vector<Outgoing> TakeSendableLocked() {
    std::vector<Outgoing> out;
    while (!unsent_.empty()) {
      Unsent& u = unsent_.front();
      Instance* instance = ChooseLocked(u.lost);
      if (instance == nullptr) break;
      const unsigned long long id = ++next_request_id_;
      u.request->request_id(id);
      Pending p{std::move(u.done), u.called, u.deadline, instance, u.retry, u.attempts + 1,
                u.retry ? u.request : nullptr};
      ++instance->outstanding;
      out.push_back({instance, id, std::move(u.request)});
      pending_.emplace(id, std::move(p));
      unsent_.pop_front();
    }
    return out;
  }

  // Writes a request whose call is in pending_; a failed write ends the call.
  void Write(const Outgoing& o) {
    eprosima::fastrtps::rtps::WriteParams params;  // fresh per write: write() fills it
    params.related_sample_identity().writer_guid(o.instance->reader_guid);
    if (o.instance->writer->write(o.request.get(), params)) return;
    Pending p;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      auto it = pending_.find(o.request_id);
      if (it == pending_.end()) return;  // already timed out, lost or closed
      p = std::move(it->second);
      pending_.erase(it);
      --p.instance->outstanding;
    }
    CallResult r;
    r.code = CallCode::kTransport;
    r.message = "the DDS write of the request to instance '" + o.instance->name + "' failed";
    r.instance = o.instance->name;
    r.attempts = p.attempts;
    p.done(std::move(r));
  }

  // The publisher, subscriber, request writer and reply reader of an instance, in its
  // partition. Called without the lock: creating them may call the listeners.
  void MakeEntities(Instance* instance) {
    dds::PublisherQos pub_qos = dds::PUBLISHER_QOS_DEFAULT;
    pub_qos.partition().push_back(instance->name.c_str());
    dds::SubscriberQos sub_qos = dds::SUBSCRIBER_QOS_DEFAULT;
    sub_qos.partition().push_back(instance->name.c_str());
    dds::Publisher* publisher = participant_->create_publisher(pub_qos);
    dds::Subscriber* subscriber = participant_->create_subscriber(sub_qos);
    {
      std::lock_guard<std::mutex> lock(mutex_);
      instance->publisher = publisher;
      instance->subscriber = subscriber;
    }
    dds::DataReader* reader =
        subscriber == nullptr
            ? nullptr
            : subscriber->create_datareader(reply_topic_, wire::RequestReplyReaderQos(default_subscriber_), this,
                                            dds::StatusMask::data_available() << dds::StatusMask::subscription_matched());
    // KEEP_LAST (the reply writers' QoS), not KEEP_ALL: after a kill -9 and a restart under
    // the same name, the dead instance's reader stays matched until its participant's lease
    // ends and never acknowledges; under KEEP_ALL it filled the history and every write
    // failed at once (bench/fleet.sh: 2 million kTransport in 150 s). A live reader loses a
    // request only if more than 1024 of this client's requests to it are unacknowledged.
    dds::DataWriter* writer = publisher == nullptr || reader == nullptr
                                  ? nullptr
                                  : publisher->create_datawriter(request_topic_, wire::ReplyWriterQos(publisher),
                                                                 this, dds::StatusMask::publication_matched());
    std::lock_guard<std::mutex> lock(mutex_);
    if (reader != nullptr) instance->reader_guid = reader->guid();
    instance->reader = reader;
    instance->writer = writer;
    if (writer == nullptr) {
      instance->entities_error = "instance '" + instance->name + "': its request writer and reply reader could not be made " +
                                 wire::PermissionHint(security_, "publish and subscribe in partition " + instance->name,
                                                      names_.denoise_request);
    }
  }

  void TimerLoop() {
    std::unique_lock<std::mutex> lock(mutex_);
    while (!closed_) {
      cv_.wait_for(lock, std::chrono::milliseconds(5));
      if (closed_) break;
      std::vector<Instance*> to_make;
      for (auto& [name, instance] : instances_) {
        if (instance->entities_asked || !refused_denoise_.empty()) continue;
        if (!pinned_instance_.empty() && pinned_instance_ != name) continue;
        instance->entities_asked = true;
        to_make.push_back(instance.get());
      }
      if (!to_make.empty()) {
        lock.unlock();
        for (Instance* instance : to_make) MakeEntities(instance);
        lock.lock();
      }
      const auto now = Clock::now();
      std::vector<Pending> expired;
      for (auto it = pending_.begin(); it != pending_.end();) {
        if (now >= it->second.deadline) {
          --it->second.instance->outstanding;
          expired.push_back(std::move(it->second));
          it = pending_.erase(it);
        } else {
          ++it;
        }
      }
      // Past its deadline fails; the others are sent, in call order, once an instance can take them.
      std::vector<Unsent> no_server;
      for (auto it = unsent_.begin(); it != unsent_.end();) {
        if (now >= it->deadline) {
          no_server.push_back(std::move(*it));
          it = unsent_.erase(it);
        } else {
          ++it;
        }
      }
      std::vector<Outgoing> to_send = TakeSendableLocked();
      if (expired.empty() && no_server.empty() && to_send.empty()) continue;
      std::string entities_errors;  // why an instance that was heard of could not be used
      if (!no_server.empty()) {
        for (const auto& [name, instance] : instances_) {
          if (!instance->entities_error.empty()) entities_errors += "; " + instance->entities_error;
        }
      }
      lock.unlock();
      for (auto& o : to_send) Write(o);
      for (auto& u : no_server) {
        CallResult r;
        r.attempts = u.attempts;
        const long ms = std::chrono::duration_cast<std::chrono::milliseconds>(u.deadline - u.called).count();
        if (!u.lost.empty()) {
          r.code = CallCode::kServerLost;
          r.instance = u.lost;
          r.message = "instance '" + u.lost + "' was lost before it answered, and no other instance was ready to retry on within " +
                      std::to_string(ms) + " ms";
        } else {
          r.code = CallCode::kNoServer;
          r.message = "no adpro server matched within " + std::to_string(ms) + " ms" + entities_errors;
        }
        u.done(std::move(r));
      }
      for (auto& p : expired) {
        CallResult r;
        r.code = CallCode::kTimeout;
        r.message = "no reply from instance '" + p.instance->name + "' within " +
                    std::to_string(std::chrono::duration_cast<std::chrono::milliseconds>(p.deadline - p.called).count()) +
                    " ms";
        r.instance = p.instance->name;
        r.attempts = p.attempts;
        r.latency_ms = std::chrono::duration<double, std::milli>(now - p.called).count();
        p.done(std::move(r));
      }
      lock.lock();
    }
  }

  bool ReadStatus(msg::ServerStatus* status, std::chrono::milliseconds timeout) {
    if (status_reader_ == nullptr) return false;  // refused_status_ says why
    std::unique_lock<std::mutex> lock(mutex_);
    // A status not returned before; the first call returns the latest one received.
    if (!cv_.wait_for(lock, timeout, [&] { return closed_ || status_seq_ > status_seq_read_; }) || closed_) return false;
    status_seq_read_ = status_seq_;
    *status = latest_status_;
    return true;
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
  std::string pinned_instance_;
  // Under DDS Security: why each operation was refused (empty: allowed); set in Init only.
  std::string refused_denoise_, refused_status_, refused_control_;
  wire::SecurityFiles security_;
  std::shared_ptr<wire::MalformedInput> malformed_ = std::make_shared<wire::MalformedInput>();
  wire::ServiceTopics names_;
  dds::DomainParticipant* participant_ = nullptr;
  dds::Subscriber* default_subscriber_ = nullptr;
  dds::Topic* request_topic_ = nullptr;
  dds::Topic* reply_topic_ = nullptr;
  dds::DataReader* status_reader_ = nullptr;
  dds::DataReader* control_reader_ = nullptr;
  dds::DataWriter* control_writer_ = nullptr;
  std::atomic<unsigned long long> next_request_id_{0};
  std::atomic<std::uint64_t> replies_received_{0}, foreign_replies_{0};

  mutable std::mutex mutex_;  // guards below
  std::condition_variable cv_;
  std::map<std::string, std::unique_ptr<Instance>> instances_;  // never erased: pointers stay valid
  std::mt19937_64 rng_;
  std::map<unsigned long long, Pending> pending_;
  std::deque<Unsent> unsent_;
  msg::ServerStatus latest_status_;
  std::uint64_t status_seq_ = 0, status_seq_read_ = 0;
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
  impl_->Send(std::move(request), CallOptions{timeout}, std::move(done));
}

std::future<CallResult> Client::DenoiseFuture(msg::DenoiseRequest request, std::chrono::milliseconds timeout) {
  return DenoiseFuture(std::move(request), CallOptions{timeout});
}

CallResult Client::Denoise(msg::DenoiseRequest request, const CallOptions& options) {
  return DenoiseFuture(std::move(request), options).get();
}

void Client::DenoiseAsync(msg::DenoiseRequest request, const CallOptions& options, std::function<void(CallResult)> done) {
  impl_->Send(std::move(request), options, std::move(done));
}

std::future<CallResult> Client::DenoiseFuture(msg::DenoiseRequest request, const CallOptions& options) {
  auto promise = std::make_shared<std::promise<CallResult>>();
  auto future = promise->get_future();
  impl_->Send(std::move(request), options, [promise](CallResult r) { promise->set_value(std::move(r)); });
  return future;
}

std::vector<InstanceView> Client::Instances() const { return impl_->Instances(); }
std::uint64_t Client::replies_received() const { return impl_->replies_received_; }
std::uint64_t Client::foreign_replies() const { return impl_->foreign_replies_; }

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
