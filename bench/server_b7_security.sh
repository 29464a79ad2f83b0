#!/usr/bin/env bash
# Benchmark B7 (issue #17): the cost of DDS Security, on the LAN profile (UDPv4 only).
# The server and the load generator run in two network namespaces joined by a veth pair,
# as a robot on another host would, so the LAN profile's discovery and data stay inside
# them (nothing leaves this machine; needs root). In one run, alternating plain and secure
# servers ROUNDS times (default 2), the same payloads and request (B4's network-bound
# baseline: DDPM, 100 steps, no INC, no OG), closed loop at concurrency 1 and 32:
#   plain:  deploy/fastdds/lan.xml, profile adpro_lan
#   secure: profile adpro_lan_secure, credentials of a lab made here by deploy/security/adpro-pki
#           (governance: discovery, liveliness, RTPS messages and topic data encrypted)
# Targets: p50 at concurrency 1 at most 1 ms above plain, throughput at 32 at least 0.9x.
# ADPRO_PKI_TOPIC_PROTECTION=ENCRYPT measures a governance that also encrypts each topic's
# data and metadata (on top of the RTPS protection of the shipped one).
# Writes docs/benchmarks/security/{b7.md, <mode>_<round>.json}.
#   bash bench/server_b7_security.sh [--quick]     (after building the release preset; as root)
set -euo pipefail
cd "$(dirname "$0")/.."

build="$(realpath "${ADPRO_BUILD:-build/release}")"
out="${B7_OUT:-docs/benchmarks/security}"
rounds="${ROUNDS:-2}"
warmup=3
duration=10
if [[ "${1:-}" == "--quick" ]]; then rounds=1; warmup=1; duration=3; fi
request=(--steps 100 --no-inc --no-og)
domain=64
[[ "$(id -u)" == 0 ]] || { echo "b7: needs root for the network namespaces" >&2; exit 2; }
mkdir -p "$out"
out="$(realpath "$out")"

tag="adpro_b7_$$"
server_ns="${tag}_s"
client_ns="${tag}_c"
lab="$(mktemp -d -t adpro-b7-lab.XXXXXX)"
server=""
cleanup() {
  if [[ -n "$server" ]]; then kill -TERM "$server" 2>/dev/null || true; wait "$server" 2>/dev/null || true; fi
  ip netns del "$server_ns" 2>/dev/null || true
  ip netns del "$client_ns" 2>/dev/null || true
  rm -rf "$lab"
}
trap cleanup EXIT

# Two namespaces, one veth pair; multicast (SPDP) routed onto it.
ip netns add "$server_ns"
ip netns add "$client_ns"
ip link add "${tag:0:8}a" type veth peer name "${tag:0:8}b"
ip link set "${tag:0:8}a" netns "$server_ns"
ip link set "${tag:0:8}b" netns "$client_ns"
for ns in "$server_ns" "$client_ns"; do ip -n "$ns" link set lo up; done
ip -n "$server_ns" addr add 10.231.0.1/24 dev "${tag:0:8}a"
ip -n "$client_ns" addr add 10.231.0.2/24 dev "${tag:0:8}b"
ip -n "$server_ns" link set "${tag:0:8}a" up
ip -n "$client_ns" link set "${tag:0:8}b" up
ip -n "$server_ns" route add 224.0.0.0/4 dev "${tag:0:8}a"
ip -n "$client_ns" route add 224.0.0.0/4 dev "${tag:0:8}b"
# The profile asks for 4 MiB socket buffers (lan.xml); the namespaces share the host's caps.
sysctl -q -w net.core.rmem_max=4194304 net.core.wmem_max=4194304 || true

bash deploy/security/adpro-pki init "$lab/lab" >/dev/null
bash deploy/security/adpro-pki enroll "$lab/lab" server server >/dev/null
bash deploy/security/adpro-pki enroll "$lab/lab" robot1 robot >/dev/null

