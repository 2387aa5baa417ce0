#!/usr/bin/env python3
"""Writes the hand-made seed files of tests/fuzz/corpus (docs/fuzzing.md). Re-running it rewrites them
identically. The recorded seeds of fuzz_canopen_master come from fuzz_canopen_master_seed_writer instead,
the YAML seeds are files copied or written by hand.

  python3 tests/fuzz/make_seeds.py            (from the repository root)
"""
import os
import re
import struct
import zlib

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
CORPUS = os.path.join(ROOT, "tests", "fuzz", "corpus")
EXTENDED, RTR, FD, BRS, ERROR = 1, 2, 4, 8, 32


def frame(can_id, data=b"", flags=0, length=None):
    """One frame record of tests/fuzz/fuzz_frames.hpp."""
    n = len(data) if length is None else length
    wide = flags & (EXTENDED | ERROR)
    return bytes([flags]) + struct.pack("<I" if wide else "<H", can_id) + bytes([n]) + data


def candump_frames(path):
    """The frames of a `candump -L` log (classic `ID#DATA`, FD `ID##FDATA`, remote `ID#R`)."""
    out = []
    for line in open(path):
        m = re.match(r"\(\S+\)\s+\S+\s+([0-9A-Fa-f]+)#(#?)([0-9A-Fa-f]*|R)\s*$", line)
        if not m:
            continue
        ident, fd, rest = m.group(1), m.group(2), m.group(3)
        flags = EXTENDED if len(ident) > 3 else 0
        if rest == "R":
            out.append(frame(int(ident, 16), b"", flags | RTR))
            continue
        if fd:
            fl, rest = int(rest[0], 16), rest[1:]
            flags |= FD | (BRS if fl & 1 else 0)
        out.append(frame(int(ident, 16), bytes.fromhex(rest), flags))
    return out


def write(target, name, data):
    d = os.path.join(CORPUS, target)
    os.makedirs(d, exist_ok=True)
    with open(os.path.join(d, name), "wb") as f:
        f.write(data)


def codec_header(words, setup=0, node=3, download_len=0, server_node=3):
    """PDO mapping (count, 8 entries of index u16, sub, bits code) and the SDO client/server setup."""
    h = bytes([len(words)])
    for i in range(8):
        w = words[i] if i < len(words) else 0
        bits = {8: 0, 16: 1, 32: 2}[w & 0xFF] if w else 0
        h += struct.pack("<HBB", w >> 16, (w >> 8) & 0xFF, bits)
    return h + bytes([setup, node - 1, download_len, server_node - 1])


def codec_seeds():
    log = candump_frames(os.path.join(ROOT, "tests", "can", "data", "canopen_sample.log"))
    tpdo1 = [0x60410010, 0x60610008, 0x60640020]
    tpdo2 = [0x606C0020, 0x60770010]
    fd_tpdo1 = tpdo1 + tpdo2
    rpdo1 = [0x60400010, 0x60600008, 0x607A0020]
    # The sample log (upload of 0x1008 from node 3: the client uploads it too), with each mapping.
    write("fuzz_canopen_codec", "canopen_sample_log_tpdo1", codec_header(tpdo1, setup=0x00) + b"".join(log))
    write("fuzz_canopen_codec", "canopen_sample_log_tpdo2", codec_header(tpdo2, setup=0x00) + b"".join(log))
    write("fuzz_canopen_codec", "canopen_sample_log_rpdo1", codec_header(rpdo1, setup=0x00) + b"".join(log))
    # A segmented download of 10 bytes to node 3's 0x2000 (client) answered by a server; the server of
    # node 5 sees requests for itself.
    dl = [frame(0x583, bytes([0x60, 0x00, 0x20, 0x00, 0, 0, 0, 0])),
          frame(0x583, bytes([0x20, 0, 0, 0, 0, 0, 0, 0])),
          frame(0x583, bytes([0x30, 0, 0, 0, 0, 0, 0, 0])),
          frame(0x605, bytes([0x40, 0x00, 0x20, 0x00, 0, 0, 0, 0])),
          frame(0x605, bytes([0x60, 0, 0, 0, 0, 0, 0, 0])),
          frame(0x605, bytes([0x21, 0x00, 0x20, 0x01, 9, 0, 0, 0])),
          frame(0x605, bytes([0x00, 1, 2, 3, 4, 5, 6, 7])),
          frame(0x605, bytes([0x1B, 8, 9, 0, 0, 0, 0, 0])),
          frame(0x605, bytes([0x2F, 0x01, 0x20, 0x00, 1, 0, 0, 0]))]
    write("fuzz_canopen_codec", "sdo_segmented_download_and_server",
          codec_header(fd_tpdo1, setup=0x01, node=3, download_len=10, server_node=5) + b"".join(dl))
    # FD TPDO1 (13 bytes in 16), error frames (bus-off, controller passive + counters), NMT, SYNC counter.
    misc = [frame(0x183, bytes(range(16)), FD | BRS),
            frame(0x040, bytes(8), ERROR),
            frame(0x204, bytes([0, 0x30, 0, 0, 0, 0, 0x80, 0x7F]), ERROR),
            frame(0x000, bytes([0x81, 0x00])),
            frame(0x080, bytes([0x05])),
            frame(0x703, bytes([0x85]))]
    write("fuzz_canopen_codec", "fd_error_nmt_sync", codec_header(fd_tpdo1) + b"".join(misc))


