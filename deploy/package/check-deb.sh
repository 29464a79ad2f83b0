#!/usr/bin/env bash
# The Debian packages of a build, checked on this machine (CI; root, after scripts/setup):
# cpack builds adpro and libadpro-client-dev (cmake/AdproInstall.cmake), dpkg-deb -I shows
# their control fields, apt-get installs them, /usr/bin/adpro-server starts with
# /usr/share/adpro/server.yaml and must become ready and answer `adpro status`, the
# controller of tests/deploy/installed_controller builds against /usr and gets an OK reply,
# SIGTERM must end the server with status 0; then both packages are purged.
#   bash deploy/package/check-deb.sh BUILD_DIR
# ADPRO_DOMAIN (default 228) is the DDS domain of the check.
set -euo pipefail

build="$(cd "${1:?usage: check-deb.sh BUILD_DIR}" && pwd)"
domain="${ADPRO_DOMAIN:-228}"
repo="$(cd "$(dirname "$0")/../.." && pwd)"
service="adpro_deb_$$"
work="$(mktemp -d -t adpro-deb.XXXXXX)"
server=""
installed=0
cleanup() {
  if [[ -n "$server" ]] && kill -0 "$server" 2>/dev/null; then kill -KILL "$server" 2>/dev/null || true; fi
  if ((installed)); then
    echo "== apt-get purge adpro libadpro-client-dev"
    DEBIAN_FRONTEND=noninteractive apt-get purge -y -q adpro libadpro-client-dev >/dev/null
  fi
  rm -rf "$work"
}
trap cleanup EXIT
fail() {
  echo "check-deb: FAIL: $*" >&2
  if [[ -f "$work/server.log" ]]; then echo "--- adpro-server log ---" >&2; cat "$work/server.log" >&2; fi
  exit 1
}

echo "== cpack -G DEB ($build)"
cpack --config "$build/CPackConfig.cmake" -G DEB -B "$work/packages" >"$work/cpack.log" 2>&1 ||
  { cat "$work/cpack.log" >&2; fail "cpack"; }
debs=("$work"/packages/*.deb)
((${#debs[@]} == 2)) || fail "expected 2 packages, cpack made: ${debs[*]}"
for deb in "${debs[@]}"; do
  echo "== dpkg-deb -I $(basename "$deb")"
  dpkg-deb -I "$deb"
done
dpkg-deb -f "$work"/packages/adpro_*.deb Depends | grep -q libfastrtps || fail "adpro's Depends miss libfastrtps"

echo "== apt-get install"
installed=1
DEBIAN_FRONTEND=noninteractive apt-get install -y -q "${debs[@]}" >"$work/apt.log" 2>&1 ||
  { cat "$work/apt.log" >&2; fail "apt-get install"; }

echo "== /usr/bin/adpro-server on domain $domain, service $service"
/usr/bin/adpro-server --config /usr/share/adpro/server.yaml --domain "$domain" --service "$service" \
  >"$work/server.log" 2>&1 &
server=$!
for ((i = 0; i < 240; ++i)); do
  grep -q ' ready' "$work/server.log" && break
  kill -0 "$server" 2>/dev/null || fail "adpro-server exited before it was ready"
  sleep 0.5
done
grep -q ' ready' "$work/server.log" || fail "adpro-server not ready within 120 s"
grep ' ready' "$work/server.log"

connection=(--domain "$domain" --service "$service" --profiles /usr/share/adpro/fastdds/same_host.xml)
echo "== /usr/bin/adpro status"
/usr/bin/adpro status "${connection[@]}" | tee "$work/status.json"
grep -q '"ready": *true' "$work/status.json" || fail "adpro status does not say ready"

echo "== tests/deploy/installed_controller against /usr"
cmake -S "$repo/tests/deploy/installed_controller" -B "$work/controller" -DCMAKE_BUILD_TYPE=Release \
  >"$work/configure.log" 2>&1 || { cat "$work/configure.log" >&2; fail "configure the controller"; }
cmake --build "$work/controller" >"$work/build.log" 2>&1 || { cat "$work/build.log" >&2; fail "build the controller"; }
"$work/controller/installed_controller" "$domain" "$service" /usr/share/adpro/fastdds/same_host.xml 60 ||
  fail "installed_controller"

kill -TERM "$server"
server_status=0
wait "$server" || server_status=$?
server=""
((server_status == 0)) || fail "adpro-server exited $server_status after SIGTERM"
echo "check-deb: PASS (adpro-server exited 0 after SIGTERM)"
