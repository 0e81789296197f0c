"""What crosses a lab host's link: every IPv4/UDP frame, one JSON line each (no tcpdump here).

    python tests/netns_sniff.py IFNAME OUT.jsonl SECONDS

Run in the lab's bridge namespace on a host's port (``Lab.sniff``). A frame the bridge sends
to the host is ``"out": true``. The tap sits after the port's queue, so a frame a shaped link
dropped on the way out of the bridge is not seen, and one the host's own queue dropped never
arrives. Each line holds ``t`` (s since the start), ``out``, ``src``, ``dst``, ``len`` (the IP
total length), ``frag`` (the fragment offset, bytes) and ``mf`` (more fragments follow). A
datagram's first frame also has ``sport``, ``dport``, ``udp`` (the UDP length: the whole
datagram's, however many frames carry it) and ``rtps``: the RTPS submessages in that frame, as
``[id, writer entity id]`` for DATA / DATA_FRAG and ``[id]`` otherwise.

:func:`read` reads the lines back; :func:`summarise` turns them into datagram counts per
direction: how many IP split, the largest, and the split ones by the DDS writer that sent
them (:data:`WRITERS`: SPDP is the participant announcement, SEDP the endpoint announcements).
"""
from __future__ import annotations

import json
import socket
import struct
import sys
import time
from collections import Counter

ETH_P_ALL = 0x0003
ETH_P_IP = b"\x08\x00"
PACKET_OUTGOING = 4
UDP = 17
DATA, DATA_FRAG = 0x15, 0x16
#: Fast DDS's builtin writers by entity id (RTPS 2.x, section 9.3.1.4; the type lookup service's
#: are Fast DDS's own); any other writer is a user topic's.
WRITERS = {"000100c2": "SPDP", "000003c2": "SEDP publications", "000004c2": "SEDP subscriptions",
           "000200c2": "participant message", "000300c3": "type lookup request",
           "000301c3": "type lookup reply"}


def rtps_submessages(payload: bytes) -> list | None:
    """The submessages of an RTPS message (as far as ``payload`` holds it), or None."""
    if payload[:4] != b"RTPS":
        return None
    out, i = [], 20                      # after the 20-byte header
    while i + 4 <= len(payload):
        sid, flags = payload[i], payload[i + 1]
        (length,) = struct.unpack("<H" if flags & 1 else ">H", payload[i + 2:i + 4])
        body = payload[i + 4:i + 4 + length] if length else payload[i + 4:]
        out.append([sid, body[8:12].hex()] if sid in (DATA, DATA_FRAG) and len(body) >= 12
                   else [sid])
        if length == 0:                  # the last submessage runs to the end
            break
        i += 4 + length
    return out


def parse_frame(frame: bytes, outgoing: bool) -> dict | None:
    """One Ethernet frame as a record (see the module docstring); None if not IPv4/UDP."""
    if frame[12:14] != ETH_P_IP:
        return None
    ip = frame[14:]
    if len(ip) < 20 or ip[9] != UDP:
        return None
    ihl = (ip[0] & 15) * 4
    (total,), (flags,) = struct.unpack(">H", ip[2:4]), struct.unpack(">H", ip[6:8])
    rec = {"out": bool(outgoing), "src": socket.inet_ntoa(ip[12:16]),
           "dst": socket.inet_ntoa(ip[16:20]), "len": total, "frag": (flags & 0x1FFF) * 8,
           "mf": bool(flags & 0x2000)}
    if rec["frag"] == 0:
        sport, dport, length = struct.unpack(">HHH", ip[ihl:ihl + 6])
        rec.update(sport=sport, dport=dport, udp=length,
                   rtps=rtps_submessages(ip[ihl + 8:]))
    return rec


def read(path) -> list[dict]:
    """The records of a capture file; a capture still running may have a last line cut short,
    which is left out."""
    with open(path) as f:
        return [json.loads(line) for line in f if line.endswith("}\n")]


def _writers(rec: dict) -> str:
    names = sorted({WRITERS.get(s[1], "user") for s in rec.get("rtps") or [] if len(s) > 1})
    return " + ".join(names) or "no DATA"


def summarise(records: list[dict]) -> dict:
    """Datagrams per direction (``"to host"`` / ``"from host"``): counts, the split ones."""
    out = {}
    for key, outgoing in (("from host", False), ("to host", True)):
        firsts = [r for r in records if r["out"] == outgoing and r["frag"] == 0]
        split = [r for r in firsts if r["mf"]]
        out[key] = {"frames": sum(r["out"] == outgoing for r in records),
                    "datagrams": len(firsts), "split by IP": len(split),
                    "largest": max((r["udp"] for r in firsts), default=0),
                    "split, by writer": dict(Counter(map(_writers, split)).most_common())}
    return out


def main(argv=None) -> int:
    ifname, path, seconds = (argv or sys.argv[1:])[:3]
    sock = socket.socket(socket.AF_PACKET, socket.SOCK_RAW, socket.ntohs(ETH_P_ALL))
    sock.bind((ifname, 0))
    sock.settimeout(0.5)
    t0 = time.monotonic()
    with open(path, "w") as f:
        while time.monotonic() - t0 < float(seconds):
            try:
                frame, addr = sock.recvfrom(70000)
            except socket.timeout:
                continue
            except OSError:                  # the lab took the port down: the capture ends
                break
            rec = parse_frame(frame, addr[2] == PACKET_OUTGOING)
            if rec is not None:
                f.write(json.dumps({"t": round(time.monotonic() - t0, 4), **rec}) + "\n")
                f.flush()
    return 0


if __name__ == "__main__":
    sys.exit(main())
