#!/usr/bin/env bash
# The installed adpro, as a controller's developer and an operator get it:
#   1. cmake --install BUILD into a temporary prefix; the layout is checked;
#   2. tests/deploy/installed_controller is configured and built against that prefix alone
#      (CMAKE_PREFIX_PATH, find_package(adpro_client));
#   3. the installed adpro-server starts with the installed server.yaml on DOMAIN, the
#      controller sends one denoise request and must get an OK reply;
#   4. SIGTERM: the server must drain and exit 0.
#   bash tests/deploy/installed_package_test.sh BUILD DOMAIN [CMAKE_ARGS for the controller...]
# CMAKE (default: cmake) is the cmake to run. Registered with ctest (tests/CMakeLists.txt).
set -euo pipefail

build="$(cd "$1" && pwd)"
domain="$2"
shift 2
controller_args=("$@")
cmake="${CMAKE:-cmake}"
here="$(cd "$(dirname "$0")" && pwd)"
service="adpro_install_$$"  # even a domain shared by mistake cannot cross-talk

work="$(mktemp -d -t adpro-installed.XXXXXX)"
prefix="$work/prefix"
server=""
cleanup() {
  if [[ -n "$server" ]] && kill -0 "$server" 2>/dev/null; then kill -KILL "$server" 2>/dev/null || true; fi
  rm -rf "$work"
}
trap cleanup EXIT
fail() {
  echo "FAIL: $*" >&2
  if [[ -f "$work/server.log" ]]; then echo "--- adpro-server log ---" >&2; cat "$work/server.log" >&2; fi
  exit 1
}

echo "== cmake --install $build --prefix $prefix"
"$cmake" --install "$build" --prefix "$prefix" >"$work/install.log" 2>&1 || { cat "$work/install.log" >&2; fail "cmake --install"; }

for f in bin/adpro-server bin/adpro bin/adpro-sim-controller bin/adpro-task bin/adpro-register \
    include/adpro/client/client.h include/adpro/wire/service_entities.h \
    include/adpro/msg/adpro.h include/adpro/msg/adproPubSubTypes.h \
    lib/libadpro_client.a lib/libadpro_wire.a lib/libadpro_idl.a \
    lib/cmake/adpro_client/adpro_clientConfig.cmake lib/cmake/adpro_client/adpro_clientConfigVersion.cmake \
    share/adpro/server.yaml share/adpro/models/adp-reference/1/config.json \
    share/adpro/models/adp-reference/1/model.safetensors share/adpro/fastdds/same_host.xml \
    share/adpro/security/adpro-pki lib/systemd/system/adpro-server.service share/doc/adpro/README.md; do
  [[ -e "$prefix/$f" ]] || fail "not installed: $f"
done
if find "$prefix" -name 'libadpro_gemm_reference*' -o -name 'adpro-bench-*' | grep -q .; then
  fail "a benchmark-only file was installed"
fi
grep -Eq '^[[:space:]]*repository:[[:space:]]*models([[:space:]]|$)' "$prefix/share/adpro/server.yaml" ||
  fail "installed server.yaml does not point at share/adpro/models"

echo "== the controller project against $prefix"
"$cmake" -S "$here/installed_controller" -B "$work/controller" -DCMAKE_BUILD_TYPE=Release \
  -DCMAKE_PREFIX_PATH="$prefix" "${controller_args[@]}" >"$work/configure.log" 2>&1 ||
  { cat "$work/configure.log" >&2; fail "configure the controller"; }
found="$(sed -n 's/^adpro_client_DIR:PATH=//p' "$work/controller/CMakeCache.txt")"
[[ "$found" == "$prefix/lib/cmake/adpro_client" ]] || fail "find_package(adpro_client) found '$found', not the prefix"
"$cmake" --build "$work/controller" >"$work/build.log" 2>&1 || { cat "$work/build.log" >&2; fail "build the controller"; }

echo "== installed adpro-server on domain $domain, service $service"
"$prefix/bin/adpro-server" --config "$prefix/share/adpro/server.yaml" --domain "$domain" --service "$service" \
  >"$work/server.log" 2>&1 &
server=$!
# Ready once the model is checked and a warm-up inference ran (seconds; minutes under ASan).
for ((i = 0; i < 600; ++i)); do
  grep -q ' ready' "$work/server.log" && break
  kill -0 "$server" 2>/dev/null || fail "adpro-server exited before it was ready"
  sleep 0.5
done
grep -q ' ready' "$work/server.log" || fail "adpro-server not ready within 300 s"

controller_status=0
"$work/controller/installed_controller" "$domain" "$service" "$prefix/share/adpro/fastdds/same_host.xml" 60 >"$work/controller.log" 2>&1 ||
  controller_status=$?
cat "$work/controller.log"
((controller_status == 0)) || fail "installed_controller exited $controller_status"
grep -q '^installed_controller: OK' "$work/controller.log" || fail "installed_controller printed no OK"

kill -TERM "$server"
server_status=0
wait "$server" || server_status=$?
server=""
((server_status == 0)) || fail "adpro-server exited $server_status after SIGTERM"
echo "PASS: installed package: controller built with find_package(adpro_client), reply OK, server exited 0"
