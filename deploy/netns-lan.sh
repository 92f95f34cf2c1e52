#!/usr/bin/env bash
# A five-host capture LAN on one machine: four station hosts and one server host, each in its own
# network namespace, joined by veth pairs to a bridge that lives in a sixth namespace. The
# daemons run on the hosts and talk real TCP over the veths, as on a rig's switch.
#
#   deploy/netns-lan.sh check           exit 0 if namespaces can be made here, else say why (exit 77)
#   deploy/netns-lan.sh up              make the namespaces, the bridge and the links
#   deploy/netns-lan.sh start           keys, hair-server on the server host, hair-node on each station
#   deploy/netns-lan.sh ctl ARGS...     hairctl on the server host, e.g. `ctl capture --label x`
#   deploy/netns-lan.sh link N down|up  cut or restore station N's cable (its veth on the bridge)
#   deploy/netns-lan.sh stop            stop the daemons
#   deploy/netns-lan.sh down            stop the daemons and remove everything `up` made
#
# Environment: HAIR_NETNS_PREFIX (default "hair", namespaces are PREFIX-server, PREFIX-st1..4 and
# PREFIX-lan), HAIR_NETNS_SUBNET (default 10.77.0), HAIR_BUILD (default ./build),
# HAIR_NETNS_DIR (state: keys, logs, sessions; default /tmp/PREFIX-netns-lan),
# HAIR_NETNS_CAMERA_QUERY (extra hairsim:// query for the simulated stations, default strands=300),
# HAIR_NETNS_SERVER_ARGS (more hair-server arguments, e.g. '--capture-timeout-ms 60000'),
# HAIR_NETNS_STOP_WAIT_S (how long `stop` waits for a daemon to end on SIGTERM before SIGKILL,
# default 15).
# Needs root (CAP_SYS_ADMIN and CAP_NET_ADMIN) and iproute2. Traffic stays inside these namespaces.
set -euo pipefail
cd "$(dirname "$0")/.."

prefix="${HAIR_NETNS_PREFIX:-hair}"
subnet="${HAIR_NETNS_SUBNET:-10.77.0}"
build="${HAIR_BUILD:-./build}"
state="${HAIR_NETNS_DIR:-/tmp/${prefix}-netns-lan}"
query="${HAIR_NETNS_CAMERA_QUERY:-strands=300}"
read -r -a server_args <<< "${HAIR_NETNS_SERVER_ARGS:-}"
lan="${prefix}-lan"
server_ns="${prefix}-server"
server_ip="${subnet}.1"
stations=(1 2 3 4)

station_ns() { echo "${prefix}-st$1"; }
station_ip() { echo "${subnet}.$((10 + $1))"; }

die() { echo "netns-lan: $*" >&2; exit 1; }

check() {
  command -v ip > /dev/null || { echo "netns-lan: network namespaces unavailable: iproute2 ('ip') is not installed" >&2; return 77; }
  [[ $(id -u) == 0 ]] || { echo "netns-lan: network namespaces unavailable: needs root (CAP_SYS_ADMIN, CAP_NET_ADMIN), running as uid $(id -u)" >&2; return 77; }
  local probe="${prefix}-probe$$" err
  if ! err=$(ip netns add "$probe" 2>&1); then
    echo "netns-lan: network namespaces unavailable: 'ip netns add' failed: $err" >&2
    return 77
  fi
  if ! err=$(ip -n "$probe" link add "${prefix}pa" type veth peer name "${prefix}pb" 2>&1); then
    ip netns del "$probe" 2>/dev/null || true
    echo "netns-lan: network namespaces unavailable: cannot make a veth pair: $err" >&2
    return 77
  fi
  ip netns del "$probe"
}

# One host: a namespace with loopback up and a veth to the bridge.
add_host() {
  local ns=$1 ip_addr=$2 short=$3
  ip netns add "$ns"
  ip -n "$ns" link set lo up
  ip -n "$lan" link add "v-${short}" type veth peer name eth0 netns "$ns"
  ip -n "$lan" link set "v-${short}" master br0 up
  ip -n "$ns" addr add "${ip_addr}/24" dev eth0
  ip -n "$ns" link set eth0 up
}

up() {
  check || exit $?
  ip netns list | grep -q "^${lan}\b" && die "already up ($lan exists); run '$0 down' first"
  ip netns add "$lan"
  ip -n "$lan" link set lo up
  ip -n "$lan" link add br0 type bridge
  ip -n "$lan" link set br0 up
  add_host "$server_ns" "$server_ip" server
  for i in "${stations[@]}"; do add_host "$(station_ns "$i")" "$(station_ip "$i")" "st$i"; done
  for ns in "$server_ns" $(for i in "${stations[@]}"; do station_ns "$i"; done); do
    for _ in $(seq 1 20); do
      ip -n "$ns" link show eth0 | grep -q LOWER_UP && break
      sleep 0.1
    done
    ip -n "$ns" link show eth0 | grep -q LOWER_UP || die "the link of $ns did not come up"
  done
  echo "netns-lan: up: server host $server_ns ($server_ip), stations $(for i in "${stations[@]}"; do printf '%s(%s) ' "$(station_ns "$i")" "$(station_ip "$i")"; done)"
}

