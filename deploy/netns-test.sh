#!/usr/bin/env bash
# The swarm across four hosts, made of network namespaces joined by veth links to a bridge in host B, with one
# Zenoh router per host, meshed over mutual TLS (`[zenoh] mesh`), each enforcing the access-control list for its
# own clients:
#
#   host A (10.77.0.2): its router and the sim-server
#   host B (10.77.0.1): its router and the recorder (MODE=decentralised, the default) or the coordinator (central)
#   host C (10.77.0.3): its router and agents 0 and 1
#   host D (10.77.0.4): its router and agents 2 and 3
#
# A secured 70-step run, paced at 0.3 s a step (each host gets only its own certificates, as a real one would;
# each agent runs from its `swarm bundle`, made for its host's router, and hosts C and D run their routers from a
# bundle too, `swarm bundle --with-router`).
# 1. At step 10 host C's link is cut for 5 s (`ip link set … down`), then restored: the cut must be noticed (steps
#    without C's agents), host D's agents must go on stepping while C is away (at least 3 steps of the 5 s cut),
#    and C's agents must come back.
# 2. At step 45 host D's router is SIGKILLed: D's agents drop out and the others go on stepping to the last step
#    without it (nothing is restarted); D's agents, which keep asking for their dead router, are then stopped.
# The run must log every step once, and every other process must end by itself. The steps after the kill and the
# longest pauses are printed. Everything this makes (namespaces, links, processes, files) goes again on exit,
# failure included, and it sends traffic only between the addresses it gave its own links.
#
# Needs root (CI runs as root) and the debug binaries (`cargo test --workspace` builds them; BIN=DIR for others).
# Skips with a message where the machine refuses network namespaces.
set -euo pipefail
cd "$(dirname "$0")/.."
BIN=$(realpath "${BIN:-target/debug}")
MODE=${MODE:-decentralised}
STEPS=70
CUT_AT=10
CUT_S=5
KILL_AT=45
PERIOD_MS=300   # paced: 70 steps take 21 s, so the run outlasts the cut, the rejoin and the kill

say() { echo "netns-test: $*"; }
case "$MODE" in decentralised|central) ;; *) say "MODE must be decentralised or central, not $MODE"; exit 2 ;; esac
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
declare -A ADDR=([a]=10.77.0.2 [b]=10.77.0.1 [c]=10.77.0.3 [d]=10.77.0.4)
for h in a c d; do
    ip link add "$P${h}0" type veth peer name "$P${h}1"
    ip link set "$P${h}0" netns "$P$h"
    ip link set "$P${h}1" netns "${P}b"
    ip -n "$P$h" addr add "${ADDR[$h]}/24" dev "$P${h}0"
    ip -n "$P$h" link set "$P${h}0" up
    ip -n "${P}b" link set "$P${h}1" master br0 up
done

# The swarm's certificates, made on B: the mesh routers' certificate names every host's address. Each host gets
# the CA, the router's certificate and its own identities only.
"$BIN/swarm" certs --out "$WORK/issued" --agents 4 --run netns \
    --router-host 10.77.0.1 --router-host 10.77.0.2 --router-host 10.77.0.3 --router-host 10.77.0.4 >/dev/null
run_file() { # host, certificate directory: the run's file on that host (its own router, the others' its mesh)
    local mesh="" other
    for other in a b c d; do
        [ "$other" = "$1" ] || mesh="$mesh\"tls/${ADDR[$other]}:7447\", "
    done
    cat <<EOF
[run]
name = "netns"
uavs = 4
steps = $STEPS
id = "netns-$$"

[zenoh]
router = "tls/${ADDR[$1]}:7447"
mesh = [${mesh%, }]
certs = "$2"
# The namespaces share this host's /dev/shm, which separate hosts would not: the frames must cross the links.
shared_memory_mb = 0

[sim]
step_period_ms = $PERIOD_MS

[coordination]
mode = "$MODE"

[detector]
model = "$PWD/agent/models/simdet-v1.onnx"
EOF
}
host_dir() { # host, identities…
    local h=$1 dir="$WORK/$1"
    shift
    mkdir -p "$dir/certs" "$dir/logs"
    cp "$WORK/issued/ca.pem" "$dir/certs/"
    for id in router "$@"; do cp "$WORK/issued/$id.pem" "$WORK/issued/$id.key" "$dir/certs/"; done
    run_file "$h" "$dir/certs" >"$dir/swarm.toml"
}
host_dir a sim
host_dir b recorder coordinator
host_dir c
host_dir d
# The agents' hosts get a bundle each (`swarm bundle`): binary, ONNX Runtime, model, run file, certificates; the
# first agent's on each host also the host's router (`--with-router`).
for id in 0 1 2 3; do
    host=$([ $id -lt 2 ] && echo c || echo d)
    with_router=$([ $((id % 2)) = 0 ] && echo --with-router || true)
    run_file "$host" "$WORK/issued" >"$WORK/issued/swarm-$host.toml"
    "$BIN/swarm" bundle --agent $id --config "$WORK/issued/swarm-$host.toml" --certs "$WORK/issued" \
        --out "$WORK/$host/agent-$id" --bin-dir "$BIN" $with_router >/dev/null
done

