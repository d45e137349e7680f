#!/usr/bin/env bash
# The swarm across four hosts, made of network namespaces joined by veth links to a bridge in host B:
#
#   host A (10.77.0.2): the sim-server
#   host B (10.77.0.1): the router (`swarm router`) and the coordinator
#   host C (10.77.0.3): agents 0 and 1
#   host D (10.77.0.4): agents 2 and 3
#
# A secured 50-step run, paced at 0.3 s a step (mutual TLS, the router's access-control list; each host gets only
# its own certificates, as a real one would; each agent runs from its `swarm bundle`). At step 10 host C's link is
# cut for 5 s (`ip link set … down`), then restored: the cut must be noticed (steps without C's agents), C's
# agents must come back, host D's agents must go on stepping while C is away (at least 3 steps of the 5 s cut),
# the run must reach its last step, and every process must end by itself. Until the TLS link's close was bounded
# (deploy/vendor/README.md) the router stalled while the cut link was open in about one run of four (1 step
# during the cut); since, 9–15 steps in 20 runs of 20, release and debug (deploy/vendor/README.md). The longest pause is
# printed. Everything this makes (namespaces, links, processes, files) goes again on exit, failure included, and
# it sends traffic only between the addresses it gave its own links.
#
# Needs root (CI runs as root) and the debug binaries (`cargo test --workspace` builds them; BIN=DIR for others).
# Skips with a message where the machine refuses network namespaces.
set -euo pipefail
cd "$(dirname "$0")/.."
BIN=$(realpath "${BIN:-target/debug}")
STEPS=50
CUT_AT=10
CUT_S=5
PERIOD_MS=300   # paced: 50 steps take 15 s, so the run outlasts the cut and the rejoin

say() { echo "netns-test: $*"; }
if [ "$(id -u)" != 0 ]; then say "skipped: network namespaces need root"; exit 0; fi
probe="cvprobe$$"
if ! ip netns add "$probe" 2>/dev/null; then say "skipped: this machine refuses network namespaces"; exit 0; fi
ip netns del "$probe"
for b in swarm sim-server coordinator agent; do
    [ -x "$BIN/$b" ] || { say "missing $BIN/$b: build with cargo build --workspace --bins"; exit 1; }
done

