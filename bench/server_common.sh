# Sourced by the server benchmarks: the server they start runs as $server; stop_server ends
# it with SIGTERM (its drain) and waits, and runs on exit whatever stopped the script.
server=""
stop_server() {
  if [[ -n "$server" ]] && kill -0 "$server" 2>/dev/null; then
    kill -TERM "$server"
    wait "$server" || true
  fi
  server=""
}
trap stop_server EXIT
