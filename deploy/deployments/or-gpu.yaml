# Two hosts: the OR host (cameras, tracking, calibration, recording, the example
# robot controller) and a GPU host (plenoptic depth), with DDS Security and a
# calibration that nirtrack-calibrate made. Setup (docs/deployment.md, "Layout
# 2: OR host + GPU host, secured"): on one machine make the security folder and copy it to both
# hosts (deploy/security/make-security.sh /etc/nirtrack/security); on the OR
# host calibrate (real cameras: nirtrack-calibrate board and robot,
# docs/calibration.md; the bench: deploy/calibrate-bench.sh
# /var/lib/nirtrack/calibration). Then run on each host, with its environment
# file (deploy/hosts/*.env):
#   OR host:   set -a; . deploy/hosts/or-host.env;  set +a; nirtrack launch deploy/deployments/or-gpu.yaml
#   GPU host:  set -a; . deploy/hosts/gpu-host.env; set +a; nirtrack launch deploy/deployments/or-gpu.yaml
# NIRTRACK_ROLE picks the services of the host. NIRTRACK_DDS_PEERS (the
# address of every host, the same list on both) makes every participant
# discover by unicast to those hosts, not by multicast; Fast DDS 2.9's
# discovery server does not work with DDS Security. Real cameras: replace the
# sim and set the captures' --camera to the cameras' serials (docs/cameras.md).
# tests/integration/multi_host.sh runs this file in two network namespaces.
name: or-gpu
domain: ${NIRTRACK_DOMAIN:-0}
working_dir: ${NIRTRACK_ROOT:-../..}
log_dir: ${NIRTRACK_RUN_DIR:-/tmp/nirtrack-or-gpu}/logs-${NIRTRACK_ROLE:-all}
bin_dirs: [build/services, build/examples]
env:
  FASTRTPS_DEFAULT_PROFILES_FILE: ${NIRTRACK_PROFILES:-deploy/dds/profiles.xml}
  NIRTRACK_SECURITY_DIR: ${NIRTRACK_SECURITY_DIR:-/etc/nirtrack/security}
  NIRTRACK_DDS_PEERS: ${NIRTRACK_DDS_PEERS}
requires:
  - path: ${NIRTRACK_SECURITY_DIR:-/etc/nirtrack/security}/permissions.p7s
    what: the DDS Security folder, the same on every host,
    setup: deploy/security/make-security.sh ${NIRTRACK_SECURITY_DIR:-/etc/nirtrack/security}, then copy it to every host
  - path: ${NIRTRACK_CALIBRATION_DIR:-/var/lib/nirtrack/calibration}/current/world_T_nir.yaml
    what: the calibration, by the board and robot workflows,
    setup: nirtrack-calibrate board and robot (docs/calibration.md); on the bench deploy/calibrate-bench.sh ${NIRTRACK_CALIBRATION_DIR:-/var/lib/nirtrack/calibration}
    roles: [or]
restart: {policy: on-failure, backoff_initial_s: 0.5, backoff_max_s: 30, stable_after_s: 30}
stop_timeout_s: 8
services:
  # --- OR host -------------------------------------------------------------
  - name: sim
    roles: [or]
    exec: nirtrack-sim
    args: [--config, deploy/scenarios/paper-10mm.yaml, --output-dir, "${NIRTRACK_RUN_DIR:-/tmp/nirtrack-or-gpu}/bench",
           --set, sim.nir_serial=ORGPU-NIR, --set, sim.plenoptic_serial=ORGPU-PLEN]
  - name: calibrate
    roles: [or]
    exec: nirtrack-calibrate
    args: [serve, --dir, "${NIRTRACK_CALIBRATION_DIR:-/var/lib/nirtrack/calibration}"]
    restart: always
  - name: capture-nir
    roles: [or]
    exec: nirtrack-capture
    args: [--camera, ORGPU-NIR]
    start_after: [sim]
    start_delay_s: 1.5
  - name: capture-plenoptic
    roles: [or]
    exec: nirtrack-capture
    args: [--camera, ORGPU-PLEN, --name, plenoptic, --topic, plenoptic/raw, --set, camera.frame_rate_hz=5,
           --exposure, "20000", --gain, "10"]
    start_after: [sim]
    start_delay_s: 1.5
  - name: track
    roles: [or]
    exec: nirtrack-track
    args: [--tools, "${NIRTRACK_RUN_DIR:-/tmp/nirtrack-or-gpu}/bench/fixture.yaml"]
    start_after: [sim, calibrate]
    start_delay_s: 1.0
  - name: record
    roles: [or]
    exec: nirtrack-record
    args: [--out, "${NIRTRACK_RUN_DIR:-/tmp/nirtrack-or-gpu}/run.mcap", --set, "record.exclude_topics=[plenoptic/raw]"]
    restart: always
  # The example robot controller: plain Fast DDS, not a nirtrack service, so it
  # takes its identity from the profiles file that make-security.sh made for it
  # and discovers the OR host's services by multicast on this host.
  - name: robot
    roles: [or]
    exec: nirtrack-robot-client
    nirtrack: false
    args: [--domain, "${NIRTRACK_DOMAIN:-0}", --print-ms, "1000"]
    env: {FASTRTPS_DEFAULT_PROFILES_FILE: "${NIRTRACK_SECURITY_DIR:-/etc/nirtrack/security}/profiles/robot.xml"}
  # --- GPU host ------------------------------------------------------------
  - name: depth
    roles: [gpu]
    exec: nirtrack-depth
    args: [--mode, targeted, --set, "depth.backend=${NIRTRACK_DEPTH_BACKEND:-auto}"]
