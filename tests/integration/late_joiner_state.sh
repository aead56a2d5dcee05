# A state topic (calibration/registration, TRANSIENT_LOCAL) is delivered to a
# reader that starts after the sample was published.
source "$(dirname "$0")/lib.sh"
start pub "$PROBE" --mode publish --domain "$DOMAIN" --instance pub --set probe.image_rate_hz=0 \
  --set probe.marker_rate_hz=0 --set probe.registration=nir_T_plenoptic
sleep 2  # published long before the reader exists
# Several late joiners one after the other: each gets the sample (Fast DDS
# data-sharing, which the profiles turn off, broke exactly this).
for i in 1 2 3; do
"$PROBE" --mode subscribe --domain "$DOMAIN" --instance late --set probe.image_rate_hz=0 \
  --set probe.marker_rate_hz=0 --set probe.expect_registration=true --set probe.wait_timeout_s=10 \
  --report "$WORK/report.json" >"$WORK/late.log" 2>&1 || fail "late joiner got nothing"
[[ $(json "$WORK/report.json" 'd["registration"]') == nir_T_plenoptic ]] || fail "wrong registration (joiner $i)"
done
echo PASS
