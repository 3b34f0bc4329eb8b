#!/usr/bin/env bash
# DDS Security material for the robot + workstation deployment (Fast DDS built-in plugins:
# DDS:Auth:PKI-DH, DDS:Access:Permissions, DDS:Crypto:AES-GCM-GMAC).
#
#   deploy/security/make-security.sh OUTDIR
#
# Creates, with OpenSSL:
#   OUTDIR/ca/ca.key, ca.pem          project CA (ECDSA prime256v1), both identity CA and
#                                     permissions CA. ca.key stays on the machine that runs
#                                     this script; copy only the host folders.
#   OUTDIR/governance.xml             domain governance (unsigned source)
#   OUTDIR/<host>/                    one folder per host (robot, workstation), what a service
#                                     needs (TERRAIN_DDS_SECURITY=OUTDIR/<host> or --security):
#       identity_ca.pem, permissions_ca.pem   the CA certificate
#       cert.pem, key.pem                     the host's certificate and private key
#       governance.p7s                        governance, S/MIME-signed by the CA
#       permissions.xml, permissions.p7s      the host's permissions, unsigned and signed
#
# Idempotent: an existing CA, host key and certificate are kept (a certificate is re-issued only
# when it is missing, does not verify against the CA or has another subject); the governance and
# permissions documents are regenerated from the table below and re-signed on every run.
#
# Environment: TERRAIN_SECURITY_ORG (default "terrain"): the O= of every subject;
# TERRAIN_SECURITY_DAYS (default 3650): validity of new certificates [days];
# TERRAIN_SECURITY_RTPS_PROTECTION (NONE | SIGN | ENCRYPT, default NONE): protection of whole
# RTPS messages on top of the per-submessage and payload encryption every topic gets. Not
# ENCRYPT by default: with it, Fast DDS 2.9.1 aborts a process whose writer is streaming large
# samples when a matched reader's participant leaves (assertion `receiving_list.size() > 0' in
# SecurityManager::encode_rtps_message; about every second time in security_test's reproduction).
set -euo pipefail

if [[ $# -ne 1 || "$1" == -* ]]; then
  echo "usage: $0 OUTDIR" >&2
  exit 2
fi
command -v openssl >/dev/null || { echo "$0: openssl not found (apt-get install openssl)" >&2; exit 1; }

OUT=$1
ORG=${TERRAIN_SECURITY_ORG:-terrain}
DAYS=${TERRAIN_SECURITY_DAYS:-3650}
HOSTS=(robot workstation)
RTPS_PROTECTION=${TERRAIN_SECURITY_RTPS_PROTECTION:-NONE}
case "$RTPS_PROTECTION" in
  NONE | SIGN | ENCRYPT) ;;
  *) echo "$0: TERRAIN_SECURITY_RTPS_PROTECTION must be NONE, SIGN or ENCRYPT, not '$RTPS_PROTECTION'" >&2; exit 2 ;;
esac

# ---------------------------------------------------------------------------------------------
# Who may do what: the one source of truth for both permissions documents.
# Columns: topic, then one column per host in the order of HOSTS:
#   P = publish and subscribe, S = subscribe only, - = neither.
# Robot: terrain-ingest, terrain-pose-bridge, terrain-octree (frames, poses, octree outputs);
# it reads the labels, tiles and plans that come back. Workstation: terrain-classifier,
# terrain-grid, terrain-planner, `terrain request` / `terrain status` / the recorder.
# Every topic of common/transport/include/terrain/transport/topics.h must appear here (the
# security integration test checks it).
TABLE='
terrain/frames              P  S
terrain/camera_pose         P  S
terrain/block_features      P  S
terrain/voxel_columns       P  S
terrain/block_labels        S  P
terrain/grid_tiles          S  P
terrain/grid_query_request  -  P
terrain/grid_query_reply    -  P
terrain/plan_request        -  P
terrain/plan_cancel         -  P
terrain/plan_result         S  P
terrain/plan_progress       S  P
terrain/heartbeat           P  P
'
# DDS domains the permissions grant (the governance covers the same range).
DOMAIN_MIN=0
DOMAIN_MAX=232
# ---------------------------------------------------------------------------------------------

