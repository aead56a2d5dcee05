# The whole pipeline on the virtual bench, on one host, under `nirtrack launch`,
# with DDS Security and a calibration that nirtrack-calibrate made. Setup, once
# (docs/deployment.md, "Layout 1: the bench on one host"):
#   deploy/bench-network.sh                                     as root: the bench cameras' loopback addresses
#   deploy/security/make-security.sh /etc/nirtrack/security     the CA, identities and permissions
#   deploy/calibrate-bench.sh /var/lib/nirtrack/bench-calibration   nirtrack-calibrate's board and robot
#                                                               workflows on the bench (~4 min)
# Then:
#   build/services/cli/nirtrack launch deploy/deployments/bench-one-host.yaml
# NIRTRACK_SECURITY_DIR and NIRTRACK_CALIBRATION_DIR name other folders. Ctrl-C
# stops everything in reverse order. Logs and the state file:
# $NIRTRACK_RUN_DIR/logs (default /tmp/nirtrack-bench/logs); the recording:
# $NIRTRACK_RUN_DIR/run.mcap. To read the topics from a shell, give the CLI the
# same folder and discovery: NIRTRACK_SECURITY_DIR=/etc/nirtrack/security
# NIRTRACK_DDS_PEERS=127.0.0.1 nirtrack echo tracking/markers (identity 'monitor'). The tracker and the depth service take the calibration
# from nirtrack-calibrate serve; nothing here reads the bench's true calibration.
name: bench-one-host
domain: ${NIRTRACK_DOMAIN:-0}
working_dir: ../..                      # the repository: paths below are relative to it
log_dir: ${NIRTRACK_RUN_DIR:-/tmp/nirtrack-bench}/logs
bin_dirs: [build/services, build/examples]
env:
  FASTRTPS_DEFAULT_PROFILES_FILE: deploy/dds/profiles.xml
  NIRTRACK_SECURITY_DIR: ${NIRTRACK_SECURITY_DIR:-/etc/nirtrack/security}
  # Discovery by unicast on this host, no multicast: with DDS Security, Fast DDS 2.9.1 sometimes
  # never matches a pair of participants that it discovers by multicast and unicast at once
  # (docs/deployment.md, "Discovery across hosts").
  NIRTRACK_DDS_PEERS: ${NIRTRACK_DDS_PEERS:-127.0.0.1}
requires:
  - path: ${NIRTRACK_SECURITY_DIR:-/etc/nirtrack/security}/permissions.p7s
    what: the DDS Security folder
    setup: deploy/security/make-security.sh ${NIRTRACK_SECURITY_DIR:-/etc/nirtrack/security}
  - path: ${NIRTRACK_CALIBRATION_DIR:-/var/lib/nirtrack/bench-calibration}/current/world_T_nir.yaml
    what: the bench's calibration, by the board and robot workflows,
    setup: deploy/calibrate-bench.sh ${NIRTRACK_CALIBRATION_DIR:-/var/lib/nirtrack/bench-calibration}
restart: {policy: on-failure, backoff_initial_s: 0.5, backoff_max_s: 30, stable_after_s: 30}
stop_timeout_s: 8
services:
  - name: sim
    exec: nirtrack-sim
    args: [--config, deploy/scenarios/paper-10mm.yaml, --output-dir, "${NIRTRACK_RUN_DIR:-/tmp/nirtrack-bench}/bench",
           --set, sim.nir_serial=LAUNCH-NIR, --set, sim.plenoptic_serial=LAUNCH-PLEN]
  - name: calibrate
    exec: nirtrack-calibrate
    args: [serve, --dir, "${NIRTRACK_CALIBRATION_DIR:-/var/lib/nirtrack/bench-calibration}"]
    restart: always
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
    start_after: [calibrate]
  # The fixture's marker layout (its drawing); the calibration comes from the calibrate service.
  - name: track
    exec: nirtrack-track
    args: [--tools, "${NIRTRACK_RUN_DIR:-/tmp/nirtrack-bench}/bench/fixture.yaml"]
    start_after: [sim, calibrate]
    start_delay_s: 1.0
  - name: record
    exec: nirtrack-record
    args: [--out, "${NIRTRACK_RUN_DIR:-/tmp/nirtrack-bench}/run.mcap", --set, "record.exclude_topics=[plenoptic/raw]"]
    restart: always
  - name: console
    exec: nirtrack-console
    args: [--token-file, "${NIRTRACK_RUN_DIR:-/tmp/nirtrack-bench}/console.token"]
