#!/usr/bin/python3
"""Writes the binary seed inputs of tests/fuzz/corpus/ (native_can, can_signal_decoder,
native_uart, xbus): valid frames and streams per the specs, plus a few edge cases. The text
seeds (DBC, TOML, JSON, CSV, candump, requests) are committed as written. Run from anywhere:
    /usr/bin/python3 tests/fuzz/make_seeds.py
"""
import os
import struct

HERE = os.path.dirname(os.path.abspath(__file__))


def write(target, name, data):
    d = os.path.join(HERE, "corpus", target)
    os.makedirs(d, exist_ok=True)
    with open(os.path.join(d, name), "wb") as f:
        f.write(bytes(data))


class Fdp:
    """Builds inputs in the layout FuzzedDataProvider reads: ConsumeBytes from the front,
    integers (most significant byte first) and bools from the back."""

    def __init__(self):
        self.front = bytearray()
        self.back = bytearray()  # in consumption order

    def integral(self, value, lo, hi):
        rng = hi - lo
        n = 0
        while n < 8 and (rng >> (8 * n)) > 0:
            n += 1
        v = value - lo
        self.back += bytes((v >> (8 * (n - 1 - i))) & 0xFF for i in range(n))

    def u8(self, v):
        self.integral(v, 0, 255)

    def i8(self, v):
        self.integral(v, -128, 127)

    def u16(self, v):
        self.integral(v, 0, 0xFFFF)

    def i16(self, v):
        self.integral(v, -32768, 32767)

    def boolean(self, b):
        self.u8(1 if b else 0)

    def raw(self, data):
        self.front += bytes(data)

    def data(self):
        return bytes(self.front) + bytes(reversed(self.back))


# ── native CAN (fuzz_native_can.cpp's layout) ──────────────────────────────────────────

def gyro(x, y, z, c):
    return struct.pack("<hhhH", x, y, z, c)


def status(temp, bits, rate, c):
    return struct.pack("<hBBHH", temp, bits, 1, rate, c)


def fd_sample(g, a, c, temp, bits, rate):
    return struct.pack("<hhhhhhHhBBH", *g, *a, c, temp, bits, 1, rate)


def native_can_seed(frames, two_nodes=False, sample_clock=True, tail=True):
    f = Fdp()
    f.boolean(two_nodes)
    if two_nodes:
        f.integral(1, 1, 15)
    f.boolean(sample_clock)
    f.integral(4, 1, 64)
    for offset, fd, payload, dt in frames:
        f.u8(0)  # a native id
        f.integral(offset, 0, 0x2F)
        f.boolean(fd)
        f.integral(len(payload), 0, 64 if fd else 8)
        f.raw(payload)
        f.i8(dt)
    if tail:  # the round trip: node, sample, FD status
        f.integral(3, 0, 15)
        f.u16(65535)
        for v in (1, -2, 32767, -32768, 256, 0):
            f.i16(v)
        f.i16(2512)
        f.u8(1)
        f.integral(200, 100, 1000)
    return f.data()


def native_can_seeds():
    walk = []
    for k in range(6):
        c = (65533 + k) & 0xFFFF
        if k % 3 == 0:
            walk.append((2, False, status(2500 + k, 0, 200, c), -50))
        walk.append((0, False, gyro(10 * k, -5, 300, c), -50))
        walk.append((1, False, gyro(-1, 2, 1000 + k, c), -50))
    write("native_can", "walk", native_can_seed(walk))
    # Accel before gyro, node 1, a counter gap, a duplicate, a short frame, a reserved id.
    odd = [(0x11, False, gyro(1, 2, 3, 7), 0), (0x10, False, gyro(4, 5, 6, 7), 0),
           (0x10, False, gyro(4, 5, 6, 9), 0), (0x10, False, gyro(4, 5, 6, 9), 0),
           (0x11, False, gyro(1, 2, 3, 9)[:5], 0), (0x14, False, b"\x00" * 8, 0),
           (0x10, False, gyro(32767, -32768, 0, 3), -128)]
    write("native_can", "pairing", native_can_seed(odd, two_nodes=True, sample_clock=False))
    fd = [(3, True, fd_sample((1, 2, 3), (4, 5, 6), c, -32768 if c == 2 else 3000, c & 3, 500)
           + b"\xAA" * 4, -90) for c in range(4)]
    fd[1] = (3, True, fd[1][2][:17] + b"\x02" + fd[1][2][18:], -90)  # another version
    write("native_can", "fd", native_can_seed(fd))


# ── DBC-driven decoder (fuzz_can_signal_decoder.cpp's layout) ──────────────────────────

def can_signal_seed(decoder, frames):
    f = Fdp()
    f.u8(0)  # frames mode
    f.integral(decoder, 0, 2)
    for index, payload in frames:
        f.u8(index)
        f.boolean(False)
        f.integral(len(payload), 0, 8)
        f.raw(payload)
        f.i8(-50)
    return f.data()


def can_signal_seeds():
    # Message indices follow the order of BO_ lines in each DBC.
    native = []
    for c in range(4):
        native += [(0, gyro(c, -c, 100, c)), (1, gyro(9, 8, 7, c))]
        if c == 1:
            native.append((2, status(2600, 0, 200, c)))
    write("can_signal_decoder", "native", can_signal_seed(0, native))
    xsens = []
    for c in range(4):
        xsens += [(0, struct.pack(">I", 10000 + 100 * c)), (1, struct.pack(">H", c)),
                  (2, struct.pack(">hhh", 512, -512, c)), (3, struct.pack(">hhh", 0, 0, 2511)),
                  (4, struct.pack(">h", 25 * 256))]
    write("can_signal_decoder", "xsens", can_signal_seed(1, xsens))
    j1939 = []
    for c in range(3):
        j1939 += [(0, struct.pack("<HHHH", 32000, 32000 + c, 0xFAFF, 0xFFFF)),
                  (1, struct.pack("<HHHH", 32000, 32000, 32981, 0xFFFF))]
    j1939.append((0, struct.pack("<HHHH", 0xFE00, 0xFFFF, 0xFB00, 0)))  # error / not available
    write("can_signal_decoder", "j1939", can_signal_seed(2, j1939))
    # Mapping mode: a mapping document against the native DBC.
    with open(os.path.join(HERE, "..", "..", "proto", "can", "native-v1-node0.toml"), "rb") as m:
        write("can_signal_decoder", "mapping", b"\x03" + m.read())


