// adpro-fuzz-seeds OUT: the seed corpora of the CDR, wire-conversion and RTPS fuzz targets,
// from real samples. OUT/cdr_denoise_request/ ... get serialized messages as the client and
// server build them (place-twin test episodes as `adpro denoise` sends them, small copies of
// them, replies, status, model control); OUT/rtps_message/ gets RTPS messages recorded off
// the wire between two Fast DDS participants (discovery, DATA, DATA_FRAG, HEARTBEAT,
// ACKNACK) exchanging such requests over UDPv4 on loopback; OUT/pcd/ small PCD files of an
// episode's clouds in each encoding; OUT/safetensors/ the embedded model's tensors (names,
// dtypes, metadata) cut to a few values each.
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <fastdds/dds/publisher/DataWriter.hpp>
#include <fastdds/dds/publisher/Publisher.hpp>
#include <fastdds/dds/subscriber/DataReader.hpp>
#include <fastdds/dds/subscriber/SampleInfo.hpp>
#include <fastdds/dds/subscriber/Subscriber.hpp>
#include <fastdds/dds/topic/Topic.hpp>
#include <fastdds/rtps/transport/ChainingTransport.h>
#include <fastdds/rtps/transport/ChainingTransportDescriptor.h>
#include <fastdds/rtps/transport/TransportReceiverInterface.h>
#include <fastdds/rtps/transport/UDPv4TransportDescriptor.h>
#include <fastdds/rtps/network/SenderResource.h>
#include <fastrtps/xmlparser/XMLProfileManager.h>

#include "adpro/cloud/pcd_io.h"
#include "adpro/msg/adproPubSubTypes.h"
#include "adpro/tensor/safetensors.h"
#include "episode_request.h"
#include "wire_conversion.h"

namespace fs = std::filesystem;
namespace fdds = eprosima::fastdds::dds;
namespace rtps = eprosima::fastdds::rtps;
using namespace adpro;

namespace {

void WriteFile(const fs::path& path, const unsigned char* data, std::size_t size) {
  std::ofstream out(path, std::ios::binary);
  out.write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(size));
}

template <typename PubSub>
void WriteSample(const fs::path& dir, const std::string& name, typename PubSub::type message) {
  PubSub type;
  eprosima::fastrtps::rtps::SerializedPayload_t payload(type.getSerializedSizeProvider(&message)());
  if (!type.serialize(&message, &payload)) {
    std::fprintf(stderr, "adpro-fuzz-seeds: cannot serialize %s\n", name.c_str());
    std::exit(1);
  }
  fs::create_directories(dir);
  WriteFile(dir / name, payload.data, payload.length);
}

// The first `points` x y z triples of a flat cloud.
std::vector<float> Head(const std::vector<float>& xyz, std::size_t points) {
  return std::vector<float>(xyz.begin(), xyz.begin() + static_cast<long>(std::min(xyz.size(), 3 * points)));
}

std::vector<msg::DenoiseRequest> Requests() {
  std::vector<msg::DenoiseRequest> out;
  for (int copies : {1, 2}) {
    auto episodes = client::MakeEpisodes(task::Split::kTest, copies, 2);
    if (!episodes.ok()) {
      std::fprintf(stderr, "adpro-fuzz-seeds: %s\n", episodes.status().ToString().c_str());
      std::exit(1);
    }
    for (const auto& e : *episodes) {
      msg::DenoiseRequest r = client::RequestFromEpisode(e);
      r.client_id("fuzz-seed-client");
      r.request_id(out.size() + 1);
      out.push_back(r);
    }
  }
  // Each request's settings as `adpro denoise --sampler ... --guidance ...` sets them.
  const client::RequestSettings settings[] = {
      {}, {4, "ddim", true, true, true, "paper", 7, 500, "adp-reference", 1},
      {0, "ddpm", false, false, false, "dsg", 0, 0, "", 0}, {20, "ddpm", true, false, true, "default", 3, 0, "", 0}};
  for (std::size_t i = 0; i < out.size(); ++i) {
    if (!client::ApplySettings(settings[i % 4], &out[i]).ok()) std::exit(1);
  }
  return out;
}

// Small copies (the clouds' first points, at the admission minimums and a little above):
// inputs the fuzzer mutates quickly and that pass conversion and validation.
std::vector<msg::DenoiseRequest> SmallRequests(const std::vector<msg::DenoiseRequest>& full) {
  std::vector<msg::DenoiseRequest> out;
  for (std::size_t i = 0; i < full.size(); ++i) {
    msg::DenoiseRequest r = full[i];
    r.gripper_cloud(Head(r.gripper_cloud(), i % 2 ? 32 : 40));
    r.scene_cloud(Head(r.scene_cloud(), i % 2 ? 128 : 150));
    out.push_back(r);
  }
  // Two tokens (mean-pooled by the server).
  msg::DenoiseRequest two = out.front();
  std::vector<float> embedding = two.instruction_embedding();
  embedding.insert(embedding.end(), two.instruction_embedding().begin(), two.instruction_embedding().end());
  two.instruction_embedding(embedding);
  two.instruction_tokens(2);
  out.push_back(two);
  return out;
}

