# Two hosts on one machine: network namespaces "OR host" (10.77.0.1) and "GPU
# host" (10.77.0.2, its own host name) joined by a veth pair. Each runs `nirtrack launch deploy/deployments/or-gpu.yaml` as
# shipped, with its role's environment (as deploy/hosts/*.env): DDS Security
# with a folder that deploy/security/make-security.sh made, discovery by
# unicast to both hosts and no multicast (NIRTRACK_DDS_PEERS), the calibration from
# nirtrack-calibrate serve. The OR host runs the bench, captures, calibration
# service, tracker, recorder and the example robot client; the GPU host the
# depth service. Checks: a missing setup step is an error that says how to
# make it, and starts nothing; raw plenoptic frames cross to the GPU host and
# depth comes back (markers in 3D, depth fresh); `nirtrack status` on the OR
# host shows the services of both hosts; the robot client follows; an
# unauthenticated reader on the GPU host gets no markers; and the link's
# latency and loss are measured with nirtrack-probe frames and marker arrays
# from one host to the other. Needs root (ip netns); UDP only, as the default
# profile is (the namespaces share /dev/shm, so shared memory would bypass the
# link). The calibration version served is the bench's true one, copied in so
# that the test needs no 4-minute calibration (deploy/calibrate-bench.sh makes
# a real one; tests/integration/calibrate_*.sh test the workflows).
source "$(dirname "$0")/lib.sh"
[[ $(id -u) == 0 ]] || { echo "SKIP: needs root for ip netns"; exit 77; }
ROOT="$(cd "$(dirname "$0")/../.." && pwd)"
OR=nt-or-$$ GPU=nt-gpu-$$
teardown() { ip netns del "$OR" 2>/dev/null || true; ip netns del "$GPU" 2>/dev/null || true; }
trap 'cleanup; teardown' EXIT
ip netns add "$OR" && ip netns add "$GPU" || { echo "SKIP: cannot create network namespaces"; exit 77; }
ip link add "vor$$" type veth peer name "vgpu$$"
ip link set "vor$$" netns "$OR"
ip link set "vgpu$$" netns "$GPU"
ip -n "$OR" addr add 10.77.0.1/24 dev "vor$$"
ip -n "$GPU" addr add 10.77.0.2/24 dev "vgpu$$"
for ns in "$OR" "$GPU"; do
  ip -n "$ns" link set lo up
  ip netns exec "$ns" sysctl -q -w net.core.rmem_max=16777216 net.core.wmem_max=16777216 2>/dev/null || true
done
ip -n "$OR" link set "vor$$" up
ip -n "$GPU" link set "vgpu$$" up
ip -n "$OR" addr add 127.0.0.2/8 dev lo  # the bench's plenoptic camera
# UDP only (see above): the default participant profile is.
cp "$ROOT/deploy/dds/profiles.xml" "$WORK/profiles.xml"
grep -A4 'profile_name="nirtrack.participant"' "$WORK/profiles.xml" | grep -q nirtrack_shm &&
  fail "the default participant profile has shared memory: the namespaces would bypass the link"
common=(NIRTRACK_ROOT="$ROOT" NIRTRACK_DOMAIN="$DOMAIN" OR_HOST_IP=10.77.0.1 NIRTRACK_DDS_PEERS=10.77.0.1,10.77.0.2
        NIRTRACK_PROFILES="$WORK/profiles.xml" FASTRTPS_DEFAULT_PROFILES_FILE="$WORK/profiles.xml" NIRTRACK_DEPTH_BACKEND=cpu
        NIRTRACK_SECURITY_DIR="$WORK/sec" NIRTRACK_CALIBRATION_DIR="$WORK/cal")
DEPLOY="$ROOT/deploy/deployments/or-gpu.yaml"
cp "$DEPLOY" "$WORK/or-gpu.yaml"
# The deployment's bin_dirs are relative to the repository; this build may be elsewhere.
sed -i "s|^bin_dirs: .*|bin_dirs: [$NIRTRACK_BIN, $NIRTRACK_BIN/../examples]|" "$WORK/or-gpu.yaml"
# The ideal preset: the checks below count the fixture's 4 markers; on the realistic bench a glint of
# the excitation light on the wet fixture becomes a 5th (docs/history/2026-12-24-realistic-bench.md).
sed -i "s|args: \[--config, deploy/scenarios/paper-10mm.yaml,|args: [--preset, ideal, --config, deploy/scenarios/paper-10mm.yaml,|" \
  "$WORK/or-gpu.yaml"
