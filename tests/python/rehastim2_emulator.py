"""A RehaStim 2 emulator on a pseudo-terminal, for the tests: it plays the device's side
of ScienceMode2's channel list mode, as its protocol description and pysciencemode's
client expect, and records with timestamps what it would deliver.

- It sends Init every 0.1 s until the host answers InitAck.
- It checks every packet as the device would (start and stop bytes, checksum, length,
  stuffing) and ignores a bad one (logged as `bad_packet`); it checks each command's
  data (channels, intervals, pulse widths up to 500 us, currents up to 130 mA) and
  answers with the command's acknowledgement, result 0 or -2 (parameter error), -3
  (wrong mode) for a start before the channels are initialised.
- Its watchdog: stimulating and no packet for WATCHDOG seconds (the "about a second" of
  the device's description; 1.0 s here), it stops stimulating (`watchdog_stop`).
- Every answer carries the packet number of the command it answers (Init, the
  device's own packet, its own count); GetStimulationMode is answered at any time, so
  a host that opens the port of a device a session before it acknowledged (it sends no
  Init then) can find out what the device is doing.
- Faults, after the n-th StartChannelListMode: `electrode_error` (it answers with
  StimulationError -2 and stops), `extra_ack` (its acknowledgement twice), `silent` (it answers nothing more, but still records
  what it hears), `garbage` (bytes that are no packet instead of the acknowledgement),
  `close` (the line is closed: the device is unplugged).

The log is a list of dicts with `t` (time.monotonic(), the clock other processes of the
machine share) and `event`: init_sent, init_ack, init_channel_list, start (with the
pulses: channel, mode, pulse width, current), stop, watchdog_stop, electrode_error,
silent, garbage, closed, bad_packet, unknown_command, watchdog_packet.
"""

import os
import select
import threading
import time
import tty

START, STOP, STUFFING, KEY = 0xF0, 0x0F, 0x81, 0x55
RESERVED = {0xF0, 0x0F, 0x81, 0x55, 0x0A}
WATCHDOG = 1.0


def crc8(data):
    crc = 0
    for b in data:
        crc ^= b
        for _ in range(8):
            crc = ((crc << 1) ^ 0x07) & 0xFF if crc & 0x80 else (crc << 1) & 0xFF
    return crc


def device_packet(number, command, data=()):
    """A packet from the device, stuffed as the protocol says (81, then XOR 0x55)."""
    payload = []
    for b in [number, command, *data]:
        b &= 0xFF
        payload += [STUFFING, b ^ KEY] if b in RESERVED else [b]
    return bytes([START, STUFFING, crc8(payload) ^ KEY, STUFFING, len(payload) ^ KEY, *payload, STOP])


def decode(raw):
    """(number, command, data) of a packet from the host, or a reason it is not one."""
    if len(raw) < 8 or raw[0] != START or raw[-1] != STOP or raw[1] != STUFFING or raw[3] != STUFFING:
        return "malformed frame"
    checksum, length, payload = raw[2] ^ KEY, raw[4] ^ KEY, raw[5:-1]
    if len(payload) != length:
        return f"length {length} but {len(payload)} bytes"
    if crc8(payload) != checksum:
        return "checksum"
    plain, i = [], 0
    while i < len(payload):
        if payload[i] == STUFFING:
            if i + 1 >= len(payload):
                return "stuffing at the end"
            plain.append(payload[i + 1] ^ KEY)
            i += 2
        else:
            plain.append(payload[i])
            i += 1
    # the number and the command as on the wire (the host may stuff them in place)
    return plain[0], plain[1], plain[2:]