in_host() { # host, log name, command…
    local h=$1 log=$2
    shift 2
    ip netns exec "$P$h" env RUST_LOG="info,zenoh=warn,ort=warn" "$@" >"$WORK/$h/logs/$log.log" 2>&1 &
    PIDS+=($!)
}
declare -A ROUTER
for h in a b; do
    in_host $h router "$BIN/swarm" router --config "$WORK/$h/swarm.toml" --idle-s 60
    ROUTER[$h]=${PIDS[-1]}
done
in_host c router "$WORK/c/agent-0/router.sh" --idle-s 60
ROUTER[c]=${PIDS[-1]}
in_host d router "$WORK/d/agent-2/router.sh" --idle-s 60
ROUTER[d]=${PIDS[-1]}
sleep 0.5
if [ "$MODE" = decentralised ]; then
    in_host b recorder "$BIN/coordinator" --record --config "$WORK/b/swarm.toml" --log "$WORK/b/run.jsonl"
else
    in_host b coordinator "$BIN/coordinator" --config "$WORK/b/swarm.toml" --log "$WORK/b/run.jsonl"
fi
in_host a sim-server "$BIN/sim-server" run --config "$WORK/a/swarm.toml"
for id in 0 1; do in_host c "agent-$id" "$WORK/c/agent-$id/run.sh"; done
D_AGENTS=()
for id in 2 3; do
    in_host d "agent-$id" "$WORK/d/agent-$id/run.sh"
    D_AGENTS+=("${PIDS[-1]}")
done

logged() { [ -f "$WORK/b/run.jsonl" ] && wc -l <"$WORK/b/run.jsonl" || echo 0; }
wait_steps() { # steps, seconds
    local deadline=$((SECONDS + $2))
    while [ "$(logged)" -lt "$1" ]; do
        [ $SECONDS -lt $deadline ] || { say "no $1 steps within $2 s"; exit 1; }
        sleep 0.2
    done
}
wait_steps $CUT_AT 240
say "$MODE mode, a router per host; step $(logged): cutting host C's link for $CUT_S s"
before=$(logged)
ip -n "${P}c" link set "${P}c0" down
sleep $CUT_S
during=$(($(logged) - before))
ip -n "${P}c" link set "${P}c0" up
say "link restored; $during steps while host C was cut off"

wait_steps $KILL_AT 120
killed_at=$(logged)
kill -KILL "${ROUTER[d]}"
say "step $killed_at: SIGKILL of host D's router"

# The run ends by itself without D's router: every process of hosts A, B and C after the last step. D's agents
# keep asking for their router: they are stopped once the others are done.
deadline=$((SECONDS + 60))
for pid in "${PIDS[@]}"; do
    [[ " ${D_AGENTS[*]} ${ROUTER[d]} " == *" $pid "* ]] && continue
    while kill -0 "$pid" 2>/dev/null; do
        [ $SECONDS -lt $deadline ] || { say "a process still runs 60 s after the kill (pid $pid)"; exit 1; }
        sleep 0.2
    done
    wait "$pid" || { say "process $pid failed"; exit 1; }
done
for pid in "${D_AGENTS[@]}"; do kill -TERM "$pid" 2>/dev/null || true; done
PIDS=()

python3 - "$WORK/b/run.jsonl" "$STEPS" "$during" "$WORK/b/logs/router.log" "$killed_at" <<'PY'
import json, sys
records = [json.loads(l) for l in open(sys.argv[1])]
steps, during, killed_at = int(sys.argv[2]), int(sys.argv[3]), int(sys.argv[5])
# Host B's router's clock at each step it saw, for the longest pauses of the swarm.
times = [(int(l.split()[3]), float(l.split()[0])) for l in open(sys.argv[4]) if " s  step " in l]
gap = max(b[1] - a[1] for a, b in zip(times, times[1:]))
after = [t for s, t in times if s >= killed_at - 1]
gap_after = max(b - a for a, b in zip(after, after[1:]))
assert [r["step"] for r in records] == list(range(steps)), "every step logged once, in order"
members = [r["members"] for r in records]
cut = [i for i, m in enumerate(members) if not {0, 1} <= set(m) and i < killed_at]
assert cut, "no step ran without host C's agents: the cut was not noticed"
back = members[killed_at - 5:killed_at]
assert all(m == [0, 1, 2, 3] for m in back), f"host C's agents did not come back before the kill: {back}"
assert all(r["run_id"].startswith("netns-") for r in records)
alone = [i for i in cut if members[i] == [2, 3]]
assert during >= 3, f"only {during} steps while host C was cut off: the router stalled (deploy/vendor/README.md)"
assert members[-5:] == [[0, 1]] * 5, f"the others did not fly on without host D: {members[-5:]}"
without_d = sum(1 for m in members[killed_at:] if m == [0, 1])
print(f"netns-test: {steps} steps; host C's agents out at steps {cut[0]}..{cut[-1]} and back from step "
      f"{cut[-1] + 1}; {during} steps during the cut, {len(alone)} with host D's agents alone; host D's router "
      f"killed at step {killed_at}, then {steps - killed_at} steps ({without_d} without host D's agents); longest "
      f"pause between steps {gap:.1f} s ({gap_after:.1f} s from the kill on)")
PY
say "passed"
