# The whole pipeline on the virtual bench, on one host, under `nirtrack launch`:
#   build/services/cli/nirtrack launch deploy/deployments/bench-one-host.yaml
# (as root once: deploy/bench-network.sh, for the bench cameras' loopback
# addresses). Ctrl-C stops everything in reverse order. Logs and the state
# file: $NIRTRACK_RUN_DIR/logs (default /tmp/nirtrack-bench/logs); the
# recording: $NIRTRACK_RUN_DIR/run.mcap.
name: bench-one-host
domain: ${NIRTRACK_DOMAIN:-0}
working_dir: ../..                      # the repository: paths below are relative to it
log_dir: ${NIRTRACK_RUN_DIR:-/tmp/nirtrack-bench}/logs
bin_dirs: [build/services, build/examples]
env:
  FASTRTPS_DEFAULT_PROFILES_FILE: deploy/dds/profiles.xml
restart: {policy: on-failure, backoff_initial_s: 0.5, backoff_max_s: 30, stable_after_s: 30}
stop_timeout_s: 8
services:
  - name: sim
    exec: nirtrack-sim
    args: [--config, deploy/scenarios/paper-10mm.yaml, --output-dir, "${NIRTRACK_RUN_DIR:-/tmp/nirtrack-bench}/bench",
           --set, sim.nir_serial=LAUNCH-NIR, --set, sim.plenoptic_serial=LAUNCH-PLEN]
  - name: capture-nir
    exec: nirtrack-capture
    args: [--camera, LAUNCH-NIR]
    start_after: [sim]
    start_delay_s: 1.5
  - name: capture-plenoptic
    exec: nirtrack-capture
    args: [--camera, LAUNCH-PLEN, --name, plenoptic, --topic, plenoptic/raw, --set, camera.frame_rate_hz=5,
           --exposure, "20000", --gain, "10"]
    start_after: [sim]
    start_delay_s: 1.5
  - name: depth
    exec: nirtrack-depth
    args: [--mode, targeted]
  - name: track
    exec: nirtrack-track
    args: [--tools, "${NIRTRACK_RUN_DIR:-/tmp/nirtrack-bench}/bench/fixture.yaml",
           --set, "calibration.files=[${NIRTRACK_RUN_DIR:-/tmp/nirtrack-bench}/bench/calibration/nir.yaml,${NIRTRACK_RUN_DIR:-/tmp/nirtrack-bench}/bench/calibration/nir_T_plenoptic.yaml,${NIRTRACK_RUN_DIR:-/tmp/nirtrack-bench}/bench/calibration/world_T_nir.yaml]"]
    start_after: [sim]
    start_delay_s: 1.0
  - name: record
    exec: nirtrack-record
    args: [--out, "${NIRTRACK_RUN_DIR:-/tmp/nirtrack-bench}/run.mcap", --set, "record.exclude_topics=[plenoptic/raw]"]
    restart: always
  - name: console
    exec: nirtrack-console
    args: [--token-file, "${NIRTRACK_RUN_DIR:-/tmp/nirtrack-bench}/console.token"]
