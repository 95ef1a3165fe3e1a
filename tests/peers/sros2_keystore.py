"""An SROS2 keystore made with openssl the way `ros2 security create_keystore` and
`create_enclave` lay one out: a CA (identity and permissions) under public/ and private/, the
signed governance document, and per enclave its key, identity certificate, the CA certificates,
and signed governance and permissions (enclaves/<name>/). Every topic is allowed to every
enclave; the governance admits no unauthenticated participant, checks every endpoint against
the permissions, and encrypts discovery and liveliness. Data and RTPS messages are not
protected: RustDDS 0.15 cannot protect a fragmented sample (a protected fragment outgrows its
fragment size: "DataFrag serializedData length=300 exceeds fragmentsInSubmessage=1 x
fragmentSize=256"), and clouds are fragmented. sros2's default governance asks for both.

Usage: sros2_keystore.py DIR ENCLAVE... (enclaves as absolute names, e.g. /preshape)."""

import pathlib
import shutil
import subprocess
import sys

GOVERNANCE = """<?xml version="1.0" encoding="UTF-8"?>
<dds xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance"
     xsi:noNamespaceSchemaLocation="http://www.omg.org/spec/DDS-SECURITY/20170901/omg_shared_ca_governance.xsd">
  <domain_access_rules>
    <domain_rule>
      <domains><id_range><min>0</min><max>230</max></id_range></domains>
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
          <metadata_protection_kind>NONE</metadata_protection_kind>
          <data_protection_kind>NONE</data_protection_kind>
        </topic_rule>
      </topic_access_rules>
    </domain_rule>
  </domain_access_rules>
</dds>
"""

PERMISSIONS = """<?xml version="1.0" encoding="UTF-8"?>
<dds xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance"
     xsi:noNamespaceSchemaLocation="http://www.omg.org/spec/DDS-Security/20170901/omg_shared_ca_permissions.xsd">
  <permissions>
    <grant name="{cn}">
      <subject_name>CN={cn}</subject_name>
      <validity><not_before>2020-01-01T00:00:00</not_before><not_after>2100-01-01T00:00:00</not_after></validity>
      <allow_rule>
        <domains><id_range><min>0</min><max>230</max></id_range></domains>
        <publish><topics><topic>*</topic></topics></publish>
        <subscribe><topics><topic>*</topic></topics></subscribe>
      </allow_rule>
      <default>DENY</default>
    </grant>
  </permissions>
</dds>
"""


def openssl(*args, cwd):
    subprocess.run(["openssl", *args], cwd=cwd, check=True, capture_output=True)


def sign(cwd, src, out, ca_cert, ca_key):
    openssl("smime", "-sign", "-text", "-in", src, "-out", out, "-signer", ca_cert, "-inkey", ca_key, cwd=cwd)


def make(root, enclaves):
    root = pathlib.Path(root)
    public, private, encl = root / "public", root / "private", root / "enclaves"
    for d in (public, private, encl):
        d.mkdir(parents=True, exist_ok=True)
    ca_key, ca_cert = private / "ca.key.pem", public / "ca.cert.pem"
    openssl("genpkey", "-algorithm", "EC", "-pkeyopt", "ec_paramgen_curve:P-256", "-out", str(ca_key), cwd=root)
    openssl("req", "-x509", "-new", "-key", str(ca_key), "-out", str(ca_cert), "-days", "3650",
            "-subj", "/CN=preshape_test_ca", "-addext", "basicConstraints=critical,CA:TRUE", cwd=root)
    for name in ("identity_ca", "permissions_ca"):
        shutil.copy(ca_cert, public / f"{name}.cert.pem")
        shutil.copy(ca_key, private / f"{name}.key.pem")
    (encl / "governance.xml").write_text(GOVERNANCE)
    sign(encl, "governance.xml", "governance.p7s", str(ca_cert), str(ca_key))
    for serial, enclave in enumerate(enclaves, start=2):
        d = encl / enclave.strip("/")
        d.mkdir(parents=True, exist_ok=True)
        cn = enclave.strip("/").replace("/", "_")
        openssl("genpkey", "-algorithm", "EC", "-pkeyopt", "ec_paramgen_curve:P-256", "-out", "key.pem", cwd=d)
        openssl("req", "-new", "-key", "key.pem", "-subj", f"/CN={cn}", "-out", "req.csr", cwd=d)
        openssl("x509", "-req", "-in", "req.csr", "-CA", str(ca_cert), "-CAkey", str(ca_key), "-set_serial",
                str(serial), "-days", "3650", "-out", "cert.pem", cwd=d)
        (d / "req.csr").unlink()
        shutil.copy(public / "identity_ca.cert.pem", d / "identity_ca.cert.pem")
        shutil.copy(public / "permissions_ca.cert.pem", d / "permissions_ca.cert.pem")
        shutil.copy(encl / "governance.p7s", d / "governance.p7s")
        (d / "permissions.xml").write_text(PERMISSIONS.format(cn=cn))
        sign(d, "permissions.xml", "permissions.p7s", str(ca_cert), str(ca_key))
    return root


if __name__ == "__main__":
    make(sys.argv[1], sys.argv[2:])