# ── native UART ────────────────────────────────────────────────────────────────────────

def crc16(data, crc=0xFFFF):
    for b in data:
        crc ^= b << 8
        for _ in range(8):
            crc = ((crc << 1) ^ 0x1021) & 0xFFFF if crc & 0x8000 else (crc << 1) & 0xFFFF
    return crc


def uart_frame(ftype, counter, ts, payload):
    body = bytes([7 + len(payload), ftype]) + struct.pack("<HI", counter, ts) + payload
    return b"\xA5\x5A" + body + struct.pack("<H", crc16(body))


def imu(counter, ts, g, a, temp=2500, st=0):
    return uart_frame(1, counter, ts, struct.pack("<hhhhhhhB", *g, *a, temp, st))


def uart_seeds():
    s = b"".join(imu((65534 + k) & 0xFFFF, (0xFFFFF000 + 5000 * k) & 0xFFFFFFFF,
                     (k, -k, 100), (0, 0, 1000), 2500 + k) for k in range(5))
    write("native_uart", "walk", s)
    bad = bytearray(imu(1, 0, (1, 2, 3), (4, 5, 6)))
    bad[10] ^= 0xFF  # CRC error
    edge = (b"\x00\xA5\xA5\x5A" + bytes(bad) + imu(2, 5000, (32767, -32768, 0), (0, 0, 0),
                                                   -32768, 3)
            + uart_frame(2, 3, 10000, b"xyz") + b"\xA5\x5A\x03" + imu(5, 15000, (0,) * 3, (0,) * 3)
            + imu(5, 14000, (1,) * 3, (1,) * 3) + imu(4, 20000, (0,) * 3, (0,) * 3)[:-3])
    write("native_uart", "edge", edge)


# ── Xbus ───────────────────────────────────────────────────────────────────────────────

def xbus(mid, data, bid=0xFF):
    if len(data) >= 255:
        head = bytes([bid, mid, 0xFF]) + struct.pack(">H", len(data))
    else:
        head = bytes([bid, mid, len(data)])
    body = head + bytes(data)
    return b"\xFA" + body + bytes([(-sum(body)) & 0xFF])


def item(did, data):
    return struct.pack(">HB", did, len(data)) + data


def mtdata2(counter, stf, gyro_v, acc_v, fmt=0, temp=None, status=None):
    enc = {0: lambda v: struct.pack(">f", v), 3: lambda v: struct.pack(">d", v),
           1: lambda v: struct.pack(">i", round(v * (1 << 20))),
           2: lambda v: struct.pack(">Ih", round(v * (1 << 32)) & 0xFFFFFFFF,
                                    round(v * (1 << 32)) >> 32)}[fmt]
    d = b""
    if temp is not None:
        d += item(0x0810 | fmt, enc(temp))
    d += item(0x1020, struct.pack(">H", counter)) + item(0x1060, struct.pack(">I", stf))
    d += item(0x4020 | fmt, b"".join(enc(v) for v in acc_v))
    d += item(0x8020 | fmt, b"".join(enc(v) for v in gyro_v))
    if status is not None:
        d += item(0xE020, struct.pack(">I", status))
    return xbus(0x36, d)


def xbus_seeds():
    s = b"\x00" + b"".join(mtdata2((65534 + k) & 0xFFFF, 100 * k, (0.1 * k, 0, -0.2),
                                   (0, 0.5, 9.81), temp=25.0) for k in range(4))
    write("xbus", "walk_float32", s)
    write("xbus", "formats", b"\x02" + b"".join(mtdata2(k, (0xFFFFFF00 + 100 * k) & 0xFFFFFFFF, (1.5, -2.25, 3),
                                                        (0, 0, -9.81), fmt=k, temp=-10.5,
                                                        status=0x3F00 if k == 2 else 0)
                                                for k in range(4)))
    bad = bytearray(mtdata2(9, 0, (0, 0, 0), (0, 0, 0)))
    bad[-1] ^= 1
    nan = xbus(0x36, item(0x1020, struct.pack(">H", 10)) + item(0x8020, struct.pack(">fff", float("nan"), float("inf"), 0)))
    only_acc = xbus(0x36, item(0x4020, struct.pack(">fff", 0, 0, 9.8)))
    wrong_size = xbus(0x36, item(0x8020, b"\x00" * 8) + item(0x4020, b"\x00" * 12))
    short = xbus(0x36, b"\x80\x20\x0C\x00")
    ext = xbus(0x36, item(0x1020, b"\x00\x0B") + item(0x0001, b"\x00" * 250) + item(0x4020, struct.pack(">fff", 1, 2, 3)))
    other = xbus(0x3E, b"", bid=0x01) + xbus(0x10, b"\x01\x02")
    write("xbus", "edge", b"\x01\xFA\xFF\xFA" + bytes(bad) + nan + only_acc + wrong_size + short
          + ext + other + b"\xFA\xFF\xFF\xFF\xFF")


if __name__ == "__main__":
    native_can_seeds()
    can_signal_seeds()
    uart_seeds()
    xbus_seeds()
