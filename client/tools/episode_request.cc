#include "episode_request.h"

namespace adpro::client {

Status ApplySettings(const RequestSettings& s, msg::DenoiseRequest* request) {
  msg::DenoiseOptions& o = request->options();
  o.num_steps(s.steps);
  if (s.sampler == "ddpm") o.sampler(msg::SAMPLER_DDPM);
  else if (s.sampler == "ddim") o.sampler(msg::SAMPLER_DDIM);
  else return InvalidArgument("--sampler: '" + s.sampler + "' is not ddpm or ddim");
  if (s.guidance == "default") o.guidance(msg::GUIDANCE_DEFAULT);
  else if (s.guidance == "paper") o.guidance(msg::GUIDANCE_PAPER);
  else if (s.guidance == "dsg") o.guidance(msg::GUIDANCE_DSG);
  else return InvalidArgument("--guidance: '" + s.guidance + "' is not default, paper or dsg");
  o.use_inc(s.use_inc);
  o.use_og(s.use_og);
  o.use_sgc(s.use_sgc);
  o.seed(s.seed);
  o.deadline_ms(s.deadline_ms);
  o.model_name(s.model_name);
  o.model_version(s.model_version);
  return Status::Ok();
}

msg::DenoiseRequest RequestFromEpisode(const task::Episode& e) {
  msg::DenoiseRequest request;
  request.gripper_cloud(XyzFromCloud(e.gripper));
  request.scene_cloud(XyzFromCloud(e.scene));
  request.instruction_embedding(e.instruction);
  request.instruction_tokens(1);
  const Pose& p = e.world_T_gripper_current;
  request.gripper_pose().position({p.position.x(), p.position.y(), p.position.z()});
  request.gripper_pose().orientation_xyzw({p.orientation.x(), p.orientation.y(), p.orientation.z(), p.orientation.w()});
  request.gripper_width(static_cast<float>(e.gripper_width_current_m));
  return request;
}

StatusOr<std::vector<task::Episode>> MakeEpisodes(task::Split split, int copies, std::size_t count,
                                                  std::uint64_t first_index) {
  task::PlaceTwinOptions options;
  options.copies = copies;
  const task::SeedRange range = task::SplitSeeds(split);
  std::vector<task::Episode> out;
  for (std::size_t i = 0; i < count; ++i) {
    auto e = task::GeneratePlaceTwin(options, range.begin + first_index + i);
    if (!e.ok()) return e.status();
    out.push_back(std::move(*e));
  }
  return out;
}

}  // namespace adpro::client
