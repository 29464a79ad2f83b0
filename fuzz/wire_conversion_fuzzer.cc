// A DenoiseRequest from the network as the server takes it in: CDR deserialization through
// CheckedType, ServeRequestFromWire (wire fields and limits) with deploy/server.yaml's
// policy defaults, then the admission checks of the serving engine (AdpExecutor::Admit: the
// deadline and ValidatePolicyInput against the embedded model's config.json), and the error
// reply a refused request gets (which echoes the client's ids), serialized. No network, no
// registration.
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <memory>

#include <fastdds/rtps/common/SerializedPayload.h>
#include <spdlog/spdlog.h>

#include "adpro/msg/adproPubSubTypes.h"
#include "adpro/pipeline/policy.h"
#include "adpro/predictor/predictor_config.h"
#include "adpro/wire/checked_type.h"
#include "server_config.h"
#include "wire_conversion.h"

namespace {

struct Setup {
  adpro::server::ServerConfig server;
  adpro::PredictorConfig model;
};

const Setup& GetSetup() {
  static const Setup setup = [] {
    Setup s;
    auto server = adpro::server::ReadServerConfig(ADPRO_SOURCE_DIR "/deploy/server.yaml");
    auto model = adpro::ReadPredictorConfig(ADPRO_SOURCE_DIR "/models/adp-reference/1/config.json");
    if (!server.ok() || !model.ok()) {
      std::fprintf(stderr, "fuzz_wire_conversion: cannot read deploy/server.yaml or the model's config.json\n");
      std::abort();
    }
    s.server = *server;
    s.model = *model;
    return s;
  }();
  return setup;
}

}  // namespace

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  spdlog::set_level(spdlog::level::off);
  (void)GetSetup();
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using Generated = adpro::msg::DenoiseRequestPubSubType;
  static auto malformed = std::make_shared<adpro::wire::MalformedInput>();
  static adpro::wire::CheckedType<Generated> type(malformed, GetSetup().server.dds.max_sample_bytes);
  static adpro::msg::DenoiseReplyPubSubType reply_type;
  const Setup& setup = GetSetup();

  eprosima::fastrtps::rtps::SerializedPayload_t payload(static_cast<std::uint32_t>(size));
  if (size > 0) std::memcpy(payload.data, data, size);
  payload.length = static_cast<std::uint32_t>(size);
  adpro::msg::DenoiseRequest request;
  if (!type.deserialize(&payload, &request)) return 0;

  adpro::Status status = adpro::Status::Ok();
  auto serve = adpro::server::ServeRequestFromWire(request, setup.server.policy);
  if (!serve.ok()) {
    status = serve.status();
  } else if (!(serve->deadline_ms >= 0 && serve->deadline_ms <= setup.server.engine.max_deadline_ms)) {
    status = adpro::InvalidArgument("deadline_ms");
  } else {
    status = adpro::ValidatePolicyInput(serve->input, serve->options, setup.model);
  }
  if (!status.ok()) {
    adpro::msg::DenoiseReply reply = adpro::server::ErrorReply(request.client_id(), request.request_id(), status);
    eprosima::fastrtps::rtps::SerializedPayload_t out(reply_type.getSerializedSizeProvider(&reply)());
    if (!reply_type.serialize(&reply, &out)) std::abort();
  }
  return 0;
}
