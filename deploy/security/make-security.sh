#!/usr/bin/env bash
# Makes everything DDS Security needs for a nirtrack domain, with openssl:
#   DIR/ca.pem, DIR/ca.key        the project CA (identity and permissions CA; keep ca.key offline)
#   DIR/identities/NAME.pem|.key  one certificate (CN=NAME, O=nirtrack) and key per identity
#   DIR/governance.xml, .p7s      every participant authenticated (no unauthenticated joins),
#                                 read and write access control on every topic, discovery
#                                 and liveliness encrypted, data protected as --protection says
#   DIR/permissions.xml, .p7s     what each identity may publish (below); every identity may
#                                 subscribe to every topic; anything else is denied
#   DIR/profiles/NAME.xml         a Fast DDS profiles file with NAME's security properties, for
#                                 programs that use plain Fast DDS (FASTRTPS_DEFAULT_PROFILES_FILE)
# The .p7s files are the XML signed by the CA (S/MIME), as Fast DDS's
# builtin.Access-Permissions plugin reads them. A service uses DIR with
# dds.security_dir (or $NIRTRACK_SECURITY_DIR) under the identity
# dds.security_identity (default: its instance name); docs/security.md.
#
#   deploy/security/make-security.sh DIR [--protection none|encrypt] [--days N] [IDENTITY...]
#     --protection none (default): authentication and access control; discovery and liveliness
#                  encrypted; topic data in clear. encrypt: topic data and metadata AES-GCM
#                  encrypted too (costs CPU on the image streams; docs/security.md).
#
# Identities (default: the services of deploy/deployments and the usual clients) and what
# they may publish, by name:
#   sim*          the bench: nir/image, plenoptic/raw, plenoptic/description, plenoptic/depth (oracle), sim/*
#   capture*      nir/image, plenoptic/raw
#   depth*        plenoptic/depth, plenoptic/points, plenoptic/total_focus
#   calibrate*    calibration/*, plenoptic/description
#   track*        tracking/markers, tracking/tools, tracking/depth_requests
#   console*, operator*   tracking/commands, camera/control (the only ones that may command)
#   replay*       every topic (offline domains only)
#   probe*        nirtrack-probe/* (nirtrack-probe's test traffic, on topics of its own)
#   anything else (record, igtl, robot, monitor, ...): nothing but its own system/status
# Every identity may publish system/status. Adding an identity later: run again with the same
# DIR (the CA is kept; permissions are rewritten and re-signed for the whole list given).
set -euo pipefail
case "${1:-}" in
  -h|--help|"") sed -n '2,/^set -euo/p' "$0" | sed '$d' | sed 's/^# \{0,1\}//'; [[ -n "${1:-}" ]]; exit $? ;;
  --version) echo "$(basename "$0") (nirtrack $(cat "$(dirname "$0")/../../VERSION" 2>/dev/null || echo unknown))"; exit 0 ;;
esac
dir=$1; shift
protection=none days=3650 ids=()
while [[ $# -gt 0 ]]; do
  case "$1" in
    --protection) protection=${2:-}; shift 2 ;;
    --days) days=${2:-}; shift 2 ;;
    -*) echo "make-security: unknown option '$1' (see --help)" >&2; exit 2 ;;
    *) ids+=("$1"); shift ;;
  esac
done
# (SIGN, integrity without secrecy, is left out: with Fast DDS 2.9.1 a signed command
# sample failed to decode at the tracker; docs/security.md.)
case "$protection" in none) kind=NONE ;; encrypt) kind=ENCRYPT ;;
  *) echo "make-security: --protection must be none or encrypt" >&2; exit 2 ;; esac
