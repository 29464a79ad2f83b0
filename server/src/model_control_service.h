// The model-control request/reply pair (DESIGN.md §3): list, load a version, roll back.
// Requests are handled one at a time on this service's own thread (a load takes a while and
// must never block the DDS listener or the denoise path); the reply is addressed like a
// denoise reply (related_sample_identity, a bounded wait for the client's reader to match).
#pragma once
#include <condition_variable>
#include <deque>
#include <memory>
#include <mutex>
#include <thread>

#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/publisher/DataWriter.hpp>
#include <fastdds/dds/subscriber/DataReader.hpp>

#include "adpro/msg/adpro.h"
#include "adpro/serving/model_manager.h"
#include "matched_readers.h"
#include "adpro/wire/malformed_input.h"
#include "server_config.h"

namespace adpro::server {

// What a control request does, without DDS (tested directly).
msg::ModelControlReply HandleModelControl(const msg::ModelControlRequest& request, ModelManager& manager,
                                          const std::string& model_name);

class ModelControlService {
 public:
  // Creates the topics on `participant` (owned by the caller, who deletes it after Stop).
  // Samples that do not deserialize are counted in `malformed` (the participant's counter).
  static StatusOr<std::unique_ptr<ModelControlService>> Create(const ServerConfig& config,
                                                               eprosima::fastdds::dds::DomainParticipant* participant,
                                                               ModelManager* manager,
                                                               std::shared_ptr<wire::MalformedInput> malformed);
  ~ModelControlService();
  void Stop();

 private:
  class Listener;
  struct Pending {
    msg::ModelControlRequest request;
    eprosima::fastrtps::rtps::GUID_t reader;
    eprosima::fastrtps::rtps::SampleIdentity identity;
  };
  ModelControlService(const ServerConfig& config, eprosima::fastdds::dds::DomainParticipant* participant,
                      ModelManager* manager, std::shared_ptr<wire::MalformedInput> malformed);
  Status CreateEntities();
  void Loop();

  const ServerConfig config_;
  eprosima::fastdds::dds::DomainParticipant* participant_;
  ModelManager* manager_;
  std::shared_ptr<wire::MalformedInput> malformed_;
  eprosima::fastdds::dds::Publisher* publisher_ = nullptr;
  eprosima::fastdds::dds::Subscriber* subscriber_ = nullptr;
  eprosima::fastdds::dds::Topic* request_topic_ = nullptr;
  eprosima::fastdds::dds::Topic* reply_topic_ = nullptr;
  eprosima::fastdds::dds::DataReader* reader_ = nullptr;
  eprosima::fastdds::dds::DataWriter* writer_ = nullptr;
  std::unique_ptr<Listener> listener_;

  MatchedReaders matched_;
  std::mutex mutex_;  // guards below
  std::condition_variable cv_;
  std::deque<Pending> queue_;
  bool stop_ = false;
  std::thread thread_;
};

}  // namespace adpro::server