def ball_packet(seq, stamp, x, y, z, valid=True):
    b = struct.pack("<IBBHIqddd", 0x4C414252, 1, 1 if valid else 0, 0, seq, stamp, x, y, z)
    return b + struct.pack("<I", zlib.crc32(b) & 0xFFFFFFFF)


def ball_seeds():
    start = 5_000_000_000
    now = start + 1_000_000_000  # what the harness makes of the clock field
    recs = b""
    for i in range(6):
        p = ball_packet(100 + i, now - 2_000_000 + i * 1_000_000, 2.5 - 0.1 * i, 0.1, 1.3 + 0.01 * i, valid=i != 3)
        recs += bytes([0x02, len(p)]) + p  # clock +1 ms, CRC left as written
    bad = [ball_packet(200, now, float("nan"), 0, 0),          # non-finite: out of range
           ball_packet(201, now, 11.0, 0, 0),                   # beyond 10 m
           ball_packet(199, now, 1, 1, 1),                      # out of order after 201? (older)
           ball_packet(202, now - 500_000_000, 1, 1, 1),        # stale
           ball_packet(203, now + 50_000_000, 1, 1, 1),         # in the future
           ball_packet(204, now, 1, 1, 1)[:47],                  # short
           ball_packet(205, now, 1, 1, 1) + b"\0",              # long
           b"XBAL" + ball_packet(206, now, 1, 1, 1)[4:]]        # bad magic (CRC fixed by ctl bit 0)
    for i, p in enumerate(bad):
        recs += bytes([0x01 if i == 7 else 0x00, len(p)]) + p
    write("fuzz_ball_packet", "stream_valid_and_rejected", struct.pack("<Q", start) + recs)
    write("fuzz_ball_packet", "one_valid_packet",
          struct.pack("<Q", start) + bytes([0, 48]) + ball_packet(1, now, 0.5, 0, 0.55))


def master_seeds():
    """Inputs that start from the enabled snapshot (start byte 2 classic, 3 FD)."""
    def tpdos(sw, mode=8, pos=0, vel=0, tq=0):
        return bytes([6]) + struct.pack("<HbiiH", sw, mode, pos, vel, tq & 0xFFFF)
    hb = bytes([7, 0x05])
    cyc = bytes([4, 0])
    run = (tpdos(0x0637) + hb + cyc) * 3
    qs = bytes([5, 2]) + (tpdos(0x0617, vel=100) + hb + cyc) * 2 + (tpdos(0x0617) + hb + cyc) * 3
    dis = bytes([5, 1]) + (tpdos(0x0640) + hb + cyc) * 3
    write("fuzz_canopen_master", "snapshot-classic-run-quick-stop-disable", bytes([2]) + run + qs + dis)
    write("fuzz_canopen_master", "snapshot-fd-run-quick-stop-disable", bytes([3]) + run + qs + dis)
    # Bus-off error frame, an EMCY, a TPDO of the wrong length, a late cycle.
    trip = bytes([0]) + frame(0x040, bytes(8), ERROR) + cyc
    write("fuzz_canopen_master", "snapshot-classic-bus-off", bytes([2]) + run + trip)
    emcy = bytes([0]) + frame(0x083, bytes([0x10, 0x23, 0x03, 1, 2, 3, 4, 5])) + cyc
    write("fuzz_canopen_master", "snapshot-classic-emcy", bytes([2]) + run + emcy)
    short = bytes([0]) + frame(0x183, bytes([0x37, 0x06])) + bytes([4, 0xF8])
    write("fuzz_canopen_master", "snapshot-classic-short-tpdo-late-cycle", bytes([2]) + run + short)


if __name__ == "__main__":
    codec_seeds()
    ball_seeds()
    master_seeds()
