// Wire messages <-> core's serving types. The only place that knows both; every check on a
// wire field that core cannot name (multiples of 3, enum ranges, the pose, token counts)
// happens here, with the wire's field name and the limit in the message.
#pragma once
#include <string>

#include "adpro/msg/adpro.h"
#include "adpro/serving/inference_engine.h"
#include "adpro/status.h"

namespace adpro::server {

// What a request's fields may hold, beyond what core checks (clouds, deadlines, models).
struct ConversionLimits {
  unsigned max_instruction_tokens = 77;  // CLIP's context length
  // Instruction encoders emit values of order 1 (CLIP's are normalized): anything beyond is
  // a broken or hostile client, not an instruction, and would only overflow the network.
  float max_abs_embedding = 1000.0f;
  double max_abs_position_m = 100.0;     // gripper_pose.position, as the clouds' coordinates
  unsigned max_num_steps = 1000;         // options.num_steps (the schedule has at most 1000)
  std::size_t max_name_chars = 256;      // client_id and options.model_name
};

// `text` cut to at most `max_chars` characters, with "..." when cut: error messages name
// what a client sent without echoing all of it.
std::string Abbreviate(const std::string& text, std::size_t max_chars = 64);

// `defaults` fills what the request leaves at 0 (steps) and the server-side knobs; the
// request's own switches (sampler, INC / OG / SGC, guidance, seed) override them. Seed 0 is
// replaced by a random one.
StatusOr<ServeRequest> ServeRequestFromWire(const msg::DenoiseRequest& request, const PolicyOptions& defaults,
                                            const ConversionLimits& limits = {});

msg::StatusCode WireStatusCode(StatusCode code);

// The reply for a finished request (any status).
msg::DenoiseReply ReplyFromResult(const msg::DenoiseRequest& request_ids, const ServeResult& result);
// The reply for a request refused before it reached the engine.
msg::DenoiseReply ErrorReply(const std::string& client_id, unsigned long long request_id, const Status& status);

}  // namespace adpro::server
