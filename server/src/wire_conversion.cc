#include "wire_conversion.h"

#include <cmath>
#include <random>

#include <fmt/format.h>

#include "adpro/geometry/pose.h"

namespace adpro::server {
namespace {

msg::Pose WirePose(const Pose& pose) {
  msg::Pose out;
  out.position({pose.position.x(), pose.position.y(), pose.position.z()});
  const auto& q = pose.orientation;
  out.orientation_xyzw({q.x(), q.y(), q.z(), q.w()});
  return out;
}

Status CheckTriples(const std::vector<float>& xyz, const char* field) {
  if (xyz.size() % 3 != 0) {
    return InvalidArgument(std::string(field) + ": " + std::to_string(xyz.size()) +
                           " floats is not a multiple of 3 (flat x y z triples)");
  }
  return Status::Ok();
}

std::uint64_t RandomSeed() {
  static thread_local std::mt19937_64 rng(std::random_device{}());
  std::uint64_t seed = 0;
  while (seed == 0) seed = rng();
  return seed;
}

}  // namespace

std::string Abbreviate(const std::string& text, std::size_t max_chars) {
  if (text.size() <= max_chars) return text;
  return text.substr(0, max_chars) + "... (" + std::to_string(text.size()) + " characters)";
}

StatusOr<ServeRequest> ServeRequestFromWire(const msg::DenoiseRequest& request, const PolicyOptions& defaults,
                                            const ConversionLimits& limits) {
  ServeRequest out;
  if (request.client_id().size() > limits.max_name_chars) {
    return InvalidArgument(fmt::format("client_id: {} characters exceed the limit of {}", request.client_id().size(),
                                       limits.max_name_chars));
  }
  if (request.options().model_name().size() > limits.max_name_chars) {
    return InvalidArgument(fmt::format("options.model_name: {} characters exceed the limit of {}",
                                       request.options().model_name().size(), limits.max_name_chars));
  }
  if (Status s = CheckTriples(request.gripper_cloud(), "gripper_cloud"); !s.ok()) return s;
  if (Status s = CheckTriples(request.scene_cloud(), "scene_cloud"); !s.ok()) return s;

  const unsigned tokens = request.instruction_tokens();
  const auto& embedding = request.instruction_embedding();
  if (tokens < 1 || tokens > limits.max_instruction_tokens) {
    return InvalidArgument("instruction_tokens: " + std::to_string(tokens) + " is outside [1, " +
                           std::to_string(limits.max_instruction_tokens) + "]");
  }
  if (embedding.empty() || embedding.size() % tokens != 0) {
    return InvalidArgument("instruction_embedding: " + std::to_string(embedding.size()) +
                           " floats is not instruction_tokens (" + std::to_string(tokens) + ") x dim");
  }
  for (std::size_t i = 0; i < embedding.size(); ++i) {
    if (!(std::abs(embedding[i]) <= limits.max_abs_embedding)) {
      return InvalidArgument(fmt::format("instruction_embedding: value {} is {:.6g}, beyond the limit of +-{:g}", i,
                                         embedding[i], limits.max_abs_embedding));
    }
  }
  // The model takes one pooled vector: several tokens are mean-pooled.
  const std::size_t dim = embedding.size() / tokens;
  out.input.instruction.assign(dim, 0.0f);
  for (std::size_t t = 0; t < tokens; ++t) {
    for (std::size_t i = 0; i < dim; ++i) out.input.instruction[i] += embedding[t * dim + i] / static_cast<float>(tokens);
  }

  auto pose = PoseFromWire(request.gripper_pose().position(), request.gripper_pose().orientation_xyzw(), "gripper_pose");
  if (!pose.ok()) return pose.status();
  for (int axis = 0; axis < 3; ++axis) {
    const double v = request.gripper_pose().position()[axis];
    if (std::abs(v) > limits.max_abs_position_m) {
      return InvalidArgument(fmt::format("gripper_pose.position: |{}| = {:.6g} m, beyond the limit of {:g} m",
                                         "xyz"[axis], std::abs(v), limits.max_abs_position_m));
    }
  }
  out.input.world_T_gripper_current = *pose;
  const float width = request.gripper_width();
  if (!(std::isfinite(width) && width >= 0.0f && width <= 1.0f)) {
    return InvalidArgument(fmt::format("gripper_width: {:.6g} m is outside [0, 1] m", width));
  }
  out.input.gripper_width_m = width;

  const msg::DenoiseOptions& o = request.options();
  PolicyOptions options = defaults;
  if (o.num_steps() > limits.max_num_steps) {
    return InvalidArgument(fmt::format("options.num_steps: {} is outside [0, {}] (0 = the server's default)",
                                       o.num_steps(), limits.max_num_steps));
  }
  if (o.num_steps() != 0) options.sampler.steps = static_cast<int>(o.num_steps());
  switch (o.sampler()) {
    case msg::SAMPLER_DDPM: options.sampler.sampler = SamplerKind::kDdpm; break;
    case msg::SAMPLER_DDIM: options.sampler.sampler = SamplerKind::kDdim; break;
    default:
      return InvalidArgument("options.sampler: " + std::to_string(static_cast<unsigned>(o.sampler())) +
                             " is not SAMPLER_DDPM (0) or SAMPLER_DDIM (1)");
  }
  switch (o.guidance()) {
    case msg::GUIDANCE_DEFAULT: break;
    case msg::GUIDANCE_PAPER: options.guidance.step = GuidanceStep::kPaper; break;
    case msg::GUIDANCE_DSG: options.guidance.step = GuidanceStep::kDsg; break;
    default:
      return InvalidArgument("options.guidance: " + std::to_string(static_cast<unsigned>(o.guidance())) +
                             " is not GUIDANCE_DEFAULT (0), GUIDANCE_PAPER (1) or GUIDANCE_DSG (2)");
  }
  options.use_inc = o.use_inc();
  options.use_og = o.use_og();
  options.use_sgc = o.use_sgc();
  options.seed = o.seed() != 0 ? o.seed() : RandomSeed();
  out.options = options;
  out.deadline_ms = static_cast<double>(o.deadline_ms());
  out.model_name = o.model_name();
  out.model_version = o.model_version();

  out.input.gripper = CloudFromXyz(request.gripper_cloud());
  out.input.scene = CloudFromXyz(request.scene_cloud());
  return out;
}

msg::StatusCode WireStatusCode(StatusCode code) {
  switch (code) {
    case StatusCode::kOk: return msg::STATUS_OK;
    case StatusCode::kInvalidArgument: return msg::STATUS_INVALID_ARGUMENT;
    case StatusCode::kOverloaded: return msg::STATUS_OVERLOADED;
    case StatusCode::kDeadlineExceeded: return msg::STATUS_DEADLINE_EXCEEDED;
    case StatusCode::kModelUnavailable:
    case StatusCode::kNotFound: return msg::STATUS_MODEL_UNAVAILABLE;
    case StatusCode::kFailedPrecondition:
    case StatusCode::kInternal:
    case StatusCode::kCancelled: return msg::STATUS_INTERNAL;
  }
  return msg::STATUS_INTERNAL;
}

msg::DenoiseReply ErrorReply(const std::string& client_id, unsigned long long request_id, const Status& status) {
  msg::DenoiseReply reply;
  reply.client_id(client_id);
  reply.request_id(request_id);
  reply.status(WireStatusCode(status.code()));
  reply.message(status.message());
  return reply;
}

msg::DenoiseReply ReplyFromResult(const msg::DenoiseRequest& request_ids, const ServeResult& result) {
  msg::DenoiseReply reply = ErrorReply(request_ids.client_id(), request_ids.request_id(), result.status);
  if (result.status.ok()) reply.message(result.inc_note);
  for (const PolicyAction& a : result.actions) {
    msg::Action action;
    action.pose(WirePose(a.world_T_gripper));
    action.gripper_width(static_cast<float>(a.gripper_width_m));
    reply.actions().push_back(action);
  }
  msg::RegistrationSummary& reg = reply.registration();
  if (result.registration_ran) {
    reg.scene_T_gripper(WirePose(Pose::FromMatrix(result.registration.target_T_source)));
    reg.fitness(static_cast<float>(result.registration.fitness));
    reg.inlier_rmse(static_cast<float>(result.registration.inlier_rmse_m));
  } else {
    reg.scene_T_gripper(WirePose(Pose::Identity()));
  }
  reg.used(result.inc_used);
  reg.message(result.inc_note);
  reply.model_name(result.model_name);
  reply.model_version(result.model_version);
  msg::TimingMs& t = reply.timing_ms();
  t.queue(static_cast<float>(result.timing.queue_ms));
  t.registration(static_cast<float>(result.timing.registration_ms));
  t.encode(static_cast<float>(result.timing.encode_ms));
  t.denoise(static_cast<float>(result.timing.denoise_ms));
  t.total(static_cast<float>(result.timing.total_ms));
  reply.steps_run(static_cast<unsigned>(result.steps_run));
  reply.batch_size(static_cast<unsigned>(result.batch_size));
  return reply;
}

}  // namespace adpro::server