msg::DenoiseReply OkReply(const msg::DenoiseRequest& request, int actions) {
  ServeResult result;
  result.status = Status::Ok();
  for (int i = 0; i < actions; ++i) {
    PolicyAction a;
    a.world_T_gripper.position = Vector3(0.1 * i, 0.2, 0.3);
    a.gripper_width_m = 0.04;
    result.actions.push_back(a);
  }
  result.registration_ran = true;
  result.registration.fitness = 0.8;
  result.inc_used = true;
  result.model_name = "adp-reference";
  result.model_version = 1;
  result.timing.total_ms = 120;
  result.steps_run = 10;
  result.batch_size = 4;
  return server::ReplyFromResult(request, result);
}

// Records every message its participant receives (after discovery, DATA, DATA_FRAG, ...).
class Recorder {
 public:
  void Add(const unsigned char* data, std::size_t size) {
    std::lock_guard<std::mutex> lock(mutex_);
    std::string bytes(reinterpret_cast<const char*>(data), size);
    // Keep one of each (submessage id sequence, size class): the variety, not the count.
    std::string key;
    for (std::size_t at = 20; at + 4 <= size && key.size() < 16;) {
      key.push_back(static_cast<char>(data[at]));
      const bool le = data[at + 1] & 1;
      const std::size_t len = le ? data[at + 2] | (data[at + 3] << 8) : (data[at + 2] << 8) | data[at + 3];
      if (len == 0) break;
      at += 4 + len;
    }
    key += std::to_string(size < 256 ? size : size / 1024 * 1024);
    if (seen_.insert(key).second && messages_.size() < 200) messages_.push_back(std::move(bytes));
  }
  std::vector<std::string> messages() {
    std::lock_guard<std::mutex> lock(mutex_);
    return messages_;
  }

 private:
  std::mutex mutex_;
  std::set<std::string> seen_;
  std::vector<std::string> messages_;
};
Recorder g_recorder;

class RecordingTransport;

struct RecordingDescriptor : rtps::ChainingTransportDescriptor {
  using ChainingTransportDescriptor::ChainingTransportDescriptor;
  rtps::TransportInterface* create_transport() const override;
};

class RecordingTransport : public rtps::ChainingTransport {
 public:
  explicit RecordingTransport(const RecordingDescriptor& d) : ChainingTransport(d), descriptor_(d) {}
  rtps::TransportDescriptorInterface* get_configuration() override { return &descriptor_; }
  bool send(eprosima::fastrtps::rtps::SenderResource* low, const eprosima::fastrtps::rtps::octet* data, uint32_t size,
            eprosima::fastrtps::rtps::LocatorsIterator* begin, eprosima::fastrtps::rtps::LocatorsIterator* end,
            const std::chrono::steady_clock::time_point& timeout) override {
    return low->send(data, size, begin, end, timeout);
  }
  void receive(rtps::TransportReceiverInterface* next, const eprosima::fastrtps::rtps::octet* data, uint32_t size,
               const eprosima::fastrtps::rtps::Locator_t& local, const eprosima::fastrtps::rtps::Locator_t& remote) override {
    g_recorder.Add(data, size);
    next->OnDataReceived(data, size, local, remote);
  }

 private:
  RecordingDescriptor descriptor_;
};

rtps::TransportInterface* RecordingDescriptor::create_transport() const { return new RecordingTransport(*this); }

fdds::DomainParticipant* Participant(int domain) {
  fdds::DomainParticipantQos qos;
  qos.transport().use_builtin_transports = false;
  qos.transport().user_transports.push_back(
      std::make_shared<RecordingDescriptor>(std::make_shared<rtps::UDPv4TransportDescriptor>()));
  return fdds::DomainParticipantFactory::get_instance()->create_participant(domain, qos);
}

