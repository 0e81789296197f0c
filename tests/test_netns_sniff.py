"""The link capture's parser (tests/netns_sniff.py) on frames made by hand: no root needed."""
import socket
import struct

import netns_sniff


def _frame(udp_len, payload, frag=0, mf=False, src="10.0.0.2", dst="10.0.0.1"):
    """An Ethernet frame of one IPv4 fragment; the UDP header only in the first."""
    body = (struct.pack(">HHHH", 7410, 7412, udp_len, 0) + payload) if frag == 0 else payload
    ip = struct.pack(">BBHHHBBH4s4s", 0x45, 0, 20 + len(body), 1, (mf << 13) | (frag // 8), 64,
                     17, 0, socket.inet_aton(src), socket.inet_aton(dst))
    return b"\0" * 12 + b"\x08\x00" + ip + body


def _rtps(*writers):
    """An RTPS message: INFO_TS, then one DATA per writer entity id (hex)."""
    msg = b"RTPS\x02\x03\x01\x0f" + b"\0" * 12 + bytes([0x09, 0x01]) + struct.pack("<H", 8)
    msg += b"\0" * 8
    for w in writers:
        body = b"\0" * 4 + b"\0" * 4 + bytes.fromhex(w) + b"\0" * 12
        msg += bytes([0x15, 0x01]) + struct.pack("<H", len(body)) + body
    return msg


def test_a_split_datagram_is_counted_once_by_its_writers_and_its_whole_length():
    sedp = _rtps("000003c2", "000004c2")
    frames = [
        netns_sniff.parse_frame(_frame(9000, sedp, mf=True), outgoing=False),   # first of 7
        netns_sniff.parse_frame(_frame(0, b"x" * 1480, frag=1480, mf=True), outgoing=False),
        netns_sniff.parse_frame(_frame(0, b"x" * 100, frag=2960), outgoing=False),
        netns_sniff.parse_frame(_frame(len(_rtps("1234abcd")) + 8, _rtps("1234abcd")), True),
    ]
    first = frames[0]
    assert (first["udp"], first["mf"], first["frag"], first["src"]) == (9000, True, 0, "10.0.0.2")
    assert first["rtps"] == [[0x09], [0x15, "000003c2"], [0x15, "000004c2"]]
    assert "udp" not in frames[1] and frames[1]["frag"] == 1480
    got = netns_sniff.summarise([{"t": 0.0, **f} for f in frames])
    assert got["from host"] == {"frames": 3, "datagrams": 1, "split by IP": 1, "largest": 9000,
                                "split, by writer": {
                                    "SEDP publications + SEDP subscriptions": 1}}
    assert got["to host"]["datagrams"] == 1 and got["to host"]["split by IP"] == 0


def test_frames_other_than_ipv4_udp_are_skipped():
    arp = b"\0" * 12 + b"\x08\x06" + b"\0" * 28
    tcp = bytearray(_frame(100, b"x"))
    tcp[14 + 9] = 6
    assert netns_sniff.parse_frame(arp, False) is None
    assert netns_sniff.parse_frame(bytes(tcp), False) is None
    assert netns_sniff.rtps_submessages(b"not rtps") is None


def test_a_capture_file_is_read_without_a_last_line_cut_short(tmp_path):
    path = tmp_path / "sniff.jsonl"
    path.write_text('{"t": 0.1, "out": true}\n{"t": 0.2, "out": false}\n{"t": 0.3, "o')
    assert netns_sniff.read(path) == [{"t": 0.1, "out": True}, {"t": 0.2, "out": False}]