grep -q -- "--preset, ideal" "$WORK/or-gpu.yaml" || fail "the deployment's sim entry changed: set the ideal preset"
# A setup step not done: the launcher says which, and how to make it, and starts nothing.
rc=0
ip netns exec "$OR" env "${common[@]}" NIRTRACK_ROLE=or NIRTRACK_RUN_DIR="$WORK/or" "$CLI" launch "$WORK/or-gpu.yaml" \
  >"$WORK/nosetup.log" 2>&1 || rc=$?
[[ $rc == 2 ]] || fail "a launch without the security folder: exit $rc, not 2"
grep -qF "the DDS Security folder, the same on every host, ($WORK/sec/permissions.p7s) is missing; make it with: deploy/security/make-security.sh $WORK/sec" \
  "$WORK/nosetup.log" || fail "the missing security folder is not explained: $(cat "$WORK/nosetup.log")"
grep -q "the calibration, by the board and robot workflows, (.*) is missing; make it with: nirtrack-calibrate board and robot" "$WORK/nosetup.log" ||
  fail "the missing calibration is not explained: $(cat "$WORK/nosetup.log")"
[[ ! -e $WORK/or/logs-or/sim.log ]] || fail "a launch without its setup started services"
echo "missing setup: $(grep -c "is missing" "$WORK/nosetup.log") steps named, nothing started"
# The setup: identities for every service, and a calibration version for the calibration service.
"$ROOT/deploy/security/make-security.sh" "$WORK/sec" >"$WORK/make-security.txt" || fail "make-security: $(cat "$WORK/make-security.txt")"
true_calibration_dir "$WORK/cal"
in_or() { ip netns exec "$OR" env "${common[@]}" NIRTRACK_ROLE=or NIRTRACK_RUN_DIR="$WORK/or" "$@"; }
in_gpu() { ip netns exec "$GPU" unshare --uts sh -c 'hostname gpu-host; exec "$@"' sh env "${common[@]}" NIRTRACK_ROLE=gpu NIRTRACK_RUN_DIR="$WORK/gpu" "$@"; }
# Started directly (not through the functions) so that $PID_or / $PID_gpu are the launchers themselves.
start or ip netns exec "$OR" env "${common[@]}" NIRTRACK_ROLE=or NIRTRACK_RUN_DIR="$WORK/or" \
  "$CLI" launch "$WORK/or-gpu.yaml" --status-every 0
start gpu ip netns exec "$GPU" unshare --uts sh -c 'hostname gpu-host; exec "$@"' sh env "${common[@]}" \
  NIRTRACK_ROLE=gpu NIRTRACK_RUN_DIR="$WORK/gpu" "$CLI" launch "$WORK/or-gpu.yaml" --status-every 0
wait_for_log or "track: started" 20
wait_for_log or "calibrate: started" 20
wait_for_log gpu "depth: started" 20
for i in $(seq 300); do grep -q "3D available" "$WORK/or/logs-or/track.log" 2>/dev/null && break; sleep 0.1; done
grep -q "3D available" "$WORK/or/logs-or/track.log" || fail "no 3D on the OR host: $(tail -3 "$WORK/or/logs-or/track.log"; tail -3 "$WORK/gpu/logs-gpu/depth.log")"

# Markers in 3D with depth computed on the GPU host, read on the OR host through the discovery server.
in_or "$CLI" echo tracking/markers --json --count 40 --timeout 20 --domain "$DOMAIN" >"$WORK/markers.jsonl" || fail "no markers on the OR host"
in_or "$CLI" status --json --wait 3 --domain "$DOMAIN" >"$WORK/status.jsonl" || fail "nirtrack status"
in_gpu "$CLI" hz plenoptic/raw --duration 4 --domain "$DOMAIN" >"$WORK/raw_hz.txt" 2>&1 || true
python3 - "$WORK/markers.jsonl" "$WORK/status.jsonl" <<'PY' || fail "the pipeline across hosts"
import json, sys
arrays = [json.loads(l) for l in open(sys.argv[1])]
last = arrays[-10:]
for a in last:
    assert a["depth_available"] and len(a["markers"]) == 4, a
    for m in a["markers"]:
        assert m["depth_source"] in ("DEPTH_FULL_3D", "DEPTH_HYBRID") and m["depth_age_ns"] < 800e6, m