P="cv$$"                  # names of this run's namespaces and links
WORK=$(mktemp -d /tmp/convcao-netns.XXXXXX)
PIDS=()
cleanup() {
    local rc=$?
    for pid in "${PIDS[@]}"; do kill -KILL "$pid" 2>/dev/null || true; done
    for h in a b c d; do ip netns del "$P$h" 2>/dev/null || true; done
    if [ $rc -ne 0 ]; then
        say "FAILED (exit $rc); the hosts' logs:"
        for f in "$WORK"/*/logs/*.log; do [ -f "$f" ] && { echo "== $f"; tail -n 15 "$f"; }; done
    fi
    [ -n "${KEEP:-}" ] && say "kept $WORK" || rm -rf "$WORK"
    exit $rc
}
trap cleanup EXIT

# The four hosts and their links.
for h in a b c d; do ip netns add "$P$h"; ip -n "$P$h" link set lo up; done
ip -n "${P}b" link add br0 type bridge
ip -n "${P}b" addr add 10.77.0.1/24 dev br0
ip -n "${P}b" link set br0 up
declare -A ADDR=([a]=10.77.0.2 [c]=10.77.0.3 [d]=10.77.0.4)
for h in a c d; do
    ip link add "$P${h}0" type veth peer name "$P${h}1"
    ip link set "$P${h}0" netns "$P$h"
    ip link set "$P${h}1" netns "${P}b"
    ip -n "$P$h" addr add "${ADDR[$h]}/24" dev "$P${h}0"
    ip -n "$P$h" link set "$P${h}0" up
    ip -n "${P}b" link set "$P${h}1" master br0 up
done

# The swarm's certificates, made on B; each host gets the CA and its own identities only.
"$BIN/swarm" certs --out "$WORK/issued" --agents 4 --router-host 10.77.0.1 --name netns >/dev/null
host_dir() { # host, identities…
    local dir="$WORK/$1"; shift
    mkdir -p "$dir/certs" "$dir/logs"
    cp "$WORK/issued/ca.pem" "$dir/certs/"
    for id in "$@"; do cp "$WORK/issued/$id.pem" "$WORK/issued/$id.key" "$dir/certs/"; done
    cat > "$dir/swarm.toml" <<EOF
[run]
name = "netns"
uavs = 4
steps = $STEPS
id = "netns-$$"

[zenoh]
router = "tls/10.77.0.1:7447"
certs = "$dir/certs"
# The namespaces share this host's /dev/shm, which separate hosts would not: the frames must cross the links.
shared_memory_mb = 0

[sim]
step_period_ms = $PERIOD_MS

[detector]
model = "$PWD/agent/models/simdet-v1.onnx"
EOF
}
host_dir a sim
host_dir b launcher coordinator
# The agents' hosts get a bundle each (`swarm bundle`): binary, ONNX Runtime, model, run file, certificates.
mkdir -p "$WORK/c/logs" "$WORK/d/logs"
sed "s|^certs = .*|certs = \"$WORK/issued\"|" "$WORK/b/swarm.toml" >"$WORK/issued/swarm.toml"
for id in 0 1 2 3; do
    host=$([ $id -lt 2 ] && echo c || echo d)
    "$BIN/swarm" bundle --agent $id --config "$WORK/issued/swarm.toml" --certs "$WORK/issued" \
        --out "$WORK/$host/agent-$id" --bin-dir "$BIN" >/dev/null
done

in_host() { # host, log name, command…
    local h=$1 log=$2; shift 2
    ip netns exec "$P$h" env RUST_LOG="info,zenoh=warn,ort=warn" "$@" >"$WORK/$h/logs/$log.log" 2>&1 &
    PIDS+=($!)
}
in_host b router "$BIN/swarm" router --config "$WORK/b/swarm.toml" --idle-s 60
ROUTER=${PIDS[-1]}
sleep 0.5
in_host b coordinator "$BIN/coordinator" --config "$WORK/b/swarm.toml" --log "$WORK/b/run.jsonl"
in_host a sim-server "$BIN/sim-server" run --config "$WORK/a/swarm.toml"
for id in 0 1; do in_host c "agent-$id" "$WORK/c/agent-$id/run.sh"; done
for id in 2 3; do in_host d "agent-$id" "$WORK/d/agent-$id/run.sh"; done

logged() { [ -f "$WORK/b/run.jsonl" ] && wc -l <"$WORK/b/run.jsonl" || echo 0; }
wait_steps() { # steps, seconds
    local deadline=$((SECONDS + $2))
    while [ "$(logged)" -lt "$1" ]; do
        [ $SECONDS -lt $deadline ] || { say "no $1 steps within $2 s"; exit 1; }
        sleep 0.2
    done
}
wait_steps $CUT_AT 240
say "step $(logged): cutting host C's link for $CUT_S s (router's clock: $(tail -n 1 "$WORK/b/logs/router.log" | awk '{print $1}') s)"
before=$(logged)
ip -n "${P}c" link set "${P}c0" down
sleep $CUT_S
during=$(( $(logged) - before ))
ip -n "${P}c" link set "${P}c0" up
say "link restored; $during steps while host C was cut off"

# The run ends by itself: the router after the last step, then every other process.
deadline=$((SECONDS + 60))
for pid in "${PIDS[@]}"; do
    while kill -0 "$pid" 2>/dev/null; do
        [ $SECONDS -lt $deadline ] || { say "a process still runs 60 s after the cut (pid $pid)"; exit 1; }
        sleep 0.2
    done
    wait "$pid" || { say "process $pid failed"; exit 1; }
done
PIDS=()

python3 - "$WORK/b/run.jsonl" "$STEPS" "$during" "$WORK/b/logs/router.log" <<'EOF'
import json, sys
records = [json.loads(l) for l in open(sys.argv[1])]
steps, during = int(sys.argv[2]), int(sys.argv[3])
# The router's clock at each step, for the longest pause of the swarm.
times = [float(l.split()[0]) for l in open(sys.argv[4]) if " s  step " in l]
gap = max(b - a for a, b in zip(times, times[1:]))
assert [r["step"] for r in records] == list(range(steps)), "every step logged once, in order"
members = [r["members"] for r in records]
cut = [i for i, m in enumerate(members) if not {0, 1} <= set(m)]
assert cut, "no step ran without host C's agents: the cut was not noticed"
assert all(m == [0, 1, 2, 3] for m in members[-5:]), f"host C's agents did not come back: {members[-5:]}"
assert all(r["run_id"].startswith("netns-") for r in records)
alone = [i for i in cut if members[i] == [2, 3]]
assert during >= 3, f"only {during} steps while host C was cut off: the router stalled (deploy/vendor/README.md)"
print(f"netns-test: {steps} steps; host C's agents out at steps {cut[0]}..{cut[-1]} and back for good from step "
      f"{cut[-1] + 1}; {during} steps during the cut, {len(alone)} with host D's agents alone; longest "
      f"pause between steps {gap:.1f} s")
EOF
say "passed"