[[ ${#ids[@]} -gt 0 ]] || ids=(sim capture-nir capture-plenoptic depth calibrate track record console igtl robot monitor operator probe)
for id in "${ids[@]}"; do
  [[ "$id" =~ ^[A-Za-z0-9_-]{1,60}$ ]] || { echo "make-security: identity '$id' is not 1-60 letters, digits, '-' or '_'" >&2; exit 2; }
done
command -v openssl >/dev/null || { echo "make-security: openssl not found" >&2; exit 1; }
mkdir -p "$dir/identities"
chmod 700 "$dir" "$dir/identities"
quiet() { "$@" >/dev/null 2>"$dir/.openssl.err" || { echo "make-security: ${*:1:3}...: $(cat "$dir/.openssl.err")" >&2; exit 1; }; }
if [[ ! -f "$dir/ca.pem" ]]; then
  quiet openssl ecparam -name prime256v1 -genkey -noout -out "$dir/ca.key"
  chmod 600 "$dir/ca.key"
  quiet openssl req -x509 -new -key "$dir/ca.key" -sha256 -days "$days" -subj "/O=nirtrack/CN=nirtrack CA" -out "$dir/ca.pem"
  echo "make-security: new CA $dir/ca.pem"
fi
for id in "${ids[@]}"; do
  crt="$dir/identities/$id.pem" key="$dir/identities/$id.key"
  [[ -f "$crt" && -f "$key" ]] && continue
  quiet openssl ecparam -name prime256v1 -genkey -noout -out "$key"
  chmod 600 "$key"
  quiet openssl req -new -key "$key" -subj "/O=nirtrack/CN=$id" -out "$dir/identities/$id.csr"
  quiet openssl x509 -req -in "$dir/identities/$id.csr" -CA "$dir/ca.pem" -CAkey "$dir/ca.key" -CAcreateserial \
    -sha256 -days "$days" -out "$crt"
  rm -f "$dir/identities/$id.csr"
done
rm -f "$dir/.openssl.err"

cat >"$dir/governance.xml" <<XML
<?xml version="1.0" encoding="UTF-8"?>
<!-- nirtrack DDS Security governance (deploy/security/make-security.sh, protection: $protection) -->
<dds xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance"
     xsi:noNamespaceSchemaLocation="http://www.omg.org/spec/DDS-SECURITY/20170901/omg_shared_ca_governance.xsd">
  <domain_access_rules>
    <domain_rule>
      <domains><id_range><min>0</min><max>232</max></id_range></domains>
      <allow_unauthenticated_participants>false</allow_unauthenticated_participants>
      <enable_join_access_control>true</enable_join_access_control>
      <discovery_protection_kind>ENCRYPT</discovery_protection_kind>
      <liveliness_protection_kind>ENCRYPT</liveliness_protection_kind>
      <rtps_protection_kind>NONE</rtps_protection_kind>
      <topic_access_rules>
        <topic_rule>
          <topic_expression>*</topic_expression>
          <enable_discovery_protection>true</enable_discovery_protection>
          <enable_liveliness_protection>true</enable_liveliness_protection>
          <enable_read_access_control>true</enable_read_access_control>
          <enable_write_access_control>true</enable_write_access_control>
          <metadata_protection_kind>$kind</metadata_protection_kind>
          <data_protection_kind>$kind</data_protection_kind>
        </topic_rule>
      </topic_access_rules>
    </domain_rule>
  </domain_access_rules>
</dds>
XML

topics_for() {  # the topics IDENTITY may publish, one per line (DDS names)
  local id=$1
  echo "nirtrack/system/status"
  case "$id" in
    sim*) printf '%s\n' nirtrack/nir/image nirtrack/plenoptic/raw nirtrack/plenoptic/description nirtrack/plenoptic/depth 'nirtrack/sim/*' ;;
    capture*) printf '%s\n' nirtrack/nir/image nirtrack/plenoptic/raw ;;
    depth*) printf '%s\n' nirtrack/plenoptic/depth nirtrack/plenoptic/points nirtrack/plenoptic/total_focus ;;
    calibrate*) printf '%s\n' 'nirtrack/calibration/*' nirtrack/plenoptic/description ;;
    track*) printf '%s\n' nirtrack/tracking/markers nirtrack/tracking/tools nirtrack/tracking/depth_requests ;;
    console*|operator*) printf '%s\n' nirtrack/tracking/commands nirtrack/camera/control ;;
    replay*) echo '*' ;;
    probe*) echo 'nirtrack-probe/*' ;;
  esac
}
{
  echo '<?xml version="1.0" encoding="UTF-8"?>'
  echo "<!-- nirtrack DDS Security permissions (deploy/security/make-security.sh): publish rights by identity -->"
  echo '<dds xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance"'
  echo '     xsi:noNamespaceSchemaLocation="http://www.omg.org/spec/DDS-SECURITY/20170901/omg_shared_ca_permissions.xsd">'
  echo '  <permissions>'
  now=$(date -u +%Y-%m-%dT%H:%M:%S)
  until=$(date -u -d "+$days days" +%Y-%m-%dT%H:%M:%S)
  for id in "${ids[@]}"; do
    echo "    <grant name=\"$id\">"
    echo "      <subject_name>CN=$id,O=nirtrack</subject_name>"
    echo "      <validity><not_before>$now</not_before><not_after>$until</not_after></validity>"
    echo '      <allow_rule>'
    echo '        <domains><id_range><min>0</min><max>232</max></id_range></domains>'
    echo '        <publish><topics>'
    while read -r t; do echo "          <topic>$t</topic>"; done < <(topics_for "$id")
    echo '        </topics></publish>'
    echo '        <subscribe><topics><topic>*</topic></topics></subscribe>'
    echo '      </allow_rule>'
    echo '      <default>DENY</default>'
    echo '    </grant>'
  done
  echo '  </permissions>'
  echo '</dds>'
} >"$dir/permissions.xml"
for f in governance permissions; do
  openssl smime -sign -in "$dir/$f.xml" -text -out "$dir/$f.p7s" -signer "$dir/ca.pem" -inkey "$dir/ca.key" 2>"$dir/.openssl.err" \
    || { echo "make-security: signing $f.xml: $(cat "$dir/.openssl.err")" >&2; exit 1; }