rows = [json.loads(l) for l in open(sys.argv[2])]
hosts = {r["instance"]: r["host"] for r in rows}
assert hosts.get("depth") == "gpu-host", hosts
for name in ("sim", "calibrate", "capture-nir", "capture-plenoptic", "track", "record"):
    assert name in hosts and hosts[name] != "gpu-host", (name, hosts)
depth = next(r for r in rows if r["instance"] == "depth")
raw = next(s for s in depth["inputs"] if s["topic"].endswith("plenoptic/raw"))
ages = [m["depth_age_ns"] / 1e6 for a in last for m in a["markers"]]
print("markers in 3D on the OR host, depth from the GPU host: depth age %.0f-%.0f ms" % (min(ages), max(ages)))
print("services by host:", hosts)
print("depth on the GPU host receives plenoptic/raw at %.1f Hz (%d frames, %d lost)" % (raw["rate_hz"], raw["count"], raw["lost"]))
assert raw["rate_hz"] > 3.5, raw
PY
grep -q "FOLLOW" "$WORK/or/logs-or/robot.log" || fail "the robot client on the OR host does not follow: $(tail -3 "$WORK/or/logs-or/robot.log")"
echo "robot client on the OR host: $(grep -c FOLLOW "$WORK/or/logs-or/robot.log") FOLLOW lines"

# Without an identity, a reader on the GPU host is not let in: no markers.
rc=0
in_gpu env NIRTRACK_SECURITY_DIR= "$CLI" echo tracking/markers --count 1 --timeout 5 --domain "$DOMAIN" >"$WORK/intruder.txt" 2>&1 || rc=$?
[[ $rc != 0 ]] && grep -q "no writer of .nirtrack/tracking/markers. found" "$WORK/intruder.txt" || fail "an unauthenticated reader got markers: $(head -3 "$WORK/intruder.txt")"
echo "unauthenticated reader on the GPU host: $(tail -1 "$WORK/intruder.txt")"

# The link (secured, as the deployment): probe frames (2048x1088 at 20 Hz) and marker arrays from the OR host to the GPU host.
N=200
probe=(--domain "$DOMAIN" --set dds.security_identity=probe --set probe.image_topic=/nirtrack-probe/image --set probe.marker_topic=/nirtrack-probe/markers)
start probe_sub ip netns exec "$GPU" env "${common[@]}" "$PROBE" --mode subscribe --instance probe-sub --count $N --report "$WORK/link.json" \
  --set probe.wait_timeout_s=30 "${probe[@]}"
start probe_pub ip netns exec "$OR" env "${common[@]}" "$PROBE" --mode publish --instance probe-pub --count $N --set probe.wait_readers=1 "${probe[@]}"
wait "$PID_probe_sub" || fail "probe across the link: $(tail -3 "$WORK/probe_sub.log")"
python3 - "$WORK/link.json" <<'PY' || fail "link latency and loss"
import json, sys
r = json.load(open(sys.argv[1]))
i, m = r["images"], r["markers"]
print("link OR -> GPU host: %d/%d frames (2048x1088 mono8, 20 Hz), lost %d, latency p50 %.2f ms p99 %.2f ms; "
      "%d/%d marker arrays, lost %d, latency p50 %.2f ms p99 %.2f ms" % (
      i["received"], 200, i["lost"], i["latency_p50_ms"], i["latency_p99_ms"],
      m["received"], 200, m["lost"], m["latency_p50_ms"], m["latency_p99_ms"]))
assert i["received"] == 200 and i["corrupt"] == 0 and m["received"] == 200, r
PY
cat "$WORK/raw_hz.txt" | tail -3
# Both launchers stop their services cleanly.
kill -INT "$PID_or" "$PID_gpu"
wait "$PID_or" || fail "OR launcher exit: $(tail -5 "$WORK/or.log")"
wait "$PID_gpu" || fail "GPU launcher exit: $(tail -5 "$WORK/gpu.log")"
echo PASS