mkdir -p "$OUT/ca"
OUT=$(cd "$OUT" && pwd)
CA_KEY=$OUT/ca/ca.key
CA_CERT=$OUT/ca/ca.pem

subject_of() {  # RFC 2253 subject of a certificate (the form the permissions document uses)
  openssl x509 -in "$1" -noout -subject -nameopt RFC2253 | sed 's/^subject=//'
}

# --- the CA --------------------------------------------------------------------------------------
if [[ ! -s "$CA_KEY" || ! -s "$CA_CERT" ]]; then
  echo "creating the project CA in $OUT/ca"
  (umask 077 && openssl genpkey -algorithm EC -pkeyopt ec_paramgen_curve:prime256v1 -out "$CA_KEY")
  openssl req -x509 -new -key "$CA_KEY" -sha256 -days "$DAYS" \
    -subj "/C=PL/O=$ORG/CN=$ORG DDS CA" \
    -addext "basicConstraints=critical,CA:TRUE" \
    -addext "keyUsage=critical,keyCertSign,cRLSign,digitalSignature" \
    -out "$CA_CERT" 2>/dev/null
else
  echo "keeping the project CA in $OUT/ca"
fi
# The CA signs the S/MIME documents itself: OpenSSL (and so Fast DDS) refuse a signer whose key
# usage lacks digitalSignature ("unsuitable certificate purpose").
if ! openssl x509 -in "$CA_CERT" -noout -ext keyUsage 2>/dev/null | grep -q "Digital Signature"; then
  echo "$0: $CA_CERT cannot sign documents (no digitalSignature key usage); move $OUT/ca away and run again" >&2
  exit 1
fi

# --- governance ----------------------------------------------------------------------------------
cat > "$OUT/governance.xml" <<EOF
<?xml version="1.0" encoding="UTF-8"?>
<!-- Generated by deploy/security/make-security.sh: every participant must authenticate with a
     certificate of the project CA; discovery and liveliness are encrypted; every topic's
     submessages and data are encrypted and its readers/writers are checked against the
     permissions; whole RTPS messages: $RTPS_PROTECTION (see the script). -->
<dds xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance"
     xsi:noNamespaceSchemaLocation="http://www.omg.org/spec/DDS-SECURITY/20170901/omg_shared_ca_governance.xsd">
  <domain_access_rules>
    <domain_rule>
      <domains>
        <id_range><min>$DOMAIN_MIN</min><max>$DOMAIN_MAX</max></id_range>
      </domains>
      <allow_unauthenticated_participants>false</allow_unauthenticated_participants>
      <enable_join_access_control>true</enable_join_access_control>
      <discovery_protection_kind>ENCRYPT</discovery_protection_kind>
      <liveliness_protection_kind>ENCRYPT</liveliness_protection_kind>
      <rtps_protection_kind>$RTPS_PROTECTION</rtps_protection_kind>
      <topic_access_rules>
        <topic_rule>
          <topic_expression>*</topic_expression>
          <enable_discovery_protection>true</enable_discovery_protection>
          <enable_liveliness_protection>true</enable_liveliness_protection>
          <enable_read_access_control>true</enable_read_access_control>
          <enable_write_access_control>true</enable_write_access_control>
          <metadata_protection_kind>ENCRYPT</metadata_protection_kind>
          <data_protection_kind>ENCRYPT</data_protection_kind>
        </topic_rule>
      </topic_access_rules>
    </domain_rule>
  </domain_access_rules>
</dds>
EOF

sign() {  # S/MIME signature by the CA, text mode (what Fast DDS's PKCS7_verify expects), checked
  openssl smime -sign -text -in "$1" -out "$2" -signer "$CA_CERT" -inkey "$CA_KEY"
  openssl smime -verify -text -in "$2" -CAfile "$CA_CERT" -out /dev/null 2>/dev/null ||
    { echo "$0: the signature of $2 does not verify against $CA_CERT" >&2; exit 1; }
}