done
rm -f "$dir/.openssl.err"
# For programs that use plain Fast DDS (the example robot client, a lab's own
# tools): a profiles file per identity whose default participant profile
# carries the security properties: FASTRTPS_DEFAULT_PROFILES_FILE=DIR/profiles/NAME.xml.
mkdir -p "$dir/profiles"
abs=$(cd "$dir" && pwd)
for id in "${ids[@]}"; do
  cat >"$dir/profiles/$id.xml" <<XML
<?xml version="1.0" encoding="UTF-8"?>
<!-- DDS Security for identity '$id' (deploy/security/make-security.sh), for plain Fast DDS programs:
     FASTRTPS_DEFAULT_PROFILES_FILE=$abs/profiles/$id.xml -->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <participant profile_name="nirtrack.secure.$id" is_default_profile="true">
      <rtps>
        <propertiesPolicy>
          <properties>
            <property><name>dds.sec.auth.plugin</name><value>builtin.PKI-DH</value></property>
            <property><name>dds.sec.auth.builtin.PKI-DH.identity_ca</name><value>file://$abs/ca.pem</value></property>
            <property><name>dds.sec.auth.builtin.PKI-DH.identity_certificate</name><value>file://$abs/identities/$id.pem</value></property>
            <property><name>dds.sec.auth.builtin.PKI-DH.private_key</name><value>file://$abs/identities/$id.key</value></property>
            <property><name>dds.sec.access.plugin</name><value>builtin.Access-Permissions</value></property>
            <property><name>dds.sec.access.builtin.Access-Permissions.permissions_ca</name><value>file://$abs/ca.pem</value></property>
            <property><name>dds.sec.access.builtin.Access-Permissions.governance</name><value>file://$abs/governance.p7s</value></property>
            <property><name>dds.sec.access.builtin.Access-Permissions.permissions</name><value>file://$abs/permissions.p7s</value></property>
            <property><name>dds.sec.crypto.plugin</name><value>builtin.AES-GCM-GMAC</value></property>
          </properties>
        </propertiesPolicy>
      </rtps>
    </participant>
  </profiles>
</dds>
XML
done
echo "make-security: $dir: ${#ids[@]} identities (${ids[*]}), data protection $protection"