void RecordRtps(const fs::path& dir, const std::vector<msg::DenoiseRequest>& requests) {
  eprosima::fastrtps::LibrarySettingsAttributes library;
  library.intraprocess_delivery = eprosima::fastrtps::INTRAPROCESS_OFF;  // over UDP, not in memory
  eprosima::fastrtps::xmlparser::XMLProfileManager::library_settings(library);
  const int domain = 150 + static_cast<int>(::getpid() % 70);
  fdds::DomainParticipant* a = Participant(domain);
  fdds::DomainParticipant* b = Participant(domain);
  if (a == nullptr || b == nullptr) {
    std::fprintf(stderr, "adpro-fuzz-seeds: no participant; RTPS seeds are the test datagram only\n");
    return;
  }
  fdds::TypeSupport type(new msg::DenoiseRequestPubSubType());
  type.register_type(a);
  type.register_type(b);
  fdds::Topic* ta = a->create_topic("rq/fuzzseed/denoiseRequest", type.get_type_name(), fdds::TOPIC_QOS_DEFAULT);
  fdds::Topic* tb = b->create_topic("rq/fuzzseed/denoiseRequest", type.get_type_name(), fdds::TOPIC_QOS_DEFAULT);
  fdds::DataWriterQos wq = fdds::DATAWRITER_QOS_DEFAULT;
  wq.reliability().kind = fdds::RELIABLE_RELIABILITY_QOS;
  wq.history().kind = fdds::KEEP_ALL_HISTORY_QOS;
  fdds::DataReaderQos rq = fdds::DATAREADER_QOS_DEFAULT;
  rq.reliability().kind = fdds::RELIABLE_RELIABILITY_QOS;
  rq.history().kind = fdds::KEEP_ALL_HISTORY_QOS;
  fdds::DataWriter* writer = a->create_publisher(fdds::PUBLISHER_QOS_DEFAULT)->create_datawriter(ta, wq);
  fdds::DataReader* reader = b->create_subscriber(fdds::SUBSCRIBER_QOS_DEFAULT)->create_datareader(tb, rq);
  const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(10);
  fdds::PublicationMatchedStatus matched;
  while (std::chrono::steady_clock::now() < until && (writer->get_publication_matched_status(matched), matched.current_count == 0)) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  std::size_t taken = 0;
  for (const auto& r : requests) {
    msg::DenoiseRequest copy = r;
    writer->write(&copy);  // the full ones go as DATA_FRAG (beyond 64 kB), the small as DATA
  }
  while (std::chrono::steady_clock::now() < until && taken < requests.size()) {
    msg::DenoiseRequest sample;
    fdds::SampleInfo info;
    if (reader->take_next_sample(&sample, &info) == eprosima::fastrtps::types::ReturnCode_t::RETCODE_OK) {
      if (info.valid_data) ++taken;
    } else {
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(300));  // the last HEARTBEAT / ACKNACK
  for (fdds::DomainParticipant* p : {a, b}) {
    p->delete_contained_entities();
    fdds::DomainParticipantFactory::get_instance()->delete_participant(p);
  }
  fs::create_directories(dir);
  const auto messages = g_recorder.messages();
  for (std::size_t i = 0; i < messages.size(); ++i) {
    WriteFile(dir / ("recorded_" + std::to_string(i) + ".bin"),
              reinterpret_cast<const unsigned char*>(messages[i].data()), messages[i].size());
  }
  std::printf("adpro-fuzz-seeds: %zu requests delivered, %zu distinct RTPS messages recorded\n", taken,
              messages.size());
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: adpro-fuzz-seeds OUT_DIR\n");
    return 2;
  }
  const fs::path out = argv[1];
  const auto full = Requests();
  const auto small = SmallRequests(full);
  int n = 0;
  for (const auto* set : {&full, &small}) {
    for (const auto& r : *set) {
      const std::string name = (set == &full ? "episode_" : "small_") + std::to_string(n++) + ".cdr";
      WriteSample<msg::DenoiseRequestPubSubType>(out / "cdr_denoise_request", name, r);
      WriteSample<msg::DenoiseRequestPubSubType>(out / "wire_conversion", name, r);
    }
  }

  const msg::DenoiseRequest& r0 = small.front();
  WriteSample<msg::DenoiseReplyPubSubType>(out / "cdr_denoise_reply", "ok_1.cdr", OkReply(r0, 1));
  WriteSample<msg::DenoiseReplyPubSubType>(out / "cdr_denoise_reply", "ok_4.cdr", OkReply(r0, 4));
  WriteSample<msg::DenoiseReplyPubSubType>(
      out / "cdr_denoise_reply", "invalid.cdr",
      server::ErrorReply(r0.client_id(), r0.request_id(), InvalidArgument("gripper_cloud: 31 points, fewer than 32")));
  WriteSample<msg::DenoiseReplyPubSubType>(out / "cdr_denoise_reply", "overloaded.cdr",
                                           server::ErrorReply("c", 9, Status(StatusCode::kOverloaded, "queue full: 64 requests waiting")));

  msg::ServerStatus status;
  status.server_id("host-4242");
  status.ready(true);
  status.model_name("adp-reference");
  status.model_version(1);
  status.queue_depth(3);
  status.in_flight(2);
  status.counters().received(1000);
  status.counters().ok(990);
  status.counters().malformed_samples(4);
  status.latency_ms().p50(110.5f);
  status.latency_ms().p99(240.0f);
  status.stamp_ns(1734355200000000000ull);
  WriteSample<msg::ServerStatusPubSubType>(out / "cdr_server_status", "ready.cdr", status);
  status.ready(false);
  status.model_name("");
  WriteSample<msg::ServerStatusPubSubType>(out / "cdr_server_status", "starting.cdr", status);

  msg::ModelControlRequest control;
  control.client_id("adpro-cli-1");
  control.request_id(1);
  control.command(msg::MODEL_LIST);
  WriteSample<msg::ModelControlRequestPubSubType>(out / "cdr_model_control_request", "list.cdr", control);
  control.command(msg::MODEL_LOAD);
  control.model_name("adp-reference");
  control.version(2);
  WriteSample<msg::ModelControlRequestPubSubType>(out / "cdr_model_control_request", "load.cdr", control);
  control.command(msg::MODEL_ROLLBACK);
  control.version(0);
  WriteSample<msg::ModelControlRequestPubSubType>(out / "cdr_model_control_request", "rollback.cdr", control);

  msg::ModelControlReply control_reply;
  control_reply.client_id("adpro-cli-1");
  control_reply.request_id(1);
  control_reply.status(msg::STATUS_OK);
  control_reply.model_name("adp-reference");
  control_reply.serving_version(1);
  for (unsigned v = 1; v <= 3; ++v) {
    msg::ModelVersionInfo info;
    info.model_name("adp-reference");
    info.version(v);
    info.state(v == 1 ? msg::VERSION_SERVING : v == 2 ? msg::VERSION_AVAILABLE : msg::VERSION_REFUSED);
    if (v == 3) info.message("model.safetensors: tensor head.weight has shape [9, 128], expected [10, 128]");
    control_reply.versions().push_back(info);
  }
  WriteSample<msg::ModelControlReplyPubSubType>(out / "cdr_model_control_reply", "list.cdr", control_reply);

  // PCD: the first points of an episode's clouds, in each of PCL's encodings.
  fs::create_directories(out / "pcd");
  auto episodes = client::MakeEpisodes(task::Split::kTest, 2, 1);
  if (!episodes.ok()) return 1;
  int k = 0;
  for (const PointCloud* cloud : {&episodes->front().gripper, &episodes->front().scene}) {
    PointCloud head;
    head.points.assign(cloud->points.begin(), cloud->points.begin() + std::min<std::size_t>(cloud->size(), 40));
    const std::pair<PcdEncoding, const char*> encodings[] = {
        {PcdEncoding::kAscii, "ascii"}, {PcdEncoding::kBinary, "binary"}, {PcdEncoding::kBinaryCompressed, "compressed"}};
    for (const auto& [encoding, name] : encodings) {
      if (!WritePcd((out / "pcd" / (std::string(name) + "_" + std::to_string(k) + ".pcd")).string(), head, encoding).ok()) return 1;
    }
    ++k;
  }

  // safetensors: the embedded model's first tensors (with its metadata), 6 values each, and
  // one of every dtype.
  auto model = SafetensorsFile::Read(ADPRO_SOURCE_DIR "/models/adp-reference/1/model.safetensors");
  if (!model.ok()) {
    std::fprintf(stderr, "adpro-fuzz-seeds: %s\n", model.status().ToString().c_str());
    return 1;
  }
  fs::create_directories(out / "safetensors");
  std::vector<TensorToWrite> cut;
  for (const auto& [name, info] : model->tensors()) {
    if (cut.size() == 4) break;
    auto values = model->Floats(name);
    if (!values.ok()) continue;
    values->resize(std::min<std::size_t>(values->size(), 6));
    cut.push_back(FloatTensor(name, {static_cast<std::int64_t>(values->size())}, *values));
  }
  if (!WriteSafetensors((out / "safetensors" / "model_cut.safetensors").string(), cut, model->metadata()).ok()) return 1;
  std::vector<TensorToWrite> dtypes = {FloatTensor("f32", {2, 3}, {1, 2, 3, 4, 5, 6}), Int64Tensor("i64", {2}, {7, -8})};
  for (const auto& [dtype, size] : {std::pair{DType::kF64, 8}, {DType::kI32, 4}, {DType::kU8, 1}}) {
    TensorToWrite t;
    t.name = DTypeName(dtype);
    t.dtype = dtype;
    t.shape = {2};
    t.data.assign(2 * size, 1);
    dtypes.push_back(t);
  }
  if (!WriteSafetensors((out / "safetensors" / "dtypes.safetensors").string(), dtypes, {{"format", "pt"}}).ok()) return 1;

  std::vector<msg::DenoiseRequest> wire = small;
  wire.push_back(full.front());
  RecordRtps(out / "rtps_message", wire);
  return 0;
}
