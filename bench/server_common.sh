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
# After starting $server with its output in the log $1: a server that refuses its config
# stops at once, so say why (the log's last lines) rather than let the load wait up to its
# --wait-ms for a server that will not come. Watches for 2 s.
ensure_server_started() {
  for _ in $(seq 20); do
    if ! kill -0 "$server" 2>/dev/null; then
      echo "adpro-server exited at its start; $1 ends:" >&2
      tail -n 3 "$1" >&2
      exit 1
    fi
    sleep 0.1
  done
}
