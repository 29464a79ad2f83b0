# adpro-server's default configuration. Relative paths are relative to this file's folder.
#   build/release/server/adpro-server --config deploy/server.yaml
server_id: ""                 # the instance name in a fleet (docs/fleet.md); empty: <hostname>-<pid>
log_level: info
drain_notice_ms: 500          # SIGINT / SIGTERM: publish ready = false, keep admitting this long (clients move away)
drain_timeout_ms: 5000        # then stop admitting; in-flight work may finish this long
heap_arenas: -1               # glibc malloc arenas: -1 = glibc's default (8 per core), 0 = one per engine core (docs/operations.md)

dds:
  domain_id: 0
  service: adpro              # rq/adpro/denoiseRequest, rr/adpro/denoiseReply, adpro/status
  profiles_file: fastdds/same_host.xml
  participant_profile: adpro_same_host
  reply_match_timeout_ms: 1000   # a reply waits this long for the client's reply reader to match
  status_period_ms: 1000
  max_sample_bytes: 33554432     # 32 MiB: larger samples (and DATA_FRAGs announcing them) are dropped as malformed
  # Requests and replies travel in the partition named server_id; with this on the server also
  # answers clients that use no partition (other vendors): in a fleet, on one instance only.
  serve_default_partition: true
  # DDS Security (docs/security.md): this server's credentials from deploy/security/adpro-pki
  # enroll. With them the server is secure or does not start; without, plain DDS.
  # security:
  #   folder: ../lab/participants/server1

model:
  repository: ../models       # <repository>/<name>/<version>/{config.json, model.safetensors}
  name: adp-reference
  version: 0                  # 0 = the newest complete version
  poll_interval_s: 5          # look for new versions this often (0 = only on SIGHUP or `adpro models load`)
  # A new version must appear under its final name complete: write <name>/.<v>.tmp, then
  # rename it to <name>/<v> (docs/server.md, "Hot swap").

metrics:                      # Prometheus /metrics over HTTP (docs/operations.md)
  port: 0                     # 0 = off; e.g. 9464 (or --metrics-port)
  address: 127.0.0.1          # no authentication: loopback unless a Prometheus elsewhere scrapes it

engine:
  max_batch_size: 32
  max_queue_delay_ms: 1.0     # an idle batcher waits this long for requests still registering to join its first step
  wait_for_arrivals: false    # true: it also waits for requests not yet arrived (a request alone then waits the delay)
  max_queue_size: 64
  threads: 0                  # cores the engine spends (0 = the CPUs this process may run on: taskset counts)
  registration_workers: 0     # requests registering at once (0 = threads); they share the cores
  step_threads: 0             # a batch's predictor step split over this many cores (1 or 2; 0 = 2 if threads >= 2)
  default_deadline_ms: 10000
  max_deadline_ms: 120000