run_mode() {  # mode round
  local mode=$1 round=$2 profile=adpro_lan server_sec=() client_sec=()
  if [[ "$mode" == secure ]]; then
    profile=adpro_lan_secure
    server_sec=(--security "$lab/lab/participants/server")
    client_sec=(--security "$lab/lab/participants/robot1")
  fi
  # deploy/server.yaml with the LAN profile (its relative paths made absolute).
  sed -e "s|profiles_file: fastdds/same_host.xml|profiles_file: $PWD/deploy/fastdds/lan.xml|" \
      -e "s|participant_profile: adpro_same_host|participant_profile: $profile|" \
      -e "s|repository: ../models|repository: $PWD/models|" deploy/server.yaml >"$lab/server_$mode.yaml"
  grep -q "participant_profile: $profile" "$lab/server_$mode.yaml" || { echo "b7: cannot set the profile" >&2; exit 1; }
  ip netns exec "$server_ns" "$build/server/adpro-server" --config "$lab/server_$mode.yaml" --domain "$domain" \
    --service adpro_b7 "${server_sec[@]}" >"$out/server_${mode}_${round}.log" 2>&1 &
  server=$!
  ip netns exec "$client_ns" "$build/client/adpro" load --domain "$domain" --service adpro_b7 \
    --profiles deploy/fastdds/lan.xml --profile "$profile" "${client_sec[@]}" --wait-ms 60000 --timeout-ms 30000 \
    --warmup "$warmup" --duration "$duration" --concurrency 1,32 "${request[@]}" --no-progress \
    --json "$out/${mode}_${round}.json" >"$out/${mode}_${round}.md"
  kill -TERM "$server"
  wait "$server" || true
  server=""
}

for ((r = 1; r <= rounds; ++r)); do
  echo "== round $r: plain"
  run_mode plain "$r"
  echo "== round $r: secure"
  run_mode secure "$r"
done

/usr/bin/python3 - "$out" "$rounds" <<'PY'
import json, statistics, sys
out, rounds = sys.argv[1], int(sys.argv[2])
def level(mode, r, c):
    for lv in json.load(open(f"{out}/{mode}_{r}.json"))["levels"]:
        if lv["load"] == c:
            return lv
rows = {}
for mode in ("plain", "secure"):
    p50 = [level(mode, r, 1)["latency_ms"]["p50"] for r in range(1, rounds + 1)]
    p99 = [level(mode, r, 1)["latency_ms"]["p99"] for r in range(1, rounds + 1)]
    rps = [level(mode, r, 32)["throughput_rps"] for r in range(1, rounds + 1)]
    p50_32 = [level(mode, r, 32)["latency_ms"]["p50"] for r in range(1, rounds + 1)]
    rows[mode] = (statistics.median(p50), statistics.median(p99), statistics.median(rps), statistics.median(p50_32), p50, rps)
d = rows["secure"][0] - rows["plain"][0]
ratio = rows["secure"][2] / rows["plain"][2]
import os
topic = os.environ.get("ADPRO_PKI_TOPIC_PROTECTION", "NONE")
lines = [f"# B7: DDS Security on vs off, LAN profile across two network namespaces ({rounds} rounds, medians)", "",
         f"Governance: RTPS messages ENCRYPT, per-topic data and metadata {topic}. Request: DDPM, 100 steps, no INC, no OG.", "",
         "| | c1 p50 (ms) | c1 p99 (ms) | c32 req/s | c32 p50 (ms) | c1 p50 per round | c32 req/s per round |",
         "|---|---|---|---|---|---|---|"]
for mode in ("plain", "secure"):
    p50, p99, rps, p5032, p50s, rpss = rows[mode]
    lines.append(f"| {mode} | {p50:.2f} | {p99:.2f} | {rps:.1f} | {p5032:.1f} | {', '.join(f'{v:.2f}' for v in p50s)} | {', '.join(f'{v:.1f}' for v in rpss)} |")
lines += ["", f"c1 p50 overhead: {d:+.2f} ms (target <= +1 ms: {'met' if d <= 1 else 'NOT met'}); "
          f"c32 throughput secure / plain: {ratio:.2f} (target >= 0.9: {'met' if ratio >= 0.9 else 'NOT met'})"]
open(f"{out}/b7.md", "w").write("\n".join(lines) + "\n")
print("\n".join(lines))
PY