topics_xml() {  # topics_xml COLUMN LETTERS...: <topic> lines of the rows whose COLUMN is one of LETTERS
  local column=$1
  shift
  local letters="$*"
  echo "$TABLE" | awk -v c="$column" -v l="$letters" '
    NF > 0 { if (index(" " l " ", " " $c " ") > 0) printf "              <topic>%s</topic>\n", $1 }'
}

# --- per host ------------------------------------------------------------------------------------
column=1
for host in "${HOSTS[@]}"; do
  column=$((column + 1))
  dir=$OUT/$host
  mkdir -p "$dir"
  key=$dir/key.pem
  cert=$dir/cert.pem
  want_subject="CN=$host,O=$ORG,C=PL"
  if [[ ! -s "$key" ]]; then
    echo "creating the $host key"
    (umask 077 && openssl genpkey -algorithm EC -pkeyopt ec_paramgen_curve:prime256v1 -out "$key")
    rm -f "$cert"
  fi
  if [[ -s "$cert" ]] && openssl verify -CAfile "$CA_CERT" "$cert" >/dev/null 2>&1 &&
     [[ "$(subject_of "$cert")" == "$want_subject" ]] &&
     [[ "$(openssl x509 -in "$cert" -noout -pubkey)" == "$(openssl pkey -in "$key" -pubout)" ]]; then
    echo "keeping the $host certificate"
  else
    echo "issuing the $host certificate ($want_subject)"
    csr=$(mktemp)
    ext=$(mktemp)
    printf 'basicConstraints=critical,CA:FALSE\nkeyUsage=critical,digitalSignature,keyAgreement\n' > "$ext"
    openssl req -new -key "$key" -subj "/C=PL/O=$ORG/CN=$host" -out "$csr"
    openssl x509 -req -in "$csr" -CA "$CA_CERT" -CAkey "$CA_KEY" -sha256 -days "$DAYS" \
      -set_serial "0x$(openssl rand -hex 8)" -extfile "$ext" -out "$cert" 2>/dev/null
    rm -f "$csr" "$ext"
  fi
  cp "$CA_CERT" "$dir/identity_ca.pem"
  cp "$CA_CERT" "$dir/permissions_ca.pem"

  # The grant is valid as long as the host certificate.
  not_before=$(date -u -d "$(openssl x509 -in "$cert" -noout -startdate | sed 's/^notBefore=//')" +%Y-%m-%dT%H:%M:%S)
  not_after=$(date -u -d "$(openssl x509 -in "$cert" -noout -enddate | sed 's/^notAfter=//')" +%Y-%m-%dT%H:%M:%S)
  publish=$(topics_xml "$column" P)
  subscribe=$(topics_xml "$column" P S)
  cat > "$dir/permissions.xml" <<EOF
<?xml version="1.0" encoding="UTF-8"?>
<!-- Generated by deploy/security/make-security.sh from its topic table: what $host may do. -->
<dds xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance"
     xsi:noNamespaceSchemaLocation="http://www.omg.org/spec/DDS-SECURITY/20170901/omg_shared_ca_permissions.xsd">
  <permissions>
    <grant name="${host}_grant">
      <subject_name>$(subject_of "$cert")</subject_name>
      <validity>
        <not_before>$not_before</not_before>
        <not_after>$not_after</not_after>
      </validity>
      <allow_rule>
        <domains>
          <id_range><min>$DOMAIN_MIN</min><max>$DOMAIN_MAX</max></id_range>
        </domains>
        <publish>
          <topics>
$publish
          </topics>
        </publish>
        <subscribe>
          <topics>
$subscribe
          </topics>
        </subscribe>
      </allow_rule>
      <default>DENY</default>
    </grant>
  </permissions>
</dds>
EOF
  sign "$OUT/governance.xml" "$dir/governance.p7s"
  sign "$dir/permissions.xml" "$dir/permissions.p7s"
  chmod 600 "$key"
  echo "$host: $dir"
done
echo "done: run a service with TERRAIN_DDS_SECURITY=$OUT/<host> (or --security $OUT/<host>)"