policy:                       # what a request leaves to the server
  steps: 3                    # DDPM steps when the request says 0 (ADP-3: docs/policy.md, "Fewer steps")
  inc_start_step: 3           # M: INC starts at timestep M - 1; a request with INC may ask for at most M steps
  inc_min_fitness: 0.3        # below: full-noise start, said in the reply
  guidance_rate: 1.0          # DSG's mix, tuned on validation seeds (docs/policy.md, "Tuned ablations")
  guidance_points: 256        # gripper points the Chamfer guidance moves (validation: as 512 and 1024, less CPU)
  # Points kept per cloud (the paper's 4096). 3072: the same ADP-10 successes on 400
  # validation episodes (221 against 222 of 400) in 87% of the time (docs/registration.md).
  registration_points: 3072
  # Registration radii for tabletop objects of 5-12 cm (0 = derived from the clouds' spacing).
  registration_normal_radius_m: 0.012
  registration_feature_radius_m: 0.03
  # Below this refined fitness, up to registration_max_attempts - 1 other answers (from
  # geometrically compatible feature matches) are refined too and the best fit wins
  # (docs/registration.md); 1 = FGR's answer only, the fastest. 3 attempts and the final
  # refinement on 512 points, 8 rounds: the same ADP-10 successes on validation as 5 and
  # 2048 / 12 (221 of 400), in 75% of the time.
  registration_retry_below_fitness: 0.7
  registration_max_attempts: 3
  registration_refine_points: 512
  registration_refine_iterations: 8
  # The alternatives are screened on 512 points in 5 rounds before the best is refined as
  # above (validation, 800 episodes: 411 ADP-10 successes, as with 1024 / 8, in 89% of the time).
  registration_screen_points: 512
  registration_screen_iterations: 5
  # When FGR's tuple test keeps too few matches, try those answers instead of failing:
  # registration alone 50% -> 85.5% (copies 1) on validation (docs/registration.md).
  registration_retry_when_fgr_fails: true
  # The gripper's own points (fingers, palm) are dropped before registration and guidance:
  # in the gripper frame, |y| >= opening / 2 - gripper_margin_m or z >= palm_underside_z_m - gripper_margin_m.
  gripper_self_filter: true
  palm_underside_z_m: 0.03
  gripper_margin_m: 0.0005
  # With two look-alike objects the registration lands on either; a 3-step DDIM probe of
  # the network (which reads the instruction) picks: when the probe's gripper position is
  # more than twin_choice_disagreement_m from the registered one, the held object is
  # registered again on the scene within twin_choice_crop_radius_m of the probe, less the
  # object first placed on, and that answer wins when its fitness reaches
  # twin_choice_min_relative_fitness x the first's and it lies nearer the probe
  # (docs/policy.md, "Choosing the instructed twin"). The same object half a turn about the
  # vertical fits about as well as the truth: when the probe's rotation is more than
  # twin_choice_turn_disagreement_deg from the answer's, the answer turned half a turn and
  # the probe's own placement are refined, and the one nearest the probe in rotation wins
  # when its fitness reaches twin_choice_turn_min_relative_fitness x the answer's
  # (docs/policy.md, "Choosing the instructed turn"). That turn check is off here: with the
  # probe start below, the probe's placement and its turns are tried first, and on 1600
  # validation episodes the check changed no answer (docs/registration.md). Turn it on with
  # probe_start off.
  twin_choice: true
  twin_choice_probe_steps: 3
  twin_choice_disagreement_m: 0.04
  twin_choice_crop_radius_m: 0.14
  twin_choice_exclusion_m: 0.01
  twin_choice_min_relative_fitness: 0.8
  twin_choice_turns: false
  twin_choice_turn_disagreement_deg: 120
  twin_choice_turn_min_relative_fitness: 0.9
  # INC from the probe, in this order, the first that fits being the start:
  # 1. its placement refined on the scene within probe_start_crop_margin_m of the held
  #    object's box (no descriptors, no matching, probe_start_points per cloud), taken at
  #    probe_start_min_fitness; below probe_start_confirm_below_fitness (0 = off) it is
  #    confirmed first: its half turn and the other draws' placements (below) are screened
  #    on its crop, the best refined, and that is taken when it fits better (0.815: +10 of
  #    2400 validation episodes for ~3.5 ms on 10-13% of the requests, which moves the
  #    median; off here);
  # 2. with probe_start_turns > 0 or probe_start_draws > 1: the placement, its turns about
  #    the vertical (that many, evenly spaced: 1 is the half turn, as many answers on
  #    validation as 3 or 7, with 5 starts to screen instead of 11) and the placements of the probe's other
  #    probe_start_draws - 1 noise draws (run in one batch with it), refined on one crop
  #    around them all, each first screened on
  #    probe_start_turn_screen_points points for probe_start_turn_screen_iterations outer
  #    iterations; the best, fully refined, taken at probe_start_turn_min_fitness;
  # 3. the better of the answers of 1 and 2 refined again on the scene within
  #    probe_start_search_radius_m (horizontally) of the probe, every point, no descriptors,
  #    taken at probe_start_search_crop_refine_min_fitness (0 = off);
  # 4. the registration above on that same crop, kept at probe_start_search_min_fitness;
  # 5. the registration on the whole scene.
  # The twin and turn choice follow 3-5. Needs twin_choice (its probe); docs/registration.md,
  # "The probe start", "The probe start turned", "The local answer on the search's crop" and
  # "The probe's other draws".
  probe_start: true
  probe_start_crop_margin_m: 0.03
  probe_start_min_fitness: 0.8
  probe_start_confirm_below_fitness: 0
  probe_start_points: 512
  probe_start_draws: 4
  probe_start_search_radius_m: 0.1
  probe_start_search_min_fitness: 0.7
  probe_start_search_crop_refine_min_fitness: 0.75
  probe_start_turns: 1
  probe_start_turn_min_fitness: 0.75
  probe_start_turn_screen_points: 128
  probe_start_turn_screen_iterations: 4
