"""An outsider on the node's DDS domain that never joins it: it sends forged RTPS DATA_FRAG
submessages, each ~1 KB, claiming samples of 512 MiB, 1 GiB and 4 GiB (issue 14, item 1), to
every UDP port the node listens on, addressed to the discovery readers every participant has and
to the first user readers' entity ids, from writers nobody discovered. RustDDS 0.15.1 allocated
each claimed sample at its first fragment: the node aborted ("memory allocation of 4294967040
bytes failed").

Usage: forge_peer.py NODE_PID [--sockets-only]. Prints a JSON line: the node's UDP sockets
(address, port), how many datagrams were sent, whether the node is alive and its RSS after (the
test's load peer then samples RSS while the node plans, after every forged datagram is read).
Run it where the node runs, inside a private network namespace."""

import json
import os
import socket
import struct
import sys
import time

pid = int(sys.argv[1])
sockets_only = "--sockets-only" in sys.argv[2:]


def rss_kib():
    try:
        with open(f"/proc/{pid}/status") as f:
            for line in f:
                if line.startswith("VmRSS:"):
                    return int(line.split()[1])
    except FileNotFoundError:
        pass
    return None


def node_udp_sockets():
    """(ip, port) of every UDP socket the node holds, from its fds and /proc/net/udp."""
    inodes = set()
    for fd in os.listdir(f"/proc/{pid}/fd"):
        try:
            target = os.readlink(f"/proc/{pid}/fd/{fd}")
        except OSError:
            continue
        if target.startswith("socket:["):
            inodes.add(target[8:-1])
    found = []
    with open(f"/proc/{pid}/net/udp") as f:
        next(f)
        for line in f:
            cols = line.split()
            if cols[9] in inodes:
                hexip, hexport = cols[1].split(":")
                ip = socket.inet_ntoa(struct.pack("<I", int(hexip, 16)))
                found.append((ip, int(hexport, 16)))
    return sorted(found)


def datafrag(prefix, reader, writer, sn, sample_size, fragment_size=1024):
    """An RTPS message: header and one little-endian DATA_FRAG with its first fragment."""
    header = b"RTPS" + bytes([2, 3, 0x01, 0x0F]) + prefix
    payload = b"\x00\x01\x00\x00" + bytes(fragment_size - 4)  # CDR_LE, then zeros
    body = struct.pack("<HH", 0, 28) + reader + writer
    body += struct.pack("<iI", 0, sn)  # writerSN high, low
    body += struct.pack("<IHHI", 1, 1, fragment_size, sample_size)
    body += payload
    return header + struct.pack("<BBH", 0x16, 0x01, len(body)) + body


SPDP = (bytes.fromhex("000100c7"), bytes.fromhex("000100c2"))
SEDP_PUB = (bytes.fromhex("000003c7"), bytes.fromhex("000003c2"))
SEDP_SUB = (bytes.fromhex("000004c7"), bytes.fromhex("000004c2"))
# User readers (kinds 0x04 no key, 0x07 with key) with small entity keys, as DDS implementations
# number them, written by a user writer nobody matched.
USER = [(bytes([0, 0, k, kind]), bytes([0, 0, 1, 2])) for k in range(1, 65) for kind in (0x04, 0x07)]
CLAIMS = [512 << 20, 1 << 30, 0xFFFFFF00]

def rtps_ports(found):
    return {p for _, p in found if p < 32768}


# The node's participant binds its four RTPS ports (discovery and user traffic, unicast and
# multicast) when it starts: wait for them, however slow the start (a hang guard, not a speed).
give_up = time.monotonic() + 60.0
sockets = node_udp_sockets()
while len(rtps_ports(sockets)) < 4 and time.monotonic() < give_up and rss_kib() is not None:
    time.sleep(0.1)
    sockets = node_udp_sockets()
sent = 0
if not sockets_only:
    out = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    out.setsockopt(socket.IPPROTO_IP, socket.IP_MULTICAST_TTL, 0)
    out.setsockopt(socket.IPPROTO_IP, socket.IP_MULTICAST_IF, socket.inet_aton("127.0.0.1"))
    ports = sorted(rtps_ports(sockets))
    n = 0
    for port in ports:
        for dest in ("127.0.0.1", "239.255.0.1"):
            for reader, writer in [SPDP, SEDP_PUB, SEDP_SUB] + USER:
                for claim in CLAIMS:
                    n += 1
                    # A new participant (GUID prefix) and sample for each: nothing to merge.
                    prefix = struct.pack(">4sQ", b"FRGD", n)
                    out.sendto(datafrag(prefix, reader, writer, n, claim), (dest, port))
                    sent += 1
            time.sleep(0.05)  # the node's socket buffers are finite: let it read

print(json.dumps({"sockets": sockets, "sent": sent, "alive": rss_kib() is not None, "rss_kib": rss_kib()}))
