#include "adpro/predictor/noise_predictor.h"

#include <cmath>
#include <filesystem>
#include <set>

#include "layers.h"
#include "parallel_for.h"
#include "point_groups.h"

namespace adpro {
namespace predictor_internal {

struct AttentionWeights {
  Linear q, k, v, o;
  Linear qkv;  // q, k and v stacked (3C x C): one matrix product instead of three
};

struct ContextLayerWeights {
  LayerNormWeights norm1, norm2;
  AttentionWeights attn;
  Linear ffn1, ffn2;
};

struct StepLayerWeights {
  Linear modulation;
  AttentionWeights attn;
  Linear ffn1, ffn2;
};

struct Weights {
  Linear point1, point2, point3, center1, center2;
  RowMatrix token_type;  // (3, C): scene, gripper, instruction
  Linear instruction_token;
  Linear proprio_token;  // only with PredictorConfig::proprioception
  std::vector<ContextLayerWeights> context_layers;
  LayerNormWeights context_norm;
  Linear instruction_cond, time1, time2, action_in;
  RowMatrix action_index;  // (horizon, C)
  std::vector<StepLayerWeights> step_layers;
  LayerNormWeights out_norm;
  Linear eps_head, width_head;
  std::int64_t parameter_count = 0;
};

struct ContextData {
  RowMatrix tokens;                 // (T_c, C)
  RowVector instruction_cond;       // (C)
  // Per step layer: keys transposed (C, T_c), so a head's logits are a row vector times a
  // contiguous (d_head, T_c) block, and values (T_c, C).
  std::vector<RowMatrix> keys_t;
  std::vector<RowMatrix> values;
};

namespace {

// Loads a tensor whose name and shape were already checked.
RowMatrix Matrix(const SafetensorsFile& file, const std::string& name, Eigen::Index rows, Eigen::Index cols) {
  const std::vector<float> values = *file.Floats(name);
  return Eigen::Map<const RowMatrix>(values.data(), rows, cols);
}

Linear LoadLinear(const SafetensorsFile& file, const std::string& name,
                  const std::map<std::string, std::vector<std::int64_t>>& shapes) {
  const auto& shape = shapes.at(name + ".weight");
  Linear layer;
  layer.weight = Matrix(file, name + ".weight", shape[0], shape[1]);
  layer.bias = Matrix(file, name + ".bias", 1, shape[0]);
  layer.Prepare();
  return layer;
}

LayerNormWeights LoadNorm(const SafetensorsFile& file, const std::string& name, Eigen::Index dim) {
  return {Matrix(file, name + ".weight", 1, dim), Matrix(file, name + ".bias", 1, dim)};
}

AttentionWeights LoadAttention(const SafetensorsFile& file, const std::string& prefix,
                               const std::map<std::string, std::vector<std::int64_t>>& shapes) {
  AttentionWeights a{LoadLinear(file, prefix + ".q", shapes), LoadLinear(file, prefix + ".k", shapes),
                     LoadLinear(file, prefix + ".v", shapes), LoadLinear(file, prefix + ".o", shapes), {}};
  const Eigen::Index c = a.q.out();
  a.qkv.weight.resize(3 * c, a.q.in());
  a.qkv.weight << a.q.weight, a.k.weight, a.v.weight;
  a.qkv.bias.resize(3 * c);
  a.qkv.bias << a.q.bias, a.k.bias, a.v.bias;
  a.qkv.Prepare();
  return a;
}

std::string ShapeText(const std::vector<std::int64_t>& shape) {
  std::string text = "[";
  for (std::size_t i = 0; i < shape.size(); ++i) text += (i ? ", " : "") + std::to_string(shape[i]);
  return text + "]";
}

// Multi-head self-attention of one request's tokens, rows [begin, begin + count) of qkv
// (columns: q | k | v, each C wide).
void SelfAttention(const RowMatrix& qkv, Eigen::Index begin, Eigen::Index count, int heads, RowMatrix* out) {
  const Eigen::Index c = qkv.cols() / 3;
  const Eigen::Index dh = c / heads;
  const float scale = 1.0f / std::sqrt(static_cast<float>(dh));
  RowMatrix logits(count, count);
  for (int h = 0; h < heads; ++h) {
    const auto qh = qkv.block(begin, h * dh, count, dh);
    const auto kh = qkv.block(begin, c + h * dh, count, dh);
    logits.noalias() = (qh * kh.transpose()) * scale;
    for (Eigen::Index r = 0; r < count; ++r) SoftmaxInPlace(logits.data() + r * count, count);
    out->block(begin, h * dh, count, dh).noalias() = logits * qkv.block(begin, 2 * c + h * dh, count, dh);
  }
}

}  // namespace
}  // namespace predictor_internal

using predictor_internal::RowMatrix;
using predictor_internal::RowVector;
namespace pi = predictor_internal;

std::vector<float> EncodedObservation::Tokens() const {
  if (!data_) return {};
  return std::vector<float>(data_->tokens.data(), data_->tokens.data() + data_->tokens.size());
}

NoisePredictor::NoisePredictor(PredictorConfig config, std::unique_ptr<pi::Weights> weights)
    : config_(std::move(config)), weights_(std::move(weights)) {}
NoisePredictor::~NoisePredictor() = default;

std::int64_t NoisePredictor::ParameterCount() const { return weights_->parameter_count; }

StatusOr<std::shared_ptr<const NoisePredictor>> NoisePredictor::Load(const std::string& model_dir) {
  const std::filesystem::path dir(model_dir);
  auto config = ReadPredictorConfig((dir / "config.json").string());
  if (!config.ok()) return config.status();
  auto weights = SafetensorsFile::Read((dir / "model.safetensors").string());
  if (!weights.ok()) return weights.status();
  return Create(std::move(*config), *weights);
}

StatusOr<std::shared_ptr<const NoisePredictor>> NoisePredictor::Create(PredictorConfig config,
                                                                       const SafetensorsFile& file) {
  const auto expected = config.ExpectedTensors();
  for (const auto& [name, info] : file.tensors()) {
    if (expected.count(name) == 0) return InvalidArgument("model.safetensors: unexpected tensor '" + name + "'");
  }
  std::int64_t parameters = 0;
  for (const auto& [name, shape] : expected) {
    const auto it = file.tensors().find(name);
    if (it == file.tensors().end()) return InvalidArgument("model.safetensors: missing tensor '" + name + "'");
    if (it->second.dtype != DType::kF32) {
      return InvalidArgument("model.safetensors: tensor '" + name + "' has dtype " +
                             DTypeName(it->second.dtype) + ", expected F32");
    }
    if (it->second.shape != shape) {
      return InvalidArgument("model.safetensors: tensor '" + name + "' has shape " + pi::ShapeText(it->second.shape) +
                             ", config.json implies " + pi::ShapeText(shape));
    }
    const std::vector<float> values = *file.Floats(name);
    for (std::size_t i = 0; i < values.size(); ++i) {
      if (!std::isfinite(values[i])) {
        return InvalidArgument("model.safetensors: tensor '" + name + "' holds a non-finite value at element " +
                               std::to_string(i));
      }
    }
    parameters += it->second.ElementCount();
  }

  auto w = std::make_unique<pi::Weights>();
  const Eigen::Index c = config.dim;
  w->parameter_count = parameters;
  w->point1 = pi::LoadLinear(file, "point1", expected);
  w->point2 = pi::LoadLinear(file, "point2", expected);
  w->point3 = pi::LoadLinear(file, "point3", expected);
  w->center1 = pi::LoadLinear(file, "center1", expected);
  w->center2 = pi::LoadLinear(file, "center2", expected);
  w->token_type = pi::Matrix(file, "token_type", 3, c);
  w->instruction_token = pi::LoadLinear(file, "instruction_token", expected);
  if (config.proprioception) w->proprio_token = pi::LoadLinear(file, "proprio_token", expected);
  for (int i = 0; i < config.context_layers; ++i) {
    const std::string p = "context_layers." + std::to_string(i);
    w->context_layers.push_back({pi::LoadNorm(file, p + ".norm1", c), pi::LoadNorm(file, p + ".norm2", c),
                                 pi::LoadAttention(file, p + ".attn", expected),
                                 pi::LoadLinear(file, p + ".ffn1", expected),
                                 pi::LoadLinear(file, p + ".ffn2", expected)});
  }
  w->context_norm = pi::LoadNorm(file, "context_norm", c);
  w->instruction_cond = pi::LoadLinear(file, "instruction_cond", expected);
  w->time1 = pi::LoadLinear(file, "time1", expected);
  w->time2 = pi::LoadLinear(file, "time2", expected);
  w->action_in = pi::LoadLinear(file, "action_in", expected);
  w->action_index = pi::Matrix(file, "action_index", config.horizon, c);
  for (int i = 0; i < config.step_layers; ++i) {
    const std::string p = "step_layers." + std::to_string(i);
    w->step_layers.push_back({pi::LoadLinear(file, p + ".modulation", expected),
                              pi::LoadAttention(file, p + ".attn", expected),
                              pi::LoadLinear(file, p + ".ffn1", expected),
                              pi::LoadLinear(file, p + ".ffn2", expected)});
  }
  w->out_norm = pi::LoadNorm(file, "out_norm", c);
  w->eps_head = pi::LoadLinear(file, "eps_head", expected);
  w->width_head = pi::LoadLinear(file, "width_head", expected);
  return std::shared_ptr<const NoisePredictor>(new NoisePredictor(std::move(config), std::move(w)));
}

StatusOr<std::vector<EncodedObservation>> NoisePredictor::Encode(const std::vector<Observation>& batch,
                                                                 int threads) const {
  // Encoding shares no matrix product worth batching across requests, and a large batch's
  // point-MLP activations (groups x points x 64 floats per request) fall out of cache: two
  // requests at a time measured fastest (docs/predictor.md). Results are per request, so
  // chunking changes no number.
  constexpr std::size_t kEncodeChunk = 2;
  if (batch.size() > kEncodeChunk) {
    std::vector<EncodedObservation> out;
    out.reserve(batch.size());
    for (std::size_t first = 0; first < batch.size(); first += kEncodeChunk) {
      const std::size_t last = std::min(batch.size(), first + kEncodeChunk);
      auto part = EncodeChunk(std::vector<Observation>(batch.begin() + static_cast<std::ptrdiff_t>(first),
                                                       batch.begin() + static_cast<std::ptrdiff_t>(last)),
                              first, threads);
      if (!part.ok()) return part.status();
      for (auto& e : *part) out.push_back(std::move(e));
    }
    return out;
  }
  return EncodeChunk(batch, 0, threads);
}

StatusOr<std::vector<EncodedObservation>> NoisePredictor::EncodeChunk(const std::vector<Observation>& batch,
                                                                     std::size_t first_index, int threads) const {
  const PredictorConfig& cfg = config_;
  const pi::Weights& w = *weights_;
  const Eigen::Index c = cfg.dim;
  const int ks = cfg.scene_group_size;
  const int kg = cfg.gripper_group_size;
  const Eigen::Index groups_per_request = cfg.scene_groups + cfg.gripper_groups;
  // Local offsets of request r: its scene groups (ks rows each), then its gripper groups.
  const Eigen::Index rows_per_request = static_cast<Eigen::Index>(cfg.scene_groups) * ks +
                                        static_cast<Eigen::Index>(cfg.gripper_groups) * kg;
  const Eigen::Index tc = cfg.ContextTokens();
  const auto b = static_cast<Eigen::Index>(batch.size());

  // Each request's clouds in workspace coordinates and its group centres; the grouping
  // itself runs with the point MLP below.
  RowMatrix local(b * rows_per_request, 3);
  RowMatrix centers(b * groups_per_request, 3);
  std::vector<std::vector<Eigen::Vector3f>> scene_points(static_cast<std::size_t>(b)),
      gripper_points(static_cast<std::size_t>(b));
  std::vector<std::shared_ptr<pi::ContextData>> contexts;
  for (Eigen::Index r = 0; r < b; ++r) {
    const Observation& o = batch[static_cast<std::size_t>(r)];
    const std::string where = "request " + std::to_string(first_index + static_cast<std::size_t>(r)) + ": ";
    if (o.scene == nullptr || o.gripper == nullptr || o.instruction == nullptr) {
      return InvalidArgument(where + "observation is incomplete");
    }
    const auto min_points = [&](int groups, int size) { return static_cast<std::size_t>(std::max(groups, size)); };
    if (o.scene->size() < min_points(cfg.scene_groups, ks)) {
      return InvalidArgument(where + "scene has " + std::to_string(o.scene->size()) + " points, the model needs >= " +
                             std::to_string(min_points(cfg.scene_groups, ks)));
    }
    if (o.gripper->size() < min_points(cfg.gripper_groups, kg)) {
      return InvalidArgument(where + "gripper has " + std::to_string(o.gripper->size()) +
                             " points, the model needs >= " + std::to_string(min_points(cfg.gripper_groups, kg)));
    }
    if (static_cast<int>(o.instruction->size()) != cfg.instruction_dim) {
      return InvalidArgument(where + "instruction has " + std::to_string(o.instruction->size()) +
                             " values, the model needs " + std::to_string(cfg.instruction_dim));
    }
    for (const PointCloud* cloud : {o.scene, o.gripper}) {
      for (const auto& p : cloud->points) {
        if (!p.allFinite()) return InvalidArgument(where + "cloud holds a non-finite point");
      }
    }
    for (const float v : *o.instruction) {
      if (!std::isfinite(v)) return InvalidArgument(where + "instruction holds a non-finite value");
    }
    if (cfg.proprioception || cfg.gripper_frame_origin_m) {
      if (o.gripper_pose == nullptr) {
        return InvalidArgument(where + "gripper_pose is missing: the model reads the gripper's pose (" +
                               (cfg.proprioception ? "proprioception" : "gripper_frame_origin_m") + ")");
      }
      if (!o.gripper_pose->Matrix().allFinite()) return InvalidArgument(where + "gripper_pose is not finite");
    }
    auto context = std::make_shared<pi::ContextData>();
    std::vector<Eigen::Vector3f>& scene = scene_points[static_cast<std::size_t>(r)];
    std::vector<Eigen::Vector3f>& gripper = gripper_points[static_cast<std::size_t>(r)];
    scene = pi::NormalizeToWorkspace(*o.scene, cfg.workspace);
    if (cfg.gripper_frame_origin_m) {
      // R^T (p - t) + origin for world_T_gripper = (R, t): the gripper at the origin, unturned.
      const Pose origin_T_gripper{*cfg.gripper_frame_origin_m, Quaternion::Identity()};
      gripper = pi::NormalizeToWorkspace(
          TransformedCloud(*o.gripper, (origin_T_gripper * o.gripper_pose->Inverse()).Matrix()), cfg.workspace);
    } else {
      gripper = pi::NormalizeToWorkspace(*o.gripper, cfg.workspace);
    }
    const Eigen::Index g0 = r * groups_per_request;
    for (int g = 0; g < cfg.scene_groups; ++g) {
      for (int a = 0; a < 3; ++a) centers(g0 + g, a) = scene[static_cast<std::size_t>(g)][a];
    }
    for (int g = 0; g < cfg.gripper_groups; ++g) {
      for (int a = 0; a < 3; ++a) centers(g0 + cfg.scene_groups + g, a) = gripper[static_cast<std::size_t>(g)][a];
    }
    contexts.push_back(std::move(context));
  }

  // The grouping, the point MLP and each group's max pool: most of the encode's work. Each
  // group is chosen and its rows computed alone (point_groups.h, dense.h), so the groups
  // are split over `threads` threads, one contiguous range each, with no change to any number.
  const Eigen::Index groups = b * groups_per_request;
  std::vector<Eigen::Index> group_row(static_cast<std::size_t>(groups) + 1, 0);
  for (Eigen::Index g = 0; g < groups; ++g) {
    const int size = g % groups_per_request < cfg.scene_groups ? ks : kg;
    group_row[static_cast<std::size_t>(g) + 1] = group_row[static_cast<std::size_t>(g)] + size;
  }
  RowMatrix pooled(groups, w.point2.out()), feature, p1, position;
  const auto scale = static_cast<float>(cfg.local_scale);
  const auto point_mlp = [&](std::size_t first_group, std::size_t end_group) {
    const Eigen::Index r0 = group_row[first_group], rows = group_row[end_group] - r0;
    pi::GroupScratch scratch;
    for (std::size_t g = first_group; g < end_group; ++g) {
      const auto r = static_cast<std::size_t>(static_cast<Eigen::Index>(g) / groups_per_request);
      const int in_request = static_cast<int>(static_cast<Eigen::Index>(g) % groups_per_request);
      float* rows_of_group = local.data() + group_row[g] * local.cols();
      if (in_request < cfg.scene_groups) pi::GroupOne(scene_points[r], in_request, ks, scale, rows_of_group, &scratch);
      else pi::GroupOne(gripper_points[r], in_request - cfg.scene_groups, kg, scale, rows_of_group, &scratch);
    }
    RowMatrix h1(rows, w.point1.out()), h2(rows, w.point2.out());
    pi::DenseForward(local.data() + r0 * local.cols(), static_cast<int>(rows), static_cast<int>(w.point1.in()),
                     w.point1.weight_transposed.data(), w.point1.bias.data(), static_cast<int>(w.point1.out()),
                     h1.data());
    pi::ReluInPlace(h1);
    pi::ApplyLinear(w.point2, h1, &h2);
    for (std::size_t g = first_group; g < end_group; ++g) {
      const Eigen::Index size = group_row[g + 1] - group_row[g];
      pooled.row(static_cast<Eigen::Index>(g)) = h2.middleRows(group_row[g] - r0, size).colwise().maxCoeff();
    }
  };
  const std::size_t parts = static_cast<std::size_t>(std::max(1, threads));
  internal::ParallelFor(static_cast<std::size_t>(groups), threads, point_mlp,
                        /*block=*/(static_cast<std::size_t>(groups) + parts - 1) / parts);
  pi::ApplyLinear(w.point3, pooled, &feature);
  pi::ApplyLinear(w.center1, centers, &p1);
  pi::ReluInPlace(p1);
  pi::ApplyLinear(w.center2, p1, &position);
  feature += position;

  // Context tokens of the whole batch, stacked: request r owns rows [r * T_c, (r+1) * T_c).
  RowMatrix instructions(b, cfg.instruction_dim);
  for (Eigen::Index r = 0; r < b; ++r) {
    instructions.row(r) = Eigen::Map<const RowVector>(batch[static_cast<std::size_t>(r)].instruction->data(),
                                                      cfg.instruction_dim);
  }
  RowMatrix instruction_tokens;
  pi::ApplyLinear(w.instruction_token, instructions, &instruction_tokens);
  if (cfg.proprioception) {
    // The pose as the actions are encoded (clamped position, 6-D rotation), as in training.
    RowMatrix poses(b, cfg.action_dim), proprio;
    for (Eigen::Index r = 0; r < b; ++r) {
      const auto action = ActionFromPose(cfg.workspace, *batch[static_cast<std::size_t>(r)].gripper_pose);
      poses.row(r) = Eigen::Map<const RowVector>(action.data(), kActionDim);
    }
    pi::ApplyLinear(w.proprio_token, poses, &proprio);
    instruction_tokens += proprio;
  }
  RowMatrix x(b * tc, c);
  for (Eigen::Index r = 0; r < b; ++r) {
    const Eigen::Index g0 = r * groups_per_request;
    for (Eigen::Index g = 0; g < groups_per_request; ++g) {
      x.row(r * tc + g) = feature.row(g0 + g) + w.token_type.row(g < cfg.scene_groups ? 0 : 1);
    }
    x.row(r * tc + groups_per_request) = instruction_tokens.row(r) + w.token_type.row(2);
  }

  RowMatrix y, qkv, attended, projected, f1, f2;
  for (const pi::ContextLayerWeights& layer : w.context_layers) {
    pi::LayerNorm(layer.norm1, x, &y);
    pi::ApplyLinear(layer.attn.qkv, y, &qkv);
    attended.resize(x.rows(), c);
    for (Eigen::Index r = 0; r < b; ++r) pi::SelfAttention(qkv, r * tc, tc, cfg.heads, &attended);
    pi::ApplyLinear(layer.attn.o, attended, &projected);
    x += projected;
    pi::LayerNorm(layer.norm2, x, &y);
    pi::ApplyLinear(layer.ffn1, y, &f1);
    pi::GeluInPlace(f1);
    pi::ApplyLinear(layer.ffn2, f1, &f2);
    x += f2;
  }
  RowMatrix tokens;
  pi::LayerNorm(w.context_norm, x, &tokens);
  RowMatrix instruction_cond;
  pi::ApplyLinear(w.instruction_cond, instructions, &instruction_cond);
  std::vector<RowMatrix> keys, values;
  for (const pi::StepLayerWeights& layer : w.step_layers) {
    keys.emplace_back();
    values.emplace_back();
    pi::ApplyLinear(layer.attn.k, tokens, &keys.back());
    pi::ApplyLinear(layer.attn.v, tokens, &values.back());
  }

  std::vector<EncodedObservation> out(static_cast<std::size_t>(b));
  for (Eigen::Index r = 0; r < b; ++r) {
    pi::ContextData& context = *contexts[static_cast<std::size_t>(r)];
    context.tokens = tokens.middleRows(r * tc, tc);
    context.instruction_cond = instruction_cond.row(r);
    for (std::size_t l = 0; l < keys.size(); ++l) {
      context.keys_t.push_back(keys[l].middleRows(r * tc, tc).transpose());
      context.values.push_back(values[l].middleRows(r * tc, tc));
    }
    out[static_cast<std::size_t>(r)].data_ = contexts[static_cast<std::size_t>(r)];
  }
  return out;
}

Status NoisePredictor::Step(const std::vector<StepInput>& batch, std::vector<StepOutput>* outputs) const {
  const PredictorConfig& cfg = config_;
  const pi::Weights& w = *weights_;
  const Eigen::Index c = cfg.dim;
  const Eigen::Index n = cfg.horizon;
  const Eigen::Index ad = cfg.action_dim;
  const auto b = static_cast<Eigen::Index>(batch.size());
  const int heads = cfg.heads;
  const Eigen::Index dh = c / heads;
  const Eigen::Index tc = cfg.ContextTokens();

  // Conditioning: sinusoidal timestep embedding -> MLP, plus the instruction's projection.
  RowMatrix temb(b, c), actions(b * n, ad);
  const Eigen::Index half = c / 2;
  const float exponent = static_cast<float>(-std::log(10000.0) / static_cast<double>(half - 1));
  for (Eigen::Index r = 0; r < b; ++r) {
    const StepInput& in = batch[static_cast<std::size_t>(r)];
    if (in.context == nullptr || !in.context->valid() || in.action == nullptr) {
      return InvalidArgument("step input " + std::to_string(r) + " is incomplete");
    }
    if (in.timestep < 0 || in.timestep >= cfg.schedule.num_train_timesteps) {
      return InvalidArgument("step input " + std::to_string(r) + ": timestep " + std::to_string(in.timestep) +
                             " outside [0, " + std::to_string(cfg.schedule.num_train_timesteps) + ")");
    }
    const auto t = static_cast<float>(in.timestep);
    for (Eigen::Index i = 0; i < half; ++i) {
      const float angle = t * std::exp(static_cast<float>(i) * exponent);
      temb(r, i) = std::sin(angle);
      temb(r, half + i) = std::cos(angle);
    }
    actions.middleRows(r * n, n) = Eigen::Map<const RowMatrix>(in.action, n, ad);
  }
  RowMatrix t1, cond;
  pi::ApplyLinear(w.time1, temb, &t1);
  pi::SiluInPlace(t1);
  pi::ApplyLinear(w.time2, t1, &cond);
  for (Eigen::Index r = 0; r < b; ++r) cond.row(r) += batch[static_cast<std::size_t>(r)].context->data_->instruction_cond;
  pi::SiluInPlace(cond);

  RowMatrix h;
  pi::ApplyLinear(w.action_in, actions, &h);
  for (Eigen::Index row = 0; row < h.rows(); ++row) h.row(row) += w.action_index.row(row % n);

  RowMatrix modulation, x(b * n, c), qkv, attended(b * n, c), projected, f1, f2;
  RowVector logits(tc + n);
  const float scale = 1.0f / std::sqrt(static_cast<float>(dh));
  for (std::size_t l = 0; l < w.step_layers.size(); ++l) {
    const pi::StepLayerWeights& layer = w.step_layers[l];
    pi::ApplyLinear(layer.modulation, cond, &modulation);  // shift1 | scale1 | shift2 | scale2
    const auto modulate = [&](const RowMatrix& from, int which) {
      pi::NormalizeRows(from, &x);
      for (Eigen::Index row = 0; row < x.rows(); ++row) {
        const Eigen::Index r = row / n;
        x.row(row).array() = x.row(row).array() * (1.0f + modulation.row(r).segment((which + 1) * c, c).array()) +
                             modulation.row(r).segment(which * c, c).array();
      }
    };
    modulate(h, 0);
    pi::ApplyLinear(layer.attn.qkv, x, &qkv);  // columns q | k | v
    // Each request's action tokens attend to its context and to its own action tokens.
    for (Eigen::Index r = 0; r < b; ++r) {
      const pi::ContextData& context = *batch[static_cast<std::size_t>(r)].context->data_;
      const RowMatrix& kc_t = context.keys_t[l];
      const RowMatrix& vc = context.values[l];
      for (Eigen::Index i = 0; i < n; ++i) {
        const Eigen::Index row = r * n + i;
        for (int hd = 0; hd < heads; ++hd) {
          // Logits against the context's keys and this request's own action tokens.
          const float* qh = qkv.data() + row * qkv.cols() + hd * dh;
          pi::QueryKeys(qh, static_cast<int>(dh), kc_t.data() + hd * dh * tc, static_cast<int>(tc),
                        static_cast<int>(tc), scale, logits.data());
          for (Eigen::Index j = 0; j < n; ++j) {
            const float* kj = qkv.data() + (r * n + j) * qkv.cols() + c + hd * dh;
            float dot = 0.0f;
            for (Eigen::Index d = 0; d < dh; ++d) dot += qh[d] * kj[d];
            logits[tc + j] = dot * scale;
          }
          pi::SoftmaxInPlace(logits.data(), logits.size());
          float* out = attended.data() + row * c + hd * dh;
          pi::WeightValues(logits.data(), static_cast<int>(tc), vc.data() + hd * dh, static_cast<int>(c),
                           static_cast<int>(dh), out);
          for (Eigen::Index j = 0; j < n; ++j) {
            const float* vj = qkv.data() + (r * n + j) * qkv.cols() + 2 * c + hd * dh;
            for (Eigen::Index d = 0; d < dh; ++d) out[d] += logits[tc + j] * vj[d];
          }
        }
      }
    }
    pi::ApplyLinear(layer.attn.o, attended, &projected);
    h += projected;
    modulate(h, 2);
    pi::ApplyLinear(layer.ffn1, x, &f1);
    pi::GeluInPlace(f1);
    pi::ApplyLinear(layer.ffn2, f1, &f2);
    h += f2;
  }
  RowMatrix out, eps, width;
  pi::LayerNorm(w.out_norm, h, &out);
  pi::ApplyLinear(w.eps_head, out, &eps);
  pi::ApplyLinear(w.width_head, out, &width);
  outputs->resize(batch.size());
  for (Eigen::Index r = 0; r < b; ++r) {
    StepOutput& o = (*outputs)[static_cast<std::size_t>(r)];
    o.eps.assign(eps.data() + r * n * ad, eps.data() + (r + 1) * n * ad);
    o.width.assign(width.data() + r * n, width.data() + (r + 1) * n);
  }
  return Status::Ok();
}

double NoisePredictor::StepMacsPerRequest() const {
  const double c = config_.dim, n = config_.horizon, f = config_.ffn_dim, tc = config_.ContextTokens();
  const double per_layer = n * (4 * c * c + 4 * c * c + 2 * c * f) + n * 2 * (tc + n) * c;
  return 2 * c * c + n * (config_.action_dim * c) + config_.step_layers * per_layer +
         n * c * (config_.action_dim + 1);
}

double NoisePredictor::EncodeMacsPerRequest() const {
  const PredictorConfig& cfg = config_;
  const double c = cfg.dim, f = cfg.ffn_dim, tc = cfg.ContextTokens();
  const double groups = cfg.scene_groups + cfg.gripper_groups;
  const double points = static_cast<double>(cfg.scene_groups) * cfg.scene_group_size +
                        static_cast<double>(cfg.gripper_groups) * cfg.gripper_group_size;
  const double point_mlp = points * (3.0 * cfg.point_hidden + cfg.point_hidden * cfg.point_dim) +
                           groups * (cfg.point_dim * c + 3 * c + c * c);
  const double layer = tc * (4 * c * c + 2 * c * f) + 2 * tc * tc * c;
  const double proprio = cfg.proprioception ? cfg.action_dim * c : 0.0;
  return point_mlp + 2.0 * cfg.instruction_dim * c + proprio + cfg.context_layers * layer +
         cfg.step_layers * 2 * tc * c * c;
}

}  // namespace adpro
