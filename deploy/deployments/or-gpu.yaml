# Two hosts: the OR host (cameras, tracking, recording, operator console, the
# discovery server) and a GPU host (plenoptic depth). Run on each host, with
# its environment file (deploy/hosts/*.env):
#   OR host:   set -a; . deploy/hosts/or-host.env;  set +a; nirtrack launch deploy/deployments/or-gpu.yaml
#   GPU host:  set -a; . deploy/hosts/gpu-host.env; set +a; nirtrack launch deploy/deployments/or-gpu.yaml
# NIRTRACK_ROLE picks the services of the host; NIRTRACK_DISCOVERY_SERVERS
# (OR_HOST_IP:11811) makes every participant discover through the discovery
# server instead of multicast. Real cameras: replace the sim and set the
# captures' --camera to the cameras' serials (docs/cameras.md).
# tests/integration/multi_host.sh runs this file in two network namespaces.
name: or-gpu
domain: ${NIRTRACK_DOMAIN:-0}
working_dir: ${NIRTRACK_ROOT:-../..}
log_dir: ${NIRTRACK_RUN_DIR:-/tmp/nirtrack-or-gpu}/logs-${NIRTRACK_ROLE:-all}
bin_dirs: [build/services, build/examples]
env:
  FASTRTPS_DEFAULT_PROFILES_FILE: ${NIRTRACK_PROFILES:-deploy/dds/profiles.xml}
restart: {policy: on-failure, backoff_initial_s: 0.5, backoff_max_s: 30, stable_after_s: 30}
stop_timeout_s: 8
services:
  # --- OR host -------------------------------------------------------------
  - name: discovery
    roles: [or]
    exec: fast-discovery-server
    args: [-i, "0", -l, "${OR_HOST_IP:-127.0.0.1}", -p, "11811"]
    restart: always
  - name: sim
    roles: [or]
    exec: nirtrack-sim
    args: [--config, deploy/scenarios/paper-10mm.yaml, --output-dir, "${NIRTRACK_RUN_DIR:-/tmp/nirtrack-or-gpu}/bench",
           --set, sim.nir_serial=ORGPU-NIR, --set, sim.plenoptic_serial=ORGPU-PLEN]
    start_after: [discovery]
    start_delay_s: 0.5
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
    args: [--tools, "${NIRTRACK_RUN_DIR:-/tmp/nirtrack-or-gpu}/bench/fixture.yaml",
           --set, "calibration.files=[${NIRTRACK_RUN_DIR:-/tmp/nirtrack-or-gpu}/bench/calibration/nir.yaml,${NIRTRACK_RUN_DIR:-/tmp/nirtrack-or-gpu}/bench/calibration/nir_T_plenoptic.yaml,${NIRTRACK_RUN_DIR:-/tmp/nirtrack-or-gpu}/bench/calibration/world_T_nir.yaml]"]
    start_after: [sim]
    start_delay_s: 1.0
  - name: record
    roles: [or]
    exec: nirtrack-record
    args: [--out, "${NIRTRACK_RUN_DIR:-/tmp/nirtrack-or-gpu}/run.mcap", --set, "record.exclude_topics=[plenoptic/raw]"]
    restart: always
    start_after: [discovery]
  # The example robot controller: plain Fast DDS, not a nirtrack service, so it
  # joins the discovery server through Fast DDS's own variable (a Fast DDS
  # feature, whatever its name says).
  - name: robot
    roles: [or]
    exec: nirtrack-robot-client
    nirtrack: false
    args: [--domain, "${NIRTRACK_DOMAIN:-0}", --print-ms, "1000"]
    env: {ROS_DISCOVERY_SERVER: "${OR_HOST_IP:-127.0.0.1}:11811"}
    start_after: [discovery]
  # --- GPU host ------------------------------------------------------------
  - name: depth
    roles: [gpu]
    exec: nirtrack-depth
    args: [--mode, targeted, --set, "depth.backend=${NIRTRACK_DEPTH_BACKEND:-auto}"]
