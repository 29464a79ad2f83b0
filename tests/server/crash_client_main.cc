// A client that crashes mid-request: it sends a burst of slow requests, then kills itself
// with SIGKILL before any reply can arrive (no destructor, no participant cleanup).
#include <signal.h>
#include <unistd.h>

#include <cstdio>
#include <string>

#include "adpro/client/client.h"
#include "episode_request.h"

int main(int argc, char** argv) {
  if (argc != 4) return std::fprintf(stderr, "usage: %s DOMAIN SERVICE PROFILES\n", argv[0]), 2;
  adpro::client::ClientOptions o;
  o.domain_id = std::stoi(argv[1]);
  o.service = argv[2];
  o.profiles_file = argv[3];
  o.participant_profile = "adpro_test";
  o.client_id = "doomed";
  std::string error;
  auto client = adpro::client::Client::Create(o, &error);
  if (!client || !client->WaitForServer(std::chrono::seconds(60))) return 1;
  auto episodes = adpro::client::MakeEpisodes(adpro::task::Split::kValidation, 1, 1);
  if (!episodes.ok()) return 1;
  for (int i = 0; i < 8; ++i) {
    adpro::msg::DenoiseRequest r = adpro::client::RequestFromEpisode((*episodes)[0]);
    adpro::client::RequestSettings s;
    s.steps = 40;  // with INC: registration, then 40 steps each
    s.seed = static_cast<std::uint64_t>(i + 1);
    adpro::client::ApplySettings(s, &r);
    client->DenoiseAsync(std::move(r), std::chrono::seconds(30), [](adpro::client::CallResult) {});
  }
  usleep(30'000);  // the requests are on the wire and being worked on
  raise(SIGKILL);
  return 0;
}