start() {
  local dir="$state"
  mkdir -p "$dir"
  [[ -x "$build/node/hair-node" ]] || die "no $build/node/hair-node; build first (bash deploy/build.sh)"
  "$build/server/tools/hair-keys" rig --out "$dir/keys" --stations 4 --operators 1 > /dev/null
  ip netns exec "$server_ns" "$build/server/tools/hair-server" --keys "$dir/keys" \
    --stations "tcp://${server_ip}:5770" --operators "tcp://${server_ip}:5771" --sessions "$dir/sessions" \
    ${server_args[@]+"${server_args[@]}"} > "$dir/hair-server.log" 2>&1 &
  echo $! > "$dir/hair-server.pid"
  for i in "${stations[@]}"; do
    ip netns exec "$(station_ns "$i")" "$build/node/hair-node" --station "$i" --server "tcp://${server_ip}:5770" \
      --key "$dir/keys/stations/station-$i.key" --server-key "$dir/keys/server.pub" --hostname "$(station_ns "$i")" \
      --camera "hairsim://station/$i?$query" > "$dir/hair-node-$i.log" 2>&1 &
    echo $! > "$dir/hair-node-$i.pid"
  done
  echo "netns-lan: started hair-server on $server_ns and hair-node on each station host; state in $dir"
}

ctl() {
  ip netns exec "$server_ns" "$build/server/tools/hairctl" --server "tcp://${server_ip}:5771" \
    --key "$state/keys/operators/operator-1.key" --server-key "$state/keys/server.pub" "$@"
}

# Station N's cable: the bridge end of its veth goes down (cut) or up (plugged back in).
link() {
  local i=${1:-} state=${2:-}
  [[ " ${stations[*]} " == *" $i "* ]] || die "link: no station '$i'; expected one of ${stations[*]}"
  [[ $state == up || $state == down ]] || die "link: expected 'up' or 'down', got '$state'"
  ip -n "$lan" link set "v-st$i" "$state"
  echo "netns-lan: station $i's link is $state"
}

stop() {
  local f pid pids=()
  for f in "$state"/*.pid; do
    [[ -e "$f" ]] || continue
    pids+=("$(cat "$f")")
    rm -f "$f"
  done
  # Whatever else still runs inside the namespaces.
  for ns in "$server_ns" $(for i in "${stations[@]}"; do station_ns "$i"; done); do
    while read -r pid; do [[ -n $pid ]] && pids+=("$pid"); done < <(ip netns pids "$ns" 2>/dev/null || true)
  done
  [[ ${#pids[@]} -gt 0 ]] || return 0
  kill "${pids[@]}" 2>/dev/null || true
  # A daemon gets stop_wait seconds to end on SIGTERM, then SIGKILL: deleting a namespace does not
  # end what runs in it, and a daemon left running would stream on unseen.
  local wait_s="${HAIR_NETNS_STOP_WAIT_S:-15}" waited=0 left=()
  while :; do
    left=()
    for pid in "${pids[@]}"; do kill -0 "$pid" 2>/dev/null && left+=("$pid"); done
    [[ ${#left[@]} -eq 0 ]] && return 0
    (( waited >= wait_s * 10 )) && break
    sleep 0.1
    waited=$((waited + 1))
  done
  for pid in "${left[@]}"; do
    echo "netns-lan: $(tr '\0' ' ' < "/proc/$pid/cmdline" 2>/dev/null | cut -c1-80) (pid $pid) did not end within ${wait_s} s of SIGTERM: killed" >&2
  done
  kill -9 "${left[@]}" 2>/dev/null || true
}

down() {
  stop
  for ns in "$server_ns" $(for i in "${stations[@]}"; do station_ns "$i"; done) "$lan"; do
    ip netns del "$ns" 2>/dev/null || true
  done
  echo "netns-lan: down"
}

case "${1:-}" in
  check) check; echo "netns-lan: network namespaces are available" ;;
  up) up ;;
  start) start ;;
  ctl) shift; ctl "$@" ;;
  link) shift; link "$@" ;;
  stop) stop ;;
  down) down ;;
  *) sed -n '2,18p' "$0" | sed 's/^# \{0,1\}//'; exit 2 ;;
esac