class Emulator:
    def __init__(self, faults=None):
        self.faults = dict(faults or {})
        self.master, self.slave = os.openpty()
        tty.setraw(self.slave)
        self.path = os.ttyname(self.slave)
        self.log = []
        self.number = 0
        self.acknowledged = False
        self.channels = []
        self.stimulating = False
        self.starts = 0
        self.silent = False
        self.closed = False
        self.last_packet = time.monotonic()
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    def record(self, event, **details):
        self.log.append(dict(t=time.monotonic(), event=event, **details))

    def events(self, name):
        return [e for e in self.log if e["event"] == name]

    def close(self):
        self._stop.set()
        self._thread.join(timeout=2)
        for fd in (self.master, self.slave):
            try:
                os.close(fd)
            except OSError:
                pass

    def send(self, command, data=(), number=None):
        """A packet from the device: an answer carries the number of the command it
        answers (`number`); a packet of the device's own (Init) its own count."""
        if self.silent or self.closed:
            return
        if number is None:
            number = self.number
            self.number = (self.number + 1) % 256
        os.write(self.master, device_packet(number, command, data))

    def _run(self):
        buffer = b""
        last_init = 0.0
        while not self._stop.is_set() and not self.closed:
            now = time.monotonic()
            if not self.acknowledged and now - last_init >= 0.1:
                self.send(1, [0x01])  # Init, protocol version 1
                self.record("init_sent")
                last_init = now
            if self.stimulating and now - self.last_packet > WATCHDOG:
                self.stimulating = False
                self.record("watchdog_stop", silence=now - self.last_packet)
            ready, _, _ = select.select([self.master], [], [], 0.005)
            if not ready:
                continue
            try:
                chunk = os.read(self.master, 4096)
            except OSError:
                continue  # no host on the line (it closed the port): wait for one
            buffer += chunk
            while True:
                start = buffer.find(bytes([START]))
                if start < 0:
                    buffer = b""
                    break
                buffer = buffer[start:]
                stop = buffer.find(bytes([STOP]), 5)
                if stop < 0:
                    break
                raw, buffer = buffer[:stop + 1], buffer[stop + 1:]
                self.last_packet = time.monotonic()
                self._packet(raw)

    def _packet(self, raw):
        decoded = decode(raw)
        if isinstance(decoded, str):
            self.record("bad_packet", why=decoded, raw=raw.hex())
            return
        number, command, data = decoded
        if command == 2:  # InitAck
            self.acknowledged = True
            self.record("init_ack", number=number, result=data[:1])
        elif command == 4:  # Watchdog
            self.record("watchdog_packet", number=number)
        elif command == 10:  # GetStimulationMode
            mode = 2 if self.stimulating else (1 if self.channels else 0)
            self.record("get_mode", number=number, mode=mode)
            self.send(11, [0, mode], number)
        elif command == 30:  # InitChannelListMode
            self._init_channel_list(number, data)
        elif command == 32:  # StartChannelListMode
            self._start(number, data)
        elif command == 34:  # StopChannelListMode
            self.stimulating = False
            self.channels = []
            self.record("stop", number=number)
            self.send(35, [0], number)
        else:
            self.record("unknown_command", command=command)
            self.send(3, [], number)

    def _init_channel_list(self, number, data):
        ok = len(data) == 7
        if ok:
            factor, bits, low_bits, inter_pulse, msb, lsb, mode = data
            interval = ((msb << 8) | lsb) * 0.5 + 1.0
            ok = factor <= 7 and bits != 0 and low_bits & ~bits == 0 and 8.0 <= interval <= 1025.0 and mode == 0
        if not ok:
            self.record("init_channel_list", number=number, refused=list(data))
            self.send(31, [-2], number)
            return
        self.channels = [c + 1 for c in range(8) if bits >> c & 1]
        self.record("init_channel_list", number=number, channels=self.channels, interval=interval,
                    inter_pulse=inter_pulse / 2 + 1.5)
        self.send(31, [0], number)

    def _start(self, number, data):
        if not self.channels:
            self.record("start_refused", number=number, why="not initialised")
            self.send(33, [-3], number)
            return
        if len(data) != 4 * len(self.channels):
            self.record("start_refused", number=number, why="channel count")
            self.send(33, [-2], number)
            return
        pulses = []
        for i, channel in enumerate(self.channels):
            mode, msb, lsb, current = data[4 * i:4 * i + 4]
            width = (msb << 8) | lsb
            if mode > 2 or width > 500 or current > 130:
                self.record("start_refused", number=number, why=f"channel {channel}: {list(data[4 * i:4 * i + 4])}")
                self.send(33, [-2], number)
                return
            pulses.append(dict(channel=channel, mode=mode, pulse_width=width, current=current))
        self.starts += 1
        fault = next((f for f, n in self.faults.items() if n == self.starts), None)
        if fault == "electrode_error":
            self.stimulating = False
            self.record("electrode_error", number=number)
            self.send(38, [-2])
            return
        self.stimulating = any(p["pulse_width"] > 0 and p["current"] > 0 for p in pulses)
        self.record("start", number=number, pulses=pulses)
        if self.silent:
            return
        if fault == "silent":
            self.silent = True
            self.record("silent")
            return
        if fault == "garbage":
            self.record("garbage")
            os.write(self.master, bytes([0x12, 0x34, 0x56, 0x78]))
            return
        if fault == "close":
            self.record("closed")
            self.closed = True
            self.stimulating = False
            os.close(self.master)
            os.close(self.slave)
            return
        self.send(33, [0], number)
        if fault == "extra_ack":
            # one acknowledgement too many: this Start's, again
            self.record("extra_ack", number=number)
            self.send(33, [0], number)


if __name__ == "__main__":
    emulator = Emulator()
    print(emulator.path, flush=True)
    try:
        while True:
            time.sleep(1)
    except KeyboardInterrupt:
        emulator.close()
