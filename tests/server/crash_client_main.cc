// A client that dies by SIGKILL while its requests run (no destructor, no participant
// cleanup). Modes:
//   burst  a burst of slow requests (registration, 40 steps), killed before any reply;
//   load   fast requests, 8 in flight at all times, killed after 40 replies with 8 still
//          running; its participant keeps Fast DDS's default 20 s lease, so the server keeps
//          its reply reader matched (and unacknowledging) long after it died.
#include <signal.h>
#include <unistd.h>

#include <atomic>
#include <cstdio>
#include <string>

#include "adpro/client/client.h"
#include "episode_request.h"

namespace {

using adpro::client::CallResult;

int Burst(adpro::client::Client& client, const adpro::task::Episode& episode) {
  for (int i = 0; i < 8; ++i) {
    adpro::msg::DenoiseRequest r = adpro::client::RequestFromEpisode(episode);
    adpro::client::RequestSettings s;
    s.steps = 40;  // with INC: registration, then 40 steps each
    s.seed = static_cast<std::uint64_t>(i + 1);
    if (const adpro::Status applied = adpro::client::ApplySettings(s, &r); !applied.ok()) {
      std::fprintf(stderr, "crash client: %s\n", applied.message().c_str());
      return 2;
    }
    client.DenoiseAsync(std::move(r), std::chrono::seconds(30), [](CallResult) {});
  }
  usleep(30'000);  // the requests are on the wire and being worked on
  raise(SIGKILL);
  return 0;
}

int Load(adpro::client::Client& client, const adpro::task::Episode& episode) {
  std::atomic<int> replies{0};
  std::atomic<int> in_flight{0};
  std::uint64_t seed = 1;
  for (;;) {
    while (in_flight.load() < 8) {
      adpro::msg::DenoiseRequest r = adpro::client::RequestFromEpisode(episode);
      adpro::client::RequestSettings s;
      s.use_inc = false;
      s.steps = 10;
      s.seed = seed++;
      if (const adpro::Status applied = adpro::client::ApplySettings(s, &r); !applied.ok()) {
        std::fprintf(stderr, "crash client: %s\n", applied.message().c_str());
        return 2;
      }
      ++in_flight;
      client.DenoiseAsync(std::move(r), std::chrono::seconds(30), [&](CallResult result) {
        // Only replies count: a call that ended otherwise is said (the test reads this log).
        if (result.code == adpro::client::CallCode::kOk) {
          ++replies;
        } else {
          std::printf("call ended without a reply: %s %s\n", adpro::client::CallCodeName(result.code),
                      result.message.c_str());
          std::fflush(stdout);
        }
        --in_flight;
      });
    }
    if (replies.load() >= 40) {
      std::printf("killed with %d replies, %d in flight\n", replies.load(), in_flight.load());
      std::fflush(stdout);
      raise(SIGKILL);
    }
    usleep(500);
  }
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 4 || argc > 5) return std::fprintf(stderr, "usage: %s DOMAIN SERVICE PROFILES [burst|load]\n", argv[0]), 2;
  const std::string mode = argc == 5 ? argv[4] : "burst";
  adpro::client::ClientOptions o;
  o.domain_id = std::stoi(argv[1]);
  o.service = argv[2];
  o.profiles_file = argv[3];
  o.participant_profile = mode == "load" ? "adpro_test_long_lease" : "adpro_test";
  o.client_id = "doomed";
  std::string error;
  auto client = adpro::client::Client::Create(o, &error);
  if (!client || !client->WaitForServer(std::chrono::seconds(60))) return 1;
  auto episodes = adpro::client::MakeEpisodes(adpro::task::Split::kValidation, 1, 1);
  if (!episodes.ok()) return 1;
  return mode == "load" ? Load(*client, (*episodes)[0]) : Burst(*client, (*episodes)[0]);
}
